"""Rodrigues rotation vectors, vectorised (OpenCV's convention, cv2.Rodrigues)."""

from __future__ import annotations

import numpy as np


def rodrigues(rvecs: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of rotation vectors (N, 3):
    ``R = I + sin(t) [k]x + (1 - cos(t)) [k]x^2`` with ``t = |r|``, ``k = r / t``."""
    r = np.asarray(rvecs, dtype=np.float64).reshape(-1, 3)
    t = np.linalg.norm(r, axis=1)
    small = t < 1e-12
    ts = np.where(small, 1.0, t)
    k = r / ts[:, None]
    Kx = np.zeros((len(r), 3, 3))
    Kx[:, 0, 1], Kx[:, 0, 2], Kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    Kx -= np.swapaxes(Kx, 1, 2)
    s = np.where(small, 0.0, np.sin(ts))[:, None, None]
    c = np.where(small, 0.0, 1 - np.cos(ts))[:, None, None]
    return np.eye(3) + s * Kx + c * (Kx @ Kx)


def rotation_angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angle (degrees) of the rotations ``Ra Rb^T`` (both (..., 3, 3))."""
    M = Ra @ np.swapaxes(Rb, -1, -2)
    c = np.clip((np.trace(M, axis1=-2, axis2=-1) - 1) / 2, -1.0, 1.0)
    return np.degrees(np.arccos(c))
