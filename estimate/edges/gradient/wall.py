"""The lit wall beside the back-rim arc of a thick plate's aperture: a second
step inside the gradient filter.

On the back-rim arc of a through-hole's visible aperture the grey level
steps twice going outwards: from the back light seen through the hole
(``L_in``) to the hole's lit wall (``L_w``) at the aperture's edge, then from
the wall to the plate's front face (``L_f``) at the front rim's image, a
distance ``w`` further out (0 at the aperture's corners, up to
``t sin(tilt) f / Z`` px at the ends of its minor axis: 2-7 px for the
paper's plate at 10-30 degrees). Smoothed, both steps are Gaussian ridges of
the same width ``s`` in the gradient magnitude, and where they share a sign

    M(d) = A1 exp(-(d - d*)^2 / 2 s^2) + A2 exp(-(d - d_f)^2 / 2 s^2),

    A2 / A1 = (L_w - L_f) / (L_in - L_w),

with ``d_f`` the front rim's ridge (its distance from the sample along the
normal, less its own curvature offset,
:func:`estimate.edges.gradient.curvature.blurred_disc_ridge_offset`). The
second ridge's flank pulls the three-sample fit of the first outwards, by
about ``(A2 / A1) w exp(-w^2 / 2 s^2)``: 0.07 px at ``w = 2`` px, ``s = 1.5``,
``A2 / A1 = 0.1``. :func:`subtract_wall_step` removes it: the second ridge,
scaled by the first's fitted amplitude, is subtracted from the samples and
the fit repeated (a fixed point; the amplitude changes by a few per cent).
The wall level ``L_w`` is each point's own: the mean of the pure wall
pixels near it (:func:`local_wall_levels`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...forward.conic import conic_values
from ..geometry import RimPair, ellipse_local_geometry
from ..levels import first_order_distance
from .noise import parabola_vertex

#: Fixed-point steps of :func:`subtract_wall_step` (each shrinks the
#: amplitude's error about tenfold for ``A2 / A1 ~ 0.1``).
WALL_STEPS = 6
#: Pure wall pixels: centres at least this far (px: a pixel's half-diagonal
#: plus a margin for the rims' error) inside the front rim's image and
#: outside the back rim's.
WALL_CLEARANCE_PX = 0.75
#: Fewest pure wall pixels for their mean as the wall level.
MIN_PURE_PIXELS = 4
#: Pixels whose centres lie farther than this (px, first-order) outside the
#: front rim are not the crescent's (its pixels lie within
#: :data:`WALL_CLEARANCE_PX`).
CANDIDATE_PX = 2.0


def _box_coverage(d: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Fraction of a unit pixel on the inner side of a straight edge at signed
    distance ``d`` (px, > 0: the pixel's centre outside) with unit normal
    ``normals``: the CDF of ``cos(phi) U + sin(phi) V``, U, V ~ U(-1/2, 1/2)
    (a trapezoid's)."""
    w1 = np.maximum(np.abs(normals[:, 0]), np.abs(normals[:, 1]))
    w2 = np.minimum(np.abs(normals[:, 0]), np.abs(normals[:, 1]))
    x = 0.5 * (w1 + w2) - d  # distance of the edge beyond the pixel's far corner
    w2s = np.maximum(w2, 1e-9)
    rise = x**2 / (2 * w1 * w2s)
    flat = (x - 0.5 * w2) / w1
    fall = 1 - (w1 + w2 - x) ** 2 / (2 * w1 * w2s)
    out = np.where(x <= w2, rise, np.where(x <= w1, flat, fall))
    return np.clip(np.where(x <= 0, 0.0, np.where(x >= w1 + w2, 1.0, out)), 0.0, 1.0)


class Crescent(NamedTuple):
    """The pixels clear of a through-hole's aperture (centres
    :data:`WALL_CLEARANCE_PX` outside the back rim's image) and touching the
    front rim's: centres (M, 2), grey levels (M,) and wall coverages (M,)."""

    points: np.ndarray
    values: np.ndarray
    coverage: np.ndarray


