"""Noise of the gradient detector's edge points: first order, and measured.

First order (:func:`vertex_sd`). An edge point's offset ``d*`` along the
normal is the vertex of the parabola through three samples ``(d_i, y_i)``,
``y_i = log M_i`` of the Gaussian-smoothed gradient magnitude (see
:mod:`estimate.edges.gradient`), so to first order it is a linear function of
the three ``y_i``: with the divided differences ``f01 = (y1 - y0) / (d1 - d0)``
and ``a = (f12 - f01) / (d2 - d0)`` (the quadratic coefficient),

    d* = (d0 + d1) / 2 - f01 / (2 a),
    d d*/d y = -(d f01/d y) / (2 a) + f01 (d a/d y) / (2 a^2).

``dy_i = dM_i / M_i`` and ``dM = g_hat . dg`` (``g_hat`` the gradient's
direction), and the three samples share the filter's support: their
covariance is the white pixel noise's variance times the derivative
kernels' autocorrelation at lags 0, 1 and 2 along the sampling axis
(:func:`gradient_autocorrelation`), projected on ``g_hat``.

Measured (:func:`measured_scatter_sd`). The first-order value knows only the
noise of the flat grey levels that :func:`estimate.edges.levels.blob_levels`
measures beside the edge. Noise that lives only on the boundary's pixels
escapes it: the Monte Carlo noise of a path tracer's partly covered pixels
(at 64 samples per pixel with Mitsuba's stratified sampler it is larger than
the ccd_1990 sensor's noise on those pixels), aliasing, or a detector's
own residual ripple. So each boundary's points are also checked against
their own scatter: the offsets from the boundary model, high-passed along
the arc (a running mean of ``2 w + 1`` points removed, ``w`` well beyond the
points' correlation length), give a robust (MAD) standard deviation; the
running mean also takes away about ``k / (2 w + 1)`` of the noise variance
for errors correlated over ``k`` points, which is restored.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..levels import band_pixels, clipped_level


def gradient_autocorrelation(sigma: float) -> np.ndarray:
    """Autocorrelations of the two derivative-of-Gaussian kernels
    (``scipy.ndimage.gaussian_filter`` with ``order`` 1) per unit white pixel
    noise: ``A[i, j, k]`` = cov(g_i(x), g_j(x + lag_k)) for components i, j in
    (u, v) and lags k = 0..4: 0, 1, 2 px along u (k = 0, 1, 2) and 1, 2 px
    along v (k = 3, 4)."""
    size = int(8 * sigma) + 9
    delta = np.zeros((size, size))
    delta[size // 2, size // 2] = 1.0
    ku = ndimage.gaussian_filter(delta, sigma, order=(0, 1))
    kv = ndimage.gaussian_filter(delta, sigma, order=(1, 0))
    kern = (ku, kv)
    shifts = ((0, 0), (0, 1), (0, 2), (1, 0), (2, 0))  # (dv, du)
    A = np.empty((2, 2, len(shifts)))
    for i in range(2):
        for j in range(2):
            for k, (dv, du) in enumerate(shifts):
                A[i, j, k] = np.sum(kern[i] * np.roll(kern[j], (dv, du), axis=(0, 1)))
    return A


def parabola_vertex(d: np.ndarray, y: np.ndarray):
    """Vertex ``d*`` (N,), quadratic coefficient ``a`` (N,) and the gradient
    ``d d*/d y`` (N, 3) of the parabolas through ``(d[:, i], y[:, i])``."""
    d0, d1, d2 = d[:, 0], d[:, 1], d[:, 2]
    h01, h12, h02 = d1 - d0, d2 - d1, d2 - d0
    f01 = (y[:, 1] - y[:, 0]) / h01
    f12 = (y[:, 2] - y[:, 1]) / h12
    a = (f12 - f01) / h02
    vertex = 0.5 * (d0 + d1) - f01 / (2 * a)
    zero = np.zeros_like(h01)
    df01 = np.column_stack([-1 / h01, 1 / h01, zero])
    da = (np.column_stack([zero, -1 / h12, 1 / h12]) - df01) / h02[:, None]
    grad = -df01 / (2 * a)[:, None] + (f01 / (2 * a * a))[:, None] * da
    return vertex, a, grad


def vertex_sd(grad_y: np.ndarray, mags: np.ndarray, g_hat: np.ndarray, horiz: np.ndarray, A: np.ndarray,
              noise_var) -> np.ndarray:
    """First-order sd (px) of the vertex from white pixel noise of variance
    ``noise_var``: ``grad_y`` (N, 3) its gradient in ``log M`` at the three
    samples, ``mags`` (N, 3) the magnitudes, ``g_hat`` (N, 2) the gradient's
    unit direction, ``horiz`` (N,) whether the samples run along u."""
    lag = np.where(horiz[:, None], [[0, 1, 2]], [[0, 3, 4]])
    nu, nv = g_hat[:, 0], g_hat[:, 1]
    # directional autocorrelation R(k) = g_hat^T A(k) g_hat at the three lags
    R = ((nu**2)[:, None] * A[0, 0][lag] + (nv**2)[:, None] * A[1, 1][lag]
         + (nu * nv)[:, None] * (A[0, 1] + A[1, 0])[lag])
    c = grad_y / mags
    r0, r1, r2 = R[:, 0], R[:, 1], R[:, 2]
    var = (c**2).sum(axis=1) * r0 + 2 * r1 * (c[:, 0] * c[:, 1] + c[:, 1] * c[:, 2]) + 2 * r2 * c[:, 0] * c[:, 2]
    return np.sqrt(np.maximum(var * noise_var, 0.0))


#: Half-length (points) of the running mean removed before the scatter is taken.
SCATTER_HALF_WINDOW = 12
#: Fewest points for a measured scatter (else none is measured).
MIN_SCATTER_POINTS = 40


def measured_scatter_sd(offsets: np.ndarray, angles: np.ndarray, per_independent: float) -> float:
    """Robust standard deviation (px) of edge offsets about their running mean
    along the boundary (module docstring), or NaN with too few points.

    Parameters
    ----------
    offsets : (N,) array
        Signed distances (px) of the points from the boundary model (the
        coarse ellipse or the rims), which varies slowly along the arc.
    angles : (N,) array
        Polar angle of each point about the blob's centre (orders them).
    per_independent : float
        Points per independent one (their errors' correlation length).
    """
    n = len(offsets)
    if n < MIN_SCATTER_POINTS:
        return float("nan")
    d = np.asarray(offsets, dtype=np.float64)[np.argsort(angles)]
    w = SCATTER_HALF_WINDOW
    k = 2 * w + 1
    smooth = ndimage.uniform_filter1d(d, k, mode="wrap")
    resid = d - smooth
    mad = 1.4826 * np.median(np.abs(resid - np.median(resid)))
    keep = 1.0 - min(per_independent, k / 2) / k  # variance fraction the running mean leaves
    return float(mad / np.sqrt(keep))



def band_noise_sd(image: np.ndarray, conic, inner_px: float, outer_px: float) -> tuple[float, float]:
    """Pixel noise sd (grey levels) inside and outside a blob: the pixels of
    :func:`estimate.edges.levels.blob_levels`'s two bands (``inner_px`` to
    ``outer_px`` from the coarse ellipse, first-order distance), each by
    :func:`estimate.edges.levels.clipped_level` (not the MAD: on integer
    data it is a whole number of DN)."""
    ins, out = band_pixels(image, conic, inner_px, outer_px)
    return clipped_level(ins)[1], clipped_level(out)[1]


__all__ = ["gradient_autocorrelation", "parabola_vertex", "vertex_sd", "measured_scatter_sd", "band_noise_sd"]
