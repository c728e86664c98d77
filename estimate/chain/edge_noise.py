"""The noise of a boundary's edge points, as the generalised least-squares fits take it.

A detector's points (:class:`estimate.EdgePoints`) carry each point's sd
along its normal, how many neighbours share a point's information
(``points_per_independent``: the sd a fit treating them as independent must
use is inflated by its square root), and the errors common to all of them
(``common_gain_px`` times ``common_sigma``: the moment detector's grey
levels, the limb detector's shared profile). The covariance of the points'
normal errors is then ``Sigma = diag(s^2) + G G^T`` (px^2), and a fit
minimises the whitened residuals ``W d`` with ``W^T W = Sigma^-1``.
"""

from __future__ import annotations

import numpy as np

from ..edges.points import EdgePoints
from ..errors import InsufficientDataError, InvalidInputError
from ..validate import as_finite_array
from .results import effective_sigma_px


def edge_noise(edges: EdgePoints) -> tuple[np.ndarray, np.ndarray | None]:
    """Each point's sd (px, inflated by its correlation with its neighbours)
    and the gains of the noise common to all of them (N, k) px, or None."""
    s = np.asarray(edges.sigma_px, dtype=np.float64) * np.sqrt(max(edges.points_per_independent, 1.0))
    fallback = effective_sigma_px(edges)
    if fallback is None:
        raise InsufficientDataError("the edge points carry no noise estimate")
    s = np.where(np.isfinite(s) & (s > 0), s, fallback)
    gains = None
    if edges.common_gain_px is not None and edges.common_sigma is not None:
        gains = edges.common_gain_px * np.asarray(edges.common_sigma)[None, :]
    return s, gains


def noise_whitening(sigma_px, gains: np.ndarray | None = None) -> np.ndarray:
    """A matrix ``W`` (N, N) with ``W^T W = Sigma^-1`` for the points' noise
    ``Sigma = diag(sigma_px^2) + gains gains^T`` (px^2; ``gains`` (N, k) the
    points' shifts per unit of k independent common errors, or None)."""
    s = as_finite_array(sigma_px, "sigma_px", (None,))
    if np.any(s <= 0):
        raise InvalidInputError("sigma_px must be > 0 for every point")
    if gains is None or gains.size == 0:
        return np.diag(1.0 / s)
    G = as_finite_array(gains, "gains", (len(s), None))
    Sigma = np.diag(s * s) + G @ G.T
    L = np.linalg.cholesky(Sigma)  # Sigma = L L^T, so W = L^-1
    return np.linalg.inv(L)



__all__ = ["edge_noise", "noise_whitening"]
