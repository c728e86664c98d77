"""The visible aperture of a cylindrical through-hole in a thick plate.

A hole of radius r through a plate of thickness t has two rims: the front rim
(centre c, unit normal n facing the camera, in the plate's front face) and the
back rim, the coaxial circle of the same radius at ``c - t n``. Against a back
light, a pixel is bright when its ray passes through both rim discs, so the
visible aperture is the intersection of the interiors of the two rim images::

    A = {x : F_front(x) <= 0} & {x : F_back(x) <= 0},   F(x) = [x 1] Q [x 1]^T

It is convex; its boundary is an arc of the front-rim ellipse and an arc of the
back-rim ellipse meeting at the corners, where the two conics intersect (two
corners in practice; none when one ellipse lies inside the other, as in a
face-on view, where the aperture is that ellipse). It is not an ellipse.

The corners are found exactly: with the front ellipse parametrised as
``p(phi) = centre + R diag(a, b) (cos phi, sin phi)``, ``F_back(p(phi))`` is a
trigonometric polynomial of degree 2; its sign changes, polished by Newton's
method, are the corners (:mod:`estimate.thick.corners_kernel`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DegenerateConicError, InvalidInputError
from ..forward.conic import Conic, conic_values
from ..forward.geometry import Circle
from ..forward.projection import project_circle
from ..validate import as_intrinsics, nonnegative_scalar
from .corners_kernel import STATUS_NO_OVERLAP, STATUS_NOT_ELLIPSE, trig_coefficients, trig_roots
from .corners_kernel import aperture_corners as corner_kernel

#: Labels of boundary and edge points.
FRONT_RIM = 0
BACK_RIM = 1
DROPPED = -1

#: Dense samples per arc to tabulate arc length (sampling error ~ 1/m^2).
_ARC_TABLE = 4097


def rim_circles(circle_front: Circle, thickness_mm: float) -> tuple[Circle, Circle]:
    """The front and back rims of a through-hole: the back rim is the coaxial
    circle of the same radius at ``center - thickness_mm * normal``."""
    t = nonnegative_scalar(thickness_mm, "thickness_mm")
    back = Circle(circle_front.center - t * circle_front.normal, circle_front.normal, circle_front.radius)
    return circle_front, back


def ellipse_frame(conic: Conic) -> np.ndarray:
    """The 3x3 affine map ``M`` with ``[p(phi), 1] = M (cos phi, sin phi, 1)``:
    the ellipse's parametrisation, positively oriented (det M = a b > 0)."""
    e = conic.to_ellipse()
    c, s = np.cos(e.theta), np.sin(e.theta)
    return np.array([[e.a * c, -e.b * s, e.cu], [e.a * s, e.b * c, e.cv], [0.0, 0.0, 1.0]])


def intersection_angles(M: np.ndarray, Q_other: np.ndarray) -> np.ndarray:
    """Parametric angles in [0, 2 pi), sorted, of the real intersections of the
    ellipse ``M`` (see :func:`ellipse_frame`) with the conic ``Q_other``: the
    sign changes of ``F_other(p(phi))``, a trigonometric polynomial of degree
    2, polished to machine precision
    (:func:`estimate.thick.corners_kernel.trig_roots`)."""
    M = np.ascontiguousarray(M, dtype=np.float64)
    return trig_roots(trig_coefficients(M, np.ascontiguousarray(Q_other, dtype=np.float64)))


def _ellipse_points(M: np.ndarray, phi: np.ndarray) -> np.ndarray:
    return (M[:2, :2] @ np.stack([np.cos(phi), np.sin(phi)])).T + M[:2, 2]


def _kept_arcs(M: np.ndarray, Q_self: np.ndarray, Q_other: np.ndarray) -> list[tuple[float, float]]:
    """Arcs (phi_start, phi_end), phi_end > phi_start, of the ellipse ``M`` that
    lie inside the other conic: the ones on the aperture's boundary."""
    phi = intersection_angles(M, Q_other)
    if phi.size == 0:
        inside = conic_values(Q_other, _ellipse_points(M, np.array([0.0])))[0] < 0
        return [(0.0, 2 * np.pi)] if inside else []
    starts, ends = phi, np.concatenate([phi[1:], [phi[0] + 2 * np.pi]])
    mids = _ellipse_points(M, 0.5 * (starts + ends))
    inside = conic_values(Q_other, mids) < 0
    return [(float(s), float(e)) for s, e, i in zip(starts, ends, inside) if i]


