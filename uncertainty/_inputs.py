"""Input checks shared by the public functions of :mod:`uncertainty`.

Arrays are the primary path: edge points ``(N, 2)`` in undistorted pixels and
``K`` (3, 3). A measurement-like object is accepted by duck typing (its
``edge_points_undistorted`` or ``points_undistorted`` attribute); a
calibration-like object by its ``K`` (or ``camera_matrix``) and, optionally,
``covariance`` / ``K_covariance``.
"""

from __future__ import annotations

import numpy as np

from ._errors import UncertaintyInputError

#: Fewest edge points accepted: an ellipse has five parameters.
MIN_POINTS = 5
_POINT_ATTRS = ("edge_points_undistorted", "points_undistorted", "undistorted_points", "edge_points")
_K_ATTRS = ("K", "camera_matrix", "intrinsics")


def edge_points(obj) -> np.ndarray:
    """Edge points (N, 2), float64, finite, N >= 5, from an array or a measurement."""
    for attr in _POINT_ATTRS:
        if not isinstance(obj, np.ndarray) and hasattr(obj, attr):
            obj = getattr(obj, attr)
            break
    try:
        p = np.asarray(obj, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise UncertaintyInputError(f"edge points must be numeric (N, 2), got {type(obj).__name__}") from exc
    if p.ndim != 2 or p.shape[1] != 2:
        raise UncertaintyInputError(f"edge points must have shape (N, 2), got {p.shape}")
    if len(p) < MIN_POINTS:
        raise UncertaintyInputError(f"need at least {MIN_POINTS} edge points to fit an ellipse, got {len(p)}")
    if not np.all(np.isfinite(p)):
        raise UncertaintyInputError("edge points contain NaN or infinite values")
    return p


def intrinsics(K) -> np.ndarray:
    """K (3, 3) upper triangular with K[2, 2] = 1 and fx, fy > 0, from an array
    or a calibration-like object."""
    for attr in _K_ATTRS:
        if not isinstance(K, np.ndarray) and hasattr(K, attr):
            K = getattr(K, attr)
            break
    try:
        K = np.asarray(K, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise UncertaintyInputError("K must be a numeric (3, 3) array") from exc
    if K.shape != (3, 3) or not np.all(np.isfinite(K)):
        raise UncertaintyInputError(f"K must be a finite (3, 3) array, got shape {K.shape}")
    if np.any(K[[1, 2, 2], [0, 0, 1]] != 0) or K[2, 2] != 1 or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise UncertaintyInputError(f"K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0, got {K.tolist()}")
    return K


def calibration_covariance(K, K_covariance=None) -> np.ndarray | None:
    """The covariance of (fx, fy, cx, cy) (4x4) or (fx, fy, cx, cy, s) (5x5) of
    K, given explicitly or carried by a calibration-like ``K`` object."""
    if K_covariance is None:
        for attr in ("K_covariance", "intrinsics_covariance", "covariance"):
            if not isinstance(K, np.ndarray) and hasattr(K, attr):
                K_covariance = getattr(K, attr)
                break
    if K_covariance is None:
        return None
    S = np.asarray(K_covariance, dtype=np.float64)
    if S.shape not in ((4, 4), (5, 5)) or not np.all(np.isfinite(S)):
        raise UncertaintyInputError(f"K_covariance must be a finite 4x4 (fx, fy, cx, cy) or 5x5 (+ skew) matrix, got {S.shape}")
    if not np.allclose(S, S.T) or np.linalg.eigvalsh(0.5 * (S + S.T)).min() < -1e-12 * max(np.abs(S).max(), 1e-300):
        raise UncertaintyInputError("K_covariance must be symmetric positive semi-definite")
    return 0.5 * (S + S.T)


def positive(value, name: str) -> float:
    """A finite float > 0 or an :class:`UncertaintyInputError`."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise UncertaintyInputError(f"{name} must be a number, got {value!r}") from exc
    if not np.isfinite(x) or x <= 0:
        raise UncertaintyInputError(f"{name} must be finite and > 0, got {value!r}")
    return x


def optional_positive(value, name: str) -> float | None:
    """``None`` or :func:`positive`."""
    return None if value is None else positive(value, name)
