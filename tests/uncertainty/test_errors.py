"""Bad input raises a typed UncertaintyError, never NaN."""

import importlib
import warnings

import numpy as np
import pytest

import estimate
import uncertainty as U
from tests.support.arcs import K_SYNTH, synthetic_case


@pytest.fixture(scope="module")
def pts():
    return synthetic_case(4, 25.0, n_points=40)[1]


@pytest.mark.parametrize("method", [U.posterior, U.linear, U.monte_carlo])
def test_fewer_than_5_points(method, pts):
    with pytest.raises(U.UncertaintyInputError, match="at least 5"):
        method(pts[:4], K_SYNTH, 10.0, 0.2)


@pytest.mark.parametrize("sigma", [0.0, -0.1, np.nan])
@pytest.mark.parametrize("method", [U.posterior, U.linear, U.monte_carlo])
def test_sigma_not_positive(method, pts, sigma):
    with pytest.raises(U.UncertaintyError, match="sigma"):
        method(pts, K_SYNTH, 10.0, sigma)


@pytest.mark.parametrize("method", [U.posterior, U.linear, U.monte_carlo])
def test_non_finite_points(method, pts):
    bad = pts.copy()
    bad[3, 1] = np.inf
    with pytest.raises(U.UncertaintyInputError, match="NaN or infinite"):
        method(bad, K_SYNTH, 10.0, 0.2)


def test_branch_outside_the_prior(pts):
    # the circle is 250-400 mm away; a prior on depth of 10-100 mm excludes both branches
    with pytest.raises(U.PriorSupportError, match="outside the prior"):
        U.posterior(pts, K_SYNTH, 10.0, 0.2, prior=U.PosePrior(depth_mm=(10.0, 100.0)))


def test_radius_unknown_without_second_view(pts):
    with pytest.raises(U.UncertaintyInputError, match="second_view"):
        U.posterior(pts, K_SYNTH, None, 0.2)


def test_measurement_like_object_is_accepted(pts):
    class Measurement:
        edge_points_undistorted = pts

    a = U.linear(Measurement(), K_SYNTH, 10.0, 0.2)
    b = U.linear(pts, K_SYNTH, 10.0, 0.2)
    assert np.array_equal(a.modes[0].covariance, b.modes[0].covariance)


def test_collinear_points_raise_solver_error():
    line = np.column_stack([np.linspace(0, 100, 20), np.linspace(0, 50, 20)])
    with pytest.raises(U.UncertaintyError):
        U.linear(line, K_SYNTH, 10.0, 0.2)


def _hyperbola_points(n=60, seed=0):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1.5, 1.5, n)
    branch = np.where(rng.random(n) < 0.5, 1.0, -1.0)
    x, y = 40.0 * branch * np.cosh(t), 25.0 * np.sinh(t)
    return np.column_stack([640 + x, 480 + y]) + rng.normal(0, 0.2, (n, 2))


def _short_arc_points(arc_deg=30.0, n=60, seed=0):
    # 30 deg of the ellipse of a circle 864 mm away (the case that gave cz 2513 +- 621 mm)
    rng = np.random.default_rng(seed)
    t = np.deg2rad(rng.uniform(0, arc_deg, n))
    x, y = 27.0 * np.cos(t), 24.0 * np.sin(t)
    return np.column_stack([640 + x, 480 + y]) + rng.normal(0, 0.2, (n, 2))


@pytest.mark.parametrize("points", [_hyperbola_points(), _short_arc_points()], ids=["hyperbola", "30deg-arc"])
@pytest.mark.parametrize("method", [U.posterior, U.linear, U.monte_carlo])
def test_points_that_are_no_ellipse_are_refused(method, points):
    with pytest.raises(U.UncertaintyInputError, match="do not determine an ellipse"):
        method(points, K_SYNTH, 10.0, 0.2)


@pytest.mark.parametrize("ndig", [0, 3, 1.5, True, "2"])
def test_ndig_must_be_1_or_2(pts, ndig):
    with pytest.raises(U.UncertaintyInputError, match="ndig"):
        U.monte_carlo(pts, K_SYNTH, 10.0, 0.2, ndig=ndig)


def test_monte_carlo_refuses_noise_far_too_large_for_the_ellipse():
    # 27 x 24 px ellipse, sigma 40 px: every re-fit used to stay at the nominal pose (std(cz) 3e-11 mm,
    # stabilised, no warning) where GUM says 118-197 mm
    rng = np.random.default_rng(3)
    t = rng.uniform(0, 2 * np.pi, 80)
    pts = np.column_stack([640 + 27 * np.cos(t), 480 + 24 * np.sin(t)]) + rng.normal(0, 0.2, (80, 2))
    with pytest.raises(U.SolverError, match="degenerate"):
        U.monte_carlo(pts, K_SYNTH, 10.0, 40.0, ndig=1, batch_size=1000)


def test_monte_carlo_detects_refits_stuck_at_the_nominal_ellipse(pts, monkeypatch):
    mc = importlib.import_module("uncertainty.monte_carlo")
    # a fit that can never leave its start: the failure mode of re-noised points that are no ellipse's
    monkeypatch.setattr(mc, "geometric_fit", lambda points, start=None: np.broadcast_to(start, points.shape[:-2] + (5,)))
    with pytest.raises(U.SolverError, match="degenerate"):
        U.monte_carlo(pts, K_SYNTH, 10.0, 0.2, ndig=1, batch_size=100, max_trials=400)


def test_a_measurement_gives_its_used_points_and_its_sigma(pts):
    fit = estimate.fit_ellipse(pts)
    poses = estimate.circle_poses(fit.conic.matrix[None], K_SYNTH, 10.0)
    candidates = tuple(estimate.Circle(poses.centers[0, b], poses.normals[0, b], 10.0) for b in (0, 1))
    outliers = pts[:5] + 30.0
    used = np.r_[np.ones(len(pts), dtype=bool), np.zeros(5, dtype=bool)]
    m = estimate.Measurement(hole=(0, 0), blob=None, edges=None, edges_undistorted=np.vstack([pts, outliers]),
                             fit=fit, candidates=candidates, selected=candidates[0], used=used, sigma_px=0.2)
    a, b = U.linear(m, K_SYNTH, 10.0), U.linear(pts, K_SYNTH, 10.0, 0.2)
    assert a.sigma_px == 0.2 and not a.sigma_estimated
    assert np.array_equal(a.modes[0].covariance, b.modes[0].covariance)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", U.ConvergenceWarning)
        pa = U.posterior(m, K_SYNTH, 10.0, seed=3, n_walkers=16, max_steps=100)
        pb = U.posterior(pts, K_SYNTH, 10.0, 0.2, seed=3, n_walkers=16, max_steps=100)
    assert np.array_equal(pa.modes[0].samples, pb.modes[0].samples)
    assert "sigma_px" not in pa.modes[0].summary.names  # sigma known from the measurement, not sampled
