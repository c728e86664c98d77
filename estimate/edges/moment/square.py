"""The moment detector's square window: all (2h + 1)^2 pixels around each point.

With the inside and outside levels ``L_in`` and ``L_out``, the window's sum
fixes its area inside the boundary, ``A_in = (sum_W I - N L_out) / (L_in -
L_out)``, and the edge offset ``d`` along the normal solves
``area(W & disc) = A_in`` for the boundary's osculating disc
(:mod:`estimate.edges.moment.area`), corrected by the window's exact area
inside the coarse ellipse (or its rim) minus the disc's
(:func:`square_shape_corrections`). With ``local_outside`` each window takes
its outside level from its own pixels clearly outside the boundary
(:func:`estimate.edges.moment.window_kernel.window_terms`); on a thick plate's back-rim arc the lit-wall
model replaces it (:mod:`estimate.edges.moment.wall`). The noise of the sum,
mapped by the model's slope, is each point's sigma; the level errors common
to all points are :func:`estimate.edges.moment.solution.common_gains`.
"""

from __future__ import annotations

import numpy as np

from .area import area_ratio, shape_correction, solve_offsets
from .solution import LOCAL_CLEARANCE_PX, MIN_LOCAL_PIXELS, Solution, common_gains, model_radius, window_geometry
from .wall import wall_model
from .window_kernel import window_terms

#: Step (px) of the central differences of the model's slope ``dA/dd``.
SLOPE_STEP_PX = 1e-3


def square_shape_corrections(centres, geo, rho, h, conic, rims, labels):
    """Per window, the area inside its ellipse (the coarse one, or the rim it
    lies on) minus that inside the osculating circle the model uses
    (:func:`estimate.edges.moment.area.shape_correction`)."""
    d0 = np.sum((geo.foot - centres) * geo.normals, axis=1)
    if rims is None:
        return shape_correction(conic, centres, d0, geo.normals, rho, h)
    out = np.zeros(len(centres))
    for lab, c in enumerate(rims):
        sel = labels == lab
        if np.any(sel):
            out[sel] = shape_correction(c, centres[sel], d0[sel], geo.normals[sel], rho[sel], h)
    return out


def square_solution(img, conic, levels, h, circular, blur, local_outside=False, rims=None,
                    blurred_model=True) -> Solution:
    """One pass with the square windows (the module docstring's model): with
    ``rims`` and ``local_outside`` the back-rim windows on the lit-wall model
    (:mod:`estimate.edges.moment.wall`); ``blurred_model`` False solves the
    exact (unblurred) window model whatever ``blur`` (which still sets the
    local level's clearance)."""
    centres, geo, labels = window_geometry(img, conic, h, rims)
    rho = model_radius(geo, circular)
    n_pix = (2 * h + 1) ** 2
    out_level = np.full(len(centres), levels.outside)
    n_out = np.zeros(len(centres))
    d0 = np.sum((geo.foot - centres) * geo.normals, axis=1)
    # Window sums and local outside levels, compiled (:mod:`estimate.edges.moment.window_kernel`).
    sums, loc, cnt = window_terms(img, np.ascontiguousarray(centres, dtype=np.int64), d0, geo.normals, rho, int(h),
                                  LOCAL_CLEARANCE_PX + 3 * blur, bool(local_outside))
    if local_outside:
        use = cnt >= MIN_LOCAL_PIXELS
        out_level = np.where(use, loc, out_level)
        n_out = np.where(use, cnt, 0)
    contrast = levels.inside - out_level
    target = area_ratio(sums - n_pix * out_level, contrast)
    wall = wall_model(img, sums, centres, labels, rims, levels, h) if rims is not None and local_outside else None
    on_wall = np.zeros(len(centres), bool) if wall is None else wall.on_wall
    if wall is not None:
        target = np.where(on_wall, wall.target, target)
        contrast = np.where(on_wall, wall.contrast, contrast)
        n_out = np.where(on_wall, 0, n_out)  # the wall windows use the blob-wide face level
    if circular:
        # The boundary is the coarse ellipse (or the rim), not its osculating
        # circle: the circle model then finds the ellipse's edge.
        target = target - square_shape_corrections(centres, geo, rho, h, conic, rims, labels)
    # A window without contrast (its local outside or wall level as bright as
    # the inside, as on a small, blurred or steep hole) locates no edge: drop it
    # rather than pass an infinite area to the solver.
    bad = ~np.isfinite(target)
    # From the coarse boundary's own offsets; with the model's slope there
    # (central differences of 1e-3 px, of the exact model).
    d, ok, slope = solve_offsets(np.where(bad, 0.0, target), geo.normals, rho, h, blur if blurred_model else 0.0,
                                 guess=d0, slope_step=SLOPE_STEP_PX)
    ok &= ~bad
    # Edge points whose window holds both sides of the boundary, unambiguously.
    ok &= np.abs(d) <= h - 0.5
    a_in = np.clip(target, 0, n_pix)
    # Window sum minus N L_out: the pixels' own noise, and (local level) the
    # level's, which the (N - M_out) pixels not used to estimate it share.
    var = a_in * levels.sigma_inside**2 + (n_pix - n_out - a_in).clip(0) * levels.sigma_outside**2
    var += np.where(n_out > 0, (n_pix - n_out) ** 2 / np.maximum(n_out, 1), 0.0) * levels.sigma_outside**2
    if wall is not None:
        var = np.where(on_wall, wall.var, var)
    # Dropped windows (no contrast) are excluded by ok; the floor keeps the division finite.
    sigma = np.sqrt(var) / (np.maximum(np.abs(contrast), np.finfo(float).tiny) * np.maximum(slope, 1e-9))
    gains, level_sigmas = common_gains(target, contrast, slope, n_pix, n_out, wall, levels)
    return Solution(centres, geo, d, ok, sigma, gains, level_sigmas, on_wall)


__all__ = ["square_solution", "square_shape_corrections", "SLOPE_STEP_PX"]
