"""The grey-level bands around a blob, compiled (:func:`band_values`,
behind :func:`estimate.edges.levels.band_pixels`): the pixels between two
first-order distances from an ellipse, inside and outside it, in the same
(row-major) order as numpy's masks select them. Why compiled (numba): the
band of one blob took ~25 array operations over its ~6000-pixel box, 0.4
ms; the detectors ask for it once per detection (~100 times per 6 mm
frame)."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def band_values(image, u0, u1, v0, v1, cu, cv, a, b, theta, inner_in, inner_out, outer):
    """Grey levels of the pixels of the box [v0, v1) x [u0, u1) whose
    first-order distance (px, > 0 outside) from the ellipse (cu, cv, a, b,
    theta) lies in [-outer, -inner_in] (inside) and in [inner_out, outer]
    (outside)."""
    c, s = math.cos(theta), math.sin(theta)
    ins, out = np.empty((v1 - v0) * (u1 - u0)), np.empty((v1 - v0) * (u1 - u0))
    n_in, n_out = 0, 0
    for v in range(v0, v1):
        for u in range(u0, u1):
            x, y = u - cu, v - cv
            p, q = c * x + s * y, c * y - s * x
            gx, gy = p / a**2, q / b**2
            rho = math.sqrt(p * gx + q * gy)
            dist = (rho - 1.0) * rho / math.hypot(gx, gy) if rho > 0 else -b
            if -outer <= dist <= -inner_in:
                ins[n_in] = image[v, u]
                n_in += 1
            if inner_out <= dist <= outer:
                out[n_out] = image[v, u]
                n_out += 1
    return ins[:n_in].copy(), out[:n_out].copy()


__all__ = ["band_values"]
