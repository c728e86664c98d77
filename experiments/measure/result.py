"""What :func:`experiments.measure_image` returns for one image, and its
plain-data forms (the JSON and CSV of ``circlepose measure``).

Frames and units (``docs/conventions.md``): camera frame (x right, y down,
z forward, mm), unit normals towards the camera; the paper's angles
(alpha, beta, gamma) are those of the normal pointing into the plate
(Table I), in degrees; covariances in mm^2 (centre) and rad^2 (normal).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import uncertainty

from ..errors import UnknownFeatureError
from .budget import TERMS
from .plate import PlatePose

#: Format tag of the per-image JSON.
FORMAT = "circlepose.measurement/1"
#: Every uncertainty term of a pose, then their sum.
COMPONENTS = TERMS + ("total",)


def paper_angles_deg(normal_towards_camera: np.ndarray) -> np.ndarray:
    """The paper's (alpha, beta, gamma) in degrees: of the normal pointing
    into the plate."""
    return np.rad2deg(uncertainty.paper_angles(-np.asarray(normal_towards_camera, float)))


def angles_sd_deg(normal: np.ndarray, normal_cov: np.ndarray) -> np.ndarray:
    """First-order sd (deg) of (alpha, beta, gamma) from the normal's covariance."""
    m = -np.asarray(normal, float)
    J = np.diag(1.0 / np.sqrt(np.maximum(1.0 - m ** 2, 1e-300)))  # d arccos(-n) / d n
    return np.rad2deg(np.sqrt(np.maximum(np.diag(J @ normal_cov @ J.T), 0.0)))


@dataclass(frozen=True, eq=False)
class HolePose:
    """One reported pose of one hole.

    ``id``: (row, col) of a grid, or a circles target's id. ``branch``: None
    for the hole's chosen pose; 0 or 1 when the image cannot choose and both
    closed-form branches are reported. ``center_mm``, ``normal``; ``cov``:
    by term (:data:`COMPONENTS`), the (6, 6) joint covariance of (centre,
    normal); ``rejected``: None or why the hole was left out of the plate's
    choices and pose; ``branch_note``; ``fit_rms_px`` and ``sigma_px`` (the
    edge noise used); ``n_points``; ``posterior``: the emcee summary when
    asked for (``--posterior``).
    """

    id: object
    branch: int | None
    center_mm: np.ndarray
    normal: np.ndarray
    cov: dict
    rejected: str | None = None
    branch_note: str | None = None
    fit_rms_px: float = float("nan")
    sigma_px: float = float("nan")
    n_points: int = 0
    posterior: dict | None = None

    @property
    def center_cov_mm2(self) -> np.ndarray:
        """Total centre covariance (3, 3), mm^2."""
        return self.cov["total"][:3, :3]

    @property
    def normal_cov(self) -> np.ndarray:
        """Total normal covariance (3, 3), rad^2 (rank 2)."""
        return self.cov["total"][3:, 3:]

    def u_center_mm(self, term: str = "total") -> np.ndarray:
        """Standard uncertainties (3,) of the centre's x, y, z (mm) in ``term``."""
        return np.sqrt(np.maximum(np.diag(self.cov[term][:3, :3]), 0.0))

    def u_normal_deg(self, term: str = "total") -> float:
        """RMS angular standard uncertainty of the normal (deg) in ``term``."""
        return float(np.rad2deg(np.sqrt(max(np.trace(self.cov[term][3:, 3:]), 0.0))))

    @property
    def angles_deg(self) -> np.ndarray:
        return paper_angles_deg(self.normal)

    def to_dict(self) -> dict:
        """The hole's entry of the JSON (plain data)."""
        return {
            "id": list(self.id) if isinstance(self.id, tuple) else self.id,
            "branch": self.branch,
            "center_mm": self.center_mm.tolist(),
            "normal": self.normal.tolist(),
            "center_cov_mm2": self.center_cov_mm2.tolist(),
            "normal_cov": self.normal_cov.tolist(),
            "center_normal_cov": self.cov["total"][:3, 3:].tolist(),
            "u_center_mm": {t: self.u_center_mm(t).tolist() for t in COMPONENTS},
            "u_normal_deg": {t: self.u_normal_deg(t) for t in COMPONENTS},
            "angles_deg": dict(zip(("alpha", "beta", "gamma"), self.angles_deg.tolist())),
            "u_angles_deg": dict(zip(("alpha", "beta", "gamma"),
                                     angles_sd_deg(self.normal, self.normal_cov).tolist())),
            "rejected": self.rejected,
            "branch_note": self.branch_note,
            "fit_rms_px": self.fit_rms_px,
            "sigma_px": self.sigma_px,
            "n_points": self.n_points,
            "posterior": self.posterior,
        }

    def csv_row(self) -> dict:
        """The hole's CSV row: the JSON's scalars."""
        row = {"id": _id_text(self.id), "branch": "" if self.branch is None else self.branch}
        row.update(zip(("cx_mm", "cy_mm", "cz_mm"), self.center_mm))
        row.update(zip(("nx", "ny", "nz"), self.normal))
        row.update(zip(("alpha_deg", "beta_deg", "gamma_deg"), self.angles_deg))
        row.update(zip(("u_alpha_deg", "u_beta_deg", "u_gamma_deg"), angles_sd_deg(self.normal, self.normal_cov)))
        for t in COMPONENTS:
            row.update(zip((f"u_cx_mm_{t}", f"u_cy_mm_{t}", f"u_cz_mm_{t}"), self.u_center_mm(t)))
            row[f"u_normal_deg_{t}"] = self.u_normal_deg(t)
        row.update(fit_rms_px=self.fit_rms_px, sigma_px=self.sigma_px, n_points=self.n_points,
                   rejected=self.rejected or "", branch_note=self.branch_note or "")
        if self.posterior is not None:
            row.update({f"posterior_{k}": v for k, v in self.posterior.get("scalars", {}).items()})
        return row


