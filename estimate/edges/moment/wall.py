"""The lit wall of a through-hole in the moment detector's back-rim windows.

Seen obliquely, a hole in a plate of thickness t shows, between the back-rim
arc of its visible aperture and the front rim, a crescent of its own wall,
lit by the back light (:mod:`estimate.thick.aperture`). A moment window
(:mod:`estimate.edges.moment`) on the back-rim arc then holds three levels,
the light through the hole ``L_in``, the wall ``L_w`` and the front face
``L_f``, and its sum is

    S = L_in A + L_w (A_front - A) + L_f (N - A_front),

with ``A`` its area inside the aperture (the unknown that locates the edge)
and ``A_front`` its area inside the front rim's image, exactly
(:func:`estimate.edges.moment.area.window_ellipse_area`; the rims come from a
first pose fit, to a few 0.01 px):

    A = (S - N L_f - (L_w - L_f) A_front) / (L_in - L_w).

Levels. ``L_f`` is the face level outside the front rim's image
(blob-wide: a window on the back-rim arc may hold no face pixel at all).
Not the window's own "outside" pixels: on the back-rim arc they mix wall and
face in a proportion set by the crescent's width, and taken as ``L_f`` they
pulled the edge inwards by up to 0.05 px where the crescent narrows towards
the corners (on ideal, uniformly lit, area-sampled images too; 6 mm plate,
30 deg: +1.1 mm of depth bias). ``L_w`` is the least-squares level of
``I = L_f + c (L_w - L_f)`` over the window's wall pixels (centres
:data:`WALL_CLEARANCE_PX` outside the back rim, so no light through the
hole reaches them, and wall coverage ``c >= MIN_WALL_COVERAGE``, the rest
of each being face): ``L_w = L_f + sum c (I - L_f) / sum c^2``. A narrow
crescent (10 deg: 1.3-2.5 px) has almost no pure wall pixels, and without
a wall level its back-rim edges moved out by 0.01-0.1 px. With fewer than
:data:`MIN_LOCAL_WALL_PIXELS` (effective, ``sum c^2``) in the window, from
a neighbourhood :data:`WIDE_WALL_FACTOR` times wider, else from the whole
crescent: the rendered wall is not one level (brighter towards the back
rim, which sees more of the back light, and varying along the crescent by
~20 %), and with one level for the whole crescent the back-rim edge moved
by up to 0.02 px.

Noise of a wall window's sum: ``A s_in^2 + (N - A_front) s_f^2`` from the
inside and face pixels, and from the wall, with the local level,
``Var(S_wall - W L_w) = (W + (W^2 - 2 W C1) / C2) s_w^2`` (``W = A_front -
A``, ``C1 = sum c``, ``C2 = sum c^2`` over the window: the level's error
enters with weight W and shares the window's own pixels; for pure pixels,
``C1 = C2 = n``, it is ``(W^2 / n - W) s_w^2``, zero when the wall is
exactly those pixels); with the wider neighbourhood's level
``(W + W^2 / C2) s_w^2``; with the crescent's, ``W s_w^2`` and the level's
error common to those windows (``EdgePoints.common_gain_px``). The
per-pixel wall variance is interpolated between the face and inside
pixels' (photon transfer: linear in the level).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..geometry import RimPair
from .area import area_ratio, window_ellipse_area, window_sums
from .window_kernel import wall_coverages

#: Wall pixels: centres at least this far (px, a pixel's half-diagonal plus
#: margin for the rims' error) outside the back rim.
WALL_CLEARANCE_PX = 0.75
#: Fewest wall pixels (effective: ``sum c^2`` of their wall coverages c) of
#: the whole crescent for the wall model; with fewer the back-rim windows
#: keep the detector's other outside level.
MIN_WALL_PIXELS = 4.0
#: Fewest (effective) wall pixels in one window for its own wall level.
MIN_LOCAL_WALL_PIXELS = 3.0
#: Half-width of the wider neighbourhood (in units of the window's) that
#: estimates the wall's level where the window has too few wall pixels.
WIDE_WALL_FACTOR = 3
#: Pixels covered less than this by the wall do not estimate its level.
MIN_WALL_COVERAGE = 0.25
#: Pixels whose centres lie farther than this (px, first-order) outside the
#: front rim cannot reach :data:`MIN_WALL_COVERAGE` (a centre within 0.71 px
#: can): their coverage is 0 without its exact area.
CANDIDATE_PX = 2.0


class WallModel(NamedTuple):
    """The wall model of one boundary's windows (M of them).

    ``on_wall`` (M,) the back-rim windows it applies to; ``target`` (M,) their
    aperture areas ``A`` (NaN elsewhere); ``contrast`` (M,) ``L_in - L_w``;
    ``a_front`` (M,); ``var`` (M,) the noise variance of their sums;
    ``global_level`` (M,) the windows on the crescent-wide wall level (whose
    error is common to them); ``level`` and ``n_pixels`` that level and the
    effective number of pixels behind it; ``sigma_pixel`` one wall pixel's
    noise sd.
    """

    on_wall: np.ndarray
    target: np.ndarray
    contrast: np.ndarray
    a_front: np.ndarray
    var: np.ndarray
    global_level: np.ndarray
    level: float
    n_pixels: float
    sigma_pixel: float


class Coverage(NamedTuple):
    """Wall coverages of the pixels of a box of the image: ``values`` (h, w)
    for the pixels ``[v0, v0 + h) x [u0, u0 + w)`` (zero beyond the image)."""

    values: np.ndarray
    u0: int
    v0: int

    def of(self, image: np.ndarray) -> np.ndarray:
        """The same box of ``image`` (zeros beyond it)."""
        h, w = self.values.shape
        out = np.zeros((h, w))
        H, W = image.shape
        a, b = max(self.v0, 0), min(self.v0 + h, H)
        c, d = max(self.u0, 0), min(self.u0 + w, W)
        if a < b and c < d:
            out[a - self.v0:b - self.v0, c - self.u0:d - self.u0] = image[a:b, c:d]
        return out


def wall_coverage(shape: tuple[int, int], rims: RimPair, box: tuple[int, int, int, int] | None = None) -> Coverage:
    """Each pixel's area inside the front rim's image for the pixels whose centres lie
    :data:`WALL_CLEARANCE_PX` outside the back rim's (no light through the
    hole reaches them), where that area is at least
    :data:`MIN_WALL_COVERAGE`; 0 elsewhere. Inside the front rim and outside
    the back rim is the wall: these pixels are wall and face only. Over
    the front rim's bounding box (in an image of ``shape``), or its union
    with ``box`` (u0, v0, u1, v1: the pixels u0 <= u < u1, v0 <= v < v1);
    the coverage is 0 beyond the front rim's bounding box and the image."""
    e = rims.front.to_ellipse()
    h, w = shape
    u0, u1 = max(int(e.cu - e.a - 2), 0), min(int(e.cu + e.a + 3), w)
    v0, v1 = max(int(e.cv - e.a - 2), 0), min(int(e.cv + e.a + 3), h)
    bu0, bv0, bu1, bv1 = u0, v0, max(u1, u0), max(v1, v0)
    if box is not None:
        bu0, bv0, bu1, bv1 = min(bu0, box[0]), min(bv0, box[1]), max(bu1, box[2]), max(bv1, box[3])
    cov = Coverage(np.zeros((bv1 - bv0, bu1 - bu0)), bu0, bv0)
    u0, u1, v0, v1 = max(u0, bu0), min(u1, bu1), max(v0, bv0), min(v1, bv1)
    if u1 <= u0 or v1 <= v0:
        return cov
    # Compiled, pixel by pixel (:func:`estimate.edges.moment.window_kernel.wall_coverages`):
    # only pixels outside the back rim and near the front rim can be wall (a
    # coverage of MIN_WALL_COVERAGE puts the centre within 0.71 px of it).
    # Outside the back rim's image the nearest-point iteration is well posed
    # (no evolute there); the front rim's coverage is exact.
    cov.values[v0 - bv0:v1 - bv0, u0 - bu0:u1 - bu0] = wall_coverages(
        u0, v0, u1, v1, np.array(e, dtype=np.float64), np.array(rims.back.to_ellipse(), dtype=np.float64),
        np.ascontiguousarray(rims.back.matrix, dtype=np.float64), WALL_CLEARANCE_PX, CANDIDATE_PX, MIN_WALL_COVERAGE)
    return cov


