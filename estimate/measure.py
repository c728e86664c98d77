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
dropped and the pose refitted. Then the edges are detected again
(:data:`RIM_PASSES` times) with the fitted rims' images as the detector's
geometry (:class:`estimate.edges.RimPair`: each arc's own normal and
curvature, and for the moment detector the lit wall beside the back-rim arc
as its own grey level) and the pose refitted from the last pose.

Branch choice on a thick plate. Each hole's first two-rim fit is refined from
both closed-form branches; the smaller residual is not a safe choice (the
first pass's edges are biased by more than the branches' residuals differ:
on 160 x 120 px renders at 20 deg, 2-3 holes of 6 prefer the wrong one), so
the branches are chosen together by the plate's coplanarity
(:func:`estimate.select_coplanar`), and a hole still far from the other
holes' median normal after its rim passes is refitted from the plate's side
or rejected (``Measurement.branch_note``, ``Measurement.rejected``; see
:func:`_choose_thick_branches`).

Noise. Each hole's edge noise ``sigma_px`` is the median of the detector's
per-point estimates times ``sqrt(points_per_independent)``: the detectors'
neighbouring points share pixels (``EdgePoints.points_per_independent``), so
a fit that treats them as independent must inflate its variances by that
factor. The pose covariance (centre, and normal through two small rotations)
is the fit's ``s^2 (J^T J)^-1`` at that sigma (the two-rim Jacobian, which
for a thickness 0 is the single-ellipse pose's): the Cramer-Rao bound for
the measured edge noise, evaluated at the estimate; plus the noise common to
all points of a hole (the moment detector's grey-level estimates, which
shift all its points together along their normals and so move the radius
and the depth: ``EdgePoints.common_gain_px``,
:func:`estimate.two_rim.common_mode_covariance`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ._errors import EstimateError, InsufficientDataError, InvalidInputError
from ._validate import as_finite_array, as_intrinsics
from .aperture import aperture_arcs
from .coplanar import select_coplanar
from .detect import Blob, Detections, detect_holes
from .distortion import distort_pixels, undistort_pixels
from .edges import EdgePoints, RimPair, fit_coarse_ellipse, subpixel_edges
from .edges_gradient import estimate_blur_px
from .fit import EllipseFit, fit_ellipse
from .geometry import Circle
from .grid import identify_grid
from .position import circle_pose
from .two_rim import TwoRimFit, common_mode_covariance, fit_two_rim_pose


#: Detector passes on a thick plate that take their geometry from the previous
#: pose fit's rims (:class:`estimate.edges.RimPair`).
RIM_PASSES = 2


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
    first-order covariances of ``selected`` (NaN where not available);
    ``branch_note`` says why a thick hole's branch is not the one its own
    residual preferred (coplanarity with the other holes), None otherwise;
    ``rejected`` says why a hole's normal disagrees with the plate's even
    after refitting from the plate's branch (its ``selected`` is kept for
    inspection; :func:`plate_normal` leaves it out), None otherwise.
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
    branch_note: str | None = None
    rejected: str | None = None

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


def _pose_covariance(two: TwoRimFit, m: "Measurement | None" = None, K=None) -> tuple[np.ndarray, np.ndarray]:
    """Centre (3, 3) and normal (3, 3) covariances from a two-rim fit's
    parameters (c, alpha, beta): dn = alpha u + beta v. With the measurement
    ``m`` (whose ``used`` points the fit took), plus the detector's
    common-mode grey-level noise (:func:`estimate.two_rim.common_mode_covariance`;
    the gains are along the distorted image's normals, which the
    undistortion turns by far less than a degree across one hole)."""
    cov = two.covariance
    gains = None if m is None else m.edges.common_gain_px
    if gains is not None and np.any(m.edges.common_sigma > 0):
        cov = cov + common_mode_covariance(two, m.edges_undistorted[m.used], K, gains[m.used], m.edges.common_sigma)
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


