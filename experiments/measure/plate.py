"""The plate's pose in one image from its holes' poses, with the covariance
that their joint covariance (edge noise per hole, calibration and edge
offset shared by all) gives it.

* normal: the holes' unit normals averaged with weights ``1 / trace`` of
  each one's total normal covariance, renormalised (as
  :func:`estimate.plate_normal`, which weighs by the edge noise alone);
* centre of the layout (the grid's centre, or a circles target's centroid,
  :attr:`estimate.Target.layout_center_mm`): the rigid map of the target
  frame onto the camera frame fitted (weighted least squares, Kabsch) to
  the holes' centres and, one pitch along each hole's normal, to
  ``centre + L normal`` (which fixes the map's rotation with two holes or a
  single row too), applied to that point.

Its covariance is first order, ``G C G^T``, with ``G`` the central
differences of these two functions of the stacked hole poses
(:mod:`experiments.propagation`) and ``C`` their total joint covariance:
the shared terms do not average down over holes, which the plate's
uncertainty shows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..propagation import central_jacobian, propagated_covariance

#: Central-difference step of the hole poses' components (mm and unit-vector
#: components: the map is smooth, the step only has to clear rounding).
POSE_STEP = 1e-4


@dataclass(frozen=True)
class PlatePose:
    """The plate's ``normal`` (unit, towards the camera) and the
    ``center_mm`` of its layout (camera frame), their covariances
    (rad^2 and mm^2, total: every term), the rotation ``R`` (target frame
    to camera frame) of the fitted map, and the ids of the holes used."""

    normal: np.ndarray
    normal_cov: np.ndarray
    center_mm: np.ndarray
    center_cov_mm2: np.ndarray
    R: np.ndarray
    holes: tuple

    @property
    def sigma_normal_deg(self) -> float:
        return float(np.rad2deg(np.sqrt(np.trace(self.normal_cov))))


def _kabsch(src: np.ndarray, dst: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R and translation t minimising sum w |R src + t - dst|^2."""
    w = w / w.sum()
    cs, cd = w @ src, w @ dst
    H = (src - cs).T @ ((dst - cd) * w[:, None])
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cd - R @ cs


def _plate_vector(y: np.ndarray, target_xyz: np.ndarray, center_mm: np.ndarray, w_normal: np.ndarray,
                  w_center: np.ndarray, lever_mm: float) -> tuple[np.ndarray, np.ndarray]:
    poses = y.reshape(-1, 6)
    c, n = poses[:, :3], poses[:, 3:]
    normal = (w_normal[:, None] * n).sum(axis=0)
    normal /= np.linalg.norm(normal)
    up = np.array([0.0, 0.0, lever_mm])
    src = np.concatenate([target_xyz, target_xyz + up])
    dst = np.concatenate([c, c + lever_mm * n / np.linalg.norm(n, axis=1, keepdims=True)])
    R, t = _kabsch(src, dst, np.concatenate([w_center, w_center]))
    return np.concatenate([normal, R @ center_mm + t]), R


def plate_pose(ids: Sequence, target, values: np.ndarray, covariance: np.ndarray, lever_mm: float) -> PlatePose:
    """The plate's pose (module docstring) from the holes ``ids`` of
    ``target``, their stacked poses ``values`` (6H,) and total joint
    ``covariance`` (6H, 6H); ``lever_mm`` is the distance along each normal
    of the second point (a pitch)."""
    H = len(ids)
    xyz = target.hole_centers(list(ids))
    blocks = [covariance[6 * i:6 * i + 6, 6 * i:6 * i + 6] for i in range(H)]
    w_n = np.array([1.0 / max(np.trace(b[3:, 3:]), 1e-30) for b in blocks])
    w_c = np.array([1.0 / max(np.trace(b[:3, :3]), 1e-30) for b in blocks])
    center = np.asarray(target.layout_center_mm, float)

    def f(y):
        return _plate_vector(y, xyz, center, w_n, w_c, lever_mm)[0]

    v, R = _plate_vector(values, xyz, center, w_n, w_c, lever_mm)
    G = central_jacobian(f, values, np.full(len(values), POSE_STEP))
    cov = propagated_covariance(G, covariance)
    return PlatePose(v[:3], cov[:3, :3], v[3:], cov[3:, 3:], R, tuple(ids))


__all__ = ["PlatePose", "plate_pose", "POSE_STEP"]
