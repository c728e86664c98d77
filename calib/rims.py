"""Edges detected again on the calibrated rims: alternating edges and calibration.

A first set of edge points follows an ellipse fitted to each hole's whole
visible aperture. On a thick plate the aperture is not an ellipse (an arc
of the front rim and an arc of the back rim meeting at two corners;
``estimate.aperture``), so the detector's local normal and curvature are
wrong near the corners and its outside level is wrong along the back-rim
arc, where the hole's lit wall borders it; the calibration then absorbs
those biases (several px in fx, fy, cy on the 6 mm plate of
``bench/bench_calib.py --rendered``). As the measuring chain does per hole
(``estimate.measure``: ``RIM_PASSES``, the moment detector's ``rims``,
``local_outside``, the corner mask), but with every hole's rims predicted by
the calibration itself:

1. calibrate from the first edges;
2. for each view and hole, the front rim is the circle of radius r centred
   at ``C = R P_h + t`` with normal ``N = R e_z`` (plate frame of
   ``shared/CONVENTIONS.md``), the back rim at ``C - T N``; each rim's exact
   pinhole conic (``estimate.project_circles``) is sampled, distorted with
   the calibrated coefficients (``estimate.distort_pixels``) and fitted by
   one ellipse (across one hole the distortion is nearly affine; the
   detector takes only local normals and curvatures from it);
3. detect the edges again with those rims (:class:`RimPair`), drop
   the points whose detector support reaches a corner of the aperture, where
   neither rim's model holds, and calibrate again;

:data:`RIM_PASSES` times. The thickness is the plate's (known), or the one
the caller gives.
"""

from __future__ import annotations

import cv2
import numpy as np

import estimate
from estimate import aperture_arcs
from estimate import RimPair

from ._rotation import rodrigues
from .plate import Plate

#: Re-detections after the first calibration (the measuring chain's count:
#: the second starts from rims free of the first edges' corner and wall
#: biases; a third changed fx by < 0.01 px on the rendered 6 mm set).
RIM_PASSES = 2
#: Which arcs of the aperture the re-detected edges keep: both rims', or the
#: front rim's only (the default). The back-rim arc borders the lit wall of
#: the hole, which the moment detector models by one grey level: on the
#: rendered 6 mm views of ``bench/bench_calib.py`` its points, on the true
#: rims, are off by -0.04 px (10-20 deg tilt) to +0.03 px (50 deg), the
#: front arc's by -0.005 px at every tilt; with both arcs the calibration was
#: off by fx -3.2, cy +6.0 px, with the front arcs by fx -0.10, cy -0.24 px
#: (one draw). "both" for a detector whose wall model holds (e.g. an unlit wall).
ARCS = ("both", "front")
#: Samples per rim for its distorted image's ellipse.
_RIM_SAMPLES = 360


def support_radius_px(edge_method: str, options: dict) -> float:
    """Radius (px) of the image neighbourhood one edge point depends on: the
    moment window's half-diagonal, or the gradient filter's 3 sigma plus its
    3-sample stencil (as ``estimate.measure.support_radius_px``)."""
    if edge_method == "moment":
        return (int(options.get("half_width", 4)) + 0.5) * np.sqrt(2)
    return 3.0 * float(options.get("sigma_px", 1.0)) + 1.5


def _fit_ellipse(pts: np.ndarray) -> estimate.Conic:
    """Direct least-squares ellipse (``cv2.fitEllipseDirect``) through dense
    samples of a distorted rim; float32 (~1e-5 px) is ample for local geometry."""
    (cu, cv), (w, h), ang = cv2.fitEllipseDirect(np.ascontiguousarray(pts, dtype=np.float32))
    return estimate.Conic.from_ellipse(cu, cv, w / 2, h / 2, np.deg2rad(ang))


def predicted_rims(
    K: np.ndarray,
    dist: np.ndarray,
    rvec: np.ndarray,
    tvec: np.ndarray,
    plate: Plate,
    labels: list[tuple[int, int]],
    thickness_mm: float,
) -> list[RimPair]:
    """Each hole's front and back rim images in the DISTORTED image (pixels)
    at the pose ``X_cam = R(rvec) X_plate + tvec`` (mm) under ``K`` and the
    Brown-Conrady coefficients ``dist`` (OpenCV's order); a thin plate's
    back rim is its front rim."""
    R = rodrigues(np.asarray(rvec, dtype=np.float64)[None])[0]
    C = plate.hole_centers(labels) @ R.T + np.asarray(tvec, dtype=np.float64)
    N = np.broadcast_to(R[:, 2], C.shape)
    r = plate.hole_radius_mm
    dist = np.asarray(dist, dtype=np.float64)
    out = []
    Qs = [estimate.project_circles(C, N, r, K)]
    if thickness_mm > 0:
        Qs.append(estimate.project_circles(C - thickness_mm * N, N, r, K))
    for h in range(len(labels)):
        rims = []
        for Q in Qs:
            pts = estimate.Conic.from_matrix(Q[h]).boundary_points(_RIM_SAMPLES)
            rims.append(_fit_ellipse(estimate.distort_pixels(pts, K, dist) if np.any(dist != 0) else pts))
        out.append(RimPair(rims[0], rims[-1]))
    return out


def corner_mask(points: np.ndarray, rims: RimPair, radius_px: float) -> np.ndarray:
    """True for the points (N, 2) farther than ``radius_px`` from both corners
    of the aperture bounded by ``rims`` (all of them where the rims do not
    cross: a thin plate, or a face-on view)."""
    try:
        corners = aperture_arcs(rims.front, rims.back)[2]
    except estimate.EstimateError:
        return np.ones(len(points), bool)
    if len(corners) == 0:
        return np.ones(len(points), bool)
    return np.min(np.linalg.norm(points[:, None] - corners[None], axis=2), axis=1) > radius_px


def front_arc_mask(points: np.ndarray, rims: RimPair) -> np.ndarray:
    """True for the points (N, 2) on the front-rim arc of the aperture: those
    whose first-order (Sampson) distance to the front rim's image exceeds
    that to the back rim's (the aperture's signed distance is the larger)."""
    if rims.front == rims.back:
        return np.ones(len(points), bool)
    return rims.front.sampson_distance(points) >= rims.back.sampson_distance(points)
