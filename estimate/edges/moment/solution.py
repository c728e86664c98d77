"""What one pass of the moment detector finds, and the pieces its window
models share (:mod:`estimate.edges.moment.square`,
:mod:`estimate.edges.moment.band`).

A pass puts one window on each pixel nearest the coarse boundary (one
ellipse, or the two rims' aperture: :func:`window_geometry`), solves each
window's model for the edge's offset ``d`` along the boundary's normal, and
returns a :class:`Solution`: the offsets, which windows located an edge,
their noise, and how much each point moves per unit error of the grey
levels estimated once for the whole boundary (:func:`common_gains`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..geometry import (
    LocalGeometry,
    RimPair,
    aperture_boundary_geometry,
    boundary_pixels,
    ellipse_local_geometry,
)

#: Radius of curvature (pixels) standing for a straight edge.
STRAIGHT_RADIUS_PX = 1e4
#: With ``local_outside``, a window pixel counts as "outside" when its centre
#: lies this far (px, plus 3 blur sigmas) beyond the coarse boundary: then it
#: is fully outside for any edge orientation (half-diagonal 0.71 px) and a
#: coarse boundary 0.3 px off.
LOCAL_CLEARANCE_PX = 1.0
#: Fewest outside pixels a window needs for its own outside level.
MIN_LOCAL_PIXELS = 6


class Solution(NamedTuple):
    """One pass's windows (M of them): centres (M, 2), local geometry, edge
    offsets d along the normals, the accepted ones, their noise sd (px), the
    common-level gains (M, 3) and level sds (3,), and the windows on the wall
    model."""

    centres: np.ndarray
    geo: LocalGeometry
    d: np.ndarray
    ok: np.ndarray
    sigma: np.ndarray
    gains: np.ndarray
    level_sigmas: np.ndarray
    on_wall: np.ndarray


def window_geometry(img: np.ndarray, conic, h: int, rims: RimPair | None):
    """Window centres, their local geometry, the conic each lies on (for the
    shape correction) and rim labels (None without rims)."""
    if rims is None:
        centres = boundary_pixels(conic, img.shape, margin=h + 1)
        return centres, ellipse_local_geometry(conic, centres.astype(np.float64)), None
    return aperture_boundary_geometry(rims, img.shape, margin=h + 1)


def model_radius(geo: LocalGeometry, circular: bool) -> np.ndarray:
    """Each window's model radius of curvature (px): the boundary's own
    (``circular``) or a straight edge's, at most :data:`STRAIGHT_RADIUS_PX`."""
    rho = geo.radius if circular else np.full(len(geo.radius), STRAIGHT_RADIUS_PX)
    return np.minimum(rho, STRAIGHT_RADIUS_PX)


def common_gains(target, contrast, slope, n_pix, n_out, wall, levels):
    """Edge shifts (M, 3) per unit error of the inside, blob-wide outside
    (face) and crescent-wide wall levels, and those levels' standard
    deviations (3,).

    With ``A = (S - N L_o) / (L_i - L_o)`` the edge moves by ``dA / slope``:
    ``dA/dL_i = -A / C``, ``dA/dL_o = -(N - A) / C`` (only windows on the
    blob-wide outside level; a local level's noise is each window's own and
    already in ``sigma_px``); on the wall model
    ``A = (S - N L_f - (L_w - L_f) A_f) / (L_i - L_w)``:
    ``dA/dL_f = -(N - A_f) / C`` and, for the windows on the crescent-wide
    wall level, ``dA/dL_w = (A - A_f) / C`` (:mod:`estimate.edges.moment.wall`). One
    estimate of each level serves every window of the boundary, so its
    error moves all the points together.
    """
    c = np.maximum(np.abs(contrast), np.finfo(float).tiny) * np.sign(contrast + (contrast == 0))
    a = np.nan_to_num(target)
    s = np.maximum(slope, 1e-9)
    g_in = -a / (c * s)
    g_out = np.where(n_out == 0, -(n_pix - a) / (c * s), 0.0)
    g_wall = np.zeros(len(a))
    s_in, s_out = levels.sigma_of_levels()
    s_wall = np.inf
    if wall is not None:
        g_out = np.where(wall.on_wall, -(n_pix - wall.a_front) / (c * s), g_out)
        g_wall = np.where(wall.global_level, (a - wall.a_front) / (c * s), 0.0)
        s_wall = wall.sigma_pixel / np.sqrt(wall.n_pixels)
    sig = np.array([s_in, s_out, s_wall])
    # A level no window depends on contributes nothing; an unknown one (inf) then 0.
    gains = np.column_stack([g_in, g_out, g_wall])
    used = np.any(gains != 0, axis=0)
    return gains, np.where(used & np.isfinite(sig), sig, 0.0)


__all__ = ["Solution", "window_geometry", "model_radius", "common_gains", "STRAIGHT_RADIUS_PX",
           "LOCAL_CLEARANCE_PX", "MIN_LOCAL_PIXELS"]
