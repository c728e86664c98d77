"""The two-view chain: two images along the optical axis in, holes of unknown radius out (III-B-2).

The camera moves by a known ``h`` along its own +z axis between the two
frames (the paper's stage). Per hole of the plate (identified in both frames
by the plate's grid):

edges in each frame (the measuring chain's detection, grid identification,
subpixel edges and lens-distortion compensation) -> an ellipse per frame ->
the closed form of Section III-B-2 with the paper's rule for the acceptable
root, made explicit for noisy data (:func:`acceptable_root`) -> the
maximum-likelihood refinement on both frames' points
(:func:`estimate.chain.two_view_fit.fit_two_views`; on a thick plate with
both rims of the aperture, and the edges detected again on the fitted rims'
images) -> the radius, centre and normal with their covariance from the
edge noise, the stage's displacement uncertainty and the camera's
calibration.

The acceptable root on noisy data. Each frame's ellipse gives two candidate
normals; the common normal is the pair that agrees (Section V-A-2, step 4).
Eq. 48 then gives four roots ``r = -h N_z / (s2 p2 - s1 p1)``, of which the
paper accepts the real, positive one whose plane distances ``z''_1 = s1 p1 r``
and ``z''_2 = s2 p2 r`` have the same sign (and so put the circle in front of
the camera, on one side of its plane, in both frames). On exact data one
pair agrees exactly and one root passes. With noise:

* a pair "agrees" when its normals' angle is within the noise: the
  chi-square of the angle under both frames' normal covariances (first order
  from the ellipse fits) below :data:`NORMAL_CHI2`; near a face-on view
  both pairs may agree;
* the same-sign root is positive only if the circle grows in the image as
  the camera approaches (``p2 < p1`` for ``h > 0``); noise of the size of
  ``|p2 - p1|`` can reverse that, and then **no** root is acceptable:
  :class:`estimate.NoAcceptableSolutionError`, naming both roots;
* when both pairs agree and both give an acceptable root, the roots are
  compared: radii within :data:`ROOT_AGREEMENT_SIGMAS` of each other are one
  solution (the result is flagged ``"branches_agree"`` and keeps both), else
  **both** are acceptable and the chain raises
  :class:`estimate.AmbiguousSolutionError` (no silent pick);
* a root that is acceptable but whose ``|p2 - p1|`` is within
  :data:`WEAK_ROOT_SIGMAS` of its noise is flagged ``"weak"``: its radius
  is not resolved (relative sd above ``1 / WEAK_ROOT_SIGMAS``).

The plate's hole radius (``Target.hole_radius_mm``) is not used: it is what
the chain measures. Frames and units: ``docs/conventions.md``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from ..edges.options import DetectorOptions
from ..edges.points import EdgePoints
from ..edges.subpixel import subpixel_edges
from ..errors import AmbiguousSolutionError, EstimateError, InsufficientDataError, InvalidInputError, \
    NoAcceptableSolutionError
from ..fit.ellipse import EllipseFit, fit_ellipse
from ..forward.camera import Camera
from ..forward.conic import Conic
from ..forward.geometry import Circle
from ..forward.target import Target
from ..solver.coplanar import select_coplanar
from ..solver.position import circle_poses
from ..validate import nonnegative_scalar
from .camera_sensitivity import CAMERA_PARAMETERS, camera_covariance, implicit_camera_jacobian
from .detect import Blob, detect_holes
from .edge_noise import edge_noise
from .grid import identify_grid
from .recipe import RIM_PASSES, corner_mask, image_edge_options, rim_images, support_radius_px, undistort_edges
from .results import MeasureFailure, effective_sigma_px
from .two_view_fit import TwoViewFit, fit_two_views

#: The flags of a :class:`RootDecision`.
AMBIGUITY_FLAGS = (None, "weak", "branches_agree")
#: Chi-square (2 dof) below which two frames' candidate normals agree (p = 0.001).
NORMAL_CHI2 = 13.8
#: Two acceptable roots whose radii differ by less than this many sds are one solution.
ROOT_AGREEMENT_SIGMAS = 3.0
#: An acceptable root whose ``|p2 - p1|`` is below this many sds is flagged weak.
WEAK_ROOT_SIGMAS = 3.0
#: Steps of the numerical derivatives of the closed form in the ellipse's
#: parameters (px for the centre and axes, rad for the angle).
_ELLIPSE_STEPS = np.array([1e-4, 1e-4, 1e-4, 1e-4, 1e-6])


# -- the closed form and its acceptable root ------------------------------------------
class RootCandidate(NamedTuple):
    """One root of eq. 48: the frames' branches ``(i, j)``, their normals'
    angle (deg) and its chi-square, the signs ``s1, s2``, the radius (mm),
    the sd of ``p2 - p1`` relative to it, whether the paper's rule accepts
    it, and why not."""

    branches: tuple[int, int]
    angle_deg: float
    normal_chi2: float
    s1: int
    s2: int
    radius_mm: float
    significance: float
    acceptable: bool
    reason: str


@dataclass(frozen=True)
class RootDecision:
    """The acceptable root of eq. 48 on noisy data (module docstring):
    ``circle`` (view 1's frame, radius included) and its relative radius sd
    ``radius_rel_sd`` from the ellipses' noise, ``flag`` (None, ``"weak"``
    or ``"branches_agree"``), every candidate examined, and ``alternatives``:
    the acceptable circles (two when the branches agree, in the order of
    their normals' agreement; ``circle`` is the first unless
    :meth:`choose` picked another), with ``chosen_by`` saying how."""

    circle: Circle
    radius_rel_sd: float
    flag: str | None
    candidates: tuple[RootCandidate, ...]
    alternatives: tuple[Circle, ...] = ()
    chosen_by: str = "the only acceptable root"

    def choose(self, normal: np.ndarray, why: str) -> "RootDecision":
        """The alternative whose normal is nearest ``normal`` (a plate's common
        normal), recorded as chosen ``why``."""
        pick = max(self.alternatives, key=lambda c: abs(float(c.normal @ normal)))
        return dataclasses.replace(self, circle=pick, chosen_by=why)


def _ellipse_params(fit: EllipseFit) -> np.ndarray:
    return np.asarray(tuple(fit.ellipse), dtype=np.float64)


def _unit_poses(params: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    poses = circle_poses(Conic.from_ellipse(*params), K, 1.0)
    return poses.normals[0], poses.centers[0]


def _pose_jacobians(params: np.ndarray, K: np.ndarray):
    """Unit-radius normals and centres (2, 3) of both branches and their
    derivatives in the ellipse's five parameters (2, 3, 5) each, the
    branches followed by their normals."""
    n0, c0 = _unit_poses(params, K)
    dn, dc = np.zeros((2, 3, 5)), np.zeros((2, 3, 5))
    for k, h in enumerate(_ELLIPSE_STEPS):
        out = []
        for sgn in (1.0, -1.0):
            p = params.copy()
            p[k] += sgn * h
            n, c = _unit_poses(p, K)
            order = [int(np.argmax(np.abs(n @ n0[b]))) for b in (0, 1)]
            n, c = n[order], c[order]
            n = n * np.sign(np.sum(n * n0, axis=1))[:, None]
            out.append((n, c))
        dn[:, :, k] = (out[0][0] - out[1][0]) / (2 * h)
        dc[:, :, k] = (out[0][1] - out[1][1]) / (2 * h)
    return n0, c0, dn, dc


def _finite_cov(fit: EllipseFit) -> np.ndarray:
    """The ellipse fit's covariance with the undefined angle of a circle
    (infinite variance, zero derivative) left out."""
    C = np.asarray(fit.covariance, dtype=np.float64)
    return np.where(np.isfinite(C), C, 0.0)


def decide_roots(candidates: Sequence[RootCandidate]) -> list[RootCandidate]:
    """The acceptable candidates, in the order of their normals' agreement
    (the rule of the module docstring).

    Raises
    ------
    NoAcceptableSolutionError
        None is acceptable (the message names the roots examined).
    AmbiguousSolutionError
        Two are, with radii that differ by more than
        :data:`ROOT_AGREEMENT_SIGMAS` of their noise.
    """
    ok = [c for c in candidates if c.acceptable]
    if not ok:
        agreeing = [c for c in candidates if c.normal_chi2 <= NORMAL_CHI2]
        what = "no pair of the frames' normals agrees" if not agreeing else "no root of eq. 48 is acceptable"
        detail = "; ".join(f"branches {c.branches}: r = {c.radius_mm:.4g} mm ({c.reason})"
                           for c in (agreeing or candidates) if c.s1 == c.s2)
        raise NoAcceptableSolutionError(f"{what}: {detail}")
    ok = sorted(ok, key=lambda c: c.normal_chi2)
    for other in ok[1:]:
        ra, rb = ok[0].radius_mm, other.radius_mm
        sda, sdb = ra / ok[0].significance, rb / other.significance
        if abs(ra - rb) > ROOT_AGREEMENT_SIGMAS * np.hypot(sda, sdb):
            raise AmbiguousSolutionError(
                f"both roots are acceptable: r = {ra:.4g} mm (branches {ok[0].branches}) and r = {rb:.4g} mm "
                f"(branches {other.branches}) differ by {abs(ra - rb) / np.hypot(sda, sdb):.1f} sd; both pairs of "
                f"normals agree within the noise (chi2 {ok[0].normal_chi2:.2f}, {other.normal_chi2:.2f})")
    return ok


def acceptable_root(fit1: EllipseFit, fit2: EllipseFit, K, h_mm: float) -> RootDecision:
    """The paper's acceptable root of eq. 48 from two frames' ellipse fits,
    with the noise-aware rule of the module docstring.

    Raises
    ------
    NoAcceptableSolutionError
        No pair of normals agrees, or no root is acceptable.
    AmbiguousSolutionError
        Two roots with different radii are both acceptable.
    """
    h = float(h_mm)
    if h == 0 or not np.isfinite(h):
        raise InvalidInputError(f"h must be finite and non-zero: the camera must move between the frames, got {h_mm}")
    K = np.asarray(K, dtype=np.float64)
    e1, e2 = _ellipse_params(fit1), _ellipse_params(fit2)
    C1, C2 = _finite_cov(fit1), _finite_cov(fit2)
    n1, c1, dn1, dc1 = _pose_jacobians(e1, K)
    n2, c2, dn2, dc2 = _pose_jacobians(e2, K)
    cands = []
    for i in (0, 1):
        for j in (0, 1):
            sgn = 1.0 if n1[i] @ n2[j] >= 0 else -1.0
            cos = min(abs(float(n1[i] @ n2[j])), 1.0)
            angle = float(np.arccos(cos))
            var = np.trace(dn1[i] @ C1 @ dn1[i].T) + np.trace(dn2[j] @ C2 @ dn2[j].T)
            chi2 = 2.0 * angle**2 / var if var > 0 else (0.0 if angle < 1e-9 else np.inf)
            N = n1[i] + sgn * n2[j]
            N /= np.linalg.norm(N)
            z1, z2 = float(N @ c1[i]), float(N @ c2[j])  # plane distances per unit radius
            s1, s2 = int(np.sign(z1)), int(np.sign(z2))
            p1, p2 = abs(z1), abs(z2)
            g1 = s1 * (N @ dc1[i])  # d p1 / d ellipse 1
            g2 = s2 * (N @ dc2[j])
            sd = float(np.sqrt(g1 @ C1 @ g1 + g2 @ C2 @ g2))
            dp = p2 - p1
            signif = abs(dp) / sd if sd > 0 else np.inf
            agree = chi2 <= NORMAL_CHI2
            # the four roots of eq. 48; only the frames' own signs put the circle in front of the camera
            for t1 in (1, -1):
                for t2 in (1, -1):
                    den = t2 * p2 - t1 * p1
                    r = -h * N[2] / den if den != 0 else np.inf
                    if not agree:
                        why = f"the frames' normals differ by {np.rad2deg(angle):.3f} deg (chi2 {chi2:.1f})"
                    elif t1 != t2:
                        why = "z''_1 and z''_2 of opposite signs"
                    elif (t1, t2) != (s1, s2):
                        why = "puts the circle behind the camera"
                    elif not (np.isfinite(r) and r > 0):
                        why = f"not positive (p2 - p1 = {dp:.3g} +- {sd:.2g} per mm of radius)"
                    else:
                        why = ""
                    cands.append(RootCandidate((i, j), float(np.rad2deg(angle)), float(chi2), t1, t2, float(r),
                                               float(signif), why == "", why))
    ok = decide_roots(cands)
    circles = []
    for c in ok:
        i, j = c.branches
        N = n1[i] + (1.0 if n1[i] @ n2[j] >= 0 else -1.0) * n2[j]
        circles.append(Circle(c.radius_mm * c1[i], N / np.linalg.norm(N), c.radius_mm))
    flag = "branches_agree" if len(ok) > 1 else None
    if ok[0].significance < WEAK_ROOT_SIGMAS:
        flag = "weak"
    chosen = "the only acceptable root" if len(ok) == 1 else "the closer agreement of the frames' normals"
    return RootDecision(circles[0], 1.0 / ok[0].significance, flag, tuple(cands), tuple(circles), chosen)


# -- one frame's holes -------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FrameHole:
    """One hole in one frame: its blob, edges (distorted px), undistorted
    points and the ellipse through them."""

    blob: Blob
    edges: EdgePoints
    points: np.ndarray
    fit: EllipseFit


def frame_holes(image, camera: Camera, plate: Target, detector: str = "gradient",
                edge_options: "DetectorOptions | Mapping | None" = None, x_axis_px=(1.0, 0.0),
                failures: list | None = None) -> dict[tuple[int, int], FrameHole]:
    """Every identified hole of one frame, by (row, col): the measuring
    chain's detection, grid, edges, undistortion and a geometric ellipse fit
    (the hole's radius is not used)."""
    det = detect_holes(image, polarity=plate.polarity, expected_count=plate.n_holes)
    ids = identify_grid(det, plate.rows, plate.cols, x_axis_px=x_axis_px).ids
    options = image_edge_options(image, det.blobs, detector, plate.thickness_mm, edge_options)
    out = {}
    for blob, hid in zip(det.blobs, ids):
        if hid[0] < 0:
            continue
        try:
            edges = subpixel_edges(image, blob, detector, options)
            und = undistort_edges(edges, camera.K, camera.dist_coeffs)
            fit = fit_ellipse(und, method="geometric", sigma_px=effective_sigma_px(edges))
        except EstimateError as exc:
            if failures is not None:
                failures.append(MeasureFailure(blob, f"{type(exc).__name__}: {exc}"))
            continue
        out[(int(hid[0]), int(hid[1]))] = FrameHole(blob, edges, und, fit)
    return out


# -- the measurement ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TwoViewMeasurement:
    """One hole through the two-view chain.

    ``hole`` (row, col); ``frames`` the hole in each frame; ``root`` the
    closed form's decision (:class:`RootDecision`); ``fit`` the two-frame
    maximum-likelihood fit (None when not refined); ``circle`` the result
    (view 1's camera frame, mm): the fit's front rim, or the closed form's
    circle; ``cov_edge``, ``cov_stage`` (6, 6) over ``(c, alpha, beta, r)``
    from the edge noise and the stage's displacement sd ``sigma_h_mm``;
    ``camera_jacobian`` (6, P) the parameters' sensitivity to the camera's
    parameters ``camera_names``.
    """

    hole: tuple[int, int]
    frames: tuple[FrameHole, FrameHole]
    root: RootDecision
    fit: TwoViewFit | None
    circle: Circle
    cov_edge: np.ndarray
    cov_stage: np.ndarray
    sigma_h_mm: float
    camera_jacobian: np.ndarray | None = None
    camera_names: tuple[str, ...] = CAMERA_PARAMETERS

    @property
    def radius_mm(self) -> float:
        return self.circle.radius

    @property
    def flag(self) -> str | None:
        return self.root.flag

    def calibration_cov(self, parameter_names: Sequence[str] | None = None,
                        covariance: np.ndarray | None = None) -> np.ndarray:
        """Covariance (6, 6) of ``(c, alpha, beta, r)`` from a calibration's
        covariance over ``parameter_names`` (zeros without one)."""
        if parameter_names is None or covariance is None or self.camera_jacobian is None:
            return np.zeros((6, 6))
        return camera_covariance(self.camera_jacobian, self.camera_names, parameter_names, covariance)

    def radius_sd_mm(self, parameter_names=None, covariance=None) -> dict[str, float]:
        """The radius's standard uncertainty (mm) by component: edge, stage, calibration, total."""
        cal = self.calibration_cov(parameter_names, covariance)
        parts = {"edge": self.cov_edge[5, 5], "stage": self.cov_stage[5, 5], "calibration": cal[5, 5]}
        parts["total"] = sum(parts.values())
        return {k: float(np.sqrt(v)) for k, v in parts.items()}

    def to_dict(self, parameter_names=None, covariance=None) -> dict:
        """The fields a hole's measurement carries (id, center_mm,
        center_cov_mm2, standard uncertainties by component), plus the
        radius, its uncertainties and the root's flag."""
        cal = self.calibration_cov(parameter_names, covariance)
        total = self.cov_edge + self.cov_stage + cal
        comps = {"edge": self.cov_edge, "stage": self.cov_stage, "calibration": cal, "total": total}
        return {
            "id": list(self.hole), "kind": "two_view_hole", "center_mm": self.circle.center.tolist(),
            "normal": self.circle.normal.tolist(), "radius_mm": self.radius_mm,
            "center_cov_mm2": total[:3, :3].tolist(),
            "u_mm": {k: np.sqrt(np.diag(v)[:3]).tolist() for k, v in comps.items()},
            "u_radius_mm": self.radius_sd_mm(parameter_names, covariance),
            "closed_form_radius_mm": self.root.circle.radius, "flag": self.flag,
        }


class TwoViewMeasurements(list):
    """The holes measured in both frames (a list of
    :class:`TwoViewMeasurement` sorted by hole), with ``failures``: a
    :class:`MeasureFailure` per hole the chain could not measure, whose
    reason names the typed error (``NoAcceptableSolutionError``,
    ``AmbiguousSolutionError``, ...)."""

    def __init__(self, measurements=(), failures=()):
        super().__init__(measurements)
        self.failures: list[MeasureFailure] = list(failures)


def _frame_noise(frame: FrameHole):
    return edge_noise(frame.edges)


def _rim_refit(images, holes, camera, plate, detector, options, fit: TwoViewFit, h):
    """On a thick plate: each frame's edges again on the fitted rims' images,
    the aperture's corners dropped, and the fit again."""
    frames = []
    for k, (image, fh) in enumerate(zip(images, holes)):
        shift = np.array([0.0, 0.0, h if k else 0.0])
        front = Circle(fit.circle.center - shift, fit.circle.normal, fit.circle.radius)
        back = Circle(fit.back.center - shift, fit.back.normal, fit.back.radius)
        rims = rim_images(front, back, camera.K, camera.dist_coeffs)
        edges = subpixel_edges(image, fh.blob, detector, options, rims=rims)
        keep = corner_mask(edges.xy, rims, support_radius_px(detector, options))
        edges = _subset(edges, keep)
        und = undistort_edges(edges, camera.K, camera.dist_coeffs)
        frames.append(FrameHole(fh.blob, edges, und, fh.fit))
    return frames


def _subset(edges: EdgePoints, keep: np.ndarray) -> EdgePoints:
    def cut(a):
        return None if a is None else np.asarray(a)[keep]

    return EdgePoints(edges.xy[keep], edges.normals[keep], edges.sigma_px[keep], edges.method, edges.levels,
                      cut(edges.bias_correction_px), edges.n_rejected, edges.profile_sigma_px,
                      edges.points_per_independent, cut(edges.common_gain_px), edges.common_sigma)


def _two_frame_fit(frames, camera, h, t, start):
    (s1, g1), (s2, g2) = _frame_noise(frames[0]), _frame_noise(frames[1])
    return fit_two_views(frames[0].points, frames[1].points, camera.K, h, start, t, s1, s2, g1, g2)


def measure_two_views(
    image1,
    image2,
    camera: Camera,
    plate: Target,
    h_mm: float,
    *,
    sigma_h_mm: float = 0.0,
    detector: str = "gradient",
    edge_options: "DetectorOptions | Mapping[str, Any] | None" = None,
    refine: bool = True,
    rim_passes: int = RIM_PASSES,
    camera_jacobian: bool = True,
    x_axis_px=(1.0, 0.0),
    strict: bool = False,
) -> TwoViewMeasurements:
    """Radius and pose of every hole of a plate from two frames along the optical axis.

    Parameters
    ----------
    image1, image2 : (H, W) arrays
        The frames before and after the camera moved by ``h_mm`` along its
        own +z axis (towards the plate for ``h_mm > 0``).
    camera : Camera
    plate : Target
        The plate (grid and thickness; its hole radius is not used).
    h_mm : float
        The stage's displacement (mm), and ``sigma_h_mm`` its standard uncertainty.
    detector, edge_options
        The edge detector of :func:`estimate.subpixel_edges` and its options.
    refine : bool
        Refine the closed form on both frames' points (the maximum-likelihood
        fit); on a thick plate the refinement uses both rims, and the rims'
        radius is returned.
    rim_passes : int
        On a thick plate, detections on the fitted rims' images after the first.
    camera_jacobian : bool
        Compute the result's sensitivity to the camera's parameters.
    strict : bool
        Raise the first hole's failure instead of recording it.

    Returns
    -------
    TwoViewMeasurements

    Raises
    ------
    InsufficientDataError
        No hole could be measured in both frames.
    """
    camera, plate = Camera.from_spec(camera), Target.from_spec(plate)
    h = float(h_mm)
    if h == 0 or not np.isfinite(h):
        raise InvalidInputError(f"h_mm must be finite and non-zero, got {h_mm!r}")
    sigma_h = nonnegative_scalar(sigma_h_mm, "sigma_h_mm")
    t = plate.thickness_mm
    failed: list[MeasureFailure] = []
    images = (image1, image2)
    holes = [frame_holes(im, camera, plate, detector, edge_options, x_axis_px, failed) for im in images]
    options = image_edge_options(image1, [fh.blob for fh in holes[0].values()], detector, t, edge_options)
    roots = {}
    for hid in sorted(set(holes[0]) & set(holes[1])):
        try:
            roots[hid] = acceptable_root(holes[0][hid].fit, holes[1][hid].fit, camera.K, h)
        except EstimateError as exc:
            if strict:
                raise
            failed.append(MeasureFailure(holes[0][hid].blob, f"hole {hid}: {type(exc).__name__}: {exc}"))
    roots = _plate_branches(roots)
    out = []
    for hid, root in roots.items():
        frames = (holes[0][hid], holes[1][hid])
        try:
            out.append(_measure_hole(hid, images, frames, root, camera, plate, h, sigma_h, detector, options, refine,
                                     rim_passes, camera_jacobian))
        except EstimateError as exc:
            if strict:
                raise
            failed.append(MeasureFailure(frames[0].blob, f"hole {hid}: {type(exc).__name__}: {exc}"))
    if not out:
        raise InsufficientDataError("no hole could be measured in both frames"
                                    + (f": {failed[0].reason}" if failed else ""))
    return TwoViewMeasurements(out, failed)


def _plate_branches(roots: dict) -> dict:
    """Holes whose two branches both explain the frames (``"branches_agree"``)
    take the branch that shares the plate's common normal: the coplanar
    choice of the paper's Section V-B (:func:`estimate.select_coplanar`) over
    every hole's acceptable circles (a hole with one keeps it)."""
    if len(roots) < 2 or all(len(r.alternatives) == 1 for r in roots.values()):
        return roots
    ids = list(roots)
    pairs = [tuple(roots[h].alternatives[:2]) * (2 if len(roots[h].alternatives) == 1 else 1) for h in ids]
    sel = select_coplanar([p[:2] for p in pairs])
    return {hid: (r.choose(sel.common_normal, "the plate's common normal (coplanar choice over its holes)")
                  if len(r.alternatives) > 1 else r) for hid, r in zip(ids, (roots[h] for h in ids))}


def _measure_hole(hid, images, frames, root, camera, plate, h, sigma_h, detector, options, refine, rim_passes,
                  want_jacobian) -> TwoViewMeasurement:
    t = plate.thickness_mm
    if not refine:
        rel = root.radius_rel_sd
        cov = np.zeros((6, 6))
        cov[5, 5] = (rel * root.circle.radius) ** 2
        stage = np.zeros((6, 6))
        stage[5, 5] = (root.circle.radius * sigma_h / abs(h)) ** 2  # r is proportional to h
        return TwoViewMeasurement(hid, tuple(frames), root, None, root.circle, cov, stage, sigma_h)
    fit = _two_frame_fit(frames, camera, h, t, root.circle)
    if t > 0:
        for _ in range(rim_passes):
            frames = tuple(_rim_refit(images, frames, camera, plate, detector, options, fit, h))
            fit = _two_frame_fit(frames, camera, h, t, fit.circle)
    dh = fit.stage_jacobian()
    jac = None
    if want_jacobian:
        def residuals(perturbed: Camera) -> np.ndarray:
            pts = [undistort_edges(f.edges, perturbed.K, perturbed.dist_coeffs) for f in frames]
            return fit.residuals_at(pts[0], pts[1], perturbed.K)

        jac = implicit_camera_jacobian(residuals, fit.whitened_jacobian, camera)
    return TwoViewMeasurement(hid, tuple(frames), root, fit, fit.circle, fit.covariance,
                              np.outer(dh, dh) * sigma_h**2, sigma_h, jac)


__all__ = ["AMBIGUITY_FLAGS", "RootCandidate", "RootDecision", "acceptable_root", "decide_roots", "FrameHole", "frame_holes", "TwoViewMeasurement",
           "TwoViewMeasurements", "measure_two_views", "NORMAL_CHI2", "ROOT_AGREEMENT_SIGMAS", "WEAK_ROOT_SIGMAS"]
