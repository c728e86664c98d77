"""A user's image, calibration and target in; every hole's 3-D pose with the
uncertainty a metrologist reports out: :func:`measure_image`.

The chain is :func:`estimate.measure` (detection, identification, subpixel
edges, undistortion, fits, the robust plate-level choices of
:mod:`estimate.chain.consensus`). Each reported pose then carries three
uncertainty terms and their sum (:mod:`.budget`): the edge noise, the
calibration's covariance propagated through the chain, and the edge
detector's offset (Type B, :mod:`.offset_prior`); the plate's pose gets the
covariance of all of them, correlations across holes included
(:mod:`.plate`). Where one image cannot choose a hole's branch (a target of
one circle, or fewer than two usable holes) both branches are reported and
the result says so. The edge term is checked against the plate's own
consistency, and scaled to the holes' scatter about the plate's common
normal and known layout (:mod:`.consistency`). A rejected hole's pose is kept for inspection, its
edge term scaled by its own fit residual (over its edge noise); it takes no
part in the plate's pose. Optionally each pose's emcee posterior from its
edge points (:mod:`.posterior`).
"""

from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np

import estimate

from ..errors import MeasureInputError
from ..section_vb import EdgeOffset
from .budget import COMPONENTS_SHARED, PoseBudget, pose_budget
from .camera import CameraParameters
from .consistency import NO_SCALE, edge_scale
from .inputs import as_image, camera_parameters, check_image_size, read_target
from .offset_prior import default_edge_offset
from .plate import plate_pose
from .points import HolePoints
from .posterior import hole_posterior
from .result import COMPONENTS, HolePose, MeasureResult, RejectedBlob
from .spheres import measure_sphere_image

#: The note of a pose whose branch one image cannot choose.
BRANCH_NOTE = ("one image of this circle cannot choose between the two branches of its pose (Safaee-Rad et al. "
               "1992, eq. 31): both are reported, as branch 0 and 1; a prior on the normal (--posterior with "
               "--prior-normal) or a second view decides")


def _reported(ms, thickness_mm: float, K, dist) -> list[tuple]:
    """(measurement, branch, HolePoints, fit, value Circle) of every pose to
    report: the chosen one per hole, or both branches where no choice was
    made (module docstring)."""
    usable = [m for m in ms if m.rejected is None and m.selected is not None]
    choose = len(usable) >= 2
    out = []
    for m in ms:
        if m.selected is not None and choose:
            hp, fit = HolePoints.of_measurement(m, thickness_mm, m.selected, K, dist)
            out.append((m, None, hp, fit, m.selected))
            continue
        # both branches: each closed-form branch, refitted (a thick plate's closed form is biased)
        for b, c in enumerate(_branches(m)):
            try:
                hp, fit = HolePoints.of_measurement(m, thickness_mm, c, K, dist)
            except estimate.EstimateError:
                continue
            out.append((m, b, hp, fit, c if c is m.selected else fit.front))
    return out


def _branches(m) -> list:
    """The two branches of a hole: its selected pose first where it has one
    (a thick plate's two-rim fit), then the closed-form branch farther from it."""
    if m.selected is None:
        return list(m.candidates)
    other = min(m.candidates, key=lambda c: float(c.normal @ m.selected.normal))
    return [m.selected, other]


def _lever_mm(target) -> float:
    return float(getattr(target, "pitch_x_mm", 0.0) or 4.0 * float(np.max(target.hole_radii())))


def _likely_ids(ms, target, points) -> list:
    """The target hole each unmeasured blob most likely is: the measured
    holes' centroids map the target frame onto the image (a homography with
    four or more, an affine map with three); a blob takes the nearest hole
    not measured within a third of the nearest-neighbour spacing."""
    ids = [m.hole for m in ms if target.contains(m.hole)]
    if len(ids) < 3 or not points:
        return [None] * len(points)
    src = target.hole_centers(ids)[:, :2].astype(np.float32)
    dst = np.array([ms[k].blob.centroid for k in range(len(ms)) if target.contains(ms[k].hole)], np.float32)
    allxy = target.hole_centers()[:, :2].astype(np.float32)
    if len(ids) >= 4:
        H, _ = cv2.findHomography(src, dst, 0)
        pred = cv2.perspectiveTransform(allxy[None], H)[0] if H is not None else None
    else:
        A = cv2.getAffineTransform(src[:3], dst[:3])
        pred = allxy @ A[:, :2].T + A[:, 2]
    if pred is None:
        return [None] * len(points)
    d = np.linalg.norm(dst[:, None] - dst[None], axis=2)
    np.fill_diagonal(d, np.inf)
    gate = float(np.median(d.min(axis=1))) / 3.0
    free = [k for k, lab in enumerate(target.labels) if lab not in ids]
    out = []
    for p in points:
        if not free:
            out.append(None)
            continue
        dist = np.linalg.norm(pred[free] - np.asarray(p), axis=1)
        j = int(np.argmin(dist))
        out.append(target.labels[free[j]] if dist[j] < gate else None)
    return out


