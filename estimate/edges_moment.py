"""Moment-preserving subpixel edges with a locally circular boundary.

Tabatabai & Mitchell (1984) locate an edge by preserving the sample moments
of the grey levels in a window: with the inside and outside levels ``L_in``
and ``L_out`` known, the zeroth moment (the window's sum) fixes the area of
the window that lies inside the boundary,

    A_in = (sum_W I - N L_out) / (L_in - L_out),

and the boundary's position follows from a model of its shape. Their
operator, and Tchoukanov et al.'s version for ellipses (reference [46] of
Safaee-Rad et al. 1992), assume a boundary that is locally a circular arc
rather than a straight line; here the arc is the osculating circle of the
coarse ellipse (normal ``n`` and radius of curvature ``rho`` at the window),
and the edge point is the ``d`` that solves

    area(square W  intersect  disc(centre w + (d - rho) n, radius rho)) = A_in,

with the exact area of a disc and an axis-aligned rectangle.

Why a square, pixel-aligned window (rather than Tabatabai-Mitchell's
fractionally weighted circular mask): the pixels tile it exactly, so on an
area-sampled image the window's sum *is* the inside area, with no
quantisation error, and the circular-arc model leaves no curvature bias
(``circular=False``, a straight edge, shows the bias it removes: about
``half_width^2 / (6 rho)``). An optical blur G_s before sampling makes the
window sum the integral of ``G_s * 1_W`` over the disc: where the boundary
crosses the window's sides the blur's loss and gain differ by the boundary's
slope there, which pulls the plain operator inwards by up to ``s^2 / (2 rho)``
depending on the orientation; with ``blur_px = s`` the model integrates the
blurred window instead (closed form across, Gauss-Legendre along), which
removes it. The window must hold the blurred transition: keep
``half_width >= 3 s + 1``.

Noise: the window sum's variance is ``A_in s_in^2 + (N - A_in) s_out^2``; it
maps to the edge through ``dA/dd`` (the arc's length in the window). Windows
one pixel apart share most of their pixels: neighbouring points' errors are
strongly correlated: a point's window spans ``(2 h + 1)`` px times
:data:`WINDOW_TANGENT_SPAN` of arc, so there are about that many points per
independent one (:attr:`EdgePoints.points_per_independent`; a fit that treats
the points as independent must inflate its variances by this factor).
"""

from __future__ import annotations

import numpy as np
from scipy import special

from ._errors import InvalidInputError
from .edges import (
    EdgePoints,
    RimPair,
    aperture_boundary_pixels,
    aperture_local_geometry,
    as_image,
    blob_levels,
    boundary_pixels,
    check_count,
    coarse_conic,
    ellipse_local_geometry,
    fit_coarse_ellipse,
)

#: Radius of curvature (pixels) standing for a straight edge.
STRAIGHT_RADIUS_PX = 1e4

_BISECTION_STEPS = 48

#: With ``local_outside``, a window pixel counts as "outside" when its centre
#: lies this far (px, plus 3 blur sigmas) beyond the coarse boundary: then it
#: is fully outside for any edge orientation (half-diagonal 0.71 px) and a
#: coarse boundary 0.3 px off.
LOCAL_CLEARANCE_PX = 1.0
#: Fewest outside pixels a window needs for its own outside level.
MIN_LOCAL_PIXELS = 6
#: Mean span of a square window along the boundary's tangent, in units of its
#: side, over tangent directions (the chord through a square's centre: from
#: 1 along an axis to sqrt(2) along a diagonal; its mean over angles is
#: 4 asinh(1) / pi = 1.122).
WINDOW_TANGENT_SPAN = 4 * np.arcsinh(1.0) / np.pi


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


def _window_sums(image: np.ndarray, centres: np.ndarray, h: int) -> np.ndarray:
    """Sum of the (2h+1)^2 pixels around each integer centre (u, v): a
    summed-area table (``cv2.integral`` would round float32)."""
    sat = np.zeros((image.shape[0] + 1, image.shape[1] + 1))
    sat[1:, 1:] = image.cumsum(0).cumsum(1)
    u, v = centres[:, 0], centres[:, 1]
    return sat[v + h + 1, u + h + 1] - sat[v - h, u + h + 1] - sat[v + h + 1, u - h] + sat[v - h, u - h]


