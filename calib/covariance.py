"""The parameter covariance of a least-squares calibration.

First-order (Gauss-Newton) covariance at the optimum. With J the Jacobian of
the weighted residuals ``r_i = d_i / sigma_i`` (m residuals, n parameters),
``H = J^T J`` and ``s^2 = |r|^2 / (m - n)`` the residual variance (the
per-point sigmas trusted up to one common scale estimated from the fit;
Hartley & Zisserman 2003, Sec. 5.2; Zhang 2000, Sec. 3.4), the covariance of
a least-squares estimate under residuals of correlation ``R`` is the
sandwich

    Sigma = s^2 H^-1 (J^T R J) H^-1

(Seber & Wild 1989, Sec. 2.1.4), ``s^2 H^-1`` for independent residuals.
Subpixel edge points are not independent, for two reasons, both in ``R``:

* Window overlap. A moment-detector point is the window sum of a
  ``w x w`` square of pixels (``w = 2 half_width + 1``); two windows whose
  centres differ by ``(du, dv)`` share ``(w - |du|)(w - |dv|)`` pixels, so
  (for roughly uniform pixel noise) their errors correlate by
  ``rho = (1 - |du|/w)+ (1 - |dv|/w)+``, with ``(du, dv)`` taken as the edge
  points' own offset (both lie on the boundary). Measured on the rendered
  thin-plate views of ``bench/bench_calib.py`` over 10 sensor-noise draws,
  the hole-centre modes' variance is 6.0-6.4 times (w = 9) and 3.8-4.4
  times (w = 5) the independent points' value; this model gives 7.1-7.3 and
  4.3-4.4. ``estimate.EdgePoints.points_per_independent`` (11 and 6 there:
  the window's whole span along the boundary, the worst case) is still used,
  as ``R = diag(k)``, for holes without a window size (e.g. the gradient
  detector or a caller's own points).
* Common grey levels. Each hole's inside, outside and wall levels are
  estimated once and shift all its points together, point i by ``g_ik``
  px per unit error of level k (``estimate.EdgePoints.common_gain_px``,
  standard deviations ``common_sigma``): ``R += (G / sigma) S^2 (G / sigma)^T``
  per hole, a radius-like mode the window model leaves out (measured:
  23 times the independent variance for the mean offset, the overlap
  model 7).

The covariance is always scaled by the measured residuals: ``s``
(``Calibration.residual_sigma_px``, the ratio of the residuals to their
modelled noise) multiplies every reported sigma, so noise the model leaves
out still shows in them, as if it were the modelled noise made larger
(``info["noise_model"]["covariance_scale"]`` is ``s^2``). ``s`` itself says
how well the noise model explains the residuals: on rendered views the
detector's sigmas alone gave 1.09-1.2 on the thin plate (ccd_1990,
imx264_alvium); the excess is the renderer's sampling noise at edge
pixels (256 spp: 0.002 px per point against the sensor's 0.003 px; its
per-point errors on two renders of one view with different sampler seeds
correlate by 0.003, so it is not the detector's or the model's),
which ``calib.calibrate_from_edges(extra_sigma_px=...)`` adds to the
points' sigmas where it is known (``bench/bench_calib.py`` measures it).

It leaves out: errors of the plate's geometry (pitch, radius, thickness),
and model error (e.g. distortion terms not in the model);
``bench/bench_calib.py`` checks it against repeated noise draws.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse

from .blocks import BlockStructure
from .errors import DegenerateViewsError

#: The normalised normal matrix is rank-deficient (the data do not determine
#: the parameters) when its reciprocal condition number is below this.
RCOND_MIN = 1e-14


def gram(J: np.ndarray, data, weights: np.ndarray | None = None) -> np.ndarray:
    """``Jᵀ diag(weights) J`` of an n-column bundle Jacobian of ``data``'s
    points, from its blocks (``calib.blocks``: n - 6 G camera columns, then
    6 per pose group); directly where ``data`` has no pose groups."""
    if getattr(data, "view_group", None) is None:
        return J.T @ (J if weights is None else J * weights[:, None])
    structure = BlockStructure.of_bundle(J.shape[1] - 6 * data.n_groups, data.view_group[data.point_view], data.n_groups)
    return structure.gram(J, weights)


def window_correlation(points: np.ndarray, window_px: float) -> np.ndarray:
    """Correlation (n, n) of the errors of edge points (n, 2) measured in
    ``window_px``-wide square windows centred near them: the windows' shared
    fraction of pixels (module docstring)."""
    d = np.abs(points[:, None, :] - points[None, :, :]) / window_px
    return np.clip(1.0 - d[..., 0], 0.0, None) * np.clip(1.0 - d[..., 1], 0.0, None)


def correlated_information(J: np.ndarray, data) -> np.ndarray:
    """``J^T R J`` (n, n) for the weighted-residual Jacobian J (M, n) of the
    points of ``data`` (:class:`calib.views.ViewData`), with R from the
    window overlap, ``points_per_independent`` and the common-level noise
    (module docstring). R is block-diagonal by hole, and a hole's rows of J
    are non-zero only in the camera's and its own pose's columns: each
    block is computed on those."""
    J = J.toarray() if scipy.sparse.issparse(J) else np.asarray(J)
    windows = data.hole_window_px if data.hole_window_px is not None else np.zeros(len(data.hole_slices))
    diag = ~(windows > 0)[data.point_hole]
    B = gram(J, data, np.where(diag, data.point_per_independent, 0.0))
    A = None
    if data.point_common_gain is not None:
        # (G / sigma) S per point and level, then per hole (J_h^T a)(a^T J_h)
        A = data.point_common_gain / data.point_sigma[:, None] * data.hole_common_sigma[data.point_hole]
    for h, s in enumerate(data.hole_slices):
        cols = np.flatnonzero(np.any(J[s] != 0, axis=0))
        Jh = J[s][:, cols]
        block = np.zeros((len(cols), len(cols)))
        if windows[h] > 0:
            block += Jh.T @ (window_correlation(data.points[s], windows[h]) @ Jh)
        if A is not None:
            P = Jh.T @ A[s]  # (n_h, k)
            block += P @ P.T
        B[np.ix_(cols, cols)] += block
    return B


def parameter_covariance(
    jacobian: "scipy.sparse.spmatrix | np.ndarray",
    residuals: np.ndarray,
    names: list[str],
    data=None,
    whitening=None,
) -> tuple[np.ndarray, float]:
    """``(Sigma, s2)``: the covariance (n, n) of the parameters and the residual
    variance; with ``data`` (:class:`calib.views.ViewData`) the sandwich for
    its points' correlation, else independent residuals (module docstring).
    ``whitening`` (:class:`calib.whiten.CommonModeWhitening`): the residuals
    and Jacobian are whitened ones, and the data errors enter the estimate
    through ``W J`` (:mod:`calib.whiten`).
    Raises :class:`DegenerateViewsError` naming the worst-determined parameter
    when ``J^T J`` is (numerically) singular."""
    J = jacobian.toarray() if scipy.sparse.issparse(jacobian) else np.asarray(jacobian)
    JTJ = J.T @ J if data is None else gram(J, data)
    m, n = J.shape
    if m <= n:
        raise DegenerateViewsError(f"{m} residuals for {n} parameters: the calibration is not determined")
    s2 = float(residuals @ residuals) / (m - n)
    dscale = np.sqrt(np.diag(JTJ))
    if np.any(dscale == 0):
        raise DegenerateViewsError(f"parameter {names[int(np.argmin(dscale))]} does not affect the residuals")
    N = JTJ / np.outer(dscale, dscale)
    w, V = np.linalg.eigh(N)
    if w[0] < RCOND_MIN * w[-1]:
        worst = names[int(np.argmax(np.abs(V[:, 0])))]
        raise DegenerateViewsError(f"the views do not determine the parameters (rcond {w[0] / w[-1]:.1e}); worst: {worst}")
    Hinv = ((V / w) @ V.T) / np.outer(dscale, dscale)
    if data is None:
        return s2 * Hinv, s2
    B = correlated_information(J if whitening is None else whitening.apply(J), data)
    cov = Hinv @ B @ Hinv
    return s2 * 0.5 * (cov + cov.T), s2
