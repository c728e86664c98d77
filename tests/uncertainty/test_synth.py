"""Synthetic circles with exact ground truth for the uncertainty tests and
bench: an exactly projected boundary (``estimate.project_circle``), points
drawn at random *arc length* along the image ellipse (even spacing in the
circle's own angle would leak the branch), isotropic Gaussian edge noise.
"""

from __future__ import annotations

import numpy as np

from estimate import Circle, plane_basis, project_circle
import uncertainty as U

K_SYNTH = np.array([[1200.0, 0.0, 640.0], [0.0, 1200.0, 480.0], [0.0, 0.0, 1.0]])


def random_circle(rng, tilt_deg: float, radius: float = 10.0, depth=(250.0, 400.0), off_axis_deg: float = 10.0):
    """A circle whose normal makes ``tilt_deg`` with the line of sight back to the
    camera, at a random azimuth, centre at random depth and off-axis angle."""
    z = rng.uniform(*depth)
    off = np.deg2rad(rng.uniform(0, off_axis_deg))
    az = rng.uniform(0, 2 * np.pi)
    c = z * np.array([np.tan(off) * np.cos(az), np.tan(off) * np.sin(az), 1.0])
    los = -c / np.linalg.norm(c)
    u, v = plane_basis(los)
    t, phi = np.deg2rad(tilt_deg), rng.uniform(0, 2 * np.pi)
    n = np.cos(t) * los + np.sin(t) * (np.cos(phi) * u + np.sin(phi) * v)
    return Circle(c, n, radius)


def arc_points(conic, n: int, rng) -> np.ndarray:
    """``n`` exact points of the ellipse at uniformly random arc-length positions."""
    dense = conic.boundary_points(4096)
    seg = np.linalg.norm(np.diff(np.vstack([dense, dense[:1]]), axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    target = rng.uniform(0, s[-1], n)
    k = np.clip(np.searchsorted(s, target) - 1, 0, len(dense) - 1)
    frac = (target - s[k]) / seg[k]
    p0, p1 = dense[k], dense[(k + 1) % len(dense)]
    chord = p0 + frac[:, None] * (p1 - p0)
    # project the chord point back onto the ellipse along the conic's gradient (one Newton step is exact to ~1e-10 px)
    for _ in range(3):
        h = np.column_stack([chord, np.ones(n)])
        Qh = h @ conic.matrix
        val = np.einsum("ij,ij->i", h, Qh)
        g = 2 * Qh[:, :2]
        chord = chord - (val / np.einsum("ij,ij->i", g, g))[:, None] * g
    return chord


def synthetic_case(seed: int, tilt_deg: float, n_points: int = 80, sigma: float = 0.2, radius: float = 10.0):
    """(truth Circle, noisy points (n, 2), exact points (n, 2)) for one trial."""
    rng = np.random.default_rng(seed)
    circle = random_circle(rng, tilt_deg, radius)
    exact = arc_points(project_circle(circle, K_SYNTH), n_points, rng)
    return circle, exact + rng.normal(0.0, sigma, exact.shape), exact


def pose_case(seed: int, tilt_deg: float, sigma: float = 0.2, n_points: int = 80):
    """(truth Circle, noisy points, truth pose vector) of :func:`synthetic_case`."""
    circle, pts, _ = synthetic_case(seed, tilt_deg, n_points=n_points, sigma=sigma)
    return circle, pts, U.pose_vector(circle.center, circle.normal)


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
    from uncertainty.angles import tilt

    circle, _, _ = synthetic_case(5, 42.0)
    assert np.rad2deg(tilt(circle.normal, circle.center)) == __import__("pytest").approx(42.0, abs=1e-9)
