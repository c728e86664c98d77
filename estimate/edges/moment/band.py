"""Band windows for the moment detector: only the pixels the boundary crosses.

The square moment window (:mod:`estimate.edges.moment.square`) sums all of its
``N = (2h + 1)^2`` pixels, but only the ~``2h + 1`` that the boundary
crosses carry information about the edge's offset; the fully inside and
outside ones add their noise and nothing else: per point
``sigma_d ~ sqrt(N) s / (C l)`` (``s`` a pixel's noise, ``C`` the contrast,
``l ~ 2h + 1`` the arc's length in the window).

A band window keeps the pixels p of the point's square, with fixed weights
``w_p >= 0`` chosen from the coarse boundary BEFORE the root solve (its
osculating circle at the coarse ellipse or rim: a pixel centre's signed
distance to it is ``|p - o| - rho``). Its weighted zeroth moment preserved,

    A(d) = sum_p w_p cov_p(d) = (sum_p w_p I_p - W L_out) / C,   W = sum_p w_p,

with ``cov_p(d)`` the exact area of the unit pixel p inside the osculating
disc shifted by d along the normal
(:func:`estimate.edges.moment.area.pixel_disc_area`). On an area-sampled image
each pixel is ``L_out + C cov_p`` exactly, so the model is exact for ANY
fixed weights (as the square's is); the weights only choose how much noise
enters. ``A`` is non-decreasing in d (each pixel's coverage is, for rho
above the window's half-diagonal), so the bracketed Illinois root applies
(:func:`estimate.edges.moment.area.solve_bracketed`).

* ``"band"``: ``w_p = 1`` for the pixels whose centres lie within
  ``band_px`` of the coarse boundary. By default ``band_px`` is, per window,
  the farthest a crossed pixel's centre can be (:func:`crossing_half_width`,
  0.5 px for an axis-aligned normal to 0.71 for a diagonal one) plus
  :data:`BAND_MARGIN_PX` for the coarse boundary's error: ~14-26 pixels
  against the square's 81.
* ``"matched"``: ``w_p`` = the pixel's coverage slope ``d cov_p / d d``
  averaged over the coarse boundary +- :data:`BAND_MARGIN_PX`
  (:func:`matched_weights`): to first order the minimum-variance weights for
  white pixel noise (a matched filter for the offset), widened so that a
  coarse error under the margin loses no crossed pixel.

Measured (R = 20 px ellipse at 30 deg, pixel noise 1.25 % of the contrast,
100 draws): per-point RMS 0.0121 px (square), 0.0057 (band), 0.0042
(matched); the fitted centre's RMS 0.0060, 0.0033, 0.0026. The centre gains
less than the points: along a diagonal the band spans 12.7 px of arc against
the square's effective ~8.5 (the square's overlap falls off in both axes),
so its errors are correlated over more points. The edge's sensitivity to
the blob-wide level errors (``EdgePoints.common_gain_px``, ``A / (C l)``)
shrinks with the inside area: ~4-7x. Cost: 2-3x the square's time (each
model evaluation sums the exact areas of the band's partly covered pixels).
On ccd_1990 frames (8 bits, PRNU) the same gains hold (bench/bench_edges_band.py).

Shape. Where the ellipse's curvature changes within the window, the band's
measured area is corrected by the weighted sum over its pixels of each
pixel's exact area inside the coarse ellipse (or the rim it lies on,
:func:`estimate.edges.moment.area.window_ellipse_area` with half-width 0) minus
its coverage by the osculating disc, as the square's is.

Blur (``"band"`` only). With ``blur_px = s`` each pixel's coverage is the
blurred one (the disc's indicator blurred by G_s, then area-sampled: closed
form across, 32-point Gauss-Legendre along) and the default band widens by
:data:`BAND_BLUR_SIGMAS` s. It costs ~40x the square (the Gauss-Legendre
per pixel) and gains little (0.7 px of blur: 1.15x per point).

Noise (:func:`_band_variance`): ``Var(sum w_p I_p - W L_out) =
sum w_p^2 (cov_p s_in^2 + (1 - cov_p) s_out^2)``, plus with a local outside
level (the square's pixels more than
:data:`estimate.edges.moment.solution.LOCAL_CLEARANCE_PX` outside, as for the
square) the level's own share; mapped to the edge by the model's slope.
Window neighbours one pixel apart share most of their band, which spans the
square's chord along the tangent: ``points_per_independent`` stays the
square's. Two points (du, dv) apart share ``1 - max(|du|, |dv|) / (2h + 1)``
of their band (two strips along the boundary) rather than the squares'
``(1 - |du|/(2h+1)) (1 - |dv|/(2h+1))``: the measured correlations of
neighbouring points follow the former (RMS misfit 0.07-0.08 against 0.12).

Thick plates: with ``rims`` and ``local_outside`` the back-rim windows on the
lit-wall model (:mod:`estimate.edges.moment.wall`, three levels in one window)
keep their square windows; the rest (the front-rim arc, and thin plates)
use the band.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .area import area_ratio, pixel_disc_area, solve_bracketed, window_ellipse_area
from .solution import LOCAL_CLEARANCE_PX, MIN_LOCAL_PIXELS, Solution, common_gains, model_radius, window_geometry
from .offsets import exact_pixel_coverages
from .square import square_solution

#: A unit pixel's half-diagonal (px), with a margin for rounding.
_HALF_DIAGONAL = np.sqrt(0.5) + 1e-9
#: Margin (px) of the default band beyond the crossed pixels' centres
#: (:func:`crossing_half_width`): the coarse boundary's error (a few 0.01 px
#: from the second pass on) and an unmodelled blur's spill (0.1 px of blur
#: leaks ~1e-4 px^2 per px of arc past it, cancelling inside against
#: outside to first order).
BAND_MARGIN_PX = 0.3
#: Blur sigmas added to the band's half-width by default.
BAND_BLUR_SIGMAS = 3.0


def crossing_half_width(normals: np.ndarray) -> np.ndarray:
    """Largest distance (px) from a straight edge of unit normal n (..., 2) at
    which a unit pixel's centre still has the edge crossing the pixel:
    ``(|n_u| + |n_v|) / 2``, from 0.5 (an axis) to 0.71 (a diagonal)."""
    return 0.5 * np.sum(np.abs(normals), axis=-1)


class BandLayout(NamedTuple):
    """The band windows of M points, padded to P pixels each: ``offsets``
    (M, P, 2) the pixels' offsets (px) from the window's centre pixel,
    ``weights`` (M, P) their weights (0 where padded), ``values`` (M, P) their
    grey levels, ``total`` (M,) the sum of the weights (the band's pixel count
    when flat); ``d0`` (M,) the coarse boundary's offset along the normal;
    the local outside level's pixels (of the whole square): their mean level,
    count, and summed band weight per window."""

    offsets: np.ndarray
    weights: np.ndarray
    values: np.ndarray
    total: np.ndarray
    d0: np.ndarray
    outer_level: np.ndarray
    outer_count: np.ndarray
    outer_weight: np.ndarray


def band_layout(img: np.ndarray, centres: np.ndarray, geo, rho: np.ndarray, h: int, band_px: np.ndarray,
                clearance: float, spread: float | None = None, blur: float = 0.0) -> BandLayout:
    """Band pixels of each window (module docstring): those of the square of
    half-width ``h`` around ``centres`` (M, 2 integer) whose centres lie within
    ``band_px`` (M,) of the osculating circle (normal ``geo.normals``, radius
    ``rho``) through the coarse foot point ``geo.foot``, weighted 1, or with
    ``spread`` weighted by their mean coverage slope over the coarse
    boundary +- ``spread`` (:func:`matched_weights`); and the pixels
    more than ``clearance`` outside the circle (the local outside level's)."""
    k = np.arange(-h, h + 1)
    dv, du = np.meshgrid(k, k, indexing="ij")
    off = np.column_stack([du.ravel(), dv.ravel()]).astype(np.float64)
    vals = img[centres[:, 1:2] + off[:, 1].astype(int), centres[:, 0:1] + off[:, 0].astype(int)]
    d0 = np.sum((geo.foot - centres) * geo.normals, axis=1)
    o = (d0 - rho)[:, None] * geo.normals  # the disc's centre relative to the window's centre
    dist = np.linalg.norm(off[None] - o[:, None], axis=2) - rho[:, None]
    if spread is not None:
        w = matched_weights(d0, geo.normals, rho, off, spread, blur)
    else:
        w = (np.abs(dist) <= band_px[:, None]).astype(np.float64)
    outer = dist > clearance
    n_out = outer.sum(axis=1)
    level = np.where(n_out > 0, np.sum(vals * outer, axis=1) / np.maximum(n_out, 1), np.nan)
    # Pad to the widest band: band pixels first (stable order), the rest weight 0.
    used = w > 0
    width = int(used.sum(axis=1).max())
    order = np.argsort(~used, axis=1, kind="stable")[:, :width]
    w_p = np.take_along_axis(w, order, axis=1)
    return BandLayout(off[order], w_p, np.take_along_axis(vals, order, axis=1), w.sum(axis=1), d0, level, n_out,
                      np.sum(w * outer, axis=1))


def matched_weights(d0, normals, rho, offsets, spread, blur=0.0) -> np.ndarray:
    """Weights (M, P) of the window pixels at ``offsets`` (P, 2): each one's
    coverage slope d cov / d d averaged over the boundary's offsets
    ``d0 +- spread`` (the coarse boundary's uncertainty, px),
    ``(cov(d0 + spread) - cov(d0 - spread)) / (2 spread)``. To first order the
    minimum-variance linear weights for white pixel noise (the matched
    filter of the edge's offset), widened so that a coarse error under
    ``spread`` (at least 0.05 px) loses no crossed pixel."""
    spread = np.maximum(np.broadcast_to(spread, d0.shape), 0.05)
    up, down = (pixel_coverages(d, normals, rho, offsets, blur) for d in (d0 + spread, d0 - spread))
    w = (up - down) / (2 * spread)[:, None]
    return np.where(w > 1e-6, w, 0.0)


def pixel_coverages(d: np.ndarray, normals: np.ndarray, rho: np.ndarray, offsets: np.ndarray,
                    blur: float = 0.0) -> np.ndarray:
    """Coverage (M, P) of each band pixel (``offsets`` (M, P, 2) or (P, 2)) by the disc
    of radius ``rho`` whose boundary crosses the window's normal line at
    offset ``d`` (M,) (:func:`estimate.edges.moment.area.pixel_disc_area`).

    Unblurred, a pixel whose centre lies more than its half-diagonal inside
    (outside) the circle is covered wholly (not at all): only the others
    need the exact area (a third to a half of a band's, 1.5x faster)."""
    o = (d - rho)[:, None] * normals  # (M, 2) disc centre relative to the window centre
    if blur > 0:
        rel = o[:, None, :] - offsets  # disc centre relative to each pixel's centre
        return pixel_disc_area(rel, np.broadcast_to(rho[:, None], rel.shape[:2]), blur)
    return exact_pixel_coverages(o, offsets, rho, _HALF_DIAGONAL)


def band_area(d: np.ndarray, normals: np.ndarray, rho: np.ndarray, offsets: np.ndarray, weights: np.ndarray,
              blur: float = 0.0) -> np.ndarray:
    """Model (weighted) area (px^2) of each band (M windows, ``offsets``
    (M, P, 2), ``weights`` (M, P)) inside the disc of radius ``rho`` whose
    boundary crosses the window's normal line at offset ``d`` (M,)."""
    return np.sum(weights * pixel_coverages(d, normals, rho, offsets, blur), axis=1)


def band_shape_correction(conic, centres: np.ndarray, lay: BandLayout, normals: np.ndarray,
                          rho: np.ndarray) -> np.ndarray:
    """Band area (px^2) inside the ellipse ``conic`` minus that inside the
    osculating circle through the coarse foot point (offset ``lay.d0``): the
    weighted sum over the band's pixels of each one's exact area inside the
    ellipse (:func:`estimate.edges.moment.area.window_ellipse_area`, half-width 0)
    less its disc coverage."""
    used = lay.weights > 0
    ell = np.zeros(used.shape)
    ell[used] = window_ellipse_area(conic, (centres[:, None, :] + lay.offsets)[used], 0)
    return np.sum(lay.weights * ell, axis=1) - band_area(lay.d0, normals, rho, lay.offsets, lay.weights)


def _band_variance(cov: np.ndarray, lay: BandLayout, use_local: np.ndarray, levels) -> np.ndarray:
    """Variance of ``sum_p w_p I_p - W L_out`` (``W = sum w``) from the pixel
    noise, with each pixel's coverage ``cov`` (M, P) at the edge found:
    ``sum w_p^2 (cov_p s_in^2 + (1 - cov_p) s_out^2)``; with the local level L
    (mean of the m outer pixels, of summed band weight w_O) plus
    ``(W^2 / m - 2 W w_O / m) s_out^2`` (their weights in the difference are
    ``w_p - W / m``)."""
    w2 = lay.weights**2
    var = np.sum(w2 * cov, axis=1) * levels.sigma_inside**2 + np.sum(w2 * (1 - cov), axis=1) * levels.sigma_outside**2
    m = np.maximum(lay.outer_count, 1).astype(np.float64)
    local = (lay.total**2 - 2 * lay.total * lay.outer_weight) / m
    return np.maximum(var + np.where(use_local, local, 0.0) * levels.sigma_outside**2, 0.0)


def _shape_corrections(centres, geo, rho, lay, conic, rims, labels):
    """:func:`band_shape_correction` with each window's own ellipse (the
    coarse one, or the rim it lies on)."""
    if rims is None:
        return band_shape_correction(conic, centres, lay, geo.normals, rho)
    out = np.zeros(len(centres))
    for lab, c in enumerate(rims):
        sel = labels == lab
        if np.any(sel):
            sub = BandLayout(*(x[sel] for x in lay))
            out[sel] = band_shape_correction(c, centres[sel], sub, geo.normals[sel], rho[sel])
    return out


def band_solution(img, conic, levels, h, circular, blur, local_outside, rims, band_px, matched=False) -> Solution:
    """One pass of the moment detector with band windows (module docstring):
    the same window centres and geometry as the square's, offsets, noise and
    common-level gains from each window's band; with ``rims`` and
    ``local_outside`` the windows on the lit-wall model keep the square's."""
    centres, geo, labels = window_geometry(img, conic, h, rims)
    rho = model_radius(geo, circular)
    cross = crossing_half_width(geo.normals)
    if matched:  # band_px: the spread of the weights, the coarse boundary's uncertainty
        spread = BAND_MARGIN_PX if band_px is None else float(band_px)
        half = cross + spread
    else:
        spread = None
        half = cross + BAND_MARGIN_PX + BAND_BLUR_SIGMAS * blur if band_px is None else np.full(len(cross), band_px)
    lay = band_layout(img, centres, geo, rho, h, half, LOCAL_CLEARANCE_PX + 3 * blur, spread, blur)
    out_level = np.full(len(centres), levels.outside)
    use_local = np.zeros(len(centres), bool)
    if local_outside:
        use_local = lay.outer_count >= MIN_LOCAL_PIXELS
        out_level = np.where(use_local, lay.outer_level, out_level)
    contrast = levels.inside - out_level
    target = area_ratio(np.sum(lay.weights * lay.values, axis=1) - lay.total * out_level, contrast)
    if circular:
        target = target - _shape_corrections(centres, geo, rho, lay, conic, rims, labels)
    bad = ~np.isfinite(target)
    safe = np.where(bad, 0.0, target)

    def residual(d, i):
        return band_area(d, geo.normals[i], rho[i], lay.offsets[i], lay.weights[i], blur) - safe[i]

    # The band's area saturates (0 or its total weight) once the boundary has left it:
    # a bracket of the band plus a pixel's diagonal and blur on either side of
    # the coarse boundary holds every root.
    reach = half + np.sqrt(2) + 4 * blur
    d, ok = solve_bracketed(residual, lay.d0 - reach, lay.d0 + reach)
    # Edge points whose band holds the boundary: within the band's half-width
    # of the coarse boundary (beyond it, some crossed pixels left the band).
    ok &= ~bad & (np.abs(d - lay.d0) <= half)
    eps = 1e-3
    every = np.arange(len(d))
    slope = (residual(d + eps, every) - residual(d - eps, every)) / (2 * eps)
    var = _band_variance(pixel_coverages(d, geo.normals, rho, lay.offsets, blur), lay, use_local, levels)
    sigma = np.sqrt(var) / (np.maximum(np.abs(contrast), np.finfo(float).tiny) * np.maximum(slope, 1e-9))
    n_out = np.where(use_local, lay.outer_count, 0)
    gains, level_sigmas = common_gains(target, contrast, slope, lay.total, n_out, None, levels)
    on_wall = np.zeros(len(centres), bool)
    if rims is not None and local_outside:
        sq = square_solution(img, conic, levels, h, circular, blur, local_outside, rims)
        w = sq.on_wall
        if np.any(w):
            d, ok, sigma = np.where(w, sq.d, d), np.where(w, sq.ok, ok), np.where(w, sq.sigma, sigma)
            gains = np.where(w[:, None], sq.gains, gains)
            # Either pass's level sds are that level's or 0 (unused): the merge's are the larger.
            level_sigmas, on_wall = np.maximum(level_sigmas, sq.level_sigmas), w
    return Solution(centres, geo, d, ok, sigma, gains, level_sigmas, on_wall)


__all__ = ["BAND_MARGIN_PX", "BAND_BLUR_SIGMAS", "BandLayout", "band_area", "band_layout",
           "band_shape_correction", "band_solution", "crossing_half_width", "matched_weights"]
