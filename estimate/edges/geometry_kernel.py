"""The detectors' per-point geometry, compiled: the foot point, normal and
radius of curvature on an ellipse (:func:`local_geometry`, behind
:func:`estimate.edges.geometry.ellipse_local_geometry`) and the exact area
of square windows inside an ellipse (:func:`window_ellipse_areas`, behind
:func:`estimate.edges.moment.area.window_ellipse_area`).

The same formulas as the numpy versions, point by point. Why compiled
(numba): each detector pass asks for both on ~200 points, where numpy spent
~0.5 ms per pass on its ~100 small-array calls (6 Newton iterations of four
trigonometric arrays; a polygon clipped against a disc, edge by edge), ~0.1
s of a thin plate's frame. Scalar code only: numba compiles array
expressions several times slower.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def foot_on_ellipse(cu, cv, a, b, c, s, px, py, iterations):
    """Foot point (fx, fy), outward unit normal (nx, ny) and radius of
    curvature of the point (px, py) on the ellipse (cu, cv, a, b) with major
    axis (c, s) = (cos theta, sin theta): Newton's method on the parametric
    angle, ``iterations`` steps."""
    du, dv = px - cu, py - cv
    x, y = c * du + s * dv, -s * du + c * dv
    t = math.atan2(a * y, b * x)
    for _ in range(iterations):
        ct, st = math.cos(t), math.sin(t)
        # f(t) = derivative of the squared distance / 2
        f = (a * ct - x) * (-a * st) + (b * st - y) * (b * ct)
        fp = (b * b - a * a) * (ct * ct - st * st) + x * a * ct + y * b * st
        t = t - f / (fp if abs(fp) > 1e-12 else 1e-12)
    ct, st = math.cos(t), math.sin(t)
    ex, ey = a * ct, b * st
    nx, ny = b * ct, a * st  # outward normal of the ellipse in its own frame
    nn = math.hypot(nx, ny)
    nx, ny = nx / nn, ny / nn
    return (cu + c * ex - s * ey, cv + s * ex + c * ey, c * nx - s * ny, s * nx + c * ny,
            (a * a * st * st + b * b * ct * ct) ** 1.5 / (a * b))


@numba.njit(cache=True)
def local_geometry(cu, cv, a, b, theta, points, iterations):
    """Foot points (N, 2), outward unit normals (N, 2) and radii of curvature
    (N,) on the ellipse (cu, cv, a, b, theta) of the points (N, 2)
    (:func:`foot_on_ellipse`; :func:`estimate.edges.geometry.ellipse_local_geometry`)."""
    n = points.shape[0]
    foot, normals, radius = np.empty((n, 2)), np.empty((n, 2)), np.empty(n)
    c, s = math.cos(theta), math.sin(theta)
    for i in range(n):
        fx, fy, nx, ny, r = foot_on_ellipse(cu, cv, a, b, c, s, points[i, 0], points[i, 1], iterations)
        foot[i, 0], foot[i, 1], normals[i, 0], normals[i, 1], radius[i] = fx, fy, nx, ny, r
    return foot, normals, radius


@numba.njit(cache=True)
def _edge_in_disc(px, py, qx, qy):
    """Signed area inside the unit disc of the triangle (origin, p, q): the
    edge cut where it crosses the circle, its inner piece a triangle and its
    outer pieces circular sectors (:func:`estimate.edges.moment.area.polygon_disc_area`)."""
    dx, dy = qx - px, qy - py
    aa = dx * dx + dy * dy
    bb = px * dx + py * dy
    cc = px * px + py * py - 1.0
    disc = bb * bb - aa * cc
    root = math.sqrt(max(disc, 0.0))
    safe = aa if aa > 0 else 1.0
    t1 = min(max((-bb - root) / safe, 0.0), 1.0)
    t2 = min(max((-bb + root) / safe, 0.0), 1.0)
    if not disc > 0:  # no crossing: the whole edge is outside (a sector)
        t1, t2 = 1.0, 1.0
    a1x, a1y = px + t1 * dx, py + t1 * dy
    a2x, a2y = px + t2 * dx, py + t2 * dy
    area = 0.5 * math.atan2(px * a1y - py * a1x, px * a1x + py * a1y)
    area += 0.5 * (a1x * a2y - a1y * a2x)
    area += 0.5 * math.atan2(a2x * qy - a2y * qx, a2x * qx + a2y * qy)
    return area


@numba.njit(cache=True)
def window_area(cu, cv, a, b, c, s, px, py, h):
    """Exact area (px^2) of the window of half-width ``h`` around (px, py)
    inside the ellipse (cu, cv, a, b) with major axis (c, s): the square
    mapped to the unit disc's frame, a parallelogram, clipped against the
    disc (:func:`estimate.edges.moment.area.window_ellipse_area`)."""
    a00, a01, a10, a11 = c / a, s / a, -s / b, c / b
    k = h + 0.5
    vx0, vy0 = a00 * (px - k - cu) + a01 * (py - k - cv), a10 * (px - k - cu) + a11 * (py - k - cv)
    vx1, vy1 = a00 * (px + k - cu) + a01 * (py - k - cv), a10 * (px + k - cu) + a11 * (py - k - cv)
    vx2, vy2 = a00 * (px + k - cu) + a01 * (py + k - cv), a10 * (px + k - cu) + a11 * (py + k - cv)
    vx3, vy3 = a00 * (px - k - cu) + a01 * (py + k - cv), a10 * (px - k - cu) + a11 * (py + k - cv)
    area = _edge_in_disc(vx0, vy0, vx1, vy1)  # positive order in (u, v)
    area += _edge_in_disc(vx1, vy1, vx2, vy2)
    area += _edge_in_disc(vx2, vy2, vx3, vy3)
    area += _edge_in_disc(vx3, vy3, vx0, vy0)
    return area * a * b


@numba.njit(cache=True)
def window_ellipse_areas(cu, cv, a, b, theta, centres, h):
    """Exact area (px^2) of the windows of half-width ``h`` around the pixel
    centres (M, 2) inside the ellipse (cu, cv, a, b, theta) (:func:`window_area`)."""
    c, s = math.cos(theta), math.sin(theta)
    out = np.empty(centres.shape[0])
    for i in range(centres.shape[0]):
        out[i] = window_area(cu, cv, a, b, c, s, centres[i, 0], centres[i, 1], h)
    return out


__all__ = ["foot_on_ellipse", "local_geometry", "window_area", "window_ellipse_areas"]
