"""Eberly's foot points, compiled: one loop over the points
(:func:`foot_points_compiled`, behind :func:`estimate.fit.distance.foot_points_local`).

The same safeguarded Newton iteration with geometric bisection as the numpy
version in :mod:`estimate.fit.distance` (whose docstring has the maths),
point by point: each stops as soon as it has converged instead of running as
long as the slowest, and no temporaries are built per iteration. Why
compiled (numba): the two-rim pose fits of a 6 mm plate ask for ~15 000
foot-point sets of ~200 points each; in numpy each set cost ~0.4 ms of
small-array overhead, 2.4 s of the plate's 12 s. Measured: the same feet to
a few ulps.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_MAX_ITER = 200
_G_ROUNDING = 16 * np.finfo(float).eps
_EPS4 = 4.0 * np.finfo(float).eps


@numba.njit(cache=True, inline="always")
def _g(u, z0, z1, r0, k):
    p, q = r0 * z0 / (u + k), z1 / u
    return p * p + q * q - 1.0, -2.0 * (p * p / (u + k) + q * q / u)


@numba.njit(cache=True, inline="always")
def _narrow(x, lo, hi, g_lo, dg_lo, z0, z1, r0, k):
    """The bracket [lo, hi] after a trial ``x`` (lo if ``x`` is outside it):
    ``lo`` moves to ``x`` where G(x) >= 0 (within rounding), else ``hi`` does."""
    if not (math.isfinite(x) and x > lo and x <= hi):
        x = lo
    g_x, dg_x = _g(x, z0, z1, r0, k)
    if g_x >= -_G_ROUNDING:
        return x, hi, g_x, dg_x
    return lo, x, g_lo, dg_lo


@numba.njit(cache=True)
def root_u(z0, z1, r0):
    """Root u of Eberly's G for z0 >= 0, z1 > 0 (:mod:`estimate.fit.distance`)."""
    k = r0 - 1.0
    lo = z1
    hi = max(1.0, math.hypot(r0 * z0, z1))
    g_lo, dg_lo = _g(lo, z0, z1, r0, k)
    g1, dg1 = _g(1.0, z0, z1, r0, k)
    for x in (1.0, 1.0 - g1 / dg1):
        lo, hi, g_lo, dg_lo = _narrow(x, lo, hi, g_lo, dg_lo, z0, z1, r0, k)
    for _ in range(_MAX_ITER):
        newton = lo - g_lo / dg_lo if dg_lo != 0 else math.inf
        if g_lo == 0 or newton - lo <= _EPS4 * lo or hi - lo <= _EPS4 * hi:
            break
        lo_before = lo
        lo, hi, g_lo, dg_lo = _narrow(min(newton, hi), lo, hi, g_lo, dg_lo, z0, z1, r0, k)
        if hi > 2.0 * lo or lo == lo_before:
            x = math.sqrt(lo * hi) if hi > 2.0 * lo else 0.5 * (lo + hi)
            lo, hi, g_lo, dg_lo = _narrow(x, lo, hi, g_lo, dg_lo, z0, z1, r0, k)
    return lo


@numba.njit(cache=True)
def foot_point(y0, y1, a, b):
    """Closest point (x0, x1) on x0^2/a^2 + x1^2/b^2 = 1 to (y0, y1)."""
    swap = a < b
    if swap:
        y0, y1, a, b = y1, y0, b, a
    s0 = -1.0 if y0 < 0 else 1.0
    s1 = -1.0 if y1 < 0 else 1.0
    y0, y1 = abs(y0), abs(y1)
    if y1 != 0:
        r0 = (a / b) ** 2
        u = root_u(y0 / a, y1 / b, r0)
        x0 = r0 * y0 / (u + r0 - 1.0)
        x1 = y1 / u
    else:
        # y1 = 0: the foot leaves the axis when the point is inside the evolute's cusp.
        numer, denom = a * y0, a * a - b * b
        xde = numer / denom if (numer < denom and denom > 0) else 1.0
        x0 = a * xde
        x1 = b * math.sqrt(max(0.0, 1.0 - xde * xde))
    x0, x1 = s0 * x0, s1 * x1
    if swap:
        x0, x1 = x1, x0
    return x0, x1


@numba.njit(cache=True)
def _feet(y0, y1, a, b):
    x0 = np.empty(y0.size)
    x1 = np.empty(y0.size)
    for i in range(y0.size):
        x0[i], x1[i] = foot_point(y0[i], y1[i], a[i], b[i])
    return x0, x1


def foot_points_compiled(y0, y1, a, b) -> tuple[np.ndarray, np.ndarray]:
    """Feet (x0, x1) of points (y0, y1) on axis-aligned ellipses of semi-axes
    (a, b) (all broadcast; any signs and order of a and b)."""
    y0, y1, a, b = (np.array(v, dtype=np.float64).ravel() for v in np.broadcast_arrays(y0, y1, a, b))
    return _feet(y0, y1, a, b)


__all__ = ["foot_points_compiled", "foot_point", "root_u"]
