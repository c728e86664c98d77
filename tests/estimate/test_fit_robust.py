"""Robust ellipse fitting with 20 % outliers (RANSAC / LMedS and Huber)."""

import numpy as np
import pytest

from estimate import Conic
from estimate import ellipse_distance, fit_ellipse, kcr_centre_bound
from tests.support.ellipses import GENERIC, ellipse_points, param_error_px

SIGMA, N_IN, N_OUT = 0.1, 80, 20  # 20 % of the 100 points are outliers


def _contaminated(kind: str, seed: int = 0):
    rng = np.random.default_rng(seed)
    P_true = ellipse_points(GENERIC, N_IN, 360.0)
    P = P_true + rng.normal(0, SIGMA, P_true.shape)
    if kind == "gross":  # anywhere in the ellipse's bounding box
        O = np.column_stack([rng.uniform(370, 455, N_OUT), rng.uniform(245, 330, N_OUT)])
    else:  # 2-6 px off the ellipse, the hard case for an M-estimator
        base = ellipse_points(GENERIC, N_OUT, 360.0, start=0.1)
        ang = rng.uniform(0, 2 * np.pi, N_OUT)
        O = base + rng.uniform(2, 6, (N_OUT, 1)) * np.column_stack([np.cos(ang), np.sin(ang)])
    return P_true, np.vstack([P, O])


@pytest.mark.parametrize("robust", ["ransac", "huber", "ransac+huber"])
@pytest.mark.parametrize("kind", ["gross", "close"])
@pytest.mark.parametrize("sigma_px", [None, SIGMA])
def test_robust_fit_with_20_percent_outliers(robust, kind, sigma_px):
    P_true, X = _contaminated(kind)
    fit = fit_ellipse(X, robust=robust, sigma_px=sigma_px)
    # Centre within 4x the KCR RMS of the 80 clean points: a 2-D Gaussian error exceeds
    # 4x its RMS with probability < exp(-8) = 3e-4, and the seed is fixed.
    kcr_c = np.sqrt(np.trace(kcr_centre_bound(P_true, Conic.from_ellipse(*GENERIC), SIGMA)))
    c_err = np.hypot(fit.ellipse.cu - GENERIC[0], fit.ellipse.cv - GENERIC[1])
    assert c_err < 4 * kcr_c, (c_err, kcr_c)
    # Shape within 0.15 px (the clean fit's own error is 0.06 px); the non-robust fit is
    # off by 3.7 px (gross) and 0.35 px (close), so this separates the two.
    assert param_error_px(fit.ellipse, GENERIC) < 0.15
    # Every point more than 6 sigma off the true ellipse is rejected; >= 97 % of the
    # clean points are kept (3-sigma threshold: 0.3 % loss expected).
    d_true = np.abs(ellipse_distance(X, GENERIC)[0])
    assert not np.any(fit.inliers & (d_true > 6 * SIGMA))
    assert fit.inliers[:N_IN].mean() >= 0.97
    assert fit.rms_px == pytest.approx(SIGMA, rel=0.25)  # 80 residuals: SE of an RMS is 8 %


def test_non_robust_fit_is_pulled_by_outliers():
    """Guards the test above: without a robust stage the same data fail its tolerance."""
    _, X = _contaminated("gross")
    assert param_error_px(fit_ellipse(X).ellipse, GENERIC) > 1.0


def test_ransac_with_algebraic_and_hyper_methods():
    _, X = _contaminated("gross", seed=1)
    for method in ("algebraic", "hyper"):
        fit = fit_ellipse(X, method, robust="ransac")
        assert fit.method == method
        assert param_error_px(fit.ellipse, GENERIC) < 0.2  # direct fits on 80 clean points: ~0.07 px


def test_ransac_is_deterministic_for_a_seed():
    _, X = _contaminated("gross", seed=2)
    a, b = fit_ellipse(X, robust="ransac", seed=5), fit_ellipse(X, robust="ransac", seed=5)
    assert a.ellipse == b.ellipse and np.array_equal(a.inliers, b.inliers)