#: Blobs detection left out are reported when their area is within this
#: band of the measured holes' median: a hole cut by the border or merged with
#: its neighbour, not the lit background around the plate or a noise speck.
REPORTED_AREA_BAND = (0.1, 4.0)


def _rejected_blobs(ms, target) -> list[RejectedBlob]:
    det = ms.detections
    med = float(np.median([m.blob.area_px for m in ms]))
    lo, hi = REPORTED_AREA_BAND
    items = [(r.centroid, r.area_px, f"detection: {r.reason}") for r in (det.rejected if det is not None else ())
             if lo * med <= r.area_px <= hi * med]
    items += [(f.blob.centroid, f.blob.area_px, f"measurement: {f.reason}") for f in ms.failures
              if not f.reason.startswith("covariance")]
    ids = _likely_ids(ms, target, [c for c, _, _ in items])
    return [RejectedBlob((float(c[0]), float(c[1])), float(a), why, i) for (c, a, why), i in zip(items, ids)]


def _offset_prior(edge_offset, detector: str, thickness_mm: float) -> EdgeOffset | None:
    if isinstance(edge_offset, EdgeOffset) or edge_offset is None:
        return edge_offset
    if edge_offset == "default":
        offset = default_edge_offset(detector, thickness_mm)
        if offset is None:
            raise MeasureInputError(f"no characterised edge offset for the {detector!r} detector: give edge_offset")
        return offset
    raise MeasureInputError(f"edge_offset must be 'default', None or an EdgeOffset, got {edge_offset!r}")


def measure_image(image, calibration, target, *, x_axis_px: Sequence[float] = (1.0, 0.0),
                  detector: str = "moment", edge_offset="default", calibration_term: bool = True,
                  posterior: bool = False, prior_normal: Sequence[float] | None = None,
                  prior_sd_deg: float | None = None, edge_check: bool = True, seed: int | None = 0,
                  posterior_options: dict | None = None) -> MeasureResult:
    """Measure every hole of a target in one image, with each pose's whole
    first-order uncertainty.

    Parameters
    ----------
    image : (H, W) array or path
        The sensor image as the lens formed it (distorted): 8- or 16-bit
        integers or floating point (:func:`.inputs.read_image` for a file).
    calibration : calib.Calibration, path, estimate.Camera or CameraParameters
        The camera: a calibration (its covariance propagated), a calibration
        file (the JSON of ``circlepose calibrate`` or an OpenCV YAML,
        :meth:`calib.Calibration.load`), a camera taken as exact, or a
        :class:`.camera.CameraParameters`.
    target : Target, CircleTarget, path or dict
        What the image shows, in its own frame (:func:`estimate.read_target`).
    x_axis_px : (du, dv)
        Rough image direction of the target's +x (it decides a symmetric
        layout's orientation; :func:`estimate.identify_grid`).
    detector : {"moment", "gradient"}
        The edge detector.
    edge_offset : "default", EdgeOffset or None
        The detector's offset for the Type B term: the characterised one
        (:data:`.offset_prior.EDGE_OFFSETS`), another, or None (left out).
    calibration_term : bool
        Propagate the calibration's covariance (False: leave it out, to see
        what the edge noise alone would claim).
    posterior : bool
        Also run each pose's emcee posterior (:mod:`.posterior`; thin plates).
    edge_check : bool
        Scale the edge term to the plate's own consistency: its holes'
        scatter about their common normal and known layout (:mod:`.consistency`).
    prior_normal, prior_sd_deg
        A prior on the plate's normal (camera frame, towards the camera) and
        its angular sd (deg) for the posterior's branch weights.
    seed : int, optional
        The posterior's seed.
    posterior_options : dict, optional
        More keyword arguments of :func:`uncertainty.posterior` (e.g.
        ``max_steps``, ``n_walkers``).

    Returns
    -------
    MeasureResult

    Raises
    ------
    MeasureInputError
        A bad or unreadable input, an image of another size than the
        calibration's, or nothing measurable in the image.
    """
    img = as_image(image)
    params: CameraParameters = camera_parameters(calibration)
    tgt = read_target(target)
    check_image_size(img, params.camera)
    if isinstance(tgt, estimate.SphereSet):
        return measure_sphere_image(img, params, tgt, calibration_term=calibration_term)
    offset = _offset_prior(edge_offset, detector, tgt.thickness_mm)
    try:
        ms = estimate.measure(img, params.camera, tgt, x_axis_px=tuple(float(v) for v in x_axis_px),
                              detector=detector)
    except estimate.InvalidInputError as exc:
        raise MeasureInputError(f"cannot measure: {exc}") from exc
    except estimate.EstimateError as exc:
        raise MeasureInputError(f"nothing measured in the image: {type(exc).__name__}: {exc}") from exc
    K, dist = params.camera.K, params.camera.dist_coeffs
    t = tgt.thickness_mm
    reported = _reported(ms, t, K, dist)
    if not reported:
        raise MeasureInputError("nothing measured in the image: no hole's pose could be fitted")
    values = np.concatenate([np.r_[v.center, v.normal] for _, _, _, _, v in reported])
    edge = np.array([estimate.joint_pose_covariance(fit, m, K) for m, _, _, fit, _ in reported])
    scale = NO_SCALE
    if edge_check:
        use = [i for i, (m, b, _, _, _) in enumerate(reported) if b is None and m.rejected is None]
        scale = edge_scale(tgt.hole_centers([reported[i][0].hole for i in use]),
                           values.reshape(-1, 6)[use], edge[use])
        edge = np.array([scale.apply(c) for c in edge])
    # a rejected hole's points do not follow the model: its edge term at least from its own residual
    for i, (m, _, _, fit, _) in enumerate(reported):
        if m.rejected is not None and np.isfinite(m.sigma_px) and m.sigma_px > 0:
            edge[i] *= max(1.0, (float(fit.rms_px) / float(m.sigma_px)) ** 2)
    budget: PoseBudget = pose_budget([hp for _, _, hp, _, _ in reported], values, edge, params, offset,
                                     calibration_term)
    holes = []
    for i, (m, b, hp, fit, v) in enumerate(reported):
        note = m.branch_note if b is None else BRANCH_NOTE
        holes.append(HolePose(m.hole, b, np.asarray(v.center, float), np.asarray(v.normal, float),
                              {name: budget.block(i, name) for name in COMPONENTS}, m.rejected, note,
                              float(fit.rms_px), float(m.sigma_px), int(len(hp.points_px))))
    if posterior:
        holes = [hole_posterior(h, hp, K, dist, budget.block(i, COMPONENTS_SHARED[0]) +
                                budget.block(i, COMPONENTS_SHARED[1]), prior_normal, prior_sd_deg, seed,
                                posterior_options)
                 for i, (h, (_, _, hp, _, _)) in enumerate(zip(holes, reported))]
    use = [i for i, h in enumerate(holes) if h.branch is None and h.rejected is None]
    plate = None
    if len(use) >= 2:
        idx = np.concatenate([np.arange(6 * i, 6 * i + 6) for i in use])
        plate = plate_pose([holes[i].id for i in use], tgt, values[idx], budget.total[np.ix_(idx, idx)],
                           _lever_mm(tgt))
    notes = chain_notes(ms) + _notes(params, holes, offset, calibration_term, plate, scale)
    settings = {"x_axis_px": [float(v) for v in x_axis_px], "detector": detector,
                "edge_offset": None if offset is None else offset.to_dict(), "calibration_term": calibration_term,
                "posterior": posterior, "prior_normal": None if prior_normal is None else list(prior_normal),
                "prior_sd_deg": prior_sd_deg, "calibration_covariance": params.source,
                "calibration_parameters": list(params.names), "edge_check": edge_check,
                "edge_consistency": scale.to_dict()}
    return MeasureResult(holes, plate, _rejected_blobs(ms, tgt), notes, params.camera, budget, ms, settings)