def crescent(img: np.ndarray, rims: RimPair) -> Crescent:
    """The :class:`Crescent` of a hole: computed once per detection and shared
    by :func:`wall_level`, :func:`wall_pixels` and :func:`local_wall_levels`."""
    e = rims.front.to_ellipse()
    h, w = img.shape
    u0, u1 = max(int(e.cu - e.a - 2), 0), min(int(e.cu + e.a + 3), w)
    v0, v1 = max(int(e.cv - e.a - 2), 0), min(int(e.cv + e.a + 3), h)
    if u1 <= u0 or v1 <= v0:
        return Crescent(np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    vv, uu = np.mgrid[v0:v1, u0:u1]
    pts = np.column_stack([uu.ravel(), vv.ravel()]).astype(np.float64)
    # Only pixels outside the back rim and inside or near the front rim can
    # qualify: the nearest-point iterations for those only (elementwise, so
    # the same values; 10x fewer pixels).
    cand = (conic_values(rims.back.matrix, pts) > 0) & (first_order_distance(rims.front, pts) < CANDIDATE_PX)
    pts, vals = pts[cand], img[v0:v1, u0:u1].ravel()[cand]
    gf, gb = (ellipse_local_geometry(c, pts) for c in rims)
    d_front = np.sum((pts - gf.foot) * gf.normals, axis=1)  # > 0: outside the front rim
    outside_back = np.sum((pts - gb.foot) * gb.normals, axis=1) > WALL_CLEARANCE_PX
    keep = outside_back & (d_front < WALL_CLEARANCE_PX)
    cov = _box_coverage(d_front[keep], gf.normals[keep])
    return Crescent(pts[keep], vals[keep], cov)


def wall_pixels(cres: Crescent) -> tuple[np.ndarray, np.ndarray]:
    """Centres (M, 2) and grey levels (M,) of the hole's pure wall pixels:
    those of its :class:`Crescent` whose centres lie :data:`WALL_CLEARANCE_PX`
    inside the front rim's image (and as far outside the back rim's)."""
    pure = cres.coverage >= 1.0
    return cres.points[pure], cres.values[pure]


def wall_level(cres: Crescent, face_level: float) -> tuple[float, float]:
    """Grey level of the hole's lit wall and its effective number of pixels:
    the mean of the pure wall pixels (:func:`wall_pixels`) where there are
    :data:`MIN_PURE_PIXELS`; else (a crescent narrower than ~2 px, at small
    tilts) the least-squares ``L_w`` of ``I = L_f + c (L_w - L_f)`` over the
    crescent's pixels, ``c`` their area inside the front rim's image (a
    straight edge's box coverage), with ``sum c^2`` pixels. NaN, 0 without any."""
    vals, cov = cres.values, cres.coverage
    pure = cov >= 1.0
    if np.count_nonzero(pure) >= MIN_PURE_PIXELS:
        return float(np.mean(vals[pure])), float(np.count_nonzero(pure))
    c2 = float(np.sum(cov * cov))
    if c2 == 0:
        return float("nan"), 0.0
    return float(face_level + np.sum(cov * (vals - face_level)) / c2), c2


def local_wall_levels(cres: Crescent, points: np.ndarray, radius_px: float, face_level: float,
                      min_pixels: int = 3) -> np.ndarray:
    """Wall level beside each point: the mean of the pure wall pixels within
    ``radius_px`` of it where there are ``min_pixels`` of them, else the whole
    crescent's (:func:`wall_level`; the rendered wall is brighter where it
    sees more of the back light: ~10 % along the crescent). NaN without any
    wall pixel."""
    pix, vals = wall_pixels(cres)
    whole = wall_level(cres, face_level)[0]
    if len(vals) == 0:
        return np.full(len(points), whole)
    near = np.linalg.norm(points[:, None, :] - pix[None], axis=2) <= radius_px
    count = near.sum(axis=1)
    local = (near * vals[None]).sum(axis=1) / np.maximum(count, 1)
    return np.where(count >= min_pixels, local, whole)


def subtract_wall_step(d: np.ndarray, mags: np.ndarray, d_front: np.ndarray, ratio, s2: float):
    """Three-sample fit of the aperture's ridge with the wall-face ridge removed.

    Parameters
    ----------
    d : (N, 3) array
        The samples' signed distances (px) to the aperture's boundary model.
    mags : (N, 3) array
        Gradient magnitudes at the samples.
    d_front : (N, 3) array
        The samples' signed distances (px) to the front rim's ridge.
    ratio : float or (N,) array
        ``A2 / A1`` (module docstring).
    s2 : float
        Ridge width ``s^2`` (px^2).

    Returns
    -------
    vertex, a, grad, valid
        As :func:`estimate.edges.gradient.noise.parabola_vertex` on the
        corrected samples; ``valid`` (N,) False where the subtraction left a
        sample without a positive magnitude (next to a corner, where the two
        ridges merge).
    """
    y = np.log(mags)
    vertex, a, grad = parabola_vertex(d, y)
    valid = np.ones(len(d), bool)
    second = np.exp(-0.5 * d_front**2 / s2)
    for _ in range(WALL_STEPS):
        amp = np.exp(y[:, 1] - a * (d[:, 1] - vertex) ** 2)  # the first ridge's peak, from its own fit
        m1 = mags - (np.asarray(ratio) * amp)[..., None] * second
        valid = np.all(m1 > 0, axis=1)
        y = np.log(np.where(m1 > 0, m1, mags))
        vertex, a, grad = parabola_vertex(d, y)
    return vertex, a, grad, valid


__all__ = ["Crescent", "crescent", "subtract_wall_step", "wall_level", "wall_pixels", "local_wall_levels",
           "WALL_STEPS"]
