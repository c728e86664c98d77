"""The measuring chain, image in, circles out (Section V-B-1 of the paper).

detect the holes (:func:`estimate.detect_holes`) -> identify them on the
plate's grid (:func:`estimate.identify_grid`) -> subpixel edges of each
(:func:`estimate.subpixel_edges`) -> lens-distortion compensation of the
edge points (:func:`estimate.undistort_pixels`; the paper compensates the
edge points, not the image, before fitting) -> ellipse fit
(:func:`estimate.fit_ellipse`) -> both closed-form poses
(:func:`estimate.circle_pose`) -> the coplanar choice of branch across holes
(:func:`estimate.select_coplanar`). For a plate of thickness > 0 the pose of
each hole comes instead from the two-rim model
(:func:`estimate.fit_two_rim_pose`) on the undistorted points of its
visible aperture; the points whose detector support reaches a corner of the
aperture (where the two rims meet and neither detector's model holds) are
dropped and the pose refitted. Then the edges are detected again
(:data:`RIM_PASSES` times) with the fitted rims' images as the detector's
geometry (:class:`estimate.RimPair`: each arc's own normal and curvature,
and for the moment detector the lit wall beside the back-rim arc with its
own, local grey level and the face level outside the front rim:
:mod:`estimate.edges.moment.wall`) and the pose refitted from the last pose
(the thick plate's steps: :mod:`estimate.chain.thick`; the steps the
calibration shares: :mod:`estimate.chain.recipe`; the chain's outputs:
:mod:`estimate.chain.results`).

Branch choice on a thick plate. Each hole's first two-rim fit is refined from
both closed-form branches; the smaller residual is not a safe choice (the
first pass's edges are biased by more than the branches' residuals differ:
on 160 x 120 px renders at 20 deg, 2-3 holes of 6 prefer the wrong one), so
the branches are chosen together by the plate's coplanarity
(:func:`estimate.select_coplanar`), and a hole still far from the other
holes' median normal after its rim passes is refitted from the plate's side
or rejected (``Measurement.branch_note``, ``Measurement.rejected``; see
:func:`estimate.chain.thick.choose_thick_branches`).

Plate-level choices (:mod:`estimate.chain.consensus`). Before any branch is
chosen for the whole plate, holes whose fit residual, blob area or shape are
outliers against the plate's median (a dirty or half-covered hole) are
flagged ``rejected`` with the reason and take no part in the choice; a thin
plate's choice also drops a hole whose normal is far off the others'. A
target of one circle (or with fewer than two voting holes) leaves
``selected`` None on a thin plate: one image cannot choose its branch. An
image with many more blobs than the target has holes is refused. A
``kind = "circles"`` target (:class:`estimate.CircleTarget`) is identified
by its layout (:func:`estimate.chain.layout.identify_layout`), each hole
with its own radius.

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
:func:`estimate.common_mode_covariance`). Both are computed for the
points the pose fit actually used (``Measurement.used``: the corners'
neighbourhoods dropped), with each point's own noise model (on a thick
plate's back-rim arc the wall model's, whose local wall level adds its own
noise: :mod:`estimate.edges.moment.wall`).
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from typing import Any, Mapping

import numpy as np

from ..edges.options import DetectorOptions
from ..edges.subpixel import subpixel_edges
from ..errors import EstimateError, InsufficientDataError
from ..fit.ellipse import fit_ellipse
from ..forward.camera import Camera
from ..forward.target import CircleTarget, read_target
from ..solver.position import circle_pose
from ..thick.common_mode import common_mode_covariance
from ..thick.pose import TwoRimFit, two_rim_fit_at
from .consensus import check_blob_count, choose_thin_branches, plate_median_normal, refit_flagged, screen_holes
from .detect import MAX_AREA_RATIO, MIN_AREA_RATIO, Detections, detect_holes
from .grid import GridIdentification, identify_grid
from .layout import identify_layout
from .recipe import image_edge_options, support_radius_px, undistort_edges
from .results import MeasureFailure, Measurement, Measurements, PlateNormal, effective_sigma_px, with_sigma
from .thick import both_branches, choose_thick_branches


def joint_pose_covariance(two: TwoRimFit, m: "Measurement | None" = None, K=None) -> np.ndarray:
    """The joint covariance (6, 6) of a two-rim fit's centre (mm) and unit
    normal from its parameters (c, alpha, beta): dn = alpha u + beta v. With
    the measurement ``m`` (whose ``used`` points the fit took), plus the
    detector's common-mode grey-level noise
    (:func:`estimate.common_mode_covariance`; the gains are along the
    distorted image's normals, which the undistortion turns by far less than
    a degree across one hole)."""
    cov = two.covariance
    gains = None if m is None else m.edges.common_gain_px
    if gains is not None and np.any(m.edges.common_sigma > 0):
        cov = cov + common_mode_covariance(two, m.edges_undistorted[m.used], K, gains[m.used], m.edges.common_sigma)
    G = np.zeros((6, 5))
    G[:3, :3] = np.eye(3)
    G[3:, 3:5] = two.normal_basis.T
    return G @ cov[:5, :5] @ G.T


def pose_covariance(two: TwoRimFit, m: "Measurement | None" = None, K=None) -> tuple[np.ndarray, np.ndarray]:
    """Centre (3, 3, mm^2) and normal (3, 3, rad^2) covariances of a two-rim
    fit: the diagonal blocks of :func:`joint_pose_covariance`."""
    cov = joint_pose_covariance(two, m, K)
    return cov[:3, :3], cov[3:, 3:]


def _first_fit(image, blob, hole, K, coeffs, r, t, method, detector, options):
    """Edges, single ellipse and both closed-form poses of one blob; on a thick
    plate also the first two-rim fit (both branches refined, the smaller
    residual first: :func:`estimate.chain.thick.both_branches`)."""
    edges = subpixel_edges(image, blob, detector, options)
    und = undistort_edges(edges, K, coeffs)
    sigma = effective_sigma_px(edges)
    fit = fit_ellipse(und, method=method, sigma_px=sigma)
    cands = circle_pose(fit.conic, K, r)
    if t > 0:
        two, used = both_branches(und, K, r, t, sigma, support_radius_px(detector, options), cands)
        selected = two.front
    else:
        two, used, selected = None, np.ones(len(und), bool), None
    m = Measurement(hole, blob, edges, und, fit, cands, selected, two, used)
    return with_sigma(m, sigma, fit.rms_px if two is None else two.rms_px)


def measure(
    image,
    camera: Camera,
    plate,
    *,
    method: str = "geometric",
    detector: str = "moment",
    polarity: str | None = None,
    x_axis_px=(1.0, 0.0),
    compensate_distortion: bool = True,
    edge_options: "DetectorOptions | Mapping[str, Any] | None" = None,
    strict: bool = False,
    failures: list | None = None,
) -> Measurements:
    """Measure every hole of a plate in one image.

    Parameters
    ----------
    image : (H, W) array
        The sensor image (distorted, as the lens forms it).
    camera : Camera
        The camera (:class:`estimate.Camera`), or anything
        :meth:`estimate.Camera.from_spec` reads (``K``, ``dist_coeffs``).
    plate : Target or CircleTarget
        The plate (:class:`estimate.Target`, :class:`estimate.CircleTarget`),
        or anything :func:`estimate.read_target` reads.
    method : str
        Ellipse fit of :func:`estimate.fit_ellipse`.
    detector : {"moment", "gradient"}
        Edge detector of :func:`estimate.subpixel_edges`.
    polarity : {"bright", "dark"}, optional
        Bright holes on a dark plate (back-lit) or the reverse; by default
        the plate's (:attr:`estimate.Target.polarity`).
    x_axis_px : (du, dv)
        Rough image direction of the plate's +x (:func:`estimate.identify_grid`);
        +u by default.
    compensate_distortion : bool
        Undistort the edge points with ``camera.dist_coeffs`` before fitting
        (the paper's order). False fits the distorted points (to show what
        compensation buys).
    edge_options : MomentOptions, GradientOptions or dict, optional
        The edge detector's options; by default (and for the fields a dict
        leaves out) the moment detector gets the image's measured blur and,
        on a thick plate, local outside levels
        (:func:`estimate.chain.recipe.image_edge_options`).
    strict : bool
        Raise the first hole's failure instead of recording it in the
        result's ``failures``.
    failures : list, optional
        Deprecated: read the result's ``failures`` instead. If given, it is
        extended with them too.

    Returns
    -------
    Measurements
        A list of :class:`Measurement` sorted by hole (row, col; a circles
        target's in its order), with ``failures``: a :class:`MeasureFailure`
        for every detected blob the chain could not measure (and every hole
        whose covariance could not be computed), and ``detections``. Holes
        flagged by the plate-level screen are ``rejected`` with the reason
        (module docstring). ``selected`` is, on a thick plate, the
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
    FeatureNotFoundError
        Many more blobs than the target has holes (a wrong target).
    """
    if failures is not None:
        warnings.warn("measure(failures=...) is deprecated: read the result's .failures", DeprecationWarning,
                      stacklevel=2)
    camera, plate = Camera.from_spec(camera), read_target(plate)
    K, coeffs, t = camera.K, camera.dist_coeffs, plate.thickness_mm
    if not compensate_distortion:
        coeffs = np.zeros_like(coeffs)
    polarity = plate.polarity if polarity is None else polarity
    radii = plate.hole_radii()
    spread = float(radii.max() / radii.min()) ** 2  # holes of several sizes: their areas differ by that much
    det: Detections = detect_holes(image, polarity=polarity, expected_count=plate.n_holes,
                                   area_ratios=(MIN_AREA_RATIO / spread, MAX_AREA_RATIO * spread))
    check_blob_count(det, plate.n_holes)
    ids, failed, gid = _identify(det, plate, x_axis_px)
    notes: list[str] = []
    options = image_edge_options(image, det.blobs, detector, t, edge_options, notes=notes)
    out = []
    for blob, hole in zip(det.blobs, ids):
        if hole is None:
            continue
        try:
            out.append(_first_fit(image, blob, hole, K, coeffs, _radius(plate, hole), t, method, detector,
                                  options))
        except EstimateError as exc:
            if strict:
                raise
            failed.append(MeasureFailure(blob, f"{type(exc).__name__}: {exc}"))
    if not out:
        raise InsufficientDataError("no hole could be measured")
    flags = screen_holes(out)
    if t > 0:
        out = _choose_thick(out, flags, image, K, coeffs, t, detector, options, None if strict else failed)
    elif len(out) >= 2:
        out = choose_thin_branches(out, flags)
    else:
        out = [replace(m, rejected=f) for m, f in zip(out, flags)]
    if not out:
        raise InsufficientDataError("no hole could be measured")
    out = [_with_covariance(m, K, m.candidates[0].radius, failed) for m in out]
    if failures is not None:
        failures.extend(failed)
    order = {k: i for i, k in enumerate(plate.labels)}
    return Measurements(sorted(out, key=lambda m: order.get(m.hole, -1)), failed, det, gid, notes)


def _radius(plate, hole) -> float:
    return plate.radius_of(hole) if plate.contains(hole) else plate.hole_radius_mm


def _identify(det: Detections, plate, x_axis_px) -> tuple[list, list[MeasureFailure], GridIdentification | None]:
    """Each blob's hole id (None: not one of the target's; its failure
    recorded): a grid by :func:`estimate.identify_grid` ((-1, -1) where a
    blob is off the grid, measured all the same; its identification
    returned), a circles target by
    :func:`estimate.chain.layout.identify_layout` (no grid identification)."""
    if isinstance(plate, CircleTarget):
        lay = identify_layout(det, plate, x_axis_px=x_axis_px)
        why = dict(lay.unassigned)
        failed = [MeasureFailure(b, why.get(i, "not one of the target's circles"))
                  for i, (b, k) in enumerate(zip(det.blobs, lay.labels)) if k is None]
        return list(lay.labels), failed, None
    gid = None
    if len(det.blobs) >= 4 or min(plate.rows, plate.cols) == 1:
        gid = identify_grid(det, plate.rows, plate.cols, x_axis_px=x_axis_px)
        ids = gid.ids
    else:
        ids = np.full((len(det.blobs), 2), -1)
    return [(int(h[0]), int(h[1])) for h in ids], [], gid


def _choose_thick(out, flags, image, K, coeffs, t, detector, options, failed) -> list[Measurement]:
    """The thick plate's branches: the unflagged holes through
    :func:`estimate.chain.thick.choose_thick_branches` (one call per hole
    radius: it takes one), then each flagged hole refitted from the branch
    nearest their median normal and kept rejected
    (:func:`estimate.chain.consensus.refit_flagged`)."""
    groups: dict[float, list[Measurement]] = {}
    for m, f in zip(out, flags):
        if f is None:
            groups.setdefault(m.candidates[0].radius, []).append(m)
    chosen = []
    for r, ms in groups.items():
        chosen += choose_thick_branches(ms, image, K, coeffs, r, t, detector, options, failed)
    reference = plate_median_normal(chosen)
    return chosen + [refit_flagged(m, f, reference, image, K, coeffs, t, detector, options)
                     for m, f in zip(out, flags) if f is not None]


def _with_covariance(m: Measurement, K, r, failures) -> Measurement:
    """Attach the pose covariance; on a thin plate the t = 0 pose model's at
    the selected circle (the closed form on the geometric ellipse fit: its
    maximum-likelihood estimate, :func:`estimate.thick.pose.two_rim_fit_at`).
    Without a selected pose, or where the covariance fails, it stays None
    and the hole's ``notes`` say why."""
    two = m.two_rim
    if m.selected is None:
        return replace(m, notes=m.notes + ("covariance undetermined: no selected pose (one thin hole cannot "
                                           "choose its branch)",))
    if two is None:
        try:
            two = two_rim_fit_at(m.edges_undistorted, K, r, 0.0, m.selected, sigma_px=m.sigma_px)
        except EstimateError as exc:
            failures.append(MeasureFailure(m.blob, f"covariance: {type(exc).__name__}: {exc}"))
            return replace(m, notes=m.notes + (f"covariance undetermined: {type(exc).__name__}: {exc}",))
    cc, nc = pose_covariance(two, m, K)
    if not (np.all(np.isfinite(cc)) and np.all(np.isfinite(nc))):
        failures.append(MeasureFailure(m.blob, "covariance: not finite"))
        return replace(m, notes=m.notes + ("covariance undetermined: the first-order covariance is not finite",))
    return replace(m, center_cov_mm2=cc, normal_cov=nc)


