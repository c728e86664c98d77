"""The measuring chain's outputs (:func:`estimate.measure`): one hole's
measurement, a failure, all of an image's measurements with its failures,
the plate's common normal; and the per-hole edge noise the fits use. Its
inputs are :class:`estimate.Camera` and :class:`estimate.Target`."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterable

import numpy as np

from ..edges.points import EdgePoints
from ..errors import InsufficientDataError
from ..fit.ellipse import EllipseFit
from ..forward.geometry import Circle
from ..thick.pose import TwoRimFit
from .detect import Blob, Detections
from .grid import GridIdentification


@dataclass(frozen=True, eq=False)
class Measurement:
    """One hole through the chain.

    ``hole`` (row, col) on the plate (-1, -1 where unidentified), or a
    circles target's circle id; ``blob``;
    ``edges`` as detected (distorted pixels); ``edges_undistorted`` (N, 2)
    pinhole pixels; ``used`` (N,) bool, the points the pose fit used;
    ``fit`` the single ellipse through them; ``candidates`` both closed-form
    circles of that ellipse (camera frame, mm; biased for a thick plate);
    ``selected`` the chosen pose (coplanar selection, or the two-rim fit's),
    None when it could not be chosen; ``two_rim`` the pose fit (thick plate;
    for a thin one the t = 0 fit that gives the covariance) or None;
    ``sigma_px`` the edge noise used (:func:`effective_sigma_px`; where the
    detector measured none, a noise-free image, the pose fit's residual RMS:
    ``sigma_source`` says which, ``"detector"`` or ``"fit residual"``);
    ``center_cov_mm2`` (3, 3) and ``normal_cov`` (3, 3, rad^2, rank 2) the
    first-order covariances of ``selected``, None where undetermined (no
    selected pose, or the covariance failed: ``notes`` says why);
    ``notes`` the fallbacks and gaps of this hole, one sentence each;
    ``branch_note`` says why a thick hole's branch is not the one its own
    residual preferred (coplanarity with the other holes), None otherwise;
    ``rejected`` says why a hole's normal disagrees with the plate's even
    after refitting from the plate's branch (its ``selected`` is kept for
    inspection; :func:`plate_normal` leaves it out), None otherwise.
    """

    hole: tuple[int, int] | int | str
    blob: Blob
    edges: EdgePoints
    edges_undistorted: np.ndarray
    fit: EllipseFit
    candidates: tuple[Circle, Circle]
    selected: Circle | None
    two_rim: TwoRimFit | None = None
    used: np.ndarray | None = None
    sigma_px: float = 0.0
    center_cov_mm2: np.ndarray | None = None
    normal_cov: np.ndarray | None = None
    branch_note: str | None = None
    rejected: str | None = None
    sigma_source: str = "detector"
    notes: tuple[str, ...] = ()

    def _covariance(self, name: str) -> np.ndarray:
        cov = getattr(self, name)
        if cov is None:
            why = "; ".join(self.notes) or "no selected pose"
            raise InsufficientDataError(f"hole {self.hole}: the pose covariance is undetermined ({why})")
        return cov

    @property
    def sigma_normal_deg(self) -> float:
        """First-order RMS angular sd of the normal (degrees); raises
        :class:`estimate.InsufficientDataError` where the covariance is
        undetermined (``notes``)."""
        return float(np.rad2deg(np.sqrt(np.trace(self._covariance("normal_cov")))))

    @property
    def sigma_depth_mm(self) -> float:
        """First-order sd of the centre's z (mm); raises
        :class:`estimate.InsufficientDataError` where the covariance is
        undetermined (``notes``)."""
        return float(np.sqrt(self._covariance("center_cov_mm2")[2, 2]))


@dataclass(frozen=True)
class MeasureFailure:
    """A detected blob the chain could not measure, and why."""

    blob: Blob
    reason: str


class Measurements(list):
    """The holes of one image through the chain (a list of
    :class:`Measurement`, sorted by hole (row, col)), with ``failures``: a
    :class:`MeasureFailure` for every detected blob the chain could not
    measure (and for every hole whose covariance could not be computed);
    ``detections``, the image's :class:`estimate.Detections` (the blobs
    detection left out are its ``rejected``, each with its reason), None
    where not given; and ``identification``, the grid identification the hole
    ids came from (:class:`estimate.GridIdentification`: its ``orientation``
    says how the plate frame was laid on the image and what decided it), None
    where the holes were too few to identify or the target is not a grid;
    ``notes``, the image's fallbacks, one sentence each (e.g. an edge blur
    that could not be measured on any hole)."""

    def __init__(self, measurements: Iterable[Measurement] = (), failures: Iterable[MeasureFailure] = (),
                 detections: "Detections | None" = None, identification: GridIdentification | None = None,
                 notes: Iterable[str] = ()):
        super().__init__(measurements)
        self.failures: list[MeasureFailure] = list(failures)
        self.detections = detections
        self.identification = identification
        self.notes: list[str] = list(notes)

    def __repr__(self) -> str:
        return f"Measurements({list.__repr__(self)}, failures={self.failures!r})"


@dataclass(frozen=True)
class PlateNormal:
    """The plate's common normal from all its holes: the inverse-variance
    weighted mean of the holes' normals, its first-order RMS angular sd
    (degrees) and the number of holes used."""

    normal: np.ndarray
    sigma_deg: float
    n_holes: int


def effective_sigma_px(edges: EdgePoints) -> float | None:
    """A hole's edge noise (px) for its fits: the median of the detector's
    per-point sigmas times ``sqrt(points_per_independent)`` (neighbouring
    points share pixels, so a fit that treats them as independent must
    inflate its variances by that factor); None without a positive sigma."""
    s = edges.sigma_px[np.isfinite(edges.sigma_px)]
    if s.size == 0 or np.median(s) <= 0:
        return None
    return float(np.median(s) * np.sqrt(max(edges.points_per_independent, 1.0)))


def with_sigma(m: Measurement, sigma: float | None, residual_rms_px: float) -> Measurement:
    """``m`` with its edge noise: the detector's ``sigma`` (px), or where it
    measured none (None: a noise-free image) the pose fit's residual RMS,
    noted; an exact fit with no noise estimate at all is refused
    (:class:`estimate.InsufficientDataError`: no covariance can be given)."""
    if sigma is not None:
        return replace(m, sigma_px=float(sigma), sigma_source="detector")
    rms = float(residual_rms_px)
    if not (np.isfinite(rms) and rms > 0):
        raise InsufficientDataError("the edge detector measured no noise and the fit's residual is "
                                    f"{rms:.3g} px: the edge noise is undetermined")
    note = (f"sigma_px {rms:.3g} px is the fit's residual RMS: the edge detector measured no noise "
            "(a noise-free image?)")
    return replace(m, sigma_px=rms, sigma_source="fit residual",
                   notes=tuple(n for n in m.notes if not n.startswith("sigma_px ")) + (note,))


__all__ = ["Measurement", "MeasureFailure", "Measurements", "PlateNormal", "effective_sigma_px", "with_sigma"]