def _thick_pose(und, K, r, t, sigma, radius_px, initial=None):
    two = fit_two_rim_pose(und, K, r, t, initial, sigma_px=sigma)
    used = _corner_mask(und, two, K, radius_px)
    if np.count_nonzero(used) < len(und):
        two = fit_two_rim_pose(und[used], K, r, t, two.front, sigma_px=sigma)
    return two, used


def distorted_rims(two: TwoRimFit, K: np.ndarray, coeffs: np.ndarray) -> RimPair:
    """The images of a two-rim fit's front and back rims in the distorted image:
    each rim's exact pinhole conic, sampled and distorted, then fitted by one
    ellipse (the distortion across one hole is nearly affine; the detectors
    take only local normals and curvatures from it)."""
    from .projection import project_circle

    rims = []
    for circle in (two.front, two.back):
        pts = project_circle(circle, K).boundary_points(720)
        rims.append(fit_coarse_ellipse(distort_pixels(pts, K, coeffs) if np.any(coeffs != 0) else pts))
    return RimPair(*rims)


def _undistort(edges: EdgePoints, K, coeffs) -> np.ndarray:
    return undistort_pixels(edges.xy, K, coeffs) if np.any(coeffs != 0) else edges.xy.copy()


def _both_branches(und, K, r, t, sigma, radius_px, cands):
    """The two-rim fit refined from each closed-form branch of the single
    ellipse (``cands``), the smaller residual first with the other in its
    ``other_branch``. Each is refined explicitly from its own branch: from
    the algebraic fit's branches (:func:`fit_two_rim_pose` without a start)
    one may fail to converge at steep tilts and leave no alternative."""
    fits, errors = [], []
    for c in cands[:1] if cands[0] == cands[1] else cands:
        try:
            fits.append(_thick_pose(und, K, r, t, sigma, radius_px, c))
        except EstimateError as exc:
            errors.append(exc)
    if not fits:
        raise errors[0]
    fits.sort(key=lambda f: f[0].rms_px)
    (two, used), other = fits[0], (fits[1][0] if len(fits) > 1 else None)
    if other is not None:
        two = replace(two, other_branch=other.front, other_branch_rms_px=other.rms_px)
    return two, used


def _first_fit(image, blob, hole, K, coeffs, r, t, method, detector, options):
    """Edges, single ellipse and both closed-form poses of one blob; on a thick
    plate also the first two-rim fit (both branches refined, the smaller
    residual first: :func:`estimate.two_rim.fit_two_rim_pose`)."""
    edges = subpixel_edges(image, blob, method=detector, **options)
    und = _undistort(edges, K, coeffs)
    sigma = effective_sigma_px(edges)
    fit = fit_ellipse(und, method=method, sigma_px=sigma)
    cands = circle_pose(fit.conic, K, r)
    if t > 0:
        two, used = _both_branches(und, K, r, t, sigma, support_radius_px(detector, options), cands)
        selected = two.front
    else:
        two, used, selected = None, np.ones(len(und), bool), None
    return Measurement(hole, blob, edges, und, fit, cands, selected, two, used, sigma if sigma else np.nan)


def _rim_passes(m, image, K, coeffs, r, t, detector, options, start: Circle) -> Measurement:
    """Look again with the rims' own local geometry (:class:`RimPair`), then
    refit, :data:`RIM_PASSES` times from ``start``; the second time with rims
    free of the first pass's curvature and wall biases."""
    radius_px = support_radius_px(detector, options)
    edges, und = m.edges, m.edges_undistorted
    sigma = m.sigma_px if np.isfinite(m.sigma_px) else None  # noise-free: the residual's
    two, used = _thick_pose(und, K, r, t, sigma, radius_px, start)
    for _ in range(RIM_PASSES):
        edges = subpixel_edges(image, m.blob, method=detector, rims=distorted_rims(two, K, coeffs), **options)
        und = _undistort(edges, K, coeffs)
        sigma = effective_sigma_px(edges)
        two, used = _thick_pose(und, K, r, t, sigma, radius_px, two.front)
    return replace(m, edges=edges, edges_undistorted=und, selected=two.front, two_rim=two, used=used,
                   sigma_px=sigma if sigma else np.nan)


