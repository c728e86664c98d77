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
(:func:`estimate.two_rim.fit_two_rim_pose`) on the undistorted points of its
visible aperture; the points whose detector support reaches a corner of the
aperture (where the two rims meet and neither detector's model holds) are
dropped and the pose refitted.

Noise. Each hole's edge noise ``sigma_px`` is the median of the detector's
per-point estimates times ``sqrt(points_per_independent)``: the detectors'
neighbouring points share pixels (``EdgePoints.points_per_independent``), so
a fit that treats them as independent must inflate its variances by that
factor. The pose covariance (centre, and normal through two small rotations)
is the fit's ``s^2 (J^T J)^-1`` at that sigma (the two-rim Jacobian, which
for a thickness 0 is the single-ellipse pose's): the Cramer-Rao bound for
the measured edge noise, evaluated at the estimate. It leaves out the noise
common to all points of a hole (the moment detector's grey-level estimates),
which moves the radius and so the depth.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ._errors import EstimateError, InsufficientDataError, InvalidInputError
from ._validate import as_finite_array, as_intrinsics
from .aperture import aperture_arcs
from .coplanar import select_coplanar
from .detect import Blob, Detections, detect_holes
from .distortion import undistort_pixels
from .edges import EdgePoints, subpixel_edges
from .edges_gradient import estimate_blur_px
from .fit import EllipseFit, fit_ellipse
from .geometry import Circle
from .grid import identify_grid
from .position import circle_pose
from .two_rim import TwoRimFit, fit_two_rim_pose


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
    pinhole pixels; ``used`` (N,) bool, the points the pose fit used;
    ``fit`` the single ellipse through them; ``candidates`` both closed-form
    circles of that ellipse (camera frame, mm; biased for a thick plate);
    ``selected`` the chosen pose (coplanar selection, or the two-rim fit's),
    None when it could not be chosen; ``two_rim`` the pose fit (thick plate;
    for a thin one the t = 0 fit that gives the covariance) or None;
    ``sigma_px`` the edge noise used (see the module docstring);
    ``center_cov_mm2`` (3, 3) and ``normal_cov`` (3, 3, rad^2, rank 2) the
    first-order covariances of ``selected`` (NaN where not available).
    """

    hole: tuple[int, int]
    blob: Blob
    edges: EdgePoints
    edges_undistorted: np.ndarray
    fit: EllipseFit
    candidates: tuple[Circle, Circle]
    selected: Circle | None
    two_rim: TwoRimFit | None = None
    used: np.ndarray | None = None
    sigma_px: float = float("nan")
    center_cov_mm2: np.ndarray = field(default_factory=lambda: np.full((3, 3), np.nan))
    normal_cov: np.ndarray = field(default_factory=lambda: np.full((3, 3), np.nan))

    @property
    def sigma_normal_deg(self) -> float:
        """First-order RMS angular sd of the normal (degrees)."""
        return float(np.rad2deg(np.sqrt(np.trace(self.normal_cov))))

    @property
    def sigma_depth_mm(self) -> float:
        """First-order sd of the centre's z (mm)."""
        return float(np.sqrt(self.center_cov_mm2[2, 2]))


@dataclass(frozen=True)
class MeasureFailure:
    """A detected blob the chain could not measure, and why."""

    blob: Blob
    reason: str


@dataclass(frozen=True)
class PlateNormal:
    """The plate's common normal from all its holes: the inverse-variance
    weighted mean of the holes' normals, its first-order RMS angular sd
    (degrees) and the number of holes used."""

    normal: np.ndarray
    sigma_deg: float
    n_holes: int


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


def support_radius_px(detector: str, options: dict) -> float:
    """Radius (px) of the image neighbourhood one edge point depends on: the
    moment window's half-diagonal, or the gradient filter's 3 sigma plus the
    3-sample stencil."""
    if detector == "moment":
        return (int(options.get("half_width", 4)) + 0.5) * np.sqrt(2)
    return 3.0 * float(options.get("sigma_px", 1.0)) + 1.5


def effective_sigma_px(edges: EdgePoints) -> float | None:
    """Median per-point noise inflated by the points' correlation (module docstring)."""
    s = edges.sigma_px[np.isfinite(edges.sigma_px)]
    if s.size == 0 or np.median(s) <= 0:
        return None
    return float(np.median(s) * np.sqrt(max(edges.points_per_independent, 1.0)))


def _pose_covariance(two: TwoRimFit) -> tuple[np.ndarray, np.ndarray]:
    """Centre (3, 3) and normal (3, 3) covariances from a two-rim fit's
    parameters (c, alpha, beta): dn = alpha u + beta v."""
    cov = two.covariance
    B = two.normal_basis.T  # (3, 2)
    return cov[:3, :3], B @ cov[3:5, 3:5] @ B.T


def _corner_mask(points: np.ndarray, two: TwoRimFit, K: np.ndarray, radius_px: float) -> np.ndarray:
    """True for points farther than ``radius_px`` from both corners of the
    aperture at the fitted pose."""
    from .projection import project_circle

    corners = aperture_arcs(project_circle(two.front, K), project_circle(two.back, K))[2]
    if len(corners) == 0:
        return np.ones(len(points), bool)
    return np.min(np.linalg.norm(points[:, None] - corners[None], axis=2), axis=1) > radius_px


def _thick_pose(und, K, r, t, sigma, radius_px):
    two = fit_two_rim_pose(und, K, r, t, sigma_px=sigma)
    used = _corner_mask(und, two, K, radius_px)
    if np.count_nonzero(used) < len(und):
        two = fit_two_rim_pose(und[used], K, r, t, two.front, sigma_px=sigma)
    return two, used


def _measure_blob(image, blob, hole, K, coeffs, r, t, method, detector, options):
    edges = subpixel_edges(image, blob, method=detector, **options)
    und = undistort_pixels(edges.xy, K, coeffs) if np.any(coeffs != 0) else edges.xy.copy()
    sigma = effective_sigma_px(edges)
    fit = fit_ellipse(und, method=method, sigma_px=sigma)
    cands = circle_pose(fit.conic, K, r)
    if t > 0:
        two, used = _thick_pose(und, K, r, t, sigma, support_radius_px(detector, options))
        selected = two.front
    else:
        two, used, selected = None, np.ones(len(und), bool), None
    return Measurement(hole, blob, edges, und, fit, cands, selected, two, used, sigma if sigma else np.nan)


def _edge_options(image, blobs, detector, thickness, edge_options):
    """The detector's options: for the moment detector the image's own blur
    (median of :func:`estimate.estimate_blur_px` over up to 5 holes) unless
    given, and local outside levels on a thick plate (the wall of the hole
    is lit)."""
    options = dict(edge_options or {})
    if detector == "moment":
        if "blur_px" not in options:
            blurs = []
            for b in blobs[:5]:
                try:
                    blurs.append(estimate_blur_px(image, b))
                except EstimateError:
                    continue
            options["blur_px"] = float(np.median(blurs)) if blurs else 0.0
        options.setdefault("local_outside", thickness > 0)
    return options


def measure(
    image,
    camera: CameraModel,
    plate: PlateModel,
    *,
    method: str = "geometric",
    detector: str = "moment",
    polarity: str = "bright",
    x_axis_px=(1.0, 0.0),
    compensate_distortion: bool = True,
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
    x_axis_px : (du, dv)
        Rough image direction of the plate's +x (:func:`estimate.identify_grid`);
        +u by default.
    compensate_distortion : bool
        Undistort the edge points with ``camera.dist_coeffs`` before fitting
        (the paper's order). False fits the distorted points (to show what
        compensation buys).
    edge_options : dict, optional
        Passed to the edge detector; by default the moment detector gets the
        image's measured blur and, on a thick plate, local outside levels.
    failures : list, optional
        If given, receives a :class:`MeasureFailure` for every detected blob
        the chain could not measure (otherwise the first failure raises).

    Returns
    -------
    list of Measurement
        Sorted by hole (row, col). ``selected`` is, on a thick plate, the
        two-rim pose; on a thin one with two or more holes, each hole's
        branch of the common normal (:func:`estimate.select_coplanar`); with
        one thin hole, None.

    Raises
    ------
    ImageError, FeatureNotFoundError
        From detection: an unusable image, no hole.
    InsufficientDataError
        No hole could be measured.
    """
    K, coeffs, r, t = _check_inputs(camera, plate)
    if not compensate_distortion:
        coeffs = np.zeros_like(coeffs)
    det: Detections = detect_holes(image, polarity=polarity, expected_count=int(plate.rows) * int(plate.cols))
    if len(det.blobs) >= 4 or min(plate.rows, plate.cols) == 1:
        ids = identify_grid(det, plate.rows, plate.cols, x_axis_px=x_axis_px).ids
    else:
        ids = np.full((len(det.blobs), 2), -1)
    options = _edge_options(image, det.blobs, detector, t, edge_options)
    out = []
    for blob, hole in zip(det.blobs, ids):
        try:
            out.append(_measure_blob(image, blob, (int(hole[0]), int(hole[1])), K, coeffs, r, t, method, detector,
                                     options))
        except EstimateError as exc:
            if failures is None:
                raise
            failures.append(MeasureFailure(blob, f"{type(exc).__name__}: {exc}"))
    if not out:
        raise InsufficientDataError("no hole could be measured")
    if t == 0 and len(out) >= 2:
        out = _select(out)
    out = [_with_covariance(m, K, r, failures) for m in out]
    return sorted(out, key=lambda m: m.hole)


def _select(ms: list[Measurement]) -> list[Measurement]:
    sel = select_coplanar([m.candidates for m in ms])
    return [replace(m, selected=c) for m, c in zip(ms, sel.circles)]


def _with_covariance(m: Measurement, K, r, failures) -> Measurement:
    """Attach the pose covariance; on a thin plate from a t = 0 pose fit started
    at the selected circle (the same maximum-likelihood estimate)."""
    two = m.two_rim
    if two is None and m.selected is not None and np.isfinite(m.sigma_px):
        try:
            two = fit_two_rim_pose(m.edges_undistorted, K, r, 0.0, m.selected, sigma_px=m.sigma_px)
        except EstimateError as exc:
            if failures is not None:
                failures.append(MeasureFailure(m.blob, f"covariance: {type(exc).__name__}: {exc}"))
            return m
        cc, nc = _pose_covariance(two)
        return replace(m, center_cov_mm2=cc, normal_cov=nc)
    if two is None:
        return m
    cc, nc = _pose_covariance(two)
    return replace(m, center_cov_mm2=cc, normal_cov=nc)


def plate_normal(measurements) -> PlateNormal:
    """The plate's common normal from its holes' selected normals, weighted by
    the inverse of each one's total angular variance (``trace(normal_cov)``;
    equal weights where unavailable); the holes' errors are independent, so
    its variance is ``1 / sum(1 / var_i)``.

    Raises
    ------
    InsufficientDataError
        No measurement has a selected circle.
    """
    ms = [m for m in measurements if m.selected is not None]
    if not ms:
        raise InsufficientDataError("no measurement has a selected pose")
    normals = np.array([m.selected.normal for m in ms])
    var = np.array([np.trace(m.normal_cov) for m in ms])
    w = 1.0 / var if np.all(np.isfinite(var) & (var > 0)) else np.ones(len(ms))
    n = (w[:, None] * normals).sum(0)
    n /= np.linalg.norm(n)
    sigma = float(np.rad2deg(np.sqrt(1.0 / w.sum()))) if np.all(np.isfinite(var)) else float("nan")
    return PlateNormal(n, sigma, len(ms))


__all__ = ["CameraModel", "PlateModel", "Measurement", "MeasureFailure", "PlateNormal", "measure", "plate_normal"]
