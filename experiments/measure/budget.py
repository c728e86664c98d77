"""The uncertainty of every reported pose of one image, term by term, and
their correlations across holes.

Each pose is the vector (centre (3, mm), unit normal (3)) in the camera
frame; the H poses of an image are stacked (6H,). Three independent terms
(GUM, JCGM 100:2008, 5.1.2 and 4.3):

* ``edge``: the edge noise, each hole's own two-rim fit covariance with the
  detector's common-mode grey-level noise (:func:`estimate.joint_pose_covariance`);
  independent between holes (block diagonal).
* ``calibration``: the calibration's covariance of the camera parameters
  (:class:`.camera.CameraParameters`) carried to first order through the
  chain from the edge points to the poses (:class:`.points.HolePoints`: the
  points undistorted with the moved camera and refitted), by central
  differences (:mod:`experiments.propagation`); one camera for all holes, so
  fully correlated between them.
* ``edge_offset``: the edge detector's systematic offset per arc (Type B, a
  known bias left uncorrected enters with ``u_B = sqrt(b^2 + u(b)^2)``, GUM
  F.2.4.5; :class:`experiments.section_vb.EdgeOffset`) carried the same way
  with every point of an arc moved outward
  (:func:`experiments.section_vb.arcs.shift_outward`); common to all holes.
  Only the measurement's own path: the calibration images carried the same
  offset, and what it did to the calibration is not known from a
  calibration file (:mod:`experiments.section_vb.offset` computes it where
  the calibration views are at hand).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..propagation import central_jacobian, parameter_steps, propagated_covariance
from ..section_vb import EdgeOffset
from ..section_vb.arcs import arc_delta, shift_outward
from .camera import CameraParameters
from .points import BACK_ARC, FRONT_ARC, HolePoints

#: Step (px) of the central differences in each arc's offset (as
#: :data:`experiments.section_vb.calibration.OFFSET_STEP_PX`).
OFFSET_STEP_PX = 0.05
#: The terms of :class:`PoseBudget`, in report order.
TERMS = ("edge", "calibration", "edge_offset")
#: The terms common to all holes of an image.
COMPONENTS_SHARED = ("calibration", "edge_offset")


@dataclass(frozen=True, eq=False)
class PoseBudget:
    """Stacked poses ``values`` (6H,) and each term's covariance (6H, 6H)
    (module docstring), with the sensitivities behind the shared terms:
    ``calibration_jacobian`` (6H, p) per camera parameter, ``offset_jacobian``
    (6H, 2) per px of the front- and back-arc offsets."""

    values: np.ndarray
    edge: np.ndarray
    calibration: np.ndarray
    edge_offset: np.ndarray
    calibration_jacobian: np.ndarray
    offset_jacobian: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.edge + self.calibration + self.edge_offset

    def term(self, name: str) -> np.ndarray:
        """The covariance of term ``name`` (:data:`TERMS`, or ``"total"``)."""
        return self.total if name == "total" else getattr(self, name)

    def block(self, i: int, name: str = "total") -> np.ndarray:
        """Pose ``i``'s own covariance (6, 6) in term ``name``."""
        s = slice(6 * i, 6 * i + 6)
        return self.term(name)[s, s]


def stacked_poses(holes: Sequence[HolePoints], K: np.ndarray, dist: np.ndarray, shifts=None) -> np.ndarray:
    """The poses (6H,) of ``holes`` refitted through ``K, dist``, each hole's
    points moved outward by ``shifts`` (front, back) px when given."""
    out = []
    for h in holes:
        pts = None if shifts is None else shift_outward(h.points_px, h.arcs, shifts)
        out.append(h.pose(K, dist, pts))
    return np.concatenate(out)


def calibration_jacobian(holes: Sequence[HolePoints], params: CameraParameters) -> np.ndarray:
    """d poses / d camera parameters (6H, p), central differences at half a
    standard deviation (:func:`experiments.propagation.parameter_steps`)."""
    if params.exact:
        return np.zeros((6 * len(holes), 0))
    return central_jacobian(lambda th: stacked_poses(holes, *params.unpack(th)), params.values,
                            parameter_steps(params.values, params.sd))


def offset_jacobian(holes: Sequence[HolePoints], K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """d poses / d (front-arc, back-arc) outward offset (6H, 2), per px; a
    column is zero where no hole has points on that arc."""
    cols = []
    for arc in (FRONT_ARC, BACK_ARC):
        if not any(np.any(h.arcs == arc) for h in holes):
            cols.append(np.zeros(6 * len(holes)))
            continue
        up = stacked_poses(holes, K, dist, arc_delta(arc, OFFSET_STEP_PX))
        down = stacked_poses(holes, K, dist, arc_delta(arc, -OFFSET_STEP_PX))
        cols.append((up - down) / (2 * OFFSET_STEP_PX))
    return np.column_stack(cols)


def pose_budget(holes: Sequence[HolePoints], values: np.ndarray, edge_covariances: Sequence[np.ndarray],
                params: CameraParameters, offset: EdgeOffset | None, calibration_term: bool = True) -> PoseBudget:
    """Every term of the poses' uncertainty (module docstring). ``values``
    (6H,) are the reported poses, ``edge_covariances`` each one's (6, 6)
    edge-noise covariance; ``offset`` None or ``calibration_term`` False
    leaves that term out (zero)."""
    n = 6 * len(holes)
    edge = np.zeros((n, n))
    for i, c in enumerate(edge_covariances):
        edge[6 * i:6 * i + 6, 6 * i:6 * i + 6] = c
    K, dist = params.camera.K, params.camera.dist_coeffs
    Jc = calibration_jacobian(holes, params) if calibration_term else np.zeros((n, 0))
    cal = propagated_covariance(Jc, params.covariance) if Jc.size else np.zeros((n, n))
    Jo = offset_jacobian(holes, K, dist) if offset is not None else np.zeros((n, 2))
    off = propagated_covariance(Jo, np.diag(np.square(offset.u_type_b_px))) if offset is not None \
        else np.zeros((n, n))
    return PoseBudget(np.asarray(values, float), edge, cal, off, Jc, Jo)


__all__ = ["PoseBudget", "TERMS", "COMPONENTS_SHARED", "OFFSET_STEP_PX", "stacked_poses", "calibration_jacobian", "offset_jacobian",
           "pose_budget"]
