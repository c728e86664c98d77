"""The square window's edge offsets, compiled: the root ``d`` of
``area(d) = target`` for every window of a pass in one loop
(:func:`solve_window_offsets`, behind
:func:`estimate.edges.moment.area.solve_offsets`).

The model is :mod:`estimate.edges.moment.area`'s, written out per window:
the exact area of the square window ``[-e, e]^2`` (``e = h + 1/2``) inside
the disc of radius ``rho`` whose boundary crosses the window's normal at
``d`` (:func:`estimate.edges.moment.area.model_area`), or with a blur ``s``
the Gaussian-blurred window integrated over the disc by the same 64-point
Gauss-Legendre rule (:func:`estimate.edges.moment.area.box_disc_blurred`),
and the same bracketed Illinois iteration to the same tolerance.

Why compiled (numba), and what it saves. In numpy each Illinois step of a
pass built (windows x 64) temporaries for four ``psi`` terms and two normal
CDFs per node: 1.5 s of the thin plate's 2.9 s. Per window here: the exact
model's root by secant steps from the straight edge through the window's
centre (area ``N / 2``, slope its chord), kept inside the bracket ([-full,
full], the bracketed Illinois where they do not converge): ~5 evaluations
where Illinois on the whole bracket took ~10; the blurred root by secant
steps from the exact one with the exact model's slope (the blur moves the
edge by ~``s^2 / 2 rho``): ~3 blurred evaluations where a bracket around it
and Illinois took ~8; the box's blur along u depends only on the nodes,
which stay put while the disc's u-extent covers the blurred box (all but
the smallest discs), so it is computed once per window; and a ``psi`` whose
argument lies beyond +-:data:`PSI_TAIL` is its asymptote (``0`` or ``z``, to
1e-16), which most chord ends are. Measured: the same roots to 5e-11 px as
the bracketed Illinois, 1.7x less time (thin plate's 16 000 windows: 0.15
-> 0.09 s with the blur, 0.036 -> 0.022 s without).
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: The edge-offset root's tolerance (px) and the iteration cap, as
#: :mod:`estimate.edges.moment.area`'s.
ROOT_TOL_PX = 1e-10
MAX_ROOT_STEPS = 60
#: Secant steps before the bracketed Illinois iteration takes over.
MAX_SECANT_STEPS = 12
#: Beyond this |z|, ``psi(z) = z Phi(z) + phi(z)`` is 0 or z to within 1e-16.
PSI_TAIL = 8.5

_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)
_INV_SQRT2 = 1.0 / math.sqrt(2.0)
_INV_SQRT2PI = 1.0 / math.sqrt(2.0 * math.pi)


@numba.njit(cache=True)
def _ndtr(z):
    return 0.5 * math.erfc(-z * _INV_SQRT2)


@numba.njit(cache=True)
def _psi(z):
    if z > PSI_TAIL:
        return z
    if z < -PSI_TAIL:
        return 0.0
    return z * _ndtr(z) + math.exp(-0.5 * z * z) * _INV_SQRT2PI


@numba.njit(cache=True)
def _arc_primitive(x, r):
    x = min(max(x, -r), r)
    return 0.5 * (x * math.sqrt(max(r * r - x * x, 0.0)) + r * r * math.asin(min(max(x / r, -1.0), 1.0)))


@numba.njit(cache=True)
def _quadrant_area(x, y, r):
    if y <= -r:
        return 0.0
    yc = min(max(y, -r), r)
    q = math.sqrt(max(r * r - yc * yc, 0.0))
    full = 1.0 if y >= 0 else 0.0
    xc = min(max(x, -r), r)
    lo = min(xc, -q)
    area = full * 2.0 * (_arc_primitive(lo, r) - _arc_primitive(-r, r))
    mid = min(max(xc, -q), q)
    area += yc * (mid + q) + _arc_primitive(mid, r) - _arc_primitive(-q, r)
    hi = max(xc, q)
    area += full * 2.0 * (_arc_primitive(hi, r) - _arc_primitive(q, r))
    return area


@numba.njit(cache=True)
def _exact_area(d, nx, ny, rho, e):
    ox, oy = (d - rho) * nx, (d - rho) * ny
    x0, x1, y0, y1 = -e - ox, e - ox, -e - oy, e - oy
    return (_quadrant_area(x1, y1, rho) - _quadrant_area(x0, y1, rho) - _quadrant_area(x1, y0, rho)
            + _quadrant_area(x0, y0, rho))


@numba.njit(cache=True)
def _blurred_area(d, nx, ny, rho, e, s, gx, gw, bx_cache, cached):
    """The blurred model; ``bx_cache`` holds the box's blur at the nodes of
    the full blurred box (``cached[0]``: whether it is filled for this window)."""
    ox, oy = (d - rho) * nx, (d - rho) * ny
    reach = e + 6.0 * s
    a = max(ox - rho, -reach)
    b = min(ox + rho, reach)
    # Where the disc's u-extent covers the blurred box the nodes are the same
    # at every d: their box blur is computed once per window.
    fixed = a == -reach and b == reach
    half_span, mid = 0.5 * (b - a), 0.5 * (a + b)
    total = 0.0
    for k in range(gx.size):
        x = half_span * gx[k] + mid
        half = math.sqrt(max(rho * rho - (x - ox) ** 2, 0.0))
        y0, y1 = oy - half, oy + half
        inner = s * (_psi((e - y0) / s) - _psi((e - y1) / s) - _psi((-e - y0) / s) + _psi((-e - y1) / s))
        if fixed:
            if cached[0] == 0:
                for j in range(gx.size):
                    xj = reach * gx[j]
                    bx_cache[j] = _ndtr((e - xj) / s) - _ndtr((-e - xj) / s)
                cached[0] = 1
            bx = bx_cache[k]
        else:
            bx = _ndtr((e - x) / s) - _ndtr((-e - x) / s)
        total += gw[k] * bx * inner
    return half_span * total


@numba.njit(cache=True)
def _area(d, nx, ny, rho, e, s, gx, gw, bx_cache, cached):
    if s == 0.0:
        return _exact_area(d, nx, ny, rho, e)
    return _blurred_area(d, nx, ny, rho, e, s, gx, gw, bx_cache, cached)


@numba.njit(cache=True)
def _illinois(target, nx, ny, rho, e, s, gx, gw, bx_cache, cached, lo, hi, f_lo, f_hi):
    """Illinois iterations on [lo, hi] with f(lo) < 0 < f(hi), as
    :func:`estimate.edges.moment.area.solve_bracketed`'s."""
    last = 0
    d = 0.5 * (lo + hi)
    for _ in range(MAX_ROOT_STEPS):
        x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if not (x > lo and x < hi):
            x = 0.5 * (lo + hi)
        fx = _area(x, nx, ny, rho, e, s, gx, gw, bx_cache, cached) - target
        step = abs(x - d)
        d = x
        up = fx < 0
        if up and last == 1:
            f_hi = 0.5 * f_hi
        if (not up) and last == -1:
            f_lo = 0.5 * f_lo
        if up:
            lo, f_lo, last = x, fx, 1
        else:
            hi, f_hi, last = x, fx, -1
        if step < ROOT_TOL_PX or hi - lo < ROOT_TOL_PX or fx == 0:
            break
    return d


