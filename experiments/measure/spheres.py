"""Balls measured in a user's image (``kind = "spheres"`` targets): each
ball's centre (camera frame, mm) with its uncertainty by term, in the same
fields as the holes' poses (:class:`experiments.measure.result.HolePose`),
less the normal a ball does not have.

The chain is :func:`estimate.measure_spheres` (limb edges, undistortion,
the maximum-likelihood outline fit of Section IV's cone); the terms:
``edge`` (the fit's covariance for the limb points' noise), ``calibration``
(the centre's sensitivity to the camera, through the calibration's
covariance) and ``edge_offset`` (zero: the limb detector models the ball's
own profile, so no offset is characterised; the notes say so).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import estimate

from ..errors import MeasureInputError
from .budget import TERMS
from .camera import CameraParameters
from .result import COMPONENTS, MeasureResult, RejectedBlob

#: What the notes say of the edge-offset term of a ball.
LIMB_OFFSET_NOTE = ("edge offset (Type B): none characterised for balls (the limb detector fits the ball's own "
                    "profile: shading, pixel box and blur); the term is zero")


@dataclass(frozen=True, eq=False)
class SpherePose:
    """One ball's centre: ``id``, ``radius_mm`` (the target's), ``center_mm``
    (camera frame), ``cov`` by term (:data:`COMPONENTS`, (3, 3), mm^2), the
    paper's closed form (eq. 56) from the fitted outline ellipse for
    comparison, the outline fit's ``chi2_per_dof`` and ``n_points``."""

    id: str
    radius_mm: float
    center_mm: np.ndarray
    cov: dict
    closed_form_center_mm: np.ndarray
    chi2_per_dof: float
    n_points: int
    rejected: str | None = None

    @property
    def center_cov_mm2(self) -> np.ndarray:
        """Total centre covariance (3, 3), mm^2."""
        return self.cov["total"]

    def u_center_mm(self, term: str = "total") -> np.ndarray:
        """Standard uncertainties (3,) of the centre's x, y, z (mm) in ``term``."""
        return np.sqrt(np.maximum(np.diag(self.cov[term]), 0.0))

    def to_dict(self) -> dict:
        """The ball's entry of the JSON: the holes' centre fields, with
        ``normal`` None."""
        return {"id": self.id, "kind": "sphere", "radius_mm": self.radius_mm, "center_mm": self.center_mm.tolist(),
                "normal": None, "center_cov_mm2": self.center_cov_mm2.tolist(),
                "u_center_mm": {t: self.u_center_mm(t).tolist() for t in COMPONENTS},
                "closed_form_center_mm": self.closed_form_center_mm.tolist(),
                "chi2_per_dof": self.chi2_per_dof, "n_points": self.n_points, "rejected": self.rejected}

    def csv_row(self) -> dict:
        """The ball's CSV row (the holes' centre columns)."""
        row = {"id": self.id, "kind": "sphere", "radius_mm": self.radius_mm}
        row.update(zip(("cx_mm", "cy_mm", "cz_mm"), self.center_mm))
        for t in COMPONENTS:
            row.update(zip((f"u_cx_mm_{t}", f"u_cy_mm_{t}", f"u_cz_mm_{t}"), self.u_center_mm(t)))
        row.update(chi2_per_dof=self.chi2_per_dof, n_points=self.n_points, rejected=self.rejected or "")
        return row


def sphere_pose(m: "estimate.SphereMeasurement", params: CameraParameters, calibration_term: bool) -> SpherePose:
    """The reported centre of one measured ball (module docstring)."""
    cal = (m.calibration_cov_mm2(params.names, params.covariance) if calibration_term and not params.exact
           else np.zeros((3, 3)))
    cov = {"edge": np.asarray(m.center_cov_mm2, float), "calibration": cal, "edge_offset": np.zeros((3, 3))}
    cov["total"] = sum(cov[t] for t in TERMS)
    return SpherePose(m.id, float(m.target.radius_mm), np.asarray(m.center_mm, float), cov,
                      np.asarray(m.closed_form.center, float), float(m.outline_fit.chi2_per_dof),
                      int(m.outline_fit.n_points))


def measure_sphere_image(img: np.ndarray, params: CameraParameters, target: "estimate.SphereSet", *,
                         calibration_term: bool = True) -> MeasureResult:
    """Every ball of ``target`` in ``img`` (:func:`estimate.measure_spheres`)
    as a :class:`MeasureResult` whose ``spheres`` hold the centres (no holes,
    no plate). Raises :class:`MeasureInputError` when no ball is measured."""
    try:
        ms = estimate.measure_spheres(img, params.camera, target)
    except estimate.InvalidInputError as exc:
        raise MeasureInputError(f"cannot measure: {exc}") from exc
    except estimate.EstimateError as exc:
        raise MeasureInputError(f"nothing measured in the image: {type(exc).__name__}: {exc}") from exc
    balls = [sphere_pose(m, params, calibration_term) for m in ms]
    rejected = [RejectedBlob(tuple(float(x) for x in f.blob.centroid), float(f.blob.area_px), f.reason)
                for f in ms.failures]
    notes = [LIMB_OFFSET_NOTE]
    if params.exact:
        notes.append(f"{params.source}: the calibration term is zero, the uncertainties cover the edge noise only")
    elif not calibration_term:
        notes.append("calibration term switched off: the uncertainties leave out the calibration's covariance")
    if ms.missing:
        notes.append(f"balls of the target not found in the image: {', '.join(ms.missing)}")
    settings = {"detector": "limb", "calibration_term": calibration_term,
                "calibration_covariance": params.source, "calibration_parameters": list(params.names)}
    return MeasureResult([], None, rejected, notes, params.camera, None, ms, settings, balls)


__all__ = ["SpherePose", "sphere_pose", "measure_sphere_image", "LIMB_OFFSET_NOTE"]