def _model_area(d: np.ndarray, normals: np.ndarray, rho: np.ndarray, h: int) -> np.ndarray:
    """Area of the window [-h-1/2, h+1/2]^2 (centred at 0) inside the disc of
    radius rho whose boundary crosses the normal line at distance d."""
    o = (d - rho)[:, None] * normals  # disc centre relative to the window centre
    e = h + 0.5
    return rect_disc_area(-e - o[:, 0], e - o[:, 0], -e - o[:, 1], e - o[:, 1], rho)


_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _blurred_box_integral(y0, y1, e, s):
    """Integral over [y0, y1] of the box [-e, e] blurred by a Gaussian of sd s:
    with Psi(z) = z Phi(z) + phi(z), the primitive of Phi((c - y)/s) is -s Psi((c - y)/s)."""
    def psi(z):
        return z * special.ndtr(z) + np.exp(-0.5 * z * z) / np.sqrt(2 * np.pi)

    return s * (psi((e - y0) / s) - psi((e - y1) / s) - psi((-e - y0) / s) + psi((-e - y1) / s))


def _model_area_blurred(d, normals, rho, h, s):
    """Expected window sum (in units of the contrast) of the disc model blurred
    by a Gaussian of sd s: the integral of (G_s * 1_W) over the disc, by
    64-point Gauss-Legendre over u of the closed-form integral over v."""
    o = (d - rho)[:, None] * normals
    e = h + 0.5
    a = np.maximum(o[:, 0] - rho, -e - 6 * s)[:, None]
    b = np.minimum(o[:, 0] + rho, e + 6 * s)[:, None]
    x = 0.5 * (b - a) * _GL_X + 0.5 * (a + b)  # (N, 64)
    half = np.sqrt(np.maximum(rho[:, None] ** 2 - (x - o[:, :1]) ** 2, 0.0))
    inner = _blurred_box_integral(o[:, 1:2] - half, o[:, 1:2] + half, e, s)
    bx = special.ndtr((e - x) / s) - special.ndtr((-e - x) / s)
    return 0.5 * (b - a)[:, 0] * np.sum(_GL_W * bx * inner, axis=1)


def _solve_offsets(target: np.ndarray, normals: np.ndarray, rho: np.ndarray, h: int, blur: float = 0.0):
    """Bisection for d with model area = target (monotone increasing in d);
    returns d and a mask of windows whose target lies in the model's range."""
    def model(d):
        return _model_area(d, normals, rho, h) if blur == 0 else _model_area_blurred(d, normals, rho, h, blur)

    lo = np.full(len(target), -(h + 1.0) * np.sqrt(2))
    hi = -lo
    ok = (model(lo) < target) & (model(hi) > target)
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        below = model(mid) < target
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return 0.5 * (lo + hi), ok


def _window_pixels(image: np.ndarray, centres: np.ndarray, h: int):
    """Values (M, P) of the window's pixels and their offsets (P, 2) from its centre."""
    k = np.arange(-h, h + 1)
    dv, du = np.meshgrid(k, k, indexing="ij")
    off = np.column_stack([du.ravel(), dv.ravel()])
    vals = image[centres[:, 1:2] + off[:, 1], centres[:, 0:1] + off[:, 0]]
    return vals, off.astype(np.float64)


def _local_outside_levels(img, centres, d0, normals, rho, h, clearance):
    """Mean grey level ``L_loc`` (M,) and count ``M_out`` (M,) of each window's
    pixels whose centre lies more than ``clearance`` px outside the window's
    osculating circle (the coarse boundary, offset ``d0`` along ``normals``)."""
    vals, off = _window_pixels(img, centres, h)
    o = (d0 - rho)[:, None] * normals  # disc centre relative to the window centre
    dist = np.linalg.norm(off[None] - o[:, None], axis=2) - rho[:, None]
    outer = dist > clearance
    count = outer.sum(axis=1)
    level = np.where(count > 0, np.sum(vals * outer, axis=1) / np.maximum(count, 1), np.nan)
    return level, count


def _front_disc_areas(rims, centres, h):
    """Area (px^2) of each window inside the front rim's image (its osculating
    circle at the window), and the window's offset d to it along the normal."""
    g = ellipse_local_geometry(rims.front, centres.astype(np.float64))
    d = np.sum((g.foot - centres) * g.normals, axis=1)
    return _model_area(d, g.normals, np.minimum(g.radius, STRAIGHT_RADIUS_PX), h)