def _id_text(i) -> str:
    return f"r{i[0]}c{i[1]}" if isinstance(i, tuple) else str(i)


@dataclass(frozen=True)
class RejectedBlob:
    """A blob the chain did not measure: its centroid (u, v, px), area, why,
    and the target hole it most likely is (None where it cannot tell)."""

    centroid_px: tuple[float, float]
    area_px: float
    reason: str
    id: object = None

    def to_dict(self) -> dict:
        return {"centroid_px": list(self.centroid_px), "area_px": self.area_px, "reason": self.reason,
                "id": list(self.id) if isinstance(self.id, tuple) else self.id}


@dataclass(frozen=True, eq=False)
class MeasureResult:
    """One image measured: ``holes`` (:class:`HolePose`, the target's order;
    two per hole where both branches are reported), the ``plate`` pose (None
    with fewer than two usable holes), the blobs left out
    (``rejected_blobs``), ``notes`` (what the reader must know: an exact
    calibration, an unresolved branch, ...), the ``camera`` used, the joint
    ``budget`` (:class:`experiments.measure.budget.PoseBudget`) of the
    stacked poses in ``holes``' order, and the chain's ``measurements``;
    for a ``kind = "spheres"`` target, ``spheres`` hold the balls' centres
    (:class:`experiments.measure.spheres.SpherePose`) and ``holes`` is empty."""

    holes: list[HolePose]
    plate: PlatePose | None
    rejected_blobs: list[RejectedBlob]
    notes: list[str]
    camera: object
    budget: object
    measurements: object
    settings: dict = field(default_factory=dict)
    spheres: list = field(default_factory=list)

    def hole(self, id_, branch: int | None = None) -> HolePose:
        """The pose of hole ``id_`` (and ``branch``, where both are reported).
        Raises :class:`experiments.UnknownFeatureError` (a ``KeyError``) naming
        the ids it holds."""
        for h in self.holes:
            if h.id == id_ and (branch is None or h.branch == branch):
                return h
        held = sorted({str(h.id) for h in self.holes})
        raise UnknownFeatureError(f"no hole {id_!r}" + (f" (branch {branch})" if branch is not None else "")
                                  + f" in this measurement; it holds {', '.join(held) or 'none'}")

    def to_dict(self) -> dict:
        """The JSON's measured part (the files add the inputs' hashes and the versions)."""
        p = self.plate
        plate = None if p is None else {
            "normal": p.normal.tolist(), "normal_cov": p.normal_cov.tolist(),
            "u_normal_deg": p.sigma_normal_deg, "angles_deg": dict(zip(("alpha", "beta", "gamma"),
                                                                      paper_angles_deg(p.normal).tolist())),
            "center_mm": p.center_mm.tolist(), "center_cov_mm2": p.center_cov_mm2.tolist(),
            "u_center_mm": np.sqrt(np.maximum(np.diag(p.center_cov_mm2), 0)).tolist(),
            "R_target_to_camera": p.R.tolist(),
            "holes": [list(h) if isinstance(h, tuple) else h for h in p.holes],
        }
        return {"holes": [h.to_dict() for h in self.holes], "spheres": [b.to_dict() for b in self.spheres],
                "plate": plate,
                "rejected_blobs": [b.to_dict() for b in self.rejected_blobs], "notes": list(self.notes),
                "settings": self.settings}


__all__ = ["HolePose", "RejectedBlob", "MeasureResult", "FORMAT", "COMPONENTS", "paper_angles_deg", "angles_sd_deg"]
