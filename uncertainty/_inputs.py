"""Input checks shared by the public functions of :mod:`uncertainty`.

Arrays are the primary path: edge points ``(N, 2)`` in undistorted pixels and
``K`` (3, 3) (``docs/conventions.md``). An ``estimate.Measurement`` is
accepted for the points: its ``edges_undistorted``, restricted to the points
its fit used (``used``), and its ``sigma_px`` as the edge noise; other
measurement-like objects by their ``edge_points_undistorted`` or
``points_undistorted`` attribute. A calibration-like object is accepted for
K by its ``K`` (or ``camera_matrix``) and, optionally, ``covariance`` /
``K_covariance``. Whether the points are an ellipse's at all is decided by
``estimate.fit_ellipse``'s own checks (:func:`checked_fit`).
"""

from __future__ import annotations

import numpy as np

import estimate

from ._errors import SolverError, UncertaintyInputError

#: Fewest edge points accepted: an ellipse has five parameters.
MIN_POINTS = 5
_POINT_ATTRS = ("edges_undistorted", "edge_points_undistorted", "points_undistorted", "undistorted_points",
                "edge_points")
_K_ATTRS = ("K", "camera_matrix", "intrinsics")


def _measurement_points(obj):
    """The undistorted points of a measurement-like object (those its fit used,
    where it says so), or ``obj`` itself."""
    for attr in _POINT_ATTRS:
        if not isinstance(obj, np.ndarray) and hasattr(obj, attr):
            points = getattr(obj, attr)
            used = getattr(obj, "used", None)
            if used is not None and points is not None:
                used = np.asarray(used, dtype=bool)
                if used.shape != (len(points),):
                    raise UncertaintyInputError(f"measurement's used mask has shape {used.shape}, its "
                                                f"{attr} {np.shape(points)}")
                points = np.asarray(points)[used]
            return points
    return obj


def measurement_sigma(obj) -> float | None:
    """A measurement's edge noise ``sigma_px`` (px) when it has a finite positive one, else None."""
    s = getattr(obj, "sigma_px", None) if not isinstance(obj, np.ndarray) else None
    try:
        s = float(s) if s is not None else None
    except (TypeError, ValueError):
        return None
    return s if s is not None and np.isfinite(s) and s > 0 else None


def checked_fit(points: np.ndarray, sigma: float | None) -> None:
    """Refuse points that are not an ellipse's, by ``estimate.fit_ellipse``'s checks
    (a hyperbola or a degenerate conic, too short an arc for the noise, a fit
    that runs off or does not converge, as on a 30-degree arc):
    :class:`UncertaintyInputError`; :class:`SolverError` for any other failure
    of the fit."""
    try:
        estimate.fit_ellipse(points, method="geometric", sigma_px=sigma)
    except (estimate.InsufficientDataError, estimate.DegenerateConicError, estimate.FitDidNotConvergeError) as exc:
        raise UncertaintyInputError(f"the edge points do not determine an ellipse: {exc}") from exc
    except estimate.EstimateError as exc:
        raise SolverError(f"the ellipse fit failed: {exc}") from exc


def edge_points(obj) -> np.ndarray:
    """Edge points (N, 2), float64, finite, N >= 5, from an array or a measurement."""
    obj = _measurement_points(obj)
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


def points_and_sigma(points_or_measurement, sigma) -> tuple[np.ndarray, float | None]:
    """The edge points (N, 2) and their noise sigma (px; the measurement's
    own where ``sigma`` is None; None where neither gives one), checked."""
    points = edge_points(points_or_measurement)
    if sigma is None:
        sigma = measurement_sigma(points_or_measurement)
    return points, optional_positive(sigma, "sigma")


def propagation_inputs(points_or_measurement, K, K_covariance, radius, sigma):
    """The checked inputs of a propagation (:func:`uncertainty.linear`,
    :func:`uncertainty.monte_carlo`): points (N, 2), sigma (px or None),
    K (3, 3), its covariance (or None) and the radius (mm)."""
    Kc = calibration_covariance(K, K_covariance)
    K = intrinsics(K)
    radius = positive(radius, "radius")
    points, sigma = points_and_sigma(points_or_measurement, sigma)
    return points, sigma, K, Kc, radius

