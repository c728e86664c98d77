"""The synthetic circles of experiments.synthetic: points on the exact conic,
uniform in arc length, at the asked tilt."""

from __future__ import annotations

import numpy as np
import pytest

from estimate import project_circle
from experiments.synthetic import K_SYNTH, arc_points, random_circle, synthetic_case
from uncertainty.angles import tilt


def test_arc_points_lie_on_the_exact_conic():
    circle, _, exact = synthetic_case(3, 30.0)
    conic = project_circle(circle, K_SYNTH)
    assert np.max(np.abs(conic.sampson_distance(exact))) < 1e-8


def test_arc_points_are_uniform_in_arc_length():
    rng = np.random.default_rng(0)
    circle = random_circle(rng, 60.0)
    conic = project_circle(circle, K_SYNTH)
    p = arc_points(conic, 20000, rng)
    e = conic.to_ellipse()
    # fraction of points on the two flat sides (|local x| < a / 2) vs the arc-length fraction there
    c, s = np.cos(e.theta), np.sin(e.theta)
    x = (p[:, 0] - e.cu) * c + (p[:, 1] - e.cv) * s
    dense = conic.boundary_points(20000)
    xd = (dense[:, 0] - e.cu) * c + (dense[:, 1] - e.cv) * s
    seg = np.linalg.norm(np.diff(np.vstack([dense, dense[:1]]), axis=0), axis=1)
    expected = seg[np.abs(xd) < e.a / 2].sum() / seg.sum()
    # binomial sd at n = 20000 is ~0.0035: 4 sd
    assert abs(np.mean(np.abs(x) < e.a / 2) - expected) < 0.014


def test_tilt_of_the_synthetic_circle():
    circle, _, _ = synthetic_case(5, 42.0)
    assert np.rad2deg(tilt(circle.normal, circle.center)) == pytest.approx(42.0, abs=1e-9)