def _branch_pairs(ms: list[Measurement]) -> list[tuple[Circle, Circle]]:
    """Each thick hole's two refined branches, the better-fitting first."""
    return [(m.two_rim.front, m.two_rim.other_branch) for m in ms]


def _robust_plate_normal(ms: list[Measurement]) -> np.ndarray:
    """Component-wise median of the selected normals, renormalised: one wrong
    branch among several holes cannot move it far (a mean could)."""
    n = np.median(np.array([m.selected.normal for m in ms]), axis=0)
    return n / np.linalg.norm(n)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.rad2deg(np.arccos(np.clip(a @ b, -1.0, 1.0))))


def _choose_thick_branches(ms, image, K, coeffs, r, t, detector, options, failures):
    """The coplanar choice of branch on a thick plate, then the rim passes.

    Each hole's own choice (the branch with the smaller two-rim residual)
    fails on a thick plate where the first pass's edges are biased (one
    ellipse's geometry across the corners, the lit wall) by more than the
    residual difference between the branches: then the wrong branch's back
    rim absorbs the bias. All holes of the plate share one normal, so the
    branches are chosen together (:func:`estimate.select_coplanar` over the
    two refined branches of each hole); a hole whose plate branch is not its
    own best is refitted from that branch and reported in
    ``Measurement.branch_note``. After the rim passes a hole whose normal is
    still more than :data:`OUTLIER_SIGMAS` of its sigmas (and
    :data:`OUTLIER_MIN_DEG`) from the plate's median normal is refitted from
    the closed-form branch nearest the plate normal; if that does not bring
    it within the limit, or fits much worse, it is kept, flagged in
    ``Measurement.rejected`` and left out of :func:`plate_normal`.
    """
    # Only holes with both branches vote: one with a single branch would drag
    # the choice to its side whichever that is (the plate's wrong branches are
    # nearly parallel too); its own branch is then tested as an outlier below.
    pick = np.zeros(len(ms), int)
    both = np.array([m.two_rim.other_branch is not None for m in ms], bool)
    if np.count_nonzero(both) >= 2:
        pick[both] = select_coplanar(_branch_pairs([m for m, b in zip(ms, both) if b])).branches
    out, first = [], []
    for m, b in zip(ms, pick):
        note = None
        start = m.two_rim.front
        if b == 1 and m.two_rim.other_branch is not None:
            start = m.two_rim.other_branch
            note = (f"branch re-assigned by coplanarity: own best fit {m.two_rim.rms_px:.4f} px rms, "
                    f"plate's branch {m.two_rim.other_branch_rms_px:.4f} px rms, "
                    f"{_angle_deg(m.two_rim.front.normal, start.normal):.1f} deg apart")
        try:
            out.append(replace(_rim_passes(m, image, K, coeffs, r, t, detector, options, start), branch_note=note))
            first.append(m)
        except EstimateError as exc:
            if failures is None:
                raise
            failures.append(MeasureFailure(m.blob, f"{type(exc).__name__}: {exc}"))
    if len(out) < 3:
        return out  # a median of two cannot tell which one is off
    return [_check_outlier(m, m0, out, image, K, coeffs, r, t, detector, options) for m, m0 in zip(out, first)]


#: A hole's normal farther than this many of its own sigmas from the plate's
#: median normal (and than :data:`OUTLIER_MIN_DEG`) is an outlier.
OUTLIER_SIGMAS = 6.0
#: Absolute floor of the outlier test (deg): the wrong branch lies about twice
#: the tilt away, far beyond it at the tilts where the branches differ; the
#: floor keeps an edge bias of a few tenths of a degree from triggering it.
OUTLIER_MIN_DEG = 2.0
#: The refitted branch is accepted when its residual is at most this factor
#: times the original's.
OUTLIER_RMS_FACTOR = 3.0


def _outlier_limit_deg(m: Measurement) -> float:
    s = m.two_rim.sigma_normal_deg if m.two_rim is not None else np.nan
    return max(OUTLIER_SIGMAS * s, OUTLIER_MIN_DEG) if np.isfinite(s) else OUTLIER_MIN_DEG