#: Wall pixels: centres at least this far (px, a pixel's half-diagonal plus
#: margin for the rims' error) inside the front rim and outside the back rim.
WALL_CLEARANCE_PX = 0.75
#: Fewest pure wall pixels for the wall model; with fewer the back-rim
#: windows keep the local outside level.
MIN_WALL_PIXELS = 4


def wall_level(img: np.ndarray, rims: RimPair) -> tuple[float, int]:
    """Mean grey level of the hole's lit wall and the number of pixels used:
    the pixels whose centres lie :data:`WALL_CLEARANCE_PX` inside the front
    rim's image and as far outside the back rim's (the crescent between the
    back-rim arc of the aperture and the front rim)."""
    e = rims.front.to_ellipse()
    h, w = img.shape
    u0, u1 = max(int(e.cu - e.a - 2), 0), min(int(e.cu + e.a + 3), w)
    v0, v1 = max(int(e.cv - e.a - 2), 0), min(int(e.cv + e.a + 3), h)
    vv, uu = np.mgrid[v0:v1, u0:u1]
    pts = np.column_stack([uu.ravel(), vv.ravel()]).astype(np.float64)
    d = [np.sum((pts - g.foot) * g.normals, axis=1) for g in (ellipse_local_geometry(c, pts) for c in rims)]
    wall = (d[0] < -WALL_CLEARANCE_PX) & (d[1] > WALL_CLEARANCE_PX)
    n = int(np.count_nonzero(wall))
    return (float(np.mean(img[v0:v1, u0:u1].ravel()[wall])) if n else np.nan), n


def _wall_targets(img, sums, centres, labels, rims, levels, out_level, h):
    """Aperture areas of the back-rim windows with the lit wall modelled.

    On the back-rim arc the outside of the aperture is first the hole's lit
    wall (level ``L_w``, inside the front rim's image), then the front face
    (``L_f``): ``S = L_in A + L_w (A_front - A) + L_f (N - A_front)`` with
    ``A_front`` the window's area inside the front rim (its osculating
    circle; the rims come from a first pose fit, to a few 0.01 px) and
    ``L_w`` the mean of the pure wall pixels (:func:`wall_level`). Returns
    the targets ``A`` (NaN off the back rim), ``L_w``, ``A_front`` and the
    number of wall pixels, or ``(None, nan, None, n)`` with too few.
    """
    l_wall, n = wall_level(img, rims)
    if n < MIN_WALL_PIXELS:
        return None, np.nan, None, n
    a_front = _front_disc_areas(rims, centres, h)
    n_pix = (2 * h + 1) ** 2
    target = _area_ratio(sums - out_level * n_pix - (l_wall - out_level) * a_front, levels.inside - l_wall)
    return np.where(labels == 1, target, np.nan), l_wall, a_front, n


#: Contrasts (grey levels) below this fraction of the inside level count as none.
MIN_CONTRAST_FRACTION = 1e-3


def _area_ratio(excess, contrast):
    """``excess / contrast`` (the window's area inside the edge), NaN where the
    contrast is below :data:`MIN_CONTRAST_FRACTION` of its scale (no division
    by zero, no inf: the caller drops those windows)."""
    contrast = np.broadcast_to(np.asarray(contrast, float), np.shape(excess))
    scale = np.max(np.abs(contrast)) if contrast.size else 0.0
    good = np.abs(contrast) > MIN_CONTRAST_FRACTION * max(scale, np.finfo(float).tiny)
    return np.divide(excess, contrast, out=np.full(np.shape(excess), np.nan), where=good)