def chain_notes(ms) -> list[str]:
    """The measuring chain's fallbacks (``estimate.Measurements.notes``, each
    hole's ``notes``), one sentence each; a hole's undetermined branch is
    left out (both branches are then reported, with their own covariances)."""
    own = [f"hole {m.hole}: {n}" for m in ms for n in getattr(m, "notes", ())  # balls have none
           if not n.startswith("covariance undetermined: no selected pose")]
    return [f"chain: {n}" for n in getattr(ms, "notes", [])] + own


def _notes(params, holes, offset, calibration_term, plate, scale) -> list[str]:
    notes = []
    if scale.center != 1 or scale.normal != 1:
        notes.append(f"edge term scaled by the plate's own consistency (Birge ratio squared): centres x "
                     f"{scale.center:.2f} (chi2 {scale.center_chi2:.1f} / {scale.center_nu}), normals x "
                     f"{scale.normal:.2f} (chi2 {scale.normal_chi2:.1f} / {scale.normal_nu})")
    if params.exact:
        notes.append(f"{params.source}: the calibration term is zero, the uncertainties cover the edge noise "
                     "and the edge offset only")
    elif not calibration_term:
        notes.append("calibration term switched off: the uncertainties leave out the calibration's covariance")
    if offset is None:
        notes.append("edge offset (Type B) left out")
    else:
        notes.append("edge offset (Type B): the detector's characterised offset, through this measurement only "
                     f"(u_B = {offset.u_type_b_px[0]:.3f} px front arc, {offset.u_type_b_px[1]:.3f} px back arc)")
    if any(h.branch is not None for h in holes):
        notes.append(BRANCH_NOTE)
    rejected = [h for h in holes if h.rejected is not None]
    if rejected:
        notes.append(f"{len(rejected)} hole(s) left out of the plate's choices and pose: "
                     + "; ".join(f"{h.id}: {h.rejected}" for h in rejected))
    if plate is None and not any(h.branch is not None for h in holes):
        notes.append("no plate pose: fewer than two usable holes")
    return notes


__all__ = ["measure_image", "chain_notes", "BRANCH_NOTE"]
