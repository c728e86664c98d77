"""The exact visible aperture of circular through-holes, sampled as edge points.

A ray passes through a cylindrical through-hole iff it crosses both its front
and back rim disks (the hole is convex), so the image of the visible aperture
is the intersection of the two rims' image ellipses: the front-rim points that
lie inside the back rim's ellipse, and the back-rim points inside the front
rim's. Points are computed exactly in the pinhole image and then distorted
(OpenCV's Brown-Conrady). Used by :mod:`calib.synthetic` and the centre
correction (:mod:`calib.centres`); ``estimate.two_rim.visible_aperture`` is the
measuring chain's counterpart.
"""

from __future__ import annotations

import numpy as np

import estimate

from ._distortion import distort_pixels


def rim_points(C: np.ndarray, N: np.ndarray, radius: float, n: int) -> np.ndarray:
    """Points (H, n, 3) evenly spaced in angle on circles (centres C, normals N)."""
    helper = np.where(np.abs(N[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = np.cross(helper, N)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(N, u)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return C[:, None] + radius * (np.cos(t)[None, :, None] * u[:, None] + np.sin(t)[None, :, None] * v[:, None])


def _project(P: np.ndarray, K: np.ndarray) -> np.ndarray:
    h = P @ K.T
    return h[..., :2] / h[..., 2:3]


def _inside(Q: np.ndarray, uv: np.ndarray) -> np.ndarray:
    h = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1)
    return np.einsum("hni,hij,hnj->hn", h, Q, h) <= 0


def aperture_edge_points(
    K: np.ndarray, dist: np.ndarray, C: np.ndarray, N: np.ndarray, radius: float, thickness_mm: float, n: int = 180
) -> list[np.ndarray]:
    """Edge points (distorted px) of each hole's visible aperture.

    ``C`` (H, 3) are the front-rim centres and ``N`` (H, 3) the unit plate
    normals (towards the camera), camera frame, mm; ``n`` points per rim before
    the hidden ones are dropped.
    """
    front = _project(rim_points(C, N, radius, n), K)
    if thickness_mm <= 0:
        return [distort_pixels(f, K, dist) for f in front]
    Cb = C - thickness_mm * N
    back = _project(rim_points(Cb, N, radius, n), K)
    Qf = estimate.project_circles(C, N, radius, K)
    Qb = estimate.project_circles(Cb, N, radius, K)
    keep_f, keep_b = _inside(Qb, front), _inside(Qf, back)
    return [distort_pixels(np.concatenate([f[kf], b[kb]]), K, dist) for f, b, kf, kb in zip(front, back, keep_f, keep_b)]
