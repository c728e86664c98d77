"""The vectorised ellipse geometry behind every method, against exact values."""

import numpy as np
import pytest

from estimate import Conic, ellipse_distance, fit_ellipse
from uncertainty import shapes as E


@pytest.fixture
def ellipse():
    return Conic.from_ellipse(310.3, 220.1, 80.0, 50.0, 0.7)


def test_conic_to_shape_axes_match_estimate(ellipse):
    e, valid = E.conic_to_shape(ellipse.matrix)
    a, b, c, s = E.shape_axes(e)
    assert valid
    assert (e[0], e[1], a, b) == pytest.approx((310.3, 220.1, 80.0, 50.0), abs=1e-9)
    assert np.arctan2(s, c) % np.pi == pytest.approx(0.7, abs=1e-12)
    Q = E.shape_to_conic(e)
    assert np.allclose(Conic(Q).matrix, ellipse.matrix, atol=1e-12)


def test_distances_against_brute_force(ellipse):
    rng = np.random.default_rng(0)
    base = ellipse.boundary_points(40)
    offs = rng.uniform(-2.0, 2.0, (40, 1)) * rng.normal(size=(40, 2)) / np.sqrt(2)
    pts = base + offs
    e, _ = E.conic_to_shape(ellipse.matrix)
    d = E.distances(pts, e)
    dense = ellipse.boundary_points(400_000)  # spacing delta <= 2 pi a / 400000 = 0.00126 px
    brute = np.array([np.min(np.hypot(*(dense - p).T)) for p in pts])
    # the nearest sample lies at most delta / 2 along the curve from the foot: brute^2 - d^2 <= (delta / 2)^2
    gap = brute**2 - d**2
    assert np.all(gap > -1e-10) and np.all(gap < 0.00065**2)
    assert np.all(np.sign(d) == np.sign(ellipse(pts)))  # positive outside


def test_foot_point_iterations_are_converged(ellipse, monkeypatch):
    pts = ellipse.boundary_points(50) + np.random.default_rng(1).normal(0, 1.0, (50, 2))
    e, _ = E.conic_to_shape(ellipse.matrix)
    d3 = E.distances(pts, e)
    monkeypatch.setattr(E, "FOOT_ITERATIONS", 12)
    assert np.max(np.abs(d3 - E.distances(pts, e))) < 1e-10


def test_distance_jacobian_matches_central_differences(ellipse):
    pts = ellipse.boundary_points(50) + np.random.default_rng(2).normal(0, 0.3, (50, 2))
    e, _ = E.conic_to_shape(ellipse.matrix)
    _, J = E.distance_jacobian(pts, e)
    h = 1e-5 * np.array([1, 1, e[2], e[2], e[2]])
    Jn = np.stack([(E.distances(pts, e + h[i] * np.eye(5)[i]) - E.distances(pts, e - h[i] * np.eye(5)[i])) / (2 * h[i])
                   for i in range(5)], -1)
    assert np.max(np.abs(J - Jn) / np.abs(J).max(axis=0)) < 1e-7


def test_geometric_fit_recovers_exact_ellipse_and_batches(ellipse):
    pts = ellipse.boundary_points(30)
    e_true, _ = E.conic_to_shape(ellipse.matrix)
    e = E.geometric_fit(pts)
    assert np.allclose(e, e_true, rtol=1e-9, atol=1e-9)
    noisy = pts[None] + np.random.default_rng(3).normal(0, 0.2, (4, 30, 2))
    batch = E.geometric_fit(noisy, e)
    single = np.stack([E.geometric_fit(p) for p in noisy])
    assert np.allclose(batch, single, rtol=1e-7, atol=1e-8)


@pytest.mark.parametrize("seed, tilt_deg, n_points", [(0, 10.0, 30), (1, 45.0, 80), (2, 70.0, 20)])
def test_geometric_fit_equals_estimate_fit_ellipse(seed, tilt_deg, n_points):
    # the batched fit exists for speed only: it must land on estimate's own orthogonal-distance minimiser
    from tests.support.arcs import synthetic_case
    from uncertainty.linear import fit_shape

    _, pts, _ = synthetic_case(seed, tilt_deg, n_points=n_points, sigma=0.3)
    ours = E.geometric_fit(pts)
    fit = fit_ellipse(pts, method="geometric")
    theirs, valid = E.conic_to_shape(fit.conic.matrix)
    assert valid
    # both stop on their own rules (relative cost change < 1e-10 here, step < 1e-12 a there); the
    # cost rule bounds the remaining error by sqrt(1e-10 N) ~ 1e-4 standard deviations of the fit
    sd = np.sqrt(np.diag(fit_shape(pts, 0.3)[4]))
    assert np.all(np.abs(ours - theirs) < 1e-4 * sd), (ours - theirs) / sd
    # and the residuals (our 3 Newton steps against estimate's exact Eberly distance) agree to round-off
    assert np.max(np.abs(E.distances(pts, ours) - fit.residuals_px)) < 1e-8


def test_distances_equal_estimate_ellipse_distance(ellipse):
    pts = ellipse.boundary_points(60) + np.random.default_rng(4).normal(0, 1.5, (60, 2))
    e, _ = E.conic_to_shape(ellipse.matrix)
    d_est, _ = ellipse_distance(pts, ellipse)
    assert np.max(np.abs(E.distances(pts, e) - d_est)) < 1e-9


def test_algebraic_start_is_estimates_direct_fit(ellipse):
    pts = ellipse.boundary_points(25) + np.random.default_rng(5).normal(0, 0.5, (25, 2))
    e, _ = E.conic_to_shape(fit_ellipse(pts, method="algebraic").conic.matrix)
    assert np.allclose(E.algebraic_fit(pts), e, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("axis_ratio", [0.34, 0.17, 0.087])  # tilts of ~70, 80 and 85 degrees
def test_distances_exact_on_very_eccentric_ellipses(axis_ratio):
    """Points up to 3 px either side of an eccentric ellipse (past the evolute
    near the major axis' ends, where a few Newton steps alone land on the far
    side of the ellipse) get their exact Eberly distance."""
    a, b, theta, c = 26.0, 26.0 * axis_ratio, 0.4, (310.0, 240.0)
    conic = Conic.from_ellipse(c[0], c[1], a, b, theta)
    rng = np.random.default_rng(7)
    t, off = rng.uniform(0, 2 * np.pi, 3000), rng.uniform(-3.0, 3.0, 3000)
    ct, st = np.cos(theta), np.sin(theta)
    x, y = a * np.cos(t), b * np.sin(t)
    n = np.stack([np.cos(t) / a, np.sin(t) / b], -1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    local = np.stack([x, y], -1) + off[:, None] * n
    pts = np.stack([c[0] + ct * local[:, 0] - st * local[:, 1], c[1] + st * local[:, 0] + ct * local[:, 1]], -1)
    e, valid = E.conic_to_shape(conic.matrix)
    assert valid
    exact, _ = ellipse_distance(pts, conic)
    got = E.distances(pts, e, iterations=E.foot_iterations_for(axis_ratio))
    assert np.max(np.abs(got - exact)) < 1e-8
