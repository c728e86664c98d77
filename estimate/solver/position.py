"""Section III-B-1: orientation and position of a circle of known radius.

For the central cone ``diag(lambda1, lambda2, lambda3)`` (``cone.py``) the two
circular sections have the unit plane normals ``(+-l, 0, n)`` (eq. 31). The
section at plane distance p (eqs. 36-41) is a circle whose centre is at
``p * (+-l lambda3 / lambda2, 0, n lambda1 / lambda2)`` and whose radius is
``p * sqrt(-lambda1 lambda3) / lambda2`` (eq. 39 with A = lambda2,
B = 0, C = -+ l n (lambda1 - lambda3), D = lambda1 l^2 + lambda3 n^2, in the
frame of eq. 36; these simplify to the closed forms used here). Setting that
radius to the known r fixes p (eq. 40); the sign of p is chosen so that the
centre is in front of the camera (eq. 41), and the rotation T1 takes both
back to the camera frame (eq. 42).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import InvalidInputError
from ..forward.conic import Conic
from ..forward.geometry import Circle
from ..validate import as_finite_array
from .cone import camera_cones, canonical_form_of_ellipses, plane_coefficients


class CirclePoses(NamedTuple):
    """Both closed-form solutions of N circles (camera frame, mm):
    ``centers`` (N, 2, 3) and unit ``normals`` (N, 2, 3) facing the camera,
    and ``face_on`` (N,) where the two solutions coincide."""

    centers: np.ndarray
    normals: np.ndarray
    face_on: np.ndarray


def _radii(radius, n: int) -> np.ndarray:
    r = as_finite_array(radius, "radius")
    r = np.broadcast_to(r, (n,)) if r.ndim == 0 else r
    if r.shape != (n,):
        raise InvalidInputError(f"radius must be a scalar or have shape ({n},), got {r.shape}")
    if np.any(r <= 0):
        raise InvalidInputError(f"radius must be > 0, got min {r.min()}")
    return r


def circle_poses(conics, K, radius) -> CirclePoses:
    """Both solutions of Section III for N image ellipses, vectorised.

    Parameters
    ----------
    conics : (N, 3, 3) array or sequence of Conic
        Image conics in pixels (any scale and sign).
    K : (3, 3) array
        Intrinsics [[fx, s, cx], [0, fy, cy], [0, 0, 1]].
    radius : float or (N,) array
        Known circle radius (mm).

    Returns
    -------
    CirclePoses
        ``centers`` (N, 2, 3) mm and ``normals`` (N, 2, 3), camera frame; entry
        0 is the branch ``+l`` of eq. 31 and entry 1 the branch ``-l``. Where
        the view is face-on (:data:`estimate.solver.cone.FACE_ON_L2`) both entries are
        the same circle.
    """
    cones = camera_cones(conics, K)
    r = _radii(radius, len(cones))
    lam, T1 = canonical_form_of_ellipses(cones, conics)
    l, n, face_on = plane_coefficients(lam)
    l1, l3 = lam[:, 0], lam[:, 2]
    e1, e3 = T1[:, :, 0], T1[:, :, 2]
    k = r / np.sqrt(-l1 * l3)
    # branch +l (entry 0) and -l (entry 1): shared and branch-signed parts
    n_common, n_branch = n[:, None] * e3, l[:, None] * e1
    c_common, c_branch = (k * n * l1)[:, None] * e3, (k * l * l3)[:, None] * e1
    normals = np.stack([n_common + n_branch, n_common - n_branch], axis=1)
    centers = np.stack([c_common + c_branch, c_common - c_branch], axis=1)
    # eq. 41: the sign of p puts the centre in front of the camera.
    centers *= np.sign(centers[..., 2:3])
    # Convention: the normal faces the camera, dot(normal, center) < 0.
    normals *= -np.sign(np.einsum("nbi,nbi->nb", normals, centers))[..., None]
    return CirclePoses(centers, normals, face_on)


def circle_pose(conic: Conic, K, radius: float) -> tuple[Circle, Circle]:
    """Both circles (camera frame, mm) whose image is ``conic``, for a known radius.

    The two solutions are the two circular sections of the cone (eq. 31);
    when the view is face-on (Case IV) both entries are the same circle.
    One image cannot tell them apart: use a second view
    (:func:`circle_pose_two_views`) or coplanar circles (:func:`select_coplanar`).
    """
    poses = circle_poses(conic, K, radius)
    r = float(_radii(radius, 1)[0])
    return tuple(Circle(poses.centers[0, b], poses.normals[0, b], r) for b in range(2))  # type: ignore[return-value]
