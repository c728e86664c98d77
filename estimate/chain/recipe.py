"""The measuring recipe: the steps the measuring chain (:func:`estimate.measure`,
one hole at a time) and the calibration (``calib``, every hole of every view
at once) share, written once.

* :func:`image_edge_options`: the edge detector's options for one image:
  for the moment detector the image's own blur (the median of
  :func:`estimate.estimate_blur_px` over the first :data:`BLUR_HOLES`
  blobs) and, on a thick plate, each window's own outside level (the hole's
  lit wall makes the outside level vary around a hole).
* :func:`support_radius_px`: how far in the image one edge point reaches
  (the detector's :attr:`~estimate.MomentOptions.support_radius_px`).
* :func:`rim_images`: a thick plate's rims as the detector's geometry in the
  image as given (distorted pixels): each rim's exact pinhole conic, sampled
  (:data:`RIM_SAMPLES` points), distorted and fitted by one ellipse (across
  one hole the distortion is nearly affine; the detectors take only local
  normals and curvatures from it). :data:`RIM_PASSES` detections on the
  previous fit's rims follow the first one.
* :func:`corner_mask`: the points whose detector support reaches a corner of
  a thick plate's aperture (where the rims meet and neither detector's model
  holds) are dropped.
* :func:`undistort_edges`: the paper's order, the edge points compensated
  for the lens distortion before any fit (not the image).

Pixels and frames: ``docs/conventions.md``.
"""

from __future__ import annotations

import warnings
from typing import Mapping, Sequence

import numpy as np

from ..edges.geometry import RimPair, fit_coarse_ellipse
from ..edges.gradient.detector import estimate_blur_px
from ..edges.image import checked_image
from ..edges.options import DetectorOptions, GradientOptions, MomentOptions, detector_options
from ..edges.points import EdgePoints
from ..errors import DegenerateConicError, EdgeOptionsWarning, EstimateError
from ..forward.distortion import distort_pixels, undistort_pixels
from ..forward.geometry import Circle
from ..forward.conic import Conic
from ..forward.projection import project_circles
from ..thick.aperture import aperture_corners

#: Detections on a thick plate that take their geometry from the previous
#: fit's rims (the second starts from rims free of the first edges' corner
#: and wall biases; a third changed fx by < 0.01 px on the rendered 6 mm
#: calibration set).
RIM_PASSES = 2
#: Holes whose blur the moment detector's options are measured on: the
#: median over a few holes.
BLUR_HOLES = 5
#: Samples per rim for the ellipse of its distorted image.
RIM_SAMPLES = 720


def image_edge_options(image: np.ndarray, blobs: Sequence, detector: str, thickness_mm: float,
                       given: "DetectorOptions | Mapping | None" = None, *,
                       notes: list | None = None) -> DetectorOptions:
    """The edge detector's options for one image (module docstring).

    ``given`` options (a dict, or None) override the defaults: for the moment
    detector ``blur_px`` is measured on ``blobs`` unless given, and
    ``local_outside`` is ``thickness_mm > 0`` unless given. Options given as
    a :class:`estimate.MomentOptions` / :class:`estimate.GradientOptions`
    are taken as they are. Where the blur could be measured on no blob the
    detector assumes none (``blur_px = 0``) and says so: a sentence appended
    to ``notes`` (a list) when given, else an :class:`estimate.EdgeOptionsWarning`.
    """
    if isinstance(given, (MomentOptions, GradientOptions)):
        return detector_options(detector, given)
    options = dict(given or {})
    if detector == "moment":
        options.setdefault("local_outside", thickness_mm > 0)
        if "blur_px" not in options:
            blurs, why = [], []
            img = checked_image(image)  # validated once for the holes' detections
            for b in blobs[:BLUR_HOLES]:
                try:
                    blurs.append(estimate_blur_px(img, b))
                except EstimateError as exc:
                    why.append(f"{type(exc).__name__}: {exc}")
                    continue
            options["blur_px"] = float(np.median(blurs)) if blurs else 0.0
            if not blurs:
                note = (f"blur_px = 0 assumed: the edge blur could be measured on none of {len(why)} holes"
                        + (f" ({why[0]})" if why else ""))
                if notes is None:
                    warnings.warn(note, EdgeOptionsWarning, stacklevel=2)
                else:
                    notes.append(note)
    return detector_options(detector, options)


def support_radius_px(detector: str, options: "DetectorOptions | Mapping | None" = None) -> float:
    """Radius (px) of the image neighbourhood one edge point of ``detector``
    depends on with ``options``: the moment window's half-diagonal, or the
    gradient filter's 3 sigma plus its 3-sample stencil (the detectors'
    defaults where not given)."""
    return detector_options(detector, options).support_radius_px


def rim_images(front: Circle, back: Circle | None, K: np.ndarray, coeffs, samples: int = RIM_SAMPLES) -> RimPair:
    """The images of a hole's front and back rims (camera frame, mm) in the
    distorted image (pixels) under ``K`` and the Brown-Conrady ``coeffs``
    (module docstring); ``back=None``: a thin plate, whose back rim is its
    front rim."""
    coeffs = np.asarray(coeffs, dtype=np.float64)
    rims = []
    for conic in pinhole_rims(front, back, K):
        pts = conic.boundary_points(samples)
        rims.append(fit_coarse_ellipse(distort_pixels(pts, K, coeffs) if np.any(coeffs != 0) else pts))
    return RimPair(rims[0], rims[-1])


def pinhole_rims(front: Circle, back: Circle | None, K: np.ndarray) -> tuple[Conic, ...]:
    """The exact pinhole images of a hole's rims (one conic for a thin plate's
    ``back=None``), projected together (:func:`estimate.project_circles`:
    one call's checks for both)."""
    circles = (front,) if back is None else (front, back)
    Q = project_circles(np.array([c.center for c in circles]), np.array([c.normal for c in circles]),
                        np.array([c.radius for c in circles]), K)
    return tuple(Conic(q) for q in Q)


def corner_mask(points: np.ndarray, rims: RimPair, radius_px: float) -> np.ndarray:
    """True for the points (N, 2) farther than ``radius_px`` from both
    corners of the aperture bounded by ``rims`` (in the points' pixels); all
    of them where the rims do not cross (a thin plate, a face-on view) or do
    not overlap."""
    points = np.asarray(points, dtype=np.float64)
    try:
        corners = aperture_corners(rims.front, rims.back)
    except DegenerateConicError:
        return np.ones(len(points), bool)
    if len(corners) == 0:
        return np.ones(len(points), bool)
    return np.min(np.linalg.norm(points[:, None] - corners[None], axis=2), axis=1) > radius_px


def undistort_edges(edges: EdgePoints, K: np.ndarray, coeffs: np.ndarray) -> np.ndarray:
    """The edge points (N, 2) in pinhole pixels: undistorted with ``coeffs``
    (a copy of ``edges.xy`` where there is no distortion)."""
    return undistort_pixels(edges.xy, K, coeffs) if np.any(coeffs != 0) else edges.xy.copy()


__all__ = ["RIM_PASSES", "BLUR_HOLES", "RIM_SAMPLES", "image_edge_options", "support_radius_px", "rim_images",
           "pinhole_rims",
           "corner_mask", "undistort_edges"]
