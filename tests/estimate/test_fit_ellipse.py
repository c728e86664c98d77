"""fit_ellipse on exact and noisy points: recovery, KCR efficiency, covariance."""

import numpy as np
import pytest

from estimate import Conic
from estimate import (
    EllipseFit,
    conic_vector,
    ellipse_distance,
    ellipse_residuals_and_jacobian,
    fit_ellipse,
    kanatani_error,
    kcr_rms,
)
from tests.support.ellipses import ECCENTRIC, GENERIC, ellipse_points, param_error_px

METHODS = ["geometric", "hyper", "algebraic"]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("e", [GENERIC, ECCENTRIC, (-35.0, 1200.0, 12.0, 11.0, 0.1)], ids=["generic", "eccentric", "near-circle"])
@pytest.mark.parametrize("arc_deg", [360.0, 180.0, 90.0])
def test_exact_recovery(method, e, arc_deg):
    P = ellipse_points(e, 40, arc_deg)
    fit = fit_ellipse(P, method)
    assert isinstance(fit, EllipseFit) and fit.converged and fit.method == method
    # 1e-9 px: the geometric fit of exact points lands within ~3e-11 px (a 30x margin);
    # OpenCV's float32 fits only reach ~1e-5 px (bench/bench_ellipse.py). The direct
    # fits work on 6x6 scatter matrices, which square the condition number of the
    # design: at a / b = 20 on a 90-degree arc they measure 1.5e-7 (algebraic) and
    # 8.5e-7 px (hyper), so they get 1e-6 px there; they are initial values only.
    tol = 1e-6 if (method != "geometric" and e is ECCENTRIC) else 1e-9
    assert param_error_px(fit.ellipse, e) < tol
    assert np.max(np.abs(fit.residuals_px)) < tol
    assert fit.inliers.all() and fit.arc_deg == pytest.approx(arc_deg * (1 if arc_deg < 360 else 39 / 40), abs=1e-6)


def test_exact_circle_and_conic_fields():
    e = (100.0, 50.0, 25.0, 25.0, 0.0)
    fit = fit_ellipse(ellipse_points(e, 30, 120.0))
    assert max(abs(fit.ellipse.cu - 100), abs(fit.ellipse.cv - 50), abs(fit.ellipse.a - 25), abs(fit.ellipse.b - 25)) < 1e-9
    assert tuple(fit.conic.to_ellipse())[:4] == pytest.approx(tuple(fit.ellipse)[:4], abs=1e-9)
    assert np.isinf(fit.covariance[4, 4])  # theta of a circle is undefined, not zero
    assert np.all(np.isfinite(fit.covariance[:4, :4]))


def _trials(P, sigma, n_trials, method, seed):
    rng = np.random.default_rng(seed)
    return [fit_ellipse(P + rng.normal(0, sigma, P.shape), method) for _ in range(n_trials)]


@pytest.mark.parametrize(
    "arc_deg, sigma, n_trials, upper",
    [(360.0, 0.1, 200, 1.10), (120.0, 0.05, 200, 1.12)],
)
def test_geometric_fit_reaches_kcr(arc_deg, sigma, n_trials, upper):
    """RMS of Kanatani's conic error and of the centre within Monte Carlo error of KCR.

    The squared error is a sum of <= 5 (conic) or 2 (centre) Gaussian components;
    its mean over M trials has relative standard error <= sqrt(2 / M) = 0.10 at
    M = 200 (one dominant component, the worst case), so the RMS has <= 5 %:
    a 2-sigma band is [0.90, 1.10]. On the 120-degree arc we allow 2 % more for
    the O(sigma^2) excess of ML over the first-order bound (bench: 1.02).
    """
    P = ellipse_points(GENERIC, 50, arc_deg)
    C = Conic.from_ellipse(*GENERIC)
    kcr_conic, kcr_centre = kcr_rms(P, C, sigma)
    fits = _trials(P, sigma, n_trials, "geometric", seed=7)
    err = kanatani_error(np.array([conic_vector(f.conic) for f in fits]), conic_vector(C))
    cerr = np.array([[f.ellipse.cu - GENERIC[0], f.ellipse.cv - GENERIC[1]] for f in fits])
    r_conic = np.sqrt(np.mean(np.sum(err**2, 1))) / kcr_conic
    r_centre = np.sqrt(np.mean(np.sum(cerr**2, 1))) / kcr_centre
    assert 0.90 <= r_conic <= upper, r_conic
    assert 0.90 <= r_centre <= upper, r_centre