@numba.njit(cache=True)
def _secant(target, nx, ny, rho, e, s, gx, gw, bx_cache, cached, x0, f0, slope, lo, hi):
    """The root of ``area(d) = target`` from ``x0`` (``f0`` its residual): a
    Newton step with ``slope``, then secant steps, each kept inside the
    bracket [lo, hi] (its middle where a step would leave it), until a step
    is below :data:`ROOT_TOL_PX`. Returns (root, slope of the last secant,
    converged): not converged after :data:`MAX_SECANT_STEPS` steps."""
    x1 = x0 - f0 / slope if slope > 0 else 0.5 * (lo + hi)
    for _ in range(MAX_SECANT_STEPS):
        if not (x1 > lo and x1 < hi):
            x1 = 0.5 * (lo + hi)
        f1 = _area(x1, nx, ny, rho, e, s, gx, gw, bx_cache, cached) - target
        if f1 < 0:
            lo = x1
        elif f1 > 0:
            hi = x1
        else:
            return x1, slope, True
        if f1 != f0:
            slope = (f1 - f0) / (x1 - x0)
        step = -f1 / slope if slope > 0 else 0.5 * (lo + hi) - x1
        x0, f0 = x1, f1
        x1 = x0 + step
        if abs(step) < ROOT_TOL_PX:
            return min(max(x1, lo), hi), slope, True
    return x0, slope, False


