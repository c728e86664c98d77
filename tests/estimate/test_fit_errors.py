"""Each bad input of fit_ellipse raises its typed error from estimate.EstimateError."""

import numpy as np
import pytest

from estimate import EstimateError, FitDidNotConvergeError, InsufficientDataError, InvalidInputError
from estimate import fit_ellipse, kcr_bound
from estimate import Conic
from tests.support.ellipses import GENERIC, ellipse_points

P = ellipse_points(GENERIC, 30, 360.0)


def test_error_classes_are_estimate_errors():
    for cls in (InsufficientDataError, InvalidInputError, FitDidNotConvergeError):
        assert issubclass(cls, EstimateError)


@pytest.mark.parametrize("method", ["geometric", "hyper", "algebraic"])
def test_too_few_points(method):
    with pytest.raises(InsufficientDataError, match="at least 5"):
        fit_ellipse(P[:4], method)


def test_duplicated_points():
    X = np.repeat(P[:4], 5, axis=0)  # 20 points, only 4 distinct
    with pytest.raises(InsufficientDataError, match="distinct"):
        fit_ellipse(X)


def test_collinear_points():
    t = np.linspace(0, 1, 20)
    with pytest.raises(InsufficientDataError, match="collinear"):
        fit_ellipse(np.column_stack([3 + 2 * t, 1 - 5 * t]))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_points(bad):
    X = P.copy()
    X[3, 1] = bad
    with pytest.raises(InvalidInputError, match="NaN or infinite"):
        fit_ellipse(X)


@pytest.mark.parametrize("shape", [(30,), (30, 3), (2, 30)])
def test_wrong_shape(shape):
    with pytest.raises(InvalidInputError, match="shape"):
        fit_ellipse(np.zeros(shape))


def test_short_arc_is_insufficient_data():
    """A 20-degree arc with 0.1 px noise: the ML ellipse is undetermined (its KCR
    centre scatter is tens of px); the fit must say so, not return a number."""
    rng = np.random.default_rng(0)
    X = ellipse_points(GENERIC, 40, 20.0) + rng.normal(0, 0.1, (40, 2))
    for method in ("geometric", "hyper", "algebraic"):
        with pytest.raises(InsufficientDataError, match="arc"):
            fit_ellipse(X, method)


def test_short_arc_of_a_circle_within_noise_is_refused():
    """0.05 px noise on a 30-degree arc of a circle of radius 25 px: a circle fits it,
    the ellipse's extra parameters are noise (refused), unless min_arc_deg allows it."""
    rng = np.random.default_rng(2)
    X = ellipse_points((50.0, 60.0, 25.0, 25.0, 0.0), 30, 30.0) + rng.normal(0, 0.05, (30, 2))
    with pytest.raises(InsufficientDataError, match="min_arc_deg"):
        fit_ellipse(X, sigma_px=0.05)


def test_short_exact_arc_is_determined():
    """Exact points on a 30-degree arc do determine the ellipse: no refusal, and the
    double-precision fit is within 1e-7 px (ill-conditioned: error ~ eps * kappa)."""
    X = ellipse_points(GENERIC, 20, 30.0)
    fit = fit_ellipse(X)
    assert abs(fit.ellipse.cu - GENERIC[0]) < 1e-7 and abs(fit.ellipse.a - GENERIC[2]) < 1e-7


def test_non_convergence():
    rng = np.random.default_rng(1)
    X = P + rng.normal(0, 0.3, P.shape)
    with pytest.raises(FitDidNotConvergeError):
        fit_ellipse(X, max_iter=1)
    fit = fit_ellipse(X, max_iter=1, strict=False)
    assert fit.converged is False and fit.n_iter == 1


@pytest.mark.parametrize(
    "kwargs",
    [
        {"method": "lsq"},
        {"robust": "tukey"},
        {"robust": "huber", "method": "algebraic"},
        {"sigma_px": 0.0},
        {"sigma_px": -1.0},
        {"weights": -np.ones(30)},
        {"weights": np.ones(29)},
        {"max_iter": 0},
        {"inlier_threshold_px": 0.0},
    ],
)
def test_invalid_options(kwargs):
    with pytest.raises(InvalidInputError):
        fit_ellipse(P, **kwargs)


def test_weights_with_too_few_positive():
    w = np.zeros(30)
    w[:4] = 1.0
    with pytest.raises(InsufficientDataError):
        fit_ellipse(P, weights=w)


def test_kcr_bad_input():
    with pytest.raises(InvalidInputError):
        kcr_bound(P, Conic.from_ellipse(*GENERIC), 0.0)
    with pytest.raises(InvalidInputError):
        kcr_bound(P[:, :1], Conic.from_ellipse(*GENERIC), 0.1)
