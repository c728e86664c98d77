"""Geometric (orthogonal-distance) ellipse fit by Levenberg-Marquardt.

Model: the ellipse ``x(t; p) = c + R(theta) [a cos t, b sin t]`` with
parameters ``p = (cu, cv, a, b, theta)``; the residual of a point ``q_i``
is its signed orthogonal distance ``d_i(p) = n_i . (q_i - x(t_i*; p))`` to
the foot point ``x(t_i*)`` (outward unit normal ``n_i``), computed exactly
by :func:`estimate.foot_points_local`. Because the foot
point minimises the distance, ``d d_i / d p = -n_i . d x / d p`` at fixed
``t_i*`` (Ahn et al.; Sturm-Gargallo), which in the ellipse frame with the
foot ``(x0, x1)`` and unit normal ``(m0, m1)`` is

    d d / d(cu, cv) = -R (m0, m1),   d d / d a = -m0 x0 / a,
    d d / d b = -m1 x1 / b,          d d / d theta = m0 x1 - m1 x0.

Minimising ``sum w_i d_i^2`` is maximum likelihood for isotropic Gaussian
point noise of variance ``sigma^2 / w_i``; its covariance reaches Kanatani's
KCR bound to first order. LM damping uses Marquardt's diagonal scaling plus
a small isotropic term so that a circle (theta undefined) stays solvable.

References
----------
S. J. Ahn, W. Rauh, H.-J. Warnecke, "Least-squares orthogonal distances
fitting of circle, sphere, ellipse, hyperbola, and parabola", Pattern
Recognition 34(12), 2001.
P. Sturm, P. Gargallo, "Conic fitting using the geometric distance",
ACCV 2007.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometric_kernel import levenberg_marquardt, residuals_into

@dataclass(frozen=True)
class GeometricSolution:
    """Raw result of :func:`fit_geometric_params` (parameters may have a < b)."""

    params: np.ndarray
    residuals: np.ndarray
    jacobian: np.ndarray
    n_iter: int
    converged: bool


def ellipse_residuals_and_jacobian(points: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed orthogonal distances (N,) (px, > 0 outside) of points (N, 2) to the
    ellipse ``p = (cu, cv, a, b, theta)`` and their Jacobian (N, 5) w.r.t. ``p``
    (compiled: :func:`estimate.fit.geometric_kernel.residuals_into`)."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    d, J = np.empty(len(pts)), np.empty((len(pts), 5))
    residuals_into(pts, np.ascontiguousarray(p, dtype=np.float64), d, J)
    return d, J


def fit_geometric_params(
    points: np.ndarray,
    p0: np.ndarray,
    weights: np.ndarray | None = None,
    max_iter: int = 100,
    tol: float = 1e-12,
) -> GeometricSolution:
    """Levenberg-Marquardt on the orthogonal distances from the initial ``p0``.

    Converged when the Gauss-Newton step moves the ellipse by less than
    ``tol * max(1, a)`` pixels, or by less than ``1e-8 * max(1, a)`` when the
    cost can no longer tell better from worse (rounding floor).
    """
    w = np.ones(len(points)) if weights is None else weights
    # Compiled, the same iteration (:mod:`estimate.fit.geometric_kernel`).
    p, d, J, n_iter, converged = levenberg_marquardt(
        np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2), np.array(p0, dtype=np.float64),
        np.ascontiguousarray(w, dtype=np.float64), int(max_iter), float(tol))
    return GeometricSolution(p, d, J, int(n_iter), bool(converged))