@numba.njit(cache=True)
def _solve_one(target, nx, ny, rho, e, s, gx, gw, bx_cache, cached, full, guess):
    """(d, ok) of one window: the exact model's root, then with a blur the
    blurred model's from it (module docstring); ``guess`` (NaN: none) the
    exact root's start."""
    # The disc lies beyond the window at d = -full: area 0.
    f_lo = -target
    f_hi = _exact_area(full, nx, ny, rho, e) - target
    exact_ok = f_lo < 0 and f_hi > 0
    d0, slope = 0.0, 0.0
    if exact_ok:
        # Secant steps from the guess (the coarse boundary's own offset), or
        # from the straight edge through the window's centre (area N / 2),
        # with the slope of a straight edge's chord 2 e / max |n|: ~3-5
        # evaluations where the bracketed Illinois took ~10.
        chord = 2.0 * e / max(abs(nx), abs(ny))
        if not (abs(guess) < full):
            guess = (target - 2.0 * e * e) / chord
        guess = min(max(guess, -full), full)
        f_guess = _exact_area(guess, nx, ny, rho, e) - target
        d0, slope, conv = _secant(target, nx, ny, rho, e, 0.0, gx, gw, bx_cache, cached, guess, f_guess, chord,
                                  -full, full)
        if not conv:
            d0 = _illinois(target, nx, ny, rho, e, 0.0, gx, gw, bx_cache, cached, -full, full, f_lo, f_hi)
        if s == 0.0:
            return d0, True
    elif s == 0.0:
        return 0.0, False
    cached[0] = 0
    if exact_ok and rho < full + 6.0 * s:
        # A disc about as small as the window: its blurred area need not be
        # monotone over the whole bracket; the numpy solver's test of its ends.
        exact_ok = (_area(-full, nx, ny, rho, e, s, gx, gw, bx_cache, cached) < target
                    and _area(full, nx, ny, rho, e, s, gx, gw, bx_cache, cached) > target)
        if not exact_ok:
            return 0.0, False
    if exact_ok:
        # The blur moves the root by ~s^2 / 2 rho: secant steps from the exact
        # root with the exact model's slope, ~3 blurred evaluations.
        f0 = _area(d0, nx, ny, rho, e, s, gx, gw, bx_cache, cached) - target
        if f0 == 0:
            return d0, True
        d, _, conv = _secant(target, nx, ny, rho, e, s, gx, gw, bx_cache, cached, d0, f0, slope, -full, full)
        if conv:
            return d, True
        w = s * s / max(rho, 1.0) + 0.01
        while True:
            lo, hi = max(d0 - w, -full), min(d0 + w, full)
            f_lo = _area(lo, nx, ny, rho, e, s, gx, gw, bx_cache, cached) - target
            f_hi = _area(hi, nx, ny, rho, e, s, gx, gw, bx_cache, cached) - target
            if (f_lo < 0 and f_hi > 0) or (lo == -full and hi == full):
                break
            w *= 4.0
    else:
        lo, hi = -full, full
        f_lo = _area(lo, nx, ny, rho, e, s, gx, gw, bx_cache, cached) - target
        f_hi = _area(hi, nx, ny, rho, e, s, gx, gw, bx_cache, cached) - target
    if not (f_lo < 0 and f_hi > 0):
        return 0.0, False
    return _illinois(target, nx, ny, rho, e, s, gx, gw, bx_cache, cached, lo, hi, f_lo, f_hi), True


@numba.njit(cache=True)
def _solve_all(target, normals, rho, h, blur, gx, gw, guess, slope_step):
    n = target.size
    d = np.zeros(n)
    ok = np.zeros(n, np.bool_)
    slope = np.zeros(n)
    e = h + 0.5
    full = (h + 1.0) * math.sqrt(2.0)
    bx_cache = np.empty(gx.size)
    cached = np.zeros(1, np.int64)
    for i in range(n):
        nx, ny = normals[i, 0], normals[i, 1]
        di, oki = _solve_one(target[i], nx, ny, rho[i], e, blur, gx, gw, bx_cache, cached, full, guess[i])
        # Outside the model's range, the bracket's middle (as the numpy solver).
        d[i], ok[i] = (di, True) if oki else (0.0, False)
        if slope_step > 0:
            # The exact model's slope there, by central differences.
            slope[i] = (_exact_area(d[i] + slope_step, nx, ny, rho[i], e)
                        - _exact_area(d[i] - slope_step, nx, ny, rho[i], e)) / (2.0 * slope_step)
    return d, ok, slope


