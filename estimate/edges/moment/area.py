"""The moment detector's window model: how much of a square window lies inside
a boundary (:mod:`estimate.edges.moment`).

* :func:`rect_disc_area`: the exact area of a rectangle inside a disc (the
  osculating-circle model of Tchoukanov et al., reference [46] of
  Safaee-Rad et al. 1992), and its blurred version
  (:func:`model_area_blurred`: the window's Gaussian-blurred indicator
  integrated over the disc);
* :func:`polygon_disc_area` and :func:`window_ellipse_area`: the exact area
  of the window inside the coarse ellipse itself (an affine map takes the
  ellipse to the unit disc and the window to a parallelogram), which
  :func:`shape_correction` compares with the osculating circle's: where the
  curvature changes within a window (the ends of the major axis of a steep
  ellipse: at 60 deg tilt the radius of curvature there is ~10 px against a
  window half-diagonal of 6.4 px) the circle model is off by a few 0.01 px;
* :func:`solve_offsets`: the root (Illinois) for the edge offset along the
  normal (:func:`solve_bracketed` for any monotone window model);
* :func:`pixel_disc_area`: one pixel's coverage by a disc (exact, or blurred),
  the band windows' model (:mod:`estimate.edges.moment.band`).

Window coordinates are pixels relative to the window's centre pixel
``(u, v)`` (``docs/conventions.md``); the window of half-width h covers
``[-h - 1/2, h + 1/2]^2``.
"""

from __future__ import annotations

import numpy as np
from scipy import special

from ...forward.conic import Conic
from .offsets import exact_window_areas, solve_window_offsets

#: The edge-offset root's tolerance (px) and the iteration cap (bisection
#: alone would need 48 steps for 1e-13 px of an 18 px bracket).
_ROOT_TOL_PX = 1e-10
_MAX_ROOT_STEPS = 60

#: Contrasts (grey levels) below this fraction of the inside level count as none.
MIN_CONTRAST_FRACTION = 1e-3


def area_ratio(excess, contrast):
    """``excess / contrast`` (the window's area inside the edge), NaN where the
    contrast is below :data:`MIN_CONTRAST_FRACTION` of its scale (no division
    by zero, no inf: the caller drops those windows)."""
    contrast = np.broadcast_to(np.asarray(contrast, float), np.shape(excess))
    scale = np.max(np.abs(contrast)) if contrast.size else 0.0
    good = np.abs(contrast) > MIN_CONTRAST_FRACTION * max(scale, np.finfo(float).tiny)
    return np.divide(excess, contrast, out=np.full(np.shape(excess), np.nan), where=good)


