"""The measuring chain, image in, circles out (Section V-B-1 of the paper).

detect the holes (:func:`estimate.detect_holes`) -> identify them on the
plate's grid (:func:`estimate.identify_grid`) -> subpixel edges of each
(:func:`estimate.subpixel_edges`) -> lens-distortion compensation of the
edge points (:func:`estimate.distortion.undistort_pixels`; the paper
compensates the edge points, not the image, before fitting) -> ellipse fit
(:func:`estimate.fit_ellipse`) -> both closed-form poses
(:func:`estimate.circle_pose`) -> the coplanar choice of branch across holes
(:func:`estimate.select_coplanar`). For a plate of thickness > 0 the pose of
each hole comes instead from the two-rim model
(:func:`estimate.two_rim.fit_two_rim_pose`) on the undistorted points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._errors import EstimateError, InsufficientDataError, InvalidInputError
from ._validate import as_finite_array, as_intrinsics
from .detect import Blob, Detections, detect_holes
from .distortion import undistort_pixels
from .edges import EdgePoints, subpixel_edges
from .fit import EllipseFit, fit_ellipse
from .geometry import Circle
from .grid import identify_grid
from .position import circle_pose


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics ``K`` (3x3), OpenCV distortion ``(k1, k2, p1, p2, k3)`` and
    ``image_size`` (width, height) in pixels."""

    K: np.ndarray
    dist_coeffs: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    image_size: tuple[int, int] | None = None


@dataclass(frozen=True)
class PlateModel:
    """A plate of ``rows`` x ``cols`` through-holes at pitches ``pitch_x_mm``
    (along a row) and ``pitch_y_mm`` (along a column), of radius
    ``hole_radius_mm``, in a plate ``thickness_mm`` thick (0: thin)."""

    rows: int
    cols: int
    pitch_x_mm: float
    pitch_y_mm: float
    hole_radius_mm: float
    thickness_mm: float = 0.0


@dataclass(frozen=True, eq=False)
class Measurement:
    """One hole through the chain.

    ``hole`` (row, col) on the plate (-1, -1 where unidentified); ``blob``;
    ``edges`` as detected (distorted pixels); ``edges_undistorted`` (N, 2)
    pinhole pixels; ``fit`` the ellipse through them; ``candidates`` both
    closed-form circles (camera frame, mm); ``selected`` the chosen one
    (coplanar selection, or the two-rim fit's), None when it could not be
    chosen; ``two_rim`` the thick-plate fit or None.
    """

    hole: tuple[int, int]
    blob: Blob
    edges: EdgePoints
    edges_undistorted: np.ndarray
    fit: EllipseFit
    candidates: tuple[Circle, Circle]
    selected: Circle | None
    two_rim: object | None = None


@dataclass(frozen=True)
class MeasureFailure:
    """A detected blob the chain could not measure, and why."""

    blob: Blob
    reason: str


def _check_inputs(camera, plate):
    K = as_intrinsics(getattr(camera, "K", None) if camera is not None else None)
    coeffs = as_finite_array(getattr(camera, "dist_coeffs", np.zeros(5)), "dist_coeffs")
    r = float(getattr(plate, "hole_radius_mm", np.nan))
    if not np.isfinite(r) or r <= 0:
        raise InvalidInputError(f"plate.hole_radius_mm must be > 0, got {r}")
    t = float(getattr(plate, "thickness_mm", 0.0))
    if not np.isfinite(t) or t < 0:
        raise InvalidInputError(f"plate.thickness_mm must be >= 0, got {t}")
    return K, coeffs, r, t


def _measure_blob(image, blob, hole, K, coeffs, r, t, method, detector, edge_options):
    edges = subpixel_edges(image, blob, method=detector, **edge_options)
    und = undistort_pixels(edges.xy, K, coeffs) if np.any(coeffs != 0) else edges.xy.copy()
    sigma = float(np.median(edges.sigma_px)) if np.all(np.isfinite(edges.sigma_px)) else None
    fit = fit_ellipse(und, method=method, sigma_px=sigma if sigma and sigma > 0 else None)
    cands = circle_pose(fit.conic, K, r)
    two = None
    if t > 0:
        from .two_rim import fit_two_rim_pose

        two = fit_two_rim_pose(und, K, r, t, sigma_px=sigma if sigma and sigma > 0 else None)
    return Measurement(hole, blob, edges, und, fit, cands, two.front if two is not None else None, two)


def measure(
    image,
    camera: CameraModel,
    plate: PlateModel,
    *,
    method: str = "geometric",
    detector: str = "moment",
    polarity: str = "bright",
    edge_options: dict | None = None,
    failures: list | None = None,
) -> list[Measurement]:
    """Measure every hole of a back-lit plate in one image.

    Parameters
    ----------
    image : (H, W) array
        The sensor image (distorted, as the lens forms it).
    camera : CameraModel
        Anything with ``K`` and ``dist_coeffs`` (OpenCV order).
    plate : PlateModel
        Anything with ``rows``, ``cols``, ``hole_radius_mm``, ``thickness_mm``.
    method : str
        Ellipse fit of :func:`estimate.fit_ellipse`.
    detector : {"moment", "gradient"}
        Edge detector of :func:`estimate.subpixel_edges`.
    polarity : {"bright", "dark"}
        Bright holes on a dark plate (back-lit) or the reverse.
    edge_options : dict, optional
        Passed to the edge detector.
    failures : list, optional
        If given, receives a :class:`MeasureFailure` for every detected blob
        the chain could not measure (otherwise the first failure raises).

    Returns
    -------
    list of Measurement
        Sorted by hole (row, col). With two or more holes on a thin plate,
        ``selected`` is each hole's branch of the common normal
        (:func:`estimate.select_coplanar`); with one, None.
    """
    K, coeffs, r, t = _check_inputs(camera, plate)
    det: Detections = detect_holes(image, polarity=polarity, expected_count=int(plate.rows) * int(plate.cols))
    if len(det.blobs) >= 4 or min(plate.rows, plate.cols) == 1:
        ids = identify_grid(det, plate.rows, plate.cols).ids
    else:
        ids = np.full((len(det.blobs), 2), -1)
    out = []
    for blob, hole in zip(det.blobs, ids):
        try:
            out.append(_measure_blob(image, blob, (int(hole[0]), int(hole[1])), K, coeffs, r, t, method, detector,
                                     edge_options or {}))
        except EstimateError as exc:
            if failures is None:
                raise
            failures.append(MeasureFailure(blob, f"{type(exc).__name__}: {exc}"))
    if not out:
        raise InsufficientDataError("no hole could be measured")
    if t == 0 and len(out) >= 2:
        out = _select(out)
    return sorted(out, key=lambda m: m.hole)


def _select(ms: list[Measurement]) -> list[Measurement]:
    from .coplanar import select_coplanar

    sel = select_coplanar([m.candidates for m in ms])
    return [
        Measurement(m.hole, m.blob, m.edges, m.edges_undistorted, m.fit, m.candidates, c, m.two_rim)
        for m, c in zip(ms, sel.circles)
    ]


__all__ = ["CameraModel", "PlateModel", "Measurement", "MeasureFailure", "measure"]