def _arc_length_table(M: np.ndarray, arc: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    phi = np.linspace(arc[0], arc[1], _ARC_TABLE)
    p = _ellipse_points(M, phi)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    return phi, s


def _arc_area(M: np.ndarray, arc: tuple[float, float]) -> float:
    """Green's theorem 1/2 \\oint (x dy - y dx) along an elliptic arc, exactly:
    ``1/2 [det(A) dphi + c x A (w(phi1) - w(phi0))]`` with ``p = c + A w``."""
    A, c = M[:2, :2], M[:2, 2]
    dw = np.array([np.cos(arc[1]) - np.cos(arc[0]), np.sin(arc[1]) - np.sin(arc[0])])
    Adw = A @ dw
    return 0.5 * (np.linalg.det(A) * (arc[1] - arc[0]) + c[0] * Adw[1] - c[1] * Adw[0])


@dataclass(frozen=True)
class ApertureBoundary:
    """The boundary of a through-hole's visible aperture (undistorted pixels).

    Attributes
    ----------
    points : (n, 2) array
        Boundary points, evenly spaced in arc length, ordered positively
        (from +u towards +v) around the aperture; no point lies on a corner.
    labels : (n,) int8 array
        :data:`FRONT_RIM` or :data:`BACK_RIM`: the rim each point lies on.
    corners : (k, 2) array
        Where the boundary passes from one rim to the other (k = 2 in
        practice; 0 when one rim's image lies inside the other's).
    front_conic, back_conic : Conic
        Exact images of the front and back rims.
    area_px2 : float
        Exact area of the aperture (Green's theorem on the elliptic arcs).
    """

    points: np.ndarray
    labels: np.ndarray
    corners: np.ndarray
    front_conic: Conic
    back_conic: Conic
    area_px2: float


def aperture_arcs(front_conic: Conic, back_conic: Conic) -> tuple[list, list, np.ndarray]:
    """The boundary arcs of the intersection of two ellipses' interiors.

    Returns ``(front_arcs, back_arcs, corners)``: each arc list holds
    ``(M, (phi_start, phi_end))`` with ``M`` the ellipse's
    :func:`ellipse_frame`; ``corners`` (k, 2) the intersection points.
    Raises :class:`DegenerateConicError` when the interiors do not overlap
    (no light passes: the hole is seen too obliquely).
    """
    Qf, Qb = front_conic.matrix, back_conic.matrix
    Mf, Mb = ellipse_frame(front_conic), ellipse_frame(back_conic)
    if np.allclose(Qf, Qb, rtol=0, atol=1e-15):  # thickness 0: one ellipse
        return [(Mf, (0.0, 2 * np.pi))], [], np.empty((0, 2))
    front = [(Mf, a) for a in _kept_arcs(Mf, Qf, Qb)]
    back = [(Mb, a) for a in _kept_arcs(Mb, Qb, Qf)]
    if not front and not back:
        raise DegenerateConicError("the rims' images do not overlap: no visible aperture")
    corners = _ellipse_points(Mf, intersection_angles(Mf, Qb))
    return front, back, corners


def aperture_corners(front_conic: Conic, back_conic: Conic) -> np.ndarray:
    """The corners (k, 2) of the aperture of two rim images, as
    :func:`aperture_arcs` returns them (none for one rim's image inside the
    other's, or the same conic twice), compiled in one call
    (:func:`estimate.thick.corners_kernel.aperture_corners`). Raises
    :class:`DegenerateConicError` where a rim's image is not an ellipse or
    the interiors do not overlap."""
    status, corners = corner_kernel(np.ascontiguousarray(front_conic.matrix, dtype=np.float64),
                                    np.ascontiguousarray(back_conic.matrix, dtype=np.float64))
    if status == STATUS_NOT_ELLIPSE:
        raise DegenerateConicError("a rim's image is not an ellipse")
    if status == STATUS_NO_OVERLAP:
        raise DegenerateConicError("the rims' images do not overlap: no visible aperture")
    return corners


def visible_aperture(circle_front: Circle, thickness_mm: float, K, n: int = 720) -> ApertureBoundary:
    """Exact boundary of the visible aperture of a through-hole.

    Parameters
    ----------
    circle_front : Circle
        The front rim (camera frame, mm); its normal faces the camera.
    thickness_mm : float
        Plate thickness t >= 0; the back rim is at ``center - t * normal``.
    K : (3, 3) array
        Intrinsics.
    n : int
        Number of boundary points (>= 8), spread over the arcs in proportion
        to their lengths.

    Returns
    -------
    ApertureBoundary
        For ``t = 0`` the front ellipse itself, all points labelled front.
    """
    K = as_intrinsics(K)
    if int(n) != n or n < 8:
        raise InvalidInputError(f"n must be an integer >= 8, got {n!r}")
    front_c, back_c = rim_circles(circle_front, thickness_mm)
    Qf, Qb = project_circle(front_c, K), project_circle(back_c, K)
    if float(thickness_mm) > 0:
        front, back, corners = aperture_arcs(Qf, Qb)
    else:
        front, back, corners = [(ellipse_frame(Qf), (0.0, 2 * np.pi))], [], np.empty((0, 2))
    arcs = [(M, a, FRONT_RIM) for M, a in front] + [(M, a, BACK_RIM) for M, a in back]
    tables = [_arc_length_table(M, a) for M, a, _ in arcs]
    lengths = np.array([s[-1] for _, s in tables])
    # Largest-remainder split of n points over the arcs by length.
    share = n * lengths / lengths.sum()
    counts = np.floor(share).astype(int)
    counts[np.argsort(share - counts)[::-1][: n - counts.sum()]] += 1
    pts, labels = [], []
    for (M, _, label), (phi, s), m in zip(arcs, tables, counts):
        # Mid-cell positions in arc length: no point falls on a corner.
        phis = np.interp((np.arange(m) + 0.5) / m * s[-1], s, phi)
        pts.append(_ellipse_points(M, phis))
        labels.append(np.full(m, label, dtype=np.int8))
    points, labels = np.concatenate(pts), np.concatenate(labels)
    # The aperture is convex: order points by angle around their centroid.
    centre = points.mean(axis=0)
    order = np.argsort(np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0]))
    area = float(sum(_arc_area(M, a) for M, a, _ in arcs))
    points, labels = points[order], labels[order]
    for arr in (points, labels, corners):
        arr.setflags(write=False)
    return ApertureBoundary(points, labels, corners, Qf, Qb, area)


__all__ = ["ApertureBoundary", "visible_aperture", "rim_circles", "aperture_arcs", "aperture_corners", "FRONT_RIM", "BACK_RIM", "DROPPED"]