@numba.njit(cache=True)
def _exact_areas(d, normals, rho, e):
    out = np.empty(d.size)
    for i in range(d.size):
        out[i] = _exact_area(d[i], normals[i, 0], normals[i, 1], rho[i], e)
    return out


@numba.njit(cache=True)
def _pixel_coverages(o, offsets, rho, half_diagonal):
    m, p = offsets.shape[0], offsets.shape[1]
    out = np.empty((m, p))
    for i in range(m):
        r = rho[i]
        for j in range(p):
            rx, ry = o[i, 0] - offsets[i, j, 0], o[i, 1] - offsets[i, j, 1]
            dist = math.sqrt(rx * rx + ry * ry) - r
            if dist < -half_diagonal:
                out[i, j] = 1.0
            elif dist > half_diagonal:
                out[i, j] = 0.0
            else:
                x0, x1, y0, y1 = -0.5 - rx, 0.5 - rx, -0.5 - ry, 0.5 - ry
                out[i, j] = (_quadrant_area(x1, y1, r) - _quadrant_area(x0, y1, r) - _quadrant_area(x1, y0, r)
                             + _quadrant_area(x0, y0, r))
    return out


def exact_pixel_coverages(o: np.ndarray, offsets: np.ndarray, rho: np.ndarray, half_diagonal: float) -> np.ndarray:
    """Coverage (M, P) of unit pixels at ``offsets`` (M, P, 2) or (P, 2) from
    each window's centre by the disc of radius ``rho`` (M,) centred at ``o``
    (M, 2) relative to it: whole (1) or none (0) where the pixel's centre
    lies more than ``half_diagonal`` inside or outside the circle, else the
    exact area (the formulas of :func:`estimate.edges.moment.area.rect_disc_area`,
    compiled: the matched window's calibration spent 20 of its 22 s CPU in
    them as numpy calls on ~50 pixels each)."""
    o = np.ascontiguousarray(o, dtype=np.float64).reshape(-1, 2)
    offsets = np.ascontiguousarray(np.broadcast_to(offsets, (o.shape[0],) + np.shape(offsets)[-2:]), dtype=np.float64)
    rho = np.ascontiguousarray(np.broadcast_to(np.asarray(rho, dtype=np.float64), o.shape[:1]))
    return _pixel_coverages(o, offsets, rho, float(half_diagonal))


def exact_window_areas(d: np.ndarray, normals: np.ndarray, rho: np.ndarray, h: int) -> np.ndarray:
    """The exact model's area (M,) of windows of half-width ``h`` at offsets
    ``d`` (M,) (:func:`estimate.edges.moment.area.model_area`), compiled."""
    d = np.ascontiguousarray(d, dtype=np.float64)
    normals = np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 2)
    rho = np.ascontiguousarray(np.broadcast_to(np.asarray(rho, dtype=np.float64), d.shape))
    return _exact_areas(d, normals, rho, h + 0.5)


def solve_window_offsets(target: np.ndarray, normals: np.ndarray, rho: np.ndarray, h: int, blur: float = 0.0,
                         guess: np.ndarray | None = None, slope_step: float = 0.0):
    """Edge offsets ``d`` (M,) (px along the normals (M, 2)) that solve the
    square window's model ``area(d) = target`` (M,) for windows of
    half-width ``h`` on discs of radius ``rho`` (M,), exact or blurred by
    ``blur`` (px), and the mask (M,) of windows whose target lies in the
    model's range (module docstring); ``guess`` (M,) a start for each root
    (the roots are the same to :data:`ROOT_TOL_PX` from any). With
    ``slope_step`` > 0 also the exact model's slope ``dA/dd`` (M,) at the
    roots, by central differences of that step."""
    target = np.ascontiguousarray(target, dtype=np.float64)
    normals = np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 2)
    rho = np.ascontiguousarray(np.broadcast_to(np.asarray(rho, dtype=np.float64), target.shape))
    guess = np.full(target.shape, np.nan) if guess is None else np.ascontiguousarray(guess, dtype=np.float64)
    d, ok, slope = _solve_all(target, normals, rho, int(h), float(blur), _GL_X, _GL_W, guess, float(slope_step))
    return (d, ok, slope) if slope_step > 0 else (d, ok)


__all__ = ["solve_window_offsets", "exact_window_areas", "exact_pixel_coverages", "ROOT_TOL_PX", "MAX_ROOT_STEPS", "PSI_TAIL"]