def plate_normal(measurements) -> PlateNormal:
    """The plate's common normal from its holes' selected normals (those not
    ``rejected``), weighted by
    the inverse of each one's total angular variance (``trace(normal_cov)``;
    equal weights where unavailable); the holes' errors are independent, so
    its variance is ``1 / sum(1 / var_i)``.

    Holes whose covariance is undetermined (``normal_cov`` None) are left
    out: their weight is unknown.

    Raises
    ------
    InsufficientDataError
        No measurement has a selected circle with a positive covariance.
    """
    ms = [m for m in measurements if m.selected is not None and m.rejected is None]
    if not ms:
        raise InsufficientDataError("no measurement has a selected, unrejected pose")
    var = np.array([np.trace(m.normal_cov) if m.normal_cov is not None else np.nan for m in ms])
    ok = np.isfinite(var) & (var > 0)
    if not np.any(ok):
        raise InsufficientDataError(f"none of the {len(ms)} selected holes has a positive normal covariance")
    ms, w = [m for m, k in zip(ms, ok) if k], 1.0 / var[ok]
    normals = np.array([m.selected.normal for m in ms])
    n = (w[:, None] * normals).sum(0)
    n /= np.linalg.norm(n)
    return PlateNormal(n, float(np.rad2deg(np.sqrt(1.0 / w.sum()))), len(ms))


__all__ = ["measure", "plate_normal", "pose_covariance", "joint_pose_covariance"]