def wall_level(img: np.ndarray, rims: RimPair, face_level: float) -> tuple[float, float]:
    """Grey level of the hole's lit wall and its effective number of pixels:
    the least-squares ``L_w`` of ``I = L_f + c (L_w - L_f)`` over the pixels
    of :func:`wall_coverage` (c their wall coverage), ``sum c^2`` (NaN, 0
    without any)."""
    cov = wall_coverage(img.shape, rims)
    c = cov.values
    c2 = float(np.sum(c * c))
    if c2 == 0:
        return np.nan, 0.0
    return float(face_level + np.sum(c * (cov.of(img) - face_level)) / c2), c2


def front_disc_areas(rims: RimPair, centres: np.ndarray, h: int) -> np.ndarray:
    """Area (px^2) of each window inside the front rim's image, exactly
    (:func:`estimate.edges.moment.area.window_ellipse_area`). Not from an osculating
    circle at the window's foot point: a window deep inside an eccentric rim
    image (a wide crescent at 60 deg) lies inside the ellipse's evolute, where
    the nearest-point iteration may settle on a far foot and a wrong circle,
    which moved the back-rim edge by 0.4 px."""
    return window_ellipse_area(rims.front, np.asarray(centres, float), h)


def pixel_variance_at(level, levels) -> np.ndarray:
    """One pixel's noise variance at grey level(s) ``level``, interpolated
    linearly between the outside and inside pixels' (photon transfer)."""
    frac = (np.asarray(level, float) - levels.outside) / (levels.inside - levels.outside)
    var = levels.sigma_outside**2 + frac * (levels.sigma_inside**2 - levels.sigma_outside**2)
    return np.maximum(var, 0.0)


