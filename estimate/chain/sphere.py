"""The sphere chain: an image in, the centres of balls of known radius out (Section IV).

A ball's outline is an ellipse in the image, the conic of its enveloping
cone (the paper's eqs. 52-56). Per ball:

detect it (:func:`estimate.detect_holes`: a dark silhouette on a back light,
or a lit ball on a dark field; the polarity from the image's border by
default) -> subpixel edges of its limb (:func:`estimate.limb_edges`, the
profile a ball's outline makes; the step detectors of
:func:`estimate.subpixel_edges` on request) -> lens-distortion compensation
of the edge points (the paper's order) -> a general ellipse fit
(:func:`estimate.fit_ellipse`) and the closed form
(:func:`estimate.sphere_center`) as the start -> the three-parameter
maximum-likelihood fit of the centre (:func:`fit_sphere_outline`) with its
covariance from the edge noise (the points' own and their common part) ->
the centre's sensitivity to the camera's parameters, for a calibration's
covariance (:mod:`estimate.chain.camera_sensitivity`).

A ball is identified by the order of the target's balls: one ball per
target entry, matched to the blobs by the projection of an approximate
centre where the entry gives one, else by the blobs' image u (left to
right). :meth:`SphereMeasurement.to_dict` writes the fields a hole's
measurement carries (id, center_mm, center_cov_mm2, standard
uncertainties by component: edge, calibration, total). Frames and units:
``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from skimage.filters import threshold_otsu

from ..edges.limb import LimbOptions, limb_edges, limb_options
from ..edges.points import EdgePoints
from ..edges.subpixel import subpixel_edges
from ..errors import EstimateError, InsufficientDataError, InvalidInputError
from ..fit.ellipse import EllipseFit, fit_ellipse
from ..forward.camera import Camera
from ..forward.distortion import undistort_pixels
from ..forward.geometry import Sphere
from ..forward.projection import project_points
from ..forward.target import SphereSet, SphereTarget
from ..solver.sphere import sphere_center
from ..validate import as_image
from .camera_sensitivity import CAMERA_PARAMETERS, camera_covariance, implicit_camera_jacobian
from .detect import Blob, detect_holes
from .results import MeasureFailure
from .edge_noise import edge_noise, noise_whitening
from .sphere_fit import SphereFit, fit_sphere_outline, outline_distances

#: Edge detectors of :func:`measure_spheres`.
SPHERE_DETECTORS = ("limb", "gradient", "moment")


@dataclass(frozen=True, eq=False)
class SphereMeasurement:
    """One ball through the chain.

    ``target`` the ball it was matched to; ``blob``; ``edges`` as detected
    (distorted pixels) and ``edges_undistorted`` (pinhole pixels); ``fit`` a
    general ellipse through the undistorted points; ``closed_form`` the
    paper's sphere from that ellipse (eq. 56); ``sphere`` the
    maximum-likelihood sphere (:func:`fit_sphere_outline`) and
    ``center_cov_mm2`` its covariance from the edge noise (camera frame,
    mm^2); ``outline_fit`` the whole fit; ``camera_jacobian`` (3, P) the
    centre's sensitivity to the camera parameters ``camera_names`` (mm per
    unit), for :meth:`calibration_cov_mm2`.
    """

    target: SphereTarget
    blob: Blob
    edges: EdgePoints
    edges_undistorted: np.ndarray
    fit: EllipseFit
    closed_form: Sphere
    sphere: Sphere
    center_cov_mm2: np.ndarray
    outline_fit: SphereFit
    camera_jacobian: np.ndarray | None = None
    camera_names: tuple[str, ...] = CAMERA_PARAMETERS

    @property
    def id(self) -> str:
        return self.target.id

    @property
    def center_mm(self) -> np.ndarray:
        return self.sphere.center

    @property
    def sigma_center_mm(self) -> np.ndarray:
        """Standard uncertainties (3,) of the centre from the edge noise (mm)."""
        return np.sqrt(np.diag(self.center_cov_mm2))

    def calibration_cov_mm2(self, parameter_names: Sequence[str] | None = None,
                            covariance: np.ndarray | None = None) -> np.ndarray:
        """The centre's covariance (3, 3, mm^2) from a calibration's
        ``covariance`` over ``parameter_names`` (zeros without one)."""
        if parameter_names is None or covariance is None or self.camera_jacobian is None:
            return np.zeros((3, 3))
        return camera_covariance(self.camera_jacobian, self.camera_names, parameter_names, covariance)

    def to_dict(self, parameter_names: Sequence[str] | None = None, covariance: np.ndarray | None = None) -> dict:
        """The fields a hole's measurement carries: ``id``, ``center_mm``,
        ``center_cov_mm2`` (edge + calibration) and the standard
        uncertainties (mm) of x, y, z by component; plus the ball's radius,
        the closed form's centre and the fit's chi-square per degree of
        freedom."""
        cal = self.calibration_cov_mm2(parameter_names, covariance)
        total = self.center_cov_mm2 + cal
        return {
            "id": self.id, "kind": "sphere", "radius_mm": self.target.radius_mm,
            "center_mm": self.center_mm.tolist(), "center_cov_mm2": total.tolist(),
            "u_mm": {"edge": self.sigma_center_mm.tolist(), "calibration": np.sqrt(np.diag(cal)).tolist(),
                     "total": np.sqrt(np.diag(total)).tolist()},
            "closed_form_center_mm": self.closed_form.center.tolist(),
            "chi2_per_dof": self.outline_fit.chi2_per_dof, "n_points": self.outline_fit.n_points,
        }


class SphereMeasurements(list):
    """The balls of one image through the chain (a list of
    :class:`SphereMeasurement` in the target's order), with ``failures``:
    a :class:`MeasureFailure` for every detected blob the chain could not
    measure, and ``missing``: the ids of the target's balls not found."""

    def __init__(self, measurements=(), failures=(), missing=()):
        super().__init__(measurements)
        self.failures: list[MeasureFailure] = list(failures)
        self.missing: list[str] = list(missing)


def image_polarity(image) -> str:
    """``"dark"`` (balls darker than their field: silhouettes) when the
    image's border lies above its Otsu threshold, else ``"bright"``."""
    img = as_image(image)
    border = np.concatenate([img[0], img[-1], img[:, 0], img[:, -1]])
    return "dark" if np.median(border) > threshold_otsu(img) else "bright"


def _targets(spheres) -> list[SphereTarget]:
    if isinstance(spheres, SphereSet):
        return list(spheres.spheres)
    items = [spheres] if isinstance(spheres, (int, float, SphereTarget, Mapping)) else list(spheres)
    if not items:
        raise InvalidInputError("the target holds no sphere")
    targets = [SphereTarget.from_spec(s, i) for i, s in enumerate(items)]
    ids = [t.id for t in targets]
    if len(set(ids)) != len(ids):
        raise InvalidInputError(f"sphere ids must be unique, got {ids}")
    return targets


def _match(blobs: Sequence[Blob], targets: Sequence[SphereTarget], K: np.ndarray) -> list[tuple[SphereTarget, Blob]]:
    """Pairs (target, blob): by the projection of each target's approximate
    centre where all give one, else the blobs left to right in the target's order."""
    if all(t.approx_center_mm is not None for t in targets):
        uv = project_points(np.array([t.approx_center_mm for t in targets]), K)
        cents = np.array([b.centroid for b in blobs])
        pairs, free = [], set(range(len(blobs)))
        for i in np.argsort([np.min(np.linalg.norm(cents - p, axis=1)) for p in uv]):
            j = min(free, key=lambda k: np.linalg.norm(cents[k] - uv[i]), default=None)
            if j is not None:
                pairs.append((targets[i], blobs[j]))
                free.discard(j)
        return sorted(pairs, key=lambda p: targets.index(p[0]))
    order = sorted(blobs, key=lambda b: b.centroid[0])
    return list(zip(targets, order))


def sphere_edges(image, blob: Blob, detector: str = "limb", options=None) -> EdgePoints:
    """A ball's outline edge points (distorted pixels) with ``detector``:
    :func:`estimate.limb_edges` or a step detector of
    :func:`estimate.subpixel_edges`."""
    if detector not in SPHERE_DETECTORS:
        raise InvalidInputError(f"detector must be one of {SPHERE_DETECTORS}, got {detector!r}")
    if detector == "limb":
        return limb_edges(image, blob, options)
    return subpixel_edges(image, blob, detector, options)


def _undistort(xy: np.ndarray, camera: Camera) -> np.ndarray:
    return undistort_pixels(xy, camera.K, camera.dist_coeffs) if camera.distorts else xy.copy()


def measure_sphere(image, blob: Blob, camera: Camera, target: SphereTarget, *, detector: str = "limb",
                   edge_options=None, compensate_distortion: bool = True,
                   camera_jacobian: bool = True) -> SphereMeasurement:
    """One ball (``blob``) through the chain (module docstring)."""
    cam = camera if compensate_distortion else Camera(camera.K, np.zeros(5), camera.image_size)
    edges = sphere_edges(image, blob, detector, edge_options)
    und = _undistort(edges.xy, cam)
    sigma, gains = edge_noise(edges)
    fit = fit_ellipse(und, method="geometric", sigma_px=float(np.median(sigma)))
    r = target.radius_mm
    closed = sphere_center(fit.conic, cam.K, r)
    outline = fit_sphere_outline(und, cam.K, r, closed, sigma, gains)
    jac = None
    if camera_jacobian:
        W = noise_whitening(sigma, gains)
        c = outline.sphere.center

        def residuals(perturbed: Camera) -> np.ndarray:
            from_points = _undistort(edges.xy, perturbed)
            return W @ outline_distances(from_points, perturbed.K, r, c)[0]

        wJ = W @ outline_distances(und, cam.K, r, c)[1]
        jac = implicit_camera_jacobian(residuals, wJ, cam)
    return SphereMeasurement(target, blob, edges, und, fit, closed, outline.sphere, outline.covariance, outline, jac)


def measure_spheres(
    image,
    camera: Camera,
    spheres,
    *,
    polarity: str | None = None,
    detector: str = "limb",
    edge_options: "LimbOptions | Mapping | None" = None,
    compensate_distortion: bool = True,
    camera_jacobian: bool = True,
    strict: bool = False,
) -> SphereMeasurements:
    """Measure every ball of a target in one image.

    Parameters
    ----------
    image : (H, W) array
        The sensor image (distorted, as the lens forms it).
    camera : Camera
        The camera (:class:`estimate.Camera` or what
        :meth:`estimate.Camera.from_spec` reads).
    spheres : SphereSet, SphereTarget, dict, float or a sequence of them
        The target's balls (a bare number is a radius in mm; a
        :class:`estimate.SphereSet` is a ``kind = "spheres"`` target file's).
    polarity : {"dark", "bright"}, optional
        Dark silhouettes on a back light or bright balls on a dark field; by
        default the SphereSet's, else :func:`image_polarity`.
    detector : {"limb", "gradient", "moment"}
        The limb detector (:func:`estimate.limb_edges`) or a step detector.
    edge_options : optional
        The detector's options.
    compensate_distortion : bool
        Undistort the edge points before fitting (the paper's order).
    camera_jacobian : bool
        Compute each centre's sensitivity to the camera's parameters.
    strict : bool
        Raise the first ball's failure instead of recording it.

    Returns
    -------
    SphereMeasurements
        In the target's order, with ``failures`` and ``missing``.

    Raises
    ------
    ImageError, FeatureNotFoundError
        From detection: an unusable image, no ball.
    InsufficientDataError
        No ball could be measured.
    """
    camera = Camera.from_spec(camera)
    targets = _targets(spheres)
    if detector not in SPHERE_DETECTORS:
        raise InvalidInputError(f"detector must be one of {SPHERE_DETECTORS}, got {detector!r}")
    if polarity is None and isinstance(spheres, SphereSet):
        polarity = spheres.polarity
    polarity = image_polarity(image) if polarity is None else polarity
    if detector == "limb":
        edge_options = limb_options(edge_options)
    det = detect_holes(image, polarity=polarity, expected_count=len(targets))
    out, failed = [], []
    for target, blob in _match(det.blobs, targets, camera.K):
        try:
            out.append(measure_sphere(image, blob, camera, target, detector=detector, edge_options=edge_options,
                                      compensate_distortion=compensate_distortion, camera_jacobian=camera_jacobian))
        except EstimateError as exc:
            if strict:
                raise
            failed.append(MeasureFailure(blob, f"{target.id}: {type(exc).__name__}: {exc}"))
    if not out:
        raise InsufficientDataError("no sphere could be measured" + (f": {failed[0].reason}" if failed else ""))
    found = {m.id for m in out}
    missing = [t.id for t in targets if t.id not in found and not any(f.reason.startswith(f"{t.id}:") for f in failed)]
    return SphereMeasurements(out, failed, missing)


__all__ = ["SphereTarget", "SphereMeasurement", "SphereMeasurements", "measure_spheres", "measure_sphere",
           "sphere_edges", "image_polarity", "SPHERE_DETECTORS"]