def _one_pass(img, conic, levels, h, circular, blur, local_outside=False, rims=None):
    labels = None
    if rims is None:
        centres = boundary_pixels(conic, img.shape, margin=h + 1)
        geo = ellipse_local_geometry(conic, centres.astype(np.float64))
    else:
        centres = aperture_boundary_pixels(rims, img.shape, margin=h + 1)
        geo, _, labels = aperture_local_geometry(rims, centres.astype(np.float64))
    rho = geo.radius if circular else np.full(len(centres), STRAIGHT_RADIUS_PX)
    rho = np.minimum(rho, STRAIGHT_RADIUS_PX)
    n_pix = (2 * h + 1) ** 2
    out_level = np.full(len(centres), levels.outside)
    n_out = np.zeros(len(centres))
    if local_outside:
        d0 = np.sum((geo.foot - centres) * geo.normals, axis=1)
        loc, cnt = _local_outside_levels(img, centres, d0, geo.normals, rho, h, LOCAL_CLEARANCE_PX + 3 * blur)
        use = cnt >= MIN_LOCAL_PIXELS
        out_level = np.where(use, loc, out_level)
        n_out = np.where(use, cnt, 0)
    contrast = levels.inside - out_level
    sums = _window_sums(img, centres, h)
    target = _area_ratio(sums - n_pix * out_level, contrast)
    on_wall, a_front, l_wall, n_wall = np.zeros(len(centres), bool), np.zeros(len(centres)), np.nan, 0
    if rims is not None and local_outside:
        wall_target, l_wall, a_f, n_wall = _wall_targets(img, sums, centres, labels, rims, levels, out_level, h)
        if wall_target is not None:
            a_front = a_f
            on_wall = np.isfinite(wall_target)
            target = np.where(on_wall, wall_target, target)
            contrast = np.where(on_wall, levels.inside - l_wall, contrast)
    # A window without contrast (its local outside or wall level as bright as
    # the inside, as on a small, blurred or steep hole) locates no edge: drop it
    # rather than pass an infinite area to the solver.
    bad = ~np.isfinite(target)
    d, ok = _solve_offsets(np.where(bad, 0.0, target), geo.normals, rho, h, blur)
    ok &= ~bad
    # Edge points whose window holds both sides of the boundary, unambiguously.
    ok &= np.abs(d) <= h - 0.5
    eps = 1e-3
    slope = (_model_area(d + eps, geo.normals, rho, h) - _model_area(d - eps, geo.normals, rho, h)) / (2 * eps)
    a_in = np.clip(target, 0, n_pix)
    # Window sum minus N L_out: the pixels' own noise, and (local level) the
    # level's, which the (N - M_out) pixels not used to estimate it share.
    var = a_in * levels.sigma_inside**2 + (n_pix - n_out - a_in).clip(0) * levels.sigma_outside**2
    var += np.where(n_out > 0, (n_pix - n_out) ** 2 / np.maximum(n_out, 1), 0.0) * levels.sigma_outside**2
    # Dropped windows (no contrast) are excluded by ok; the floor keeps the division finite.
    sigma = np.sqrt(var) / (np.maximum(np.abs(contrast), np.finfo(float).tiny) * np.maximum(slope, 1e-9))
    gains, level_sigmas = _common_gains(target, contrast, slope, n_pix, n_out, on_wall, a_front, l_wall, n_wall,
                                        levels)
    xy = centres + d[:, None] * geo.normals
    arc = np.hypot(*np.diff(conic.boundary_points(720), axis=0, append=conic.boundary_points(720)[:1]).T).sum()
    per_independent = (2 * h + 1) * WINDOW_TANGENT_SPAN * len(centres) / arc
    return EdgePoints(
        xy[ok], geo.normals[ok], sigma[ok], "moment",
        (levels.inside, levels.outside), np.zeros(int(ok.sum())), int((~ok).sum()),
        points_per_independent=float(max(per_independent, 1.0)),
        common_gain_px=gains[ok], common_sigma=level_sigmas,
    )


def _common_gains(target, contrast, slope, n_pix, n_out, on_wall, a_front, l_wall, n_wall, levels):
    """Edge shifts (M, 3) per unit error of the inside, blob-wide outside and
    wall levels, and those levels' standard deviations (3,).

    With ``A = (S - N L_o) / (L_i - L_o)`` the edge moves by ``dA / slope``:
    ``dA/dL_i = -A / C``, ``dA/dL_o = -(N - A) / C`` (only windows on the
    blob-wide outside level; a local level's noise is each window's own and
    already in ``sigma_px``); on the wall model
    ``A = (S - N L_o - (L_w - L_o) A_f) / (L_i - L_w)``:
    ``dA/dL_w = (A - A_f) / C``. One estimate of each level serves every
    window of the boundary, so its error moves all the points together. The
    wall level is a mean of ``n_wall`` pixels whose noise is interpolated
    between the inside and outside pixel variances (photon transfer: the
    variance is linear in the level).
    """
    c = np.maximum(np.abs(contrast), np.finfo(float).tiny) * np.sign(contrast + (contrast == 0))
    a = np.nan_to_num(target)
    s = np.maximum(slope, 1e-9)
    g_in = -a / (c * s)
    g_out = np.where((n_out == 0) & ~on_wall, -(n_pix - a) / (c * s), 0.0)
    g_wall = np.where(on_wall, (a - a_front) / (c * s), 0.0)
    s_in, s_out = levels.sigma_of_levels()
    s_wall = np.inf
    if n_wall > 0 and np.isfinite(l_wall):
        frac = (l_wall - levels.outside) / (levels.inside - levels.outside)
        var = levels.sigma_outside**2 + frac * (levels.sigma_inside**2 - levels.sigma_outside**2)
        s_wall = np.sqrt(max(var, 0.0) / n_wall)
    sig = np.array([s_in, s_out, s_wall])
    # A level no window depends on contributes nothing; an unknown one (inf) then 0.
    gains = np.column_stack([g_in, g_out, g_wall])
    used = np.any(gains != 0, axis=0)
    return gains, np.where(used & np.isfinite(sig), sig, 0.0)


