"""The local geometry a detector takes from its coarse boundary.

A detector needs, at each candidate point, the coarse boundary's foot point,
outward normal and radius of curvature: of one ellipse (the blob's moment
ellipse, or an ellipse fitted to the previous pass's points:
:func:`fit_coarse_ellipse`), or of the two rims of a through-hole whose
visible aperture is their intersection (:class:`RimPair`); and the pixels
along that boundary where its windows sit.

Pixels follow ``docs/conventions.md``: ``(u, v) = (column, row)``, integer
coordinates at pixel centres.
"""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np

from ..errors import InsufficientDataError, InvalidInputError
from ..forward.conic import Conic
from .geometry_kernel import local_geometry
from .points import MIN_EDGE_POINTS


class LocalGeometry(NamedTuple):
    """Foot point on a coarse ellipse, unit outward normal there, and radius of
    curvature (pixels), for each query point."""

    foot: np.ndarray
    normals: np.ndarray
    radius: np.ndarray


def coarse_conic(boundary) -> Conic:
    """A :class:`Conic` from a detector's coarse boundary: a ``Blob`` (its
    ``ellipse``), an :class:`estimate.Ellipse`, or a :class:`Conic`."""
    if isinstance(boundary, Conic):
        conic = boundary
    else:
        e = getattr(boundary, "ellipse", boundary)
        try:
            conic = Conic.from_ellipse(*tuple(e)[:5])
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"boundary must be a Blob, an Ellipse (cu, cv, a, b, theta) or a Conic, got {type(boundary).__name__}"
            ) from exc
    if not conic.is_ellipse:
        raise InvalidInputError(f"coarse boundary is not an ellipse: {conic.describe()}")
    return conic


# -- local geometry of an ellipse -------------------------------------------------
def ellipse_local_geometry(conic: Conic, points: np.ndarray, iterations: int = 6) -> LocalGeometry:
    """Nearest point on the ellipse, outward unit normal and radius of curvature
    there, for query points (N, 2).

    The foot point is found by Newton iterations on the ellipse's parametric
    angle (the orthogonality condition); the radius of curvature of
    ``(a cos t, b sin t)`` is ``(a^2 sin^2 t + b^2 cos^2 t)^{3/2} / (a b)``.
    """
    e = conic.to_ellipse()
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    # Compiled, point by point (:mod:`estimate.edges.geometry_kernel`).
    return LocalGeometry(*local_geometry(e.cu, e.cv, e.a, e.b, e.theta, pts, int(iterations)))


class RimPair(NamedTuple):
    """The images of a through-hole's front and back rims, in the image as
    given (distorted pixels): the visible aperture is the intersection of
    their interiors (:mod:`estimate.thick.aperture`). Given to a detector instead of
    its refitted coarse ellipse, they supply the true local normal and
    curvature of each arc: one ellipse through the whole aperture, which is
    not an ellipse, is more curved than either rim near the corners and less
    near the ends of the minor axis, and biases the detectors' curvature
    models there (by about ``(1/rho_model - 1/rho) h^2 / 6`` px for a moment
    window of half-width h)."""

    front: Conic
    back: Conic


def aperture_local_geometry(rims: RimPair, points: np.ndarray) -> tuple[LocalGeometry, np.ndarray, np.ndarray]:
    """Local geometry of the aperture boundary nearest to each point.

    The aperture is ``{F_front <= 0} & {F_back <= 0}``, so its signed distance
    is the larger of the two rims' signed distances; each point takes the
    foot, normal and radius of curvature of the rim attaining it.

    Returns
    -------
    geometry : LocalGeometry
    signed_distance : (N,) array
        Distance (px, > 0 outside) to the attaining rim along its normal.
    labels : (N,) int array
        0 for the front rim, 1 for the back rim.
    """
    pts = np.asarray(points, dtype=np.float64)
    geos = [ellipse_local_geometry(c, pts) for c in rims]
    d = np.stack([np.sum((pts - g.foot) * g.normals, axis=1) for g in geos])
    lab = np.argmax(d, axis=0)
    pick = lab.astype(bool)[:, None]
    geo = LocalGeometry(
        np.where(pick, geos[1].foot, geos[0].foot),
        np.where(pick, geos[1].normals, geos[0].normals),
        np.where(lab == 1, geos[1].radius, geos[0].radius),
    )
    return geo, d[lab, np.arange(len(pts))], lab


