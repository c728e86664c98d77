"""OpenCV's Brown-Conrady lens distortion on normalised coordinates, vectorised.

``x_d = x r_fac + 2 p1 x y + p2 (r^2 + 2 x^2)``,
``y_d = y r_fac + p1 (r^2 + 2 y^2) + 2 p2 x y``, with
``r_fac = 1 + k1 r^2 + k2 r^4 + k3 r^6`` and coefficients in OpenCV's order
(k1, k2, p1, p2, k3) (Brown 1971; Heikkila & Silven 1997; OpenCV ``calib3d``).
The inverse is solved by Newton's method to machine precision (OpenCV's
``undistortPoints`` runs a fixed 5 fixed-point iterations, too few for the
bundle's finite-difference Jacobian). Private to :mod:`calib` until
``estimate.distortion`` lands; the tests check it against ``cv2.projectPoints``.
"""

from __future__ import annotations

import numpy as np


def _coeffs5(dist) -> np.ndarray:
    d = np.zeros(5)
    dist = np.asarray(dist, dtype=np.float64).ravel()
    d[: min(5, dist.size)] = dist[:5]
    return d


def distort_normalized(xy: np.ndarray, dist) -> np.ndarray:
    """Distorted normalised coordinates (N, 2) of undistorted ones (N, 2)."""
    k1, k2, p1, p2, k3 = _coeffs5(dist)
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    rf = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    return np.column_stack([x * rf + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), y * rf + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y])


def distortion_jacobian(xy: np.ndarray, dist) -> np.ndarray:
    """Jacobians (N, 2, 2) of :func:`distort_normalized` at ``xy`` (N, 2)."""
    k1, k2, p1, p2, k3 = _coeffs5(dist)
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    rf = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    drf = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d rf / d r2
    J = np.empty((len(xy), 2, 2))
    J[:, 0, 0] = rf + 2 * x * x * drf + 2 * p1 * y + 6 * p2 * x
    J[:, 0, 1] = 2 * x * y * drf + 2 * p1 * x + 2 * p2 * y
    J[:, 1, 0] = 2 * x * y * drf + 2 * p1 * x + 2 * p2 * y
    J[:, 1, 1] = rf + 2 * y * y * drf + 6 * p1 * y + 2 * p2 * x
    return J


def undistort_normalized(xy_d: np.ndarray, dist, iterations: int = 30, tol: float = 1e-15) -> np.ndarray:
    """Undistorted normalised coordinates (N, 2) of distorted ones, by Newton's
    method started at the distorted point."""
    d = _coeffs5(dist)
    xy = xy_d.copy()
    if not np.any(d):
        return xy
    for _ in range(iterations):
        err = distort_normalized(xy, d) - xy_d
        if np.max(np.abs(err), initial=0.0) < tol:
            break
        xy = xy - solve2x2(distortion_jacobian(xy, d), err)
    return xy


def solve2x2(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solutions (N, 2) of the 2x2 systems ``J x = b`` (Cramer's rule, vectorised)."""
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    return np.column_stack([J[:, 1, 1] * b[:, 0] - J[:, 0, 1] * b[:, 1], J[:, 0, 0] * b[:, 1] - J[:, 1, 0] * b[:, 0]]) / det[:, None]


def pixels_to_normalized(uv: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Normalised coordinates (N, 2) of pixels (N, 2) under K (skew allowed)."""
    y = (uv[:, 1] - K[1, 2]) / K[1, 1]
    x = (uv[:, 0] - K[0, 2] - K[0, 1] * y) / K[0, 0]
    return np.column_stack([x, y])


def normalized_to_pixels(xy: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) of normalised coordinates (N, 2) under K."""
    return np.column_stack([K[0, 0] * xy[:, 0] + K[0, 1] * xy[:, 1] + K[0, 2], K[1, 1] * xy[:, 1] + K[1, 2]])


def distort_pixels(uv: np.ndarray, K: np.ndarray, dist) -> np.ndarray:
    """Distorted pixels (N, 2) of pinhole (undistorted) pixels (N, 2)."""
    return normalized_to_pixels(distort_normalized(pixels_to_normalized(uv, K), dist), K)


def undistort_pixels(uv: np.ndarray, K: np.ndarray, dist) -> np.ndarray:
    """Pinhole (undistorted) pixels (N, 2) of distorted pixels (N, 2)."""
    return normalized_to_pixels(undistort_normalized(pixels_to_normalized(uv, K), dist), K)