def test_algebraic_fit_is_worse_than_kcr_on_an_arc():
    """The direct fit's known bias (Kanatani) shows on a 120-degree arc: the test
    fails if 'algebraic' silently ran the geometric fit. Bench: 1.44 at 0.1 px."""
    P = ellipse_points(GENERIC, 50, 120.0)
    C = Conic.from_ellipse(*GENERIC)
    kcr_conic, _ = kcr_rms(P, C, 0.1)
    fits = _trials(P, 0.1, 100, "algebraic", seed=3)
    err = kanatani_error(np.array([conic_vector(f.conic) for f in fits]), conic_vector(C))
    assert np.sqrt(np.mean(np.sum(err**2, 1))) / kcr_conic > 1.2


def test_covariance_matches_monte_carlo():
    """Reported covariance vs the scatter of 300 fits (full ellipse, sigma 0.2 px).

    The standard error of a sample standard deviation from M = 300 draws is
    1 / sqrt(2 M) = 4.1 %: 15 % is > 3.5 sigma. The residual-based covariance
    (no sigma_px) is unbiased on average: its mean over 300 fits, each with
    n - 5 = 55 degrees of freedom, has a relative error sqrt(2 / (55 * 300)) =
    1.1 %; 5 % is > 4 sigma.
    """
    sigma = 0.2
    P = ellipse_points(GENERIC, 60, 360.0)
    rng = np.random.default_rng(11)
    est, cov_sig, cov_res = [], [], []
    for _ in range(300):
        Q = P + rng.normal(0, sigma, P.shape)
        f = fit_ellipse(Q, sigma_px=sigma)
        est.append(f.ellipse)
        cov_sig.append(f.covariance)
        cov_res.append(fit_ellipse(Q).covariance)
    est = np.array(est)
    sd_mc = est.std(axis=0, ddof=1)
    sd_rep = np.sqrt(np.diag(np.mean(cov_sig, axis=0)))
    np.testing.assert_allclose(sd_rep, sd_mc, rtol=0.15)
    np.testing.assert_allclose(np.diag(np.mean(cov_res, axis=0)), sd_rep**2, rtol=0.05)
    # The reported covariance at sigma_px is the Cramer-Rao bound at the truth, to first order.
    _, J = ellipse_residuals_and_jacobian(P, np.array(GENERIC))
    np.testing.assert_allclose(sd_rep, np.sqrt(np.diag(sigma**2 * np.linalg.inv(J.T @ J))), rtol=0.02)


def test_residuals_are_orthogonal_distances():
    rng = np.random.default_rng(5)
    P = ellipse_points(GENERIC, 50, 360.0) + rng.normal(0, 0.3, (50, 2))
    fit = fit_ellipse(P)
    d, _ = ellipse_distance(P, fit.ellipse)
    np.testing.assert_allclose(fit.residuals_px, d, rtol=0, atol=1e-12)
    assert fit.rms_px == pytest.approx(np.sqrt(np.mean(d**2)), rel=1e-12)
    # At the optimum the gradient of the cost vanishes (first-order optimality).
    _, J = ellipse_residuals_and_jacobian(P, np.array(fit.ellipse))
    assert np.max(np.abs(J.T @ fit.residuals_px)) < 1e-9 * np.linalg.norm(J) * np.linalg.norm(d)


def test_weights_equal_to_duplicating_points():
    rng = np.random.default_rng(6)
    P = ellipse_points(GENERIC, 40, 200.0) + rng.normal(0, 0.2, (40, 2))
    w = np.ones(40)
    w[:10] = 2.0
    a = fit_ellipse(P, weights=w)
    b = fit_ellipse(np.vstack([P, P[:10] + 1e-13]))  # duplicate (nudged to stay distinct)
    assert param_error_px(a.ellipse, b.ellipse) < 1e-9
