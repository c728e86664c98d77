"""The square windows' pixel sums, compiled: each window's sum and, with a
local outside level, the mean and count of its pixels clearly outside the
coarse boundary (:func:`window_terms`, behind
:func:`estimate.edges.moment.square.square_solution`); and the lit wall's
coverage of the pixels around a hole (:func:`wall_coverages`, behind
:func:`estimate.edges.moment.wall.wall_coverage`).

The sums are :func:`estimate.edges.moment.area.window_sums`'s (a
summed-area table; on an integer image the sums are exact either way).
Why compiled (numba): the local level took (windows x 81) arrays of the
pixels, their distances to the osculating circle and masks per pass in
numpy: 0.6 ms per pass, 80 ms of a 6 mm plate's frame.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..geometry_kernel import foot_on_ellipse, window_area


@numba.njit(cache=True)
def window_terms(img, centres, d0, normals, rho, h, clearance, local):
    """Sums (M,) of the (2h + 1)^2 pixels around the integer centres (M, 2)
    and, with ``local``, the mean grey level (M,; NaN without any) and count
    (M,) of each window's pixels whose centres lie more than ``clearance``
    px outside its osculating circle (radius ``rho``, crossing the normal at
    the coarse boundary's offset ``d0``)."""
    m = centres.shape[0]
    sums, level, count = np.zeros(m), np.full(m, np.nan), np.zeros(m, np.int64)
    for i in range(m):
        u, v = centres[i, 0], centres[i, 1]
        ox, oy = (d0[i] - rho[i]) * normals[i, 0], (d0[i] - rho[i]) * normals[i, 1]
        total, outer, n_out = 0.0, 0.0, 0
        for dv in range(-h, h + 1):
            for du in range(-h, h + 1):
                value = img[v + dv, u + du]
                total += value
                if local:
                    ex, ey = du - ox, dv - oy
                    if math.sqrt(ex * ex + ey * ey) - rho[i] > clearance:
                        outer += value
                        n_out += 1
        sums[i] = total
        if n_out > 0:
            level[i], count[i] = outer / n_out, n_out
    return sums, level, count


@numba.njit(cache=True)
def wall_coverages(u0, v0, u1, v1, front, back, Qb, clearance, candidate_px, min_coverage):
    """The wall coverage (v1 - v0, u1 - u0) of the pixels [v0, v1) x [u0, u1)
    (:func:`estimate.edges.moment.wall.wall_coverage`): for pixels outside
    the back rim's image (``Qb``, negative inside; ``back`` its (cu, cv, a,
    b, theta)) by more than ``clearance`` px along its normal, their area
    inside the front rim's (``front``) where that is at least
    ``min_coverage``; 0 elsewhere. Pixels farther than ``candidate_px``
    (first-order) outside the front rim keep 0 without the exact terms."""
    fc, fs = math.cos(front[4]), math.sin(front[4])
    bc, bs = math.cos(back[4]), math.sin(back[4])
    out = np.zeros((v1 - v0, u1 - u0))
    for v in range(v0, v1):
        for u in range(u0, u1):
            x, y = float(u), float(v)
            value = (Qb[0, 0] * x * x + 2.0 * Qb[0, 1] * x * y + Qb[1, 1] * y * y + 2.0 * Qb[0, 2] * x
                     + 2.0 * Qb[1, 2] * y + Qb[2, 2])
            if not value > 0:
                continue
            # First-order distance outside the front rim (estimate.edges.levels.first_order_distance).
            dx, dy = x - front[0], y - front[1]
            p, q = fc * dx + fs * dy, fc * dy - fs * dx
            gx, gy = p / front[2] ** 2, q / front[3] ** 2
            rho = math.sqrt(p * gx + q * gy)
            dist = (rho - 1.0) * rho / math.hypot(gx, gy) if rho > 0 else -front[3]
            if not dist < candidate_px:
                continue
            fx, fy, nx, ny, _ = foot_on_ellipse(back[0], back[1], back[2], back[3], bc, bs, x, y, 6)
            if not (x - fx) * nx + (y - fy) * ny > clearance:
                continue
            c = window_area(front[0], front[1], front[2], front[3], fc, fs, x, y, 0.0)
            if c >= min_coverage:
                out[v - v0, u - u0] = c
    return out


__all__ = ["window_terms", "wall_coverages"]