def _arc_primitive(x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """P(x) = integral of sqrt(r^2 - t^2) dt from 0 to x, for |x| <= r."""
    x = np.clip(x, -r, r)
    return 0.5 * (x * np.sqrt(np.maximum(r * r - x * x, 0.0)) + r * r * np.arcsin(np.clip(x / r, -1, 1)))


def _quadrant_area(x: np.ndarray, y: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Area of {X <= x, Y <= y} inside the disc X^2 + Y^2 <= r^2 (vectorised).

    The integrand over X is ``y + s(X)`` where ``s = sqrt(r^2 - X^2) > |y|``
    and ``2 s(X)`` (if y >= 0) or 0 (if y < 0) elsewhere.
    """
    yc = np.clip(y, -r, r)
    q = np.sqrt(np.maximum(r * r - yc * yc, 0.0))
    full = (y >= 0).astype(np.float64)
    xc = np.clip(x, -r, r)
    lo = np.minimum(xc, -q)
    area = full * 2 * (_arc_primitive(lo, r) - _arc_primitive(-r, r))
    mid = np.clip(xc, -q, q)
    area += yc * (mid + q) + _arc_primitive(mid, r) - _arc_primitive(-q, r)
    hi = np.maximum(xc, q)
    area += full * 2 * (_arc_primitive(hi, r) - _arc_primitive(q, r))
    return np.where(y <= -r, 0.0, area)


def rect_disc_area(x0, x1, y0, y1, r) -> np.ndarray:
    """Exact area of the rectangle [x0, x1] x [y0, y1] inside the disc of
    radius ``r`` centred at the origin (all arguments broadcast)."""
    x0, x1, y0, y1, r = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (x0, x1, y0, y1, r)))
    return (
        _quadrant_area(x1, y1, r) - _quadrant_area(x0, y1, r) - _quadrant_area(x1, y0, r) + _quadrant_area(x0, y0, r)
    )


def window_sums(image: np.ndarray, centres: np.ndarray, h: int) -> np.ndarray:
    """Sum of the (2h+1)^2 pixels around each integer centre (u, v): a
    summed-area table (``cv2.integral`` would round float32) of the windows'
    bounding box only (one hole's, not the whole image: 8x less time on the
    thin plate's frames)."""
    if len(centres) == 0:
        return np.zeros(0)
    u, v = centres[:, 0], centres[:, 1]
    u0, v0 = int(u.min()) - h, int(v.min()) - h
    box = np.asarray(image[v0:int(v.max()) + h + 1, u0:int(u.max()) + h + 1], dtype=np.float64)
    sat = np.zeros((box.shape[0] + 1, box.shape[1] + 1))
    sat[1:, 1:] = box.cumsum(0).cumsum(1)
    u, v = u - u0, v - v0
    return sat[v + h + 1, u + h + 1] - sat[v - h, u + h + 1] - sat[v + h + 1, u - h] + sat[v - h, u - h]


def model_area(d: np.ndarray, normals: np.ndarray, rho: np.ndarray, h: int) -> np.ndarray:
    """Area of the window [-h-1/2, h+1/2]^2 (centred at 0) inside the disc of
    radius rho whose boundary crosses the normal line at distance d."""
    # The disc's centre is at (d - rho) n from the window's centre: compiled
    # (:func:`estimate.edges.moment.offsets.exact_window_areas`, the same as
    # :func:`rect_disc_area` of the window relative to it).
    return exact_window_areas(d, normals, rho, h)


_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _blurred_box_integral(y0, y1, e, s):
    """Integral over [y0, y1] of the box [-e, e] blurred by a Gaussian of sd s:
    with Psi(z) = z Phi(z) + phi(z), the primitive of Phi((c - y)/s) is -s Psi((c - y)/s)."""
    def psi(z):
        return z * special.ndtr(z) + np.exp(-0.5 * z * z) / np.sqrt(2 * np.pi)

    return s * (psi((e - y0) / s) - psi((e - y1) / s) - psi((-e - y0) / s) + psi((-e - y1) / s))


def model_area_blurred(d, normals, rho, h, s):
    """Expected window sum (in units of the contrast) of the disc model blurred
    by a Gaussian of sd s: the integral of (G_s * 1_W) over the disc, by
    64-point Gauss-Legendre over u of the closed-form integral over v."""
    o = (d - rho)[:, None] * normals
    return box_disc_blurred(o, rho, h + 0.5, s)


def box_disc_blurred(o, rho, e, s, nodes=(_GL_X, _GL_W)):
    """Integral over the disc (centre ``o`` (N, 2) relative to the box's
    centre, radius ``rho`` (N,)) of the box [-e, e]^2 blurred by a Gaussian
    of sd s: Gauss-Legendre (``nodes``) over u of the closed form over v."""
    gx, gw = nodes
    a = np.maximum(o[:, 0] - rho, -e - 6 * s)[:, None]
    b = np.minimum(o[:, 0] + rho, e + 6 * s)[:, None]
    x = 0.5 * (b - a) * gx + 0.5 * (a + b)  # (N, nodes)
    half = np.sqrt(np.maximum(rho[:, None] ** 2 - (x - o[:, :1]) ** 2, 0.0))
    inner = _blurred_box_integral(o[:, 1:2] - half, o[:, 1:2] + half, e, s)
    bx = special.ndtr((e - x) / s) - special.ndtr((-e - x) / s)
    return 0.5 * (b - a)[:, 0] * np.sum(gw * bx * inner, axis=1)


#: Gauss-Legendre nodes of one pixel's blurred coverage (a span of 1 + 12 s
#: px, against the window's 2 h + 1 + 12 s for the window model's 64).
_GL_PIXEL = np.polynomial.legendre.leggauss(32)


def pixel_disc_area(o: np.ndarray, rho: np.ndarray, blur: float = 0.0) -> np.ndarray:
    """Coverage of unit pixels by discs: the area of [-1/2, 1/2]^2 inside the
    disc of radius ``rho`` centred at ``o`` (..., 2) (both relative to the
    pixel's centre, px), exact (:func:`rect_disc_area`), or with ``blur`` > 0
    the expected value of the pixel when the disc's indicator is blurred by a
    Gaussian of that sd before the area sampling (:func:`box_disc_blurred`
    with 32 nodes)."""
    o = np.asarray(o, dtype=np.float64)
    rho = np.broadcast_to(np.asarray(rho, dtype=np.float64), o.shape[:-1])
    if blur == 0:
        return rect_disc_area(-0.5 - o[..., 0], 0.5 - o[..., 0], -0.5 - o[..., 1], 0.5 - o[..., 1], rho)
    flat = box_disc_blurred(o.reshape(-1, 2), rho.reshape(-1), 0.5, blur, _GL_PIXEL)
    return flat.reshape(o.shape[:-1])


def solve_offsets(target: np.ndarray, normals: np.ndarray, rho: np.ndarray, h: int, blur: float = 0.0):
    """Solve model area(d) = target for the edge offset d (px along the
    normal; the area is monotone increasing in d); returns d and a mask of
    windows whose target lies in the model's range.

    Bracketed Illinois (modified regula falsi) rather than bisection: the area
    is C1 in d (its derivative is the boundary's chord inside the window), so
    the iteration converges superlinearly and never leaves the bracket
    (measured on rendered 6 mm plates: the same roots as 48 bisection steps
    to 1e-9 px with about 10 model evaluations). Compiled, one loop over the
    windows (:func:`estimate.edges.moment.offsets.solve_window_offsets`: the
    blurred model from a bracket around the exact one's root, 3x less time
    than this module's numpy models, the same roots to 1e-10 px).
    """
    return solve_window_offsets(target, normals, rho, h, blur)


def solve_bracketed(residual, lo: np.ndarray, hi: np.ndarray):
    """Roots of ``residual(d, i)`` (non-decreasing in d, for the windows of
    index array i) on the brackets [lo, hi] (Illinois, :func:`_illinois`);
    returns them and a mask of the windows whose residual changes sign on
    their bracket (elsewhere the bracket's middle)."""
    every = np.arange(len(lo))
    f_lo, f_hi = residual(lo, every), residual(hi, every)
    ok = (f_lo < 0) & (f_hi > 0)
    return _illinois(residual, lo, hi, f_lo, f_hi, ok), ok


def _illinois(residual, lo, hi, f_lo, f_hi, ok) -> np.ndarray:
    """Vectorised Illinois iterations on the brackets [lo, hi] with
    f(lo) < 0 < f(hi) where ``ok``, each window until its step or bracket is
    below :data:`_ROOT_TOL_PX`; windows outside ``ok`` get the bracket's middle."""
    lo, hi, f_lo, f_hi = lo.copy(), hi.copy(), f_lo.copy(), f_hi.copy()
    last = np.zeros(len(lo), np.int8)  # the end replaced last time: +1 lo, -1 hi
    d = 0.5 * (lo + hi)
    active = np.flatnonzero(ok)
    for _ in range(_MAX_ROOT_STEPS):
        if active.size == 0:
            break
        i = active
        x = (lo[i] * f_hi[i] - hi[i] * f_lo[i]) / (f_hi[i] - f_lo[i])
        x = np.where((x > lo[i]) & (x < hi[i]), x, 0.5 * (lo[i] + hi[i]))
        fx = residual(x, i)
        step = np.abs(x - d[i])
        d[i] = x
        up = fx < 0  # the root lies above x: x replaces lo
        # Illinois: the end that survives a second time has its value halved,
        # which stops regula falsi's one-sided stalling.
        f_hi[i] = np.where(up & (last[i] == 1), 0.5 * f_hi[i], f_hi[i])
        f_lo[i] = np.where(~up & (last[i] == -1), 0.5 * f_lo[i], f_lo[i])
        lo[i], f_lo[i] = np.where(up, x, lo[i]), np.where(up, fx, f_lo[i])
        hi[i], f_hi[i] = np.where(up, hi[i], x), np.where(up, f_hi[i], fx)
        last[i] = np.where(up, 1, -1)
        done = (step < _ROOT_TOL_PX) | (hi[i] - lo[i] < _ROOT_TOL_PX) | (fx == 0)
        active = i[~done]
    return d


def polygon_disc_area(vertices: np.ndarray) -> np.ndarray:
    """Exact area of convex polygons inside the unit disc at the origin.

    ``vertices`` (M, k, 2), each polygon's k vertices in positive order. The
    area is the sum over the edges of the signed area of the triangle
    (origin, P_i, P_i+1) inside the disc: each edge is cut where it crosses
    the circle; its inner piece contributes the triangle ``cross(A, B) / 2``
    and its outer pieces the circular sector ``angle(A, B) / 2``.
    """
    p = np.asarray(vertices, dtype=np.float64)
    q = np.roll(p, -1, axis=1)
    dv = q - p
    aa = np.sum(dv * dv, axis=2)
    bb = np.sum(p * dv, axis=2)
    cc = np.sum(p * p, axis=2) - 1.0
    disc = bb * bb - aa * cc
    root = np.sqrt(np.maximum(disc, 0.0))
    safe = np.where(aa > 0, aa, 1.0)
    t1 = np.clip((-bb - root) / safe, 0.0, 1.0)
    t2 = np.clip((-bb + root) / safe, 0.0, 1.0)
    t1 = np.where(disc > 0, t1, 1.0)  # no crossing: the whole edge is outside (a sector)
    t2 = np.where(disc > 0, t2, 1.0)

    def point(t):
        return p + t[..., None] * dv

    def sector(a, b):
        return 0.5 * np.arctan2(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], np.sum(a * b, axis=-1))

    def triangle(a, b):
        return 0.5 * (a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])

    a1, a2 = point(t1), point(t2)
    area = sector(p, a1) + triangle(a1, a2) + sector(a2, q)
    return area.sum(axis=1)


def window_ellipse_area(conic: Conic, centres: np.ndarray, h: int) -> np.ndarray:
    """Exact area (px^2) of each window of half-width ``h`` around the pixel
    centres (M, 2) inside the ellipse ``conic``: the affine map
    ``x -> diag(1/a, 1/b) R(theta)^T (x - c)`` takes the ellipse to the unit
    disc and the square to a parallelogram (orientation kept), whose area
    in the disc times ``a b`` is the answer (:func:`polygon_disc_area`)."""
    e = conic.to_ellipse()
    c, s = np.cos(e.theta), np.sin(e.theta)
    A = np.array([[c / e.a, s / e.a], [-s / e.b, c / e.b]])
    k = h + 0.5
    square = np.array([[-k, -k], [k, -k], [k, k], [-k, k]])  # positive order in (u, v)
    verts = (np.asarray(centres, float)[:, None, :] + square[None] - (e.cu, e.cv)) @ A.T
    return polygon_disc_area(verts) * e.a * e.b


def shape_correction(conic: Conic, centres: np.ndarray, d: np.ndarray, normals: np.ndarray, rho: np.ndarray,
                     h: int) -> np.ndarray:
    """Window area (px^2) inside the ellipse ``conic`` minus that inside its
    osculating circle (radius ``rho``, crossing each window's normal line at
    the ellipse's own offset ``d``): subtracted from a window's measured
    area, it makes the circle model locate the edge as the ellipse would
    (to first order in the edge's offset from ``conic``, which from the
    detector's second pass on is a few 0.01 px)."""
    return window_ellipse_area(conic, centres, h) - model_area(d, normals, rho, h)
