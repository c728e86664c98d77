"""The closed-form measuring chain, as the propagation sees it:
edge points -> geometric ellipse fit (shape parameters) -> conic -> both
poses of Section III (``estimate.circle_poses``), with the two branches kept
apart by matching each solution to a reference pair of normals.
"""

from __future__ import annotations

import numpy as np

import estimate

from .shapes import shape_to_conic
from ._errors import SolverError
from .angles import pose_vector


def solve(shapes: np.ndarray, K: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres and normals (M, 2, 3) of both branches for shape parameters (M, 5).

    ``K`` is (3, 3), or (M, 3, 3) for one intrinsic matrix per circle (Monte
    Carlo over the calibration): the pose depends on the conic only through
    the cone ``K^T Q K``, which is then passed with identity intrinsics.
    """
    Q = shape_to_conic(shapes)
    try:
        if K.ndim == 3:
            cones = np.swapaxes(K, -1, -2) @ Q @ K
            poses = estimate.circle_poses(cones / np.linalg.norm(cones, axis=(-2, -1), keepdims=True), np.eye(3), radius)
        else:
            poses = estimate.circle_poses(Q, K, radius)
    except estimate.EstimateError as exc:
        raise SolverError(f"closed-form pose failed: {exc}") from exc
    return poses.centers, poses.normals


def match_branches(centers: np.ndarray, normals: np.ndarray, reference_normals: np.ndarray):
    """Reorder the two solutions of each of M circles (M, 2, 3) so that entry b
    is the one whose normal is closest to ``reference_normals[b]`` (2, 3)."""
    keep = (np.einsum("mi,i->m", normals[:, 0], reference_normals[0])
            + np.einsum("mi,i->m", normals[:, 1], reference_normals[1]))
    swap = (np.einsum("mi,i->m", normals[:, 1], reference_normals[0])
            + np.einsum("mi,i->m", normals[:, 0], reference_normals[1]))
    order = np.where((swap > keep)[:, None], [1, 0], [0, 1])
    idx = np.arange(len(centers))[:, None]
    return centers[idx, order], normals[idx, order]


def pose_vectors(shapes: np.ndarray, K: np.ndarray, radius: float, reference_normals: np.ndarray) -> np.ndarray:
    """Pose vectors (M, 2, 9) (see :data:`uncertainty.angles.POSE_NAMES`) of both
    branches, matched to ``reference_normals``."""
    c, n = solve(shapes, K, radius)
    c, n = match_branches(c, n, reference_normals)
    return pose_vector(c, n)
