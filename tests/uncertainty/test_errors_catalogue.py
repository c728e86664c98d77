"""The catalogue of bad input to :mod:`uncertainty` beyond the existing
``tests/uncertainty/test_errors.py`` (points that are no ellipse's, ndig,
noise far too large): every case raises a typed ``uncertainty.UncertaintyError``
with its reason, never a NaN, or records its fallback."""

from __future__ import annotations

import re

import numpy as np
import pytest

import uncertainty as U

K = np.array([[1000.0, 0.0, 640.0], [0.0, 1000.0, 480.0], [0.0, 0.0, 1.0]])
T = np.linspace(0, 2 * np.pi, 40, endpoint=False)
PTS = np.column_stack([700 + 27 * np.cos(T), 500 + 24 * np.sin(T)]) + np.random.default_rng(0).normal(0, 0.2, (40, 2))


class _Measurement:
    """A measurement-like object whose noise was never measured (sigma_px 0)."""
    edge_points_undistorted = PTS
    sigma_px = 0.0


def _hyperbola():
    rng = np.random.default_rng(0)
    t = rng.uniform(-1.5, 1.5, 60)
    br = np.where(rng.random(60) < 0.5, 1.0, -1.0)
    return np.column_stack([640 + 40 * br * np.cosh(t), 480 + 25 * np.sinh(t)]) + rng.normal(0, 0.2, (60, 2))


CASES = {
    "K 2x2": (lambda: U.linear(PTS, np.eye(2), 10.0, 0.2), U.UncertaintyError, "K"),
    "K NaN": (lambda: U.linear(PTS, np.where(K == 1000.0, np.nan, K), 10.0, 0.2), U.UncertaintyError, "K"),
    "radius 0": (lambda: U.linear(PTS, K, 0.0, 0.2), U.UncertaintyError, "radius"),
    "radius NaN": (lambda: U.monte_carlo(PTS, K, np.nan, 0.2), U.UncertaintyError, "radius"),
    "points of text": (lambda: U.linear(np.full((10, 2), "a"), K, 10.0, 0.2), U.UncertaintyInputError, "numeric"),
    "points (N, 3)": (lambda: U.linear(np.zeros((10, 3)), K, 10.0, 0.2), U.UncertaintyInputError, "(N, 2)"),
    # a sigma of 0 is no noise estimate: it is estimated from the residuals, and said so
    "measurement with sigma 0 and none given": (lambda: U.linear(_Measurement(), K, 10.0), None,
                                                lambda r: r.sigma_estimated and r.sigma_px > 0
                                                and all(np.all(np.isfinite(m.covariance)) for m in r.modes)),
    "hyperbola, GUM": (lambda: U.linear(_hyperbola(), K, 10.0, 0.2), U.UncertaintyInputError,
                       "do not determine an ellipse"),
    "hyperbola, Monte Carlo": (lambda: U.monte_carlo(_hyperbola(), K, 10.0, 0.2), U.UncertaintyInputError,
                               "do not determine an ellipse"),
    "ndig 3 (runs forever)": (lambda: U.monte_carlo(PTS, K, 10.0, 0.2, ndig=3), U.UncertaintyInputError, "ndig"),
    "sigma 40 px on a 27 x 24 px ellipse": (lambda: U.monte_carlo(PTS, K, 10.0, 40.0, ndig=1, batch_size=1000),
                                            U.SolverError, "degenerate"),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_uncertainty_error_catalogue(case):
    call, error, fragment = CASES[case]
    if error is None:  # a result that records its fallback
        assert fragment(call()), case
        return
    with pytest.raises(error, match=re.escape(fragment)):
        call()