def wall_model(img: np.ndarray, sums: np.ndarray, centres: np.ndarray, labels: np.ndarray, rims: RimPair,
               levels, h: int) -> WallModel | None:
    """The wall model (module docstring) for the windows around ``centres``
    (M, 2, integer pixels) with sums ``sums`` and rim ``labels`` (1: back
    rim); ``levels.outside`` is the face level. None where the crescent's
    wall pixels count fewer than :data:`MIN_WALL_PIXELS` (effective)."""
    l_face = levels.outside
    # One box holds the crescent and every window, the widest included: the
    # coverage and its products there (0 beyond the image, as a padding of
    # the image would be), not over the whole image (5x less time).
    hw = WIDE_WALL_FACTOR * h
    lo, hi = centres.min(axis=0) - hw, centres.max(axis=0) + hw + 1
    cov = wall_coverage(img.shape, rims, (int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1])))
    c, offset = cov.values, np.array([cov.u0, cov.v0])
    c2_all = float(np.sum(c * c))
    if c2_all < MIN_WALL_PIXELS:
        return None
    cp_box = c * (cov.of(img) - l_face)
    l_global = float(l_face + np.sum(cp_box) / c2_all)
    local_centres = centres - offset
    c1, c2, cp = (window_sums(x, local_centres, h) for x in (c, c * c, cp_box))
    local = c2 >= MIN_LOCAL_WALL_PIXELS
    # Too few in the window (a crescent under ~1.5 px wide): the wall's level
    # from a wider neighbourhood along it before the whole crescent's (the
    # rendered wall's level varies along the crescent by ~20 %).
    c2w, cpw = (window_sums(x, local_centres, hw) for x in (c * c, cp_box))
    wide = ~local & (c2w >= MIN_LOCAL_WALL_PIXELS)
    l_wall = np.where(local, l_face + cp / np.maximum(c2, 1e-12),
                      np.where(wide, l_face + cpw / np.maximum(c2w, 1e-12), l_global))
    a_front = front_disc_areas(rims, centres, h)
    n_pix = (2 * h + 1) ** 2
    contrast = levels.inside - l_wall
    target = area_ratio(sums - l_face * n_pix - (l_wall - l_face) * a_front, contrast)
    on_wall = (labels == 1) & np.isfinite(target)
    a_in = np.clip(np.nan_to_num(target), 0, n_pix)
    w = (a_front - a_in).clip(0)
    s_w2 = pixel_variance_at(l_wall, levels)
    # Var(S - W L_w): the wall area's own noise, the local level's, and their
    # covariance (the level is estimated from the window's own pixels).
    wall_var = np.where(local, np.maximum(w + (w * w - 2 * w * c1) / np.maximum(c2, 1e-12), 0.0),
                        w + np.where(wide, w * w / np.maximum(c2w, 1e-12), 0.0)) * s_w2
    var = a_in * levels.sigma_inside**2 + (n_pix - a_front).clip(0) * levels.sigma_outside**2 + wall_var
    return WallModel(on_wall, np.where(on_wall, target, np.nan), contrast, a_front, var, on_wall & ~local & ~wide,
                     l_global, c2_all, float(np.sqrt(pixel_variance_at(l_global, levels))))


__all__ = ["WallModel", "Coverage", "wall_model", "wall_level", "wall_coverage", "WALL_CLEARANCE_PX", "MIN_WALL_PIXELS",
           "MIN_LOCAL_WALL_PIXELS"]