def aperture_boundary_pixels(rims: RimPair, shape: tuple[int, int], margin: int) -> np.ndarray:
    """Distinct pixel centres (M, 2) nearest to the aperture's boundary: the
    pixels nearest either rim whose distance to the aperture is under 0.75 px
    (a pixel's half-diagonal, so the boundary's pixels all stay)."""
    return aperture_boundary_geometry(rims, shape, margin)[0]


def aperture_boundary_geometry(rims: RimPair, shape: tuple[int, int], margin: int):
    """:func:`aperture_boundary_pixels` (M, 2) with their
    :func:`aperture_local_geometry` (geometry and labels), computed once."""
    pix = unique_pixels(np.concatenate([boundary_pixels(c, shape, margin) for c in rims]))
    geo, d, labels = aperture_local_geometry(rims, pix.astype(np.float64))
    keep = np.abs(d) <= 0.75
    return pix[keep], LocalGeometry(*(x[keep] for x in geo)), labels[keep]


def boundary_pixels(conic: Conic, shape: tuple[int, int], margin: int) -> np.ndarray:
    """Distinct pixel centres (M, 2), in ``(u, v)``, nearest to the ellipse,
    keeping those at least ``margin`` pixels inside the image; about one per
    pixel of arc length."""
    e = conic.to_ellipse()
    n = int(np.ceil(2 * np.pi * e.a * 1.5)) + 8
    pts = conic.boundary_points(n)
    pix = unique_pixels(np.rint(pts).astype(np.int64))
    h, w = shape
    keep = (pix[:, 0] >= margin) & (pix[:, 0] < w - margin) & (pix[:, 1] >= margin) & (pix[:, 1] < h - margin)
    return pix[keep]


def unique_pixels(pix: np.ndarray) -> np.ndarray:
    """The distinct rows of integer pixels (M, 2), sorted by u then v (as
    ``np.unique(pix, axis=0)``, through one integer key per pixel: 10x
    faster than the rows' structured view)."""
    if len(pix) == 0:
        return pix.reshape(0, 2)
    lo = pix.min(axis=0)
    span = int(pix[:, 1].max() - lo[1]) + 1
    keys = np.unique((pix[:, 0] - lo[0]) * span + (pix[:, 1] - lo[1]))
    return np.column_stack([keys // span + lo[0], keys % span + lo[1]])


def fit_coarse_ellipse(xy: np.ndarray) -> Conic:
    """Direct least-squares ellipse (Fitzgibbon et al. 1999, OpenCV's
    ``cv2.fitEllipseDirect``) through edge points: only the local normal and
    curvature of the detectors' second pass come from it, so OpenCV's float32
    precision (~1e-5 px) is ample."""
    if len(xy) < MIN_EDGE_POINTS:
        raise InsufficientDataError(f"need at least {MIN_EDGE_POINTS} edge points for an ellipse, got {len(xy)}")
    (cu, cv), (w, h), ang = cv2.fitEllipseDirect(np.ascontiguousarray(xy, dtype=np.float32))
    if not (np.isfinite([cu, cv, w, h, ang]).all() and w > 0 and h > 0):
        raise InsufficientDataError("edge points do not define an ellipse")
    return Conic.from_ellipse(cu, cv, w / 2, h / 2, np.deg2rad(ang))


__all__ = ["LocalGeometry", "RimPair", "coarse_conic", "ellipse_local_geometry", "aperture_local_geometry",
           "aperture_boundary_pixels", "aperture_boundary_geometry", "boundary_pixels", "unique_pixels",
           "fit_coarse_ellipse"]
