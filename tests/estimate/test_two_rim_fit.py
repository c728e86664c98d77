"""The two-rim pose fit of a through-hole (estimate/two_rim.py) against exact truth."""

import numpy as np
import pytest
from scipy.optimize import least_squares

import estimate as E
from estimate import BACK_RIM, DROPPED, FRONT_RIM, fit_two_rim_pose, split_rims, visible_aperture

from tests.support.two_rim import K, RADIUS_MM, THICKNESS_MM, center_error_mm, hole, normal_error_deg

CASES = [hole(10, 0.3, 100, 400), hole(30, 2.0, 320, 240), hole(45, 4.0, 600, 60), hole(60, 5.5, 500, 300)]


@pytest.mark.parametrize("circle", CASES)
def test_noise_free_recovery(circle):
    pts = visible_aperture(circle, THICKNESS_MM, K, n=200).points
    fit = fit_two_rim_pose(pts, K, RADIUS_MM, THICKNESS_MM, distance="sampson")
    assert fit.converged
    assert normal_error_deg(fit.front, circle) < 1e-6 and center_error_mm(fit.front, circle) < 1e-6
    assert center_error_mm(fit.back, E.Circle(circle.center - THICKNESS_MM * circle.normal, circle.normal, 1)) < 1e-6
    assert fit.rms_px < 1e-9
    # The wrong closed-form branch cannot explain both rims: its residual stays visible.
    assert fit.other_branch_rms_px > 1e-3


def test_noise_free_recovery_orthogonal_and_thickness():
    circle = CASES[2]
    pts = visible_aperture(circle, THICKNESS_MM, K, n=200).points
    fit = fit_two_rim_pose(pts, K, RADIUS_MM, 5.0, estimate_thickness=True)  # exact distance, t free
    assert normal_error_deg(fit.front, circle) < 1e-6 and center_error_mm(fit.front, circle) < 1e-6
    assert abs(fit.thickness_mm - THICKNESS_MM) < 1e-6


def test_naive_single_ellipse_is_wrong_two_rim_is_right_at_30_degrees():
    circle = CASES[1]
    pts = visible_aperture(circle, THICKNESS_MM, K, n=200).points
    naive = E.circle_pose(_sampson_ellipse(pts), K, RADIUS_MM)
    # Even with the better of its two branches (an oracle), one ellipse is wrong by degrees.
    assert min(normal_error_deg(c, circle) for c in naive) > 1.0
    assert min(center_error_mm(c, circle) for c in naive) > 10.0
    rng = np.random.default_rng(3)
    noisy = pts + rng.normal(0, 0.05, pts.shape)
    fit = fit_two_rim_pose(noisy, K, RADIUS_MM, THICKNESS_MM, sigma_px=0.05, distance="sampson")
    # Within 4 predicted sigmas (the normal error is Rayleigh-like in 2-D: P(> 4 sigma_rms) < 1e-3).
    assert normal_error_deg(fit.front, circle) < 4 * fit.sigma_normal_deg < 0.2
    assert np.all(np.abs(fit.front.center - circle.center) < 4 * fit.sigma_center_mm)


def _sampson_ellipse(points):
    """An independent geometric (Sampson) ellipse fit in its five parameters."""
    from estimate import fit_algebraic

    e0 = fit_algebraic(points).to_ellipse()

    def res(p):
        return E.Conic.from_ellipse(*p).sampson_distance(points)

    p = least_squares(res, np.array(e0), method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    return E.Conic.from_ellipse(*p)


def test_zero_thickness_is_the_single_ellipse_closed_form():
    circle = CASES[2]
    rng = np.random.default_rng(5)
    pts = visible_aperture(circle, 0.0, K, n=150).points + rng.normal(0, 0.1, (150, 2))
    fit = fit_two_rim_pose(pts, K, RADIUS_MM, 0.0, distance="sampson")
    ref = E.circle_pose(_sampson_ellipse(pts), K, RADIUS_MM)
    got = (fit.front, fit.other_branch)
    for c in ref:
        best = min(got, key=lambda g: normal_error_deg(g, c))
        assert normal_error_deg(best, c) < 1e-6 and center_error_mm(best, c) < 1e-5
    # With one ellipse both branches explain the points equally well.
    assert fit.other_branch_rms_px == pytest.approx(fit.rms_px, rel=1e-6)
    assert np.all(fit.labels == FRONT_RIM) and fit.back == fit.front


def test_thickness_sigma_matches_monte_carlo():
    rng = np.random.default_rng(11)
    circle = hole(30, 1.0, 250, 200)
    pts = visible_aperture(circle, THICKNESS_MM, K, n=200).points
    t, sig = [], []
    for _ in range(40):
        f = fit_two_rim_pose(pts + rng.normal(0, 0.05, pts.shape), K, RADIUS_MM, 5.0,
                             sigma_px=0.05, estimate_thickness=True, distance="sampson")
        t.append(f.thickness_mm), sig.append(f.thickness_sigma_mm)
    t = np.array(t)
    # 40 trials: the sample std is within +-35% of the true one with ~97% probability (chi^2, 39 dof);
    # the mean within 3 standard errors.
    assert np.std(t, ddof=1) == pytest.approx(np.mean(sig), rel=0.35)
    assert abs(np.mean(t) - THICKNESS_MM) < 3 * np.mean(sig) / np.sqrt(40)


def test_split_rims_recovers_the_true_labels():
    circle = CASES[1]
    ab = visible_aperture(circle, THICKNESS_MM, K, n=400)
    rng = np.random.default_rng(2)
    pts = ab.points + rng.normal(0, 0.02, ab.points.shape)
    split = split_rims(pts, ab.front_conic, ab.back_conic, corner_margin_px=0.5)
    near = np.min(np.linalg.norm(pts[:, None] - ab.corners[None], axis=2), axis=1) < 0.5
    assert np.array_equal(split.labels == DROPPED, near) and split.n_dropped == near.sum()
    assert np.array_equal(split.labels[~near], ab.labels[~near])
    assert split.corners.shape == (2, 2)


def test_bad_input_raises():
    pts = visible_aperture(CASES[1], THICKNESS_MM, K, n=100).points
    with pytest.raises(E.InvalidInputError):
        fit_two_rim_pose(np.where(np.arange(200).reshape(100, 2) == 7, np.nan, pts), K, RADIUS_MM, 6.0)
    with pytest.raises(E.InvalidInputError):
        fit_two_rim_pose(pts, K, 0.0, 6.0)
    with pytest.raises(E.InvalidInputError):
        fit_two_rim_pose(pts, K, RADIUS_MM, -1.0)
    with pytest.raises(E.InvalidInputError):
        fit_two_rim_pose(pts, K, RADIUS_MM, 0.0, estimate_thickness=True)
    with pytest.raises(E.InsufficientDataError):
        fit_two_rim_pose(pts[:5], K, RADIUS_MM, 6.0)
    ab = visible_aperture(CASES[1], THICKNESS_MM, K, n=100)
    # Only two back-rim points: that arc cannot be used.
    few = np.vstack([ab.points[ab.labels == FRONT_RIM], ab.points[ab.labels == BACK_RIM][10:12]])
    with pytest.raises(E.InsufficientDataError):
        fit_two_rim_pose(few, K, RADIUS_MM, 6.0, initial=CASES[1])
