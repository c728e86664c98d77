"""Phase ripple of the three-sample Gaussian fit on an area-sampled edge.

On an image whose pixels integrate the light over their area (a box
filter), a straight edge perpendicular to the u axis at ``u = x0`` gives
the pixel values ``I_j = clip(x0 - j + 1/2, 0, 1)`` (times the contrast):
linear in ``x0`` between pixel boundaries. After any linear filter the
gradient magnitude at pixel ``k`` is therefore the *linear* interpolant, in
``x0``, of its values at the pixel boundaries, and the log-parabola through
three such samples (exact only for Gaussian samples) misses the edge by a
periodic function of the edge's phase ``f = x0 - round(x0)``:

    e(f) = sum_n b_n sin(2 pi n f)                                   (1)

(odd in ``f``: zero at a pixel's centre and at its boundary; 0.042 px at its
largest for ``sigma = 1``, 0.020 px for ``sigma = 1.5``, 0.012 px for 2).
:func:`ripple_coefficients` computes ``b_n`` exactly for the detector's own
filter taps (``scipy.ndimage.gaussian_filter1d``, ``order=1``) by running the
fit on the exact pixel values over a period of ``f``.

Oblique edges. With the normal at ``phi`` from the sampling axis the
crossing moves by ``t = tan(phi)`` per row, and a pixel's box spreads it
over ``t`` within the pixel: the separable filter's row smoothing ``w_0``
mixes the rows' profiles, so to first order in the ripple each harmonic is
damped by the characteristic function of that spread,

    A_n(t) = [sum_m w_0(m) cos(2 pi n t m)] * sinc(n t),              (2)

(``sinc(x) = sin(pi x) / (pi x)``): the ripple all but vanishes beyond
``phi ~ 15`` degrees at ``sigma = 1.5``. :func:`ripple_error` evaluates
(1) with (2); the detector subtracts it along the sampling axis.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy import ndimage

#: Harmonics of (1) kept: b_4 / b_1 < 1e-3 for sigma >= 1.
N_HARMONICS = 6
_PHASES = 256


@lru_cache(maxsize=16)
def _coefficients(sigma: float) -> tuple[np.ndarray, np.ndarray]:
    j = np.arange(48, dtype=np.float64)
    f = (np.arange(_PHASES) + 0.5) / _PHASES - 0.5
    err = np.empty(_PHASES)
    for i, fi in enumerate(f):
        x0 = 24.0 + fi
        m = np.abs(ndimage.gaussian_filter1d(np.clip(x0 - j + 0.5, 0.0, 1.0), sigma, order=1, mode="nearest"))
        k = int(np.argmax(m))
        y = np.log(m[k - 1 : k + 2])
        err[i] = k - (y[2] - y[0]) / (2 * (y[2] - 2 * y[1] + y[0])) - x0
    n = np.arange(1, N_HARMONICS + 1)
    b = 2 * np.mean(err[None] * np.sin(2 * np.pi * n[:, None] * f[None]), axis=1)
    half = int(np.ceil(4.0 * sigma))  # gaussian_filter's default truncate = 4
    w0 = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    return b, w0 / w0.sum()


def ripple_coefficients(sigma_px: float) -> np.ndarray:
    """``b_n`` (px, n = 1..:data:`N_HARMONICS`) of (1) for the filter ``sigma_px``."""
    return _coefficients(float(sigma_px))[0].copy()


def ripple_damping(tan_phi: np.ndarray, sigma_px: float) -> np.ndarray:
    """The factors ``b_n A_n(t)`` (N, :data:`N_HARMONICS`) of (1) with (2) for
    edges whose normals lie at ``arctan(tan_phi)`` from the sampling axis:
    they depend on the direction only, so a fixed-point search over the
    phase (:func:`ripple_error`) computes them once."""
    b, w0 = _coefficients(float(sigma_px))
    t = np.abs(np.asarray(tan_phi, dtype=np.float64))[:, None]
    n = np.arange(1, len(b) + 1)[None]
    m = np.arange(len(w0)) - len(w0) // 2
    rows = np.cos(2 * np.pi * (n * t)[..., None] * m) @ w0
    return b * (rows * np.sinc(n * t))


def ripple_error(phase: np.ndarray, tan_phi: np.ndarray, sigma_px: float, damping: np.ndarray | None = None):
    """Error (px, along the sampling axis, towards +u or +v) of the
    three-sample fit for an edge crossing at ``phase`` (``x0 - round(x0)``)
    with its normal at ``arctan(tan_phi)`` from the axis, from (1) and (2)
    (``damping``: :func:`ripple_damping` of ``tan_phi``, if at hand)."""
    damp = ripple_damping(tan_phi, sigma_px) if damping is None else damping
    n = np.arange(1, damp.shape[1] + 1)[None]
    return np.sum(damp * np.sin(2 * np.pi * n * np.asarray(phase, dtype=np.float64)[:, None]), axis=1)


__all__ = ["ripple_coefficients", "ripple_error", "ripple_damping", "N_HARMONICS"]