def _check_outlier(m, m0, ms, image, K, coeffs, r, t, detector, options) -> Measurement:
    """``m`` after its rim passes, ``m0`` its first pass (whose edges do not
    depend on the branch chosen), ``ms`` all holes."""
    others = [o for o in ms if o is not m]
    ref = _robust_plate_normal(others)
    off = _angle_deg(m.selected.normal, ref)
    limit = _outlier_limit_deg(m)
    if off <= limit:
        return m
    # The single ellipse's closed-form branch nearest the plate, from the first
    # pass's edges (the rim passes' edges follow the rejected pose's rims).
    start = max(m0.candidates, key=lambda c: c.normal @ ref)
    try:
        new = _rim_passes(m0, image, K, coeffs, r, t, detector, options, start)
    except EstimateError as exc:
        new, why = None, f"{type(exc).__name__}: {exc}"
    else:
        new_off = _angle_deg(new.selected.normal, ref)
        why = f"refit from the plate's branch: {new_off:.2f} deg off, rms {new.two_rim.rms_px:.4f} px"
        if new_off <= _outlier_limit_deg(new) and new.two_rim.rms_px <= OUTLIER_RMS_FACTOR * m.two_rim.rms_px:
            note = (f"branch re-assigned as an outlier: {off:.2f} deg from the other holes' median normal "
                    f"(limit {limit:.2f}), rms {m.two_rim.rms_px:.4f} px; {why}")
            return replace(new, branch_note=note if m.branch_note is None else f"{m.branch_note}; {note}")
    reason = f"normal {off:.2f} deg from the other holes' median normal (limit {limit:.2f} deg); {why}"
    return replace(m, rejected=reason)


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
        two-rim pose on the plate's branch (``branch_note`` where that is not
        the hole's own best fit; ``rejected`` where the hole disagrees with
        the plate on either branch); on a thin one with two or more holes,
        each hole's branch of the common normal
        (:func:`estimate.select_coplanar`); with one thin hole, None.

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
            out.append(_first_fit(image, blob, (int(hole[0]), int(hole[1])), K, coeffs, r, t, method, detector,
                                  options))
        except EstimateError as exc:
            if failures is None:
                raise
            failures.append(MeasureFailure(blob, f"{type(exc).__name__}: {exc}"))
    if t > 0:
        out = _choose_thick_branches(out, image, K, coeffs, r, t, detector, options, failures)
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
        cc, nc = _pose_covariance(two, m, K)
        return replace(m, center_cov_mm2=cc, normal_cov=nc)
    if two is None:
        return m
    cc, nc = _pose_covariance(two, m, K)
    return replace(m, center_cov_mm2=cc, normal_cov=nc)


def plate_normal(measurements) -> PlateNormal:
    """The plate's common normal from its holes' selected normals (those not
    ``rejected``), weighted by
    the inverse of each one's total angular variance (``trace(normal_cov)``;
    equal weights where unavailable); the holes' errors are independent, so
    its variance is ``1 / sum(1 / var_i)``.

    Raises
    ------
    InsufficientDataError
        No measurement has a selected circle.
    """
    ms = [m for m in measurements if m.selected is not None and m.rejected is None]
    if not ms:
        raise InsufficientDataError("no measurement has a selected, unrejected pose")
    normals = np.array([m.selected.normal for m in ms])
    var = np.array([np.trace(m.normal_cov) for m in ms])
    w = 1.0 / var if np.all(np.isfinite(var) & (var > 0)) else np.ones(len(ms))
    n = (w[:, None] * normals).sum(0)
    n /= np.linalg.norm(n)
    sigma = float(np.rad2deg(np.sqrt(1.0 / w.sum()))) if np.all(np.isfinite(var)) else float("nan")
    return PlateNormal(n, sigma, len(ms))


__all__ = ["CameraModel", "PlateModel", "Measurement", "MeasureFailure", "PlateNormal", "measure", "plate_normal"]
