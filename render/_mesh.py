"""The plate as a watertight triangle mesh with cylindrical through-holes.

Mitsuba has no CSG, so the solid is triangulated here (plate frame, mm).
The front face (z = 0) is split into one rectangular cell per hole; each
cell's ring between its hole polygon and its rectangle is triangulated
sector by sector (rays from the hole centre at the polygon's vertex angles
meet the rectangle; the rectangle's corners are inserted in their sectors),
so that neighbouring cells share exactly the same vertices and there are no
T-junctions. The back face (z = -thickness) mirrors it, and every boundary
edge of the front face is extruded into a wall: the hole walls (cylinders)
and the outer rim of the plate. A thickness of 0 gives the front sheet only.

Each hole polygon is regular and area-matched to the circle (its
circumradius is ``r sqrt(2 pi / (n sin(2 pi / n)))``), so its vertices lie
outside and its edge midpoints inside the circle by about ``r pi^2 / (6 n^2)``
and ``r pi^2 / (3 n^2)``; :func:`polygon_sides_for` picks ``n`` to keep that
below a tolerance in pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import PlateSpec

#: Largest allowed radial deviation of a hole polygon from its circle, px.
POLYGON_TOL_PX = 5e-4


@dataclass(frozen=True)
class PlateMesh:
    """Vertices (V, 3) in the plate frame (mm) and faces (F, 3) split by material."""

    vertices: np.ndarray
    face_triangles: np.ndarray
    wall_triangles: np.ndarray
    polygon_sides: int
    polygon_circumradius_mm: float

    @property
    def triangles(self) -> np.ndarray:
        return np.concatenate([self.face_triangles, self.wall_triangles])


def area_matched_circumradius(radius: float, sides: int) -> float:
    """Circumradius of the regular ``sides``-gon with the area of the circle."""
    return radius * np.sqrt(2 * np.pi / (sides * np.sin(2 * np.pi / sides)))


def polygon_deviation(radius: float, sides: int) -> float:
    """Largest radial distance between the area-matched polygon and its circle."""
    R = area_matched_circumradius(radius, sides)
    return max(R - radius, radius - R * np.cos(np.pi / sides))


def polygon_sides_for(radius_px: float, tol_px: float = POLYGON_TOL_PX) -> int:
    """Smallest multiple of 8 (>= 32) whose area-matched polygon deviates from
    a circle of ``radius_px`` pixels by at most ``tol_px``."""
    n = 32
    while polygon_deviation(radius_px, n) > tol_px:
        n += 8
    return n


def _ray_to_rectangle(center: np.ndarray, angles: np.ndarray, rect: tuple[float, float, float, float]) -> np.ndarray:
    """Points (n, 2) where rays from ``center`` at ``angles`` leave the rectangle."""
    x0, x1, y0, y1 = rect
    c, s = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 1e-15, (x1 - center[0]) / c, np.where(c < -1e-15, (x0 - center[0]) / c, np.inf))
        ty = np.where(s > 1e-15, (y1 - center[1]) / s, np.where(s < -1e-15, (y0 - center[1]) / s, np.inf))
    t = np.minimum(tx, ty)
    return center + t[:, None] * np.column_stack([c, s])


def _cell_ring(center, rect, R, n):
    """2-D vertices and triangles (CCW seen from +z) of one cell's ring."""
    angles = 2 * np.pi * np.arange(n) / n
    inner = center + R * np.column_stack([np.cos(angles), np.sin(angles)])
    outer = _ray_to_rectangle(center, angles, rect)
    verts = [inner, outer]
    j = np.arange(n)
    jn = (j + 1) % n
    tris = [np.column_stack([j, n + j, n + jn]), np.column_stack([j, n + jn, jn])]
    x0, x1, y0, y1 = rect
    corners = np.array([[x1, y1], [x0, y1], [x0, y0], [x1, y0]])
    corner_angles = np.mod(np.arctan2(corners[:, 1] - center[1], corners[:, 0] - center[0]), 2 * np.pi)
    next_index = 2 * n
    drop = []
    for corner, phi in zip(corners, corner_angles):
        k = phi / (2 * np.pi / n)
        if abs(k - round(k)) < 1e-9:  # the corner is already a sector boundary
            continue
        sector = int(np.floor(k)) % n
        verts.append(corner[None])
        drop.append(sector)
        tris.append(np.array([[sector, n + sector, next_index], [sector, next_index, n + (sector + 1) % n]]))
        next_index += 1
    first = tris[0]
    tris[0] = np.delete(first, drop, axis=0)
    return np.concatenate(verts), np.concatenate(tris), inner


def _cell_rectangles(plate: PlateSpec):
    """Per-hole (center (2,), rectangle) in the plate frame."""
    x_min, x_max, y_min, y_max = plate.extent_mm()
    xs = np.concatenate([[x_min], (np.arange(plate.cols - 1) + 0.5) * plate.pitch_x_mm, [x_max]])
    ys = np.concatenate([[y_min], (np.arange(plate.rows - 1) + 0.5) * plate.pitch_y_mm, [y_max]])
    for r in range(plate.rows):
        for c in range(plate.cols):
            yield np.array([c * plate.pitch_x_mm, r * plate.pitch_y_mm]), (xs[c], xs[c + 1], ys[r], ys[r + 1])


def _front_face(plate: PlateSpec, sides: int):
    """Deduplicated 2-D front-face vertices, CCW triangles, and a mask of
    hole-polygon vertices."""
    R = area_matched_circumradius(plate.hole_radius_mm, sides)
    all_v, all_t, on_hole, offset = [], [], [], 0
    for center, rect in _cell_rectangles(plate):
        v, t, _ = _cell_ring(center, rect, R, sides)
        all_v.append(v)
        all_t.append(t + offset)
        flag = np.zeros(len(v), bool)
        flag[:sides] = True
        on_hole.append(flag)
        offset += len(v)
    V, T, hole = np.concatenate(all_v), np.concatenate(all_t), np.concatenate(on_hole)
    # Merge the vertices that neighbouring cells compute on their shared sides.
    key = np.round(V / 1e-7).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return V[first], inverse.ravel()[T], hole[first], R


def boundary_edges(triangles: np.ndarray) -> np.ndarray:
    """Directed edges (E, 2) used by exactly one triangle (the mesh's boundary)."""
    e = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    und = np.sort(e, axis=1)
    _, inv, counts = np.unique(und, axis=0, return_inverse=True, return_counts=True)
    return e[counts[inv.ravel()] == 1]


def build_plate_mesh(plate: PlateSpec, sides: int) -> PlateMesh:
    """The plate solid (plate frame, mm) with ``sides``-gon holes."""
    V2, T, on_hole, R = _front_face(plate, sides)
    nv = len(V2)
    front = np.column_stack([V2, np.zeros(nv)])
    if plate.thickness_mm == 0:
        return PlateMesh(front, T, np.zeros((0, 3), np.int64), sides, R)
    back = np.column_stack([V2, np.full(nv, -plate.thickness_mm)])
    vertices = np.concatenate([front, back])
    back_tris = T[:, ::-1] + nv
    edges = boundary_edges(T)  # a -> b on the front face
    a, b = edges[:, 0], edges[:, 1]
    walls = np.concatenate([np.column_stack([b, a, a + nv]), np.column_stack([b, a + nv, b + nv])])
    is_hole_wall = np.tile(on_hole[a] & on_hole[b], 2)
    face_tris = np.concatenate([T, back_tris, walls[~is_hole_wall]])
    return PlateMesh(vertices, face_tris, walls[is_hole_wall], sides, R)
