"""Generalised least squares for the holes' common-mode edge noise.

Each hole's grey levels (inside, face, wall) are estimated once, so their
errors move all of its edge points together: point i by ``g_ik e_k`` px, with
``e_k ~ N(0, s_k^2)`` (``estimate.EdgePoints.common_gain_px`` and
``common_sigma``; ``calib/covariance.py``). This is mostly a change of the
hole's apparent size, and the size is what fixes the hole's depth in a conic
bundle: ordinary least squares weighs it as if it were known to the points'
independent noise, ~20x too well, so the focal length followed the level
noise (measured, ``bench/bench_calib.py --rendered``, thin plate: fx RMS
0.17 px against 0.027 px with independent noise of the same sigma).

Weighting the residuals by the inverse square root of their covariance
(Aitken's generalised least squares) gives each mode its true weight. For one
hole with weighted residuals ``r = d / sigma``, the modes ``A = (G / sigma) S``
(n x k) and the window overlap's variance ``kappa`` for such smooth modes
(``aᵀ R a / aᵀ a``, R the overlap correlation of ``calib/covariance.py``;
the overlap multiplies every smooth mode's variance alike), the covariance is
about ``kappa (I + A Aᵀ / kappa)``; with ``A / sqrt(kappa) = U L Vᵀ`` (thin SVD)

    (I + U L² Uᵀ)^(-1/2) = I + U ((1 + L²)^(-1/2) - 1) Uᵀ,

a rank-k update of each hole's residuals (Woodbury; exact for that
covariance). The covariance of the estimate is still the sandwich of
``calib/covariance.py``, with the whitened Jacobian whitened once more
(:meth:`CommonModeWhitening.apply` twice): ``W J`` is what the data errors
``eps`` enter the estimate through, ``dx = -H^-1 (W J)ᵀ W eps``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .covariance import window_correlation


@dataclass(frozen=True)
class CommonModeWhitening:
    """The per-hole rank-k whitening of :mod:`calib.whiten` for one :class:`calib.views.ViewData`.

    ``basis`` (M, k): each point's row of its hole's orthonormal ``U``;
    ``shrink`` (H, k): ``(1 + L²)^(-1/2) - 1`` per hole and mode;
    ``point_hole`` (M,): the hole of each point.
    """

    basis: np.ndarray
    shrink: np.ndarray
    point_hole: np.ndarray

    def apply(self, r: np.ndarray) -> np.ndarray:
        """``W r`` for weighted residuals (M,) or a Jacobian (M, n)."""
        r = np.asarray(r, dtype=np.float64)
        flat = r.reshape(len(r), -1)
        n_holes, k = self.shrink.shape
        # each hole's points are contiguous (calib.views.flatten_views): one
        # reduceat per mode sums them
        starts = np.searchsorted(self.point_hole, np.arange(n_holes))
        out = flat.copy()
        for j in range(k):
            u = self.basis[:, j]
            proj = np.add.reduceat(u[:, None] * flat, starts, axis=0)
            out += u[:, None] * (self.shrink[:, j, None] * proj)[self.point_hole]
        return out.reshape(r.shape)


def common_mode_whitening(data) -> CommonModeWhitening | None:
    """The whitening of ``data`` (:class:`calib.views.ViewData`), or None when
    no hole carries common-mode gains."""
    if data.point_common_gain is None or not np.any(data.hole_common_sigma > 0):
        return None
    if np.any(np.diff(data.point_hole) < 0):
        raise ValueError("the points of each hole must be contiguous and in hole order")
    k = data.point_common_gain.shape[1]
    basis = np.zeros((len(data.points), k))
    shrink = np.zeros((len(data.hole_slices), k))
    A_all = data.point_common_gain / data.point_sigma[:, None] * data.hole_common_sigma[data.point_hole]
    windows = data.hole_window_px if data.hole_window_px is not None else np.zeros(len(data.hole_slices))
    for h, s in enumerate(data.hole_slices):
        A = A_all[s]
        if not np.any(A):
            continue
        U, L, _ = np.linalg.svd(A, full_matrices=False)
        kappa = _overlap_variance(data.points[s], U[:, 0], windows[h], data.point_per_independent[s])
        basis[s] = U
        shrink[h] = 1.0 / np.sqrt(1.0 + L**2 / kappa) - 1.0
    return CommonModeWhitening(basis, shrink, data.point_hole)


def _overlap_variance(points: np.ndarray, mode: np.ndarray, window_px: float, per_independent: np.ndarray) -> float:
    """``aᵀ R a`` for the unit mode ``a``: the window overlap's variance factor
    for a smooth mode, or the points' ``points_per_independent`` without a
    window model."""
    if window_px > 0:
        return float(mode @ window_correlation(points, window_px) @ mode)
    return float(np.mean(per_independent))