def moment_edges(
    image,
    boundary,
    *,
    half_width: int = 4,
    circular: bool = True,
    blur_px: float = 0.0,
    passes: int = 3,
    local_outside: bool = False,
    rims: RimPair | None = None,
) -> EdgePoints:
    """Moment-preserving (area) subpixel edges with a circular-arc boundary.

    Parameters
    ----------
    image : (H, W) array
        Grey-level image.
    boundary : Blob, Ellipse or Conic
        Coarse boundary, within about a pixel of the edge.
    half_width : int
        Window of (2 half_width + 1)^2 pixels; keep it >= 3 sigma_blur + 1 and
        below the blob's radius.
    circular : bool
        Model the boundary in each window as its osculating circle (True,
        Tchoukanov et al.'s assumption) or as a straight line (False,
        Tabatabai-Mitchell's; biased inwards by about ``half_width^2 / (6 rho)``
        on a convex blob).
    blur_px : float
        Standard deviation (pixels) of a Gaussian blur of the image before its
        area sampling (optics, defocus); 0 for an exactly area-sampled image.
        Blur pulls the plain window sum inwards by up to ``blur^2 / (2 rho)``
        (orientation-dependent); the model then integrates the blurred window
        over the disc instead (see :func:`estimate.edges_gradient.estimate_blur_px`).
    local_outside : bool
        Take each window's outside level from its own pixels that lie clearly
        outside the boundary (more than :data:`LOCAL_CLEARANCE_PX` + 3 blur
        sigmas) instead of the blob's single median. Needed where the
        outside is not one level: the visible aperture of a hole in a thick
        plate, whose back-rim arc borders the lit wall of the hole and whose
        front-rim arc the dark front face. Costs some noise (the level's own,
        included in ``sigma_px``).
    passes : int
        Passes (the geometry converges about 5x per pass); each after the first
        takes the normals and curvatures of an
        ellipse fitted (``cv2.fitEllipseDirect``) to the previous one's points.
    rims : RimPair, optional
        The images of a through-hole's two rims (e.g. from a first pose fit):
        one pass whose windows follow the aperture's boundary and take their
        normal and curvature from the rim each lies on, instead of from an
        ellipse fitted to the whole (non-elliptic) aperture. ``boundary``
        still gives the grey levels.

    Returns
    -------
    EdgePoints
        One point per boundary pixel, ``method="moment"``.

    References
    ----------
    A. J. Tabatabai and O. R. Mitchell, "Edge location to subpixel values in
    digital imagery", IEEE T-PAMI 6(2), 188-201, 1984.
    Safaee-Rad et al., IEEE T-RA 8(5), 1992, reference [46].
    """
    img = as_image(image)
    h = int(half_width)
    if h < 1:
        raise InvalidInputError(f"half_width must be >= 1, got {half_width}")
    blur = float(blur_px)
    if not np.isfinite(blur) or blur < 0:
        raise InvalidInputError(f"blur_px must be finite and >= 0, got {blur_px}")
    conic = coarse_conic(boundary)
    levels = blob_levels(img, conic, inner_px=h + 1.5, outer_px=h + 6.0)
    if rims is not None:
        if not isinstance(rims, RimPair):
            raise InvalidInputError(f"rims must be an estimate.edges.RimPair, got {type(rims).__name__}")
        return check_count(_one_pass(img, conic, levels, h, circular, blur, local_outside, rims))
    points = _one_pass(img, conic, levels, h, circular, blur)
    for _ in range(max(int(passes), 1) - 1):
        conic = fit_coarse_ellipse(check_count(points).xy)
        # The local level needs the boundary within ~0.3 px: from the second pass on.
        points = _one_pass(img, conic, levels, h, circular, blur, local_outside)
    return check_count(points)


__all__ = ["moment_edges", "rect_disc_area"]
