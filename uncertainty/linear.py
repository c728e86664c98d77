"""GUM first-order propagation (JCGM 100:2008, 5.1.2 and 6.2) of the edge
noise, and optionally of the calibration of K, through the closed-form chain.

Model
-----
Each undistorted edge point is the true boundary point plus isotropic
Gaussian noise of standard deviation ``sigma`` px per coordinate; only its
component along the boundary normal moves the fit at first order. The chain

    points --(geometric fit)--> e = (cu, cv, p, q, r) --> conic Q(e)
           --(Section III closed form)--> (center, normal) of each branch
           --> (alpha, beta, gamma) = arccos(normal)

is linearised at the fit:

* fit: the orthogonal-distance least-squares estimate has
  ``cov(e) = sigma^2 (J^T J)^-1`` with ``J = d d_i / d e`` the **analytic**
  Jacobian of the signed orthogonal distances (envelope theorem, see
  ``estimate.fit.batched``); ``sigma`` is given or estimated as
  ``sqrt(sum d_i^2 / (N - 5))``;
* solver: ``d pose / d e`` and ``d pose / d K`` by **central differences**
  of ``estimate.circle_poses`` with steps ``h_j = eps^(1/3) * scale_j``
  (scale: the ellipse's semi-major axis for cu, cv and fx, fy, cx, cy, s;
  ``(p + r) / 2`` for p, q, r), truncation error O(h^2);
* angles: ``d alpha / d n_x = -1 / sqrt(1 - n_x^2)`` (analytic).

``cov(pose) = J_e cov(e) J_e^T + J_K cov(K) J_K^T`` (edge noise and
calibration independent). Left out: the bias of the fit (second order in
sigma / b), the calibration's effect on the undistortion of the points
themselves, and the non-linearity of the solver. That non-linearity is what
breaks this method near face-on: the tilt enters the conic about
quadratically (the paper's small-angle discussion), so ``d tilt / d e``
grows like 1 / tilt and the first-order interval is wrong below a few
degrees; ``near_face_on`` flags it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import pose_chain
from .shapes import distance_jacobian, geometric_fit, shape_axes
from ._errors import SolverError
from ._inputs import checked_fit, propagation_inputs
from .angles import POSE_NAMES
from .summary import PoseSummary, from_gaussian

#: Branch separation (degrees) below which the first-order result is flagged.
NEAR_FACE_ON_DEG = 5.0
_EPS13 = np.finfo(float).eps ** (1 / 3)


@dataclass(frozen=True)
class LinearResult:
    """GUM first-order result.

    Attributes
    ----------
    modes : tuple of PoseSummary
        One per closed-form branch (entry b matches ``estimate.circle_poses``
        branch b of the fitted conic), Gaussian intervals ``y +- 1.96 u``.
    shape, shape_covariance : (5,), (5, 5)
        Fitted (cu, cv, p, q, r) and its covariance.
    sigma_px : float
        Edge noise used; ``sigma_estimated`` says whether it came from the residuals.
    jacobian_shape : (2, 9, 5) array
        d pose / d shape per branch (central differences).
    jacobian_K : (2, 9, 5) array or None
        d pose / d (fx, fy, cx, cy, s) per branch, when a calibration covariance was given.
    branch_separation_deg : float
        Angle between the two branches' normals.
    near_face_on : bool
        ``branch_separation_deg < NEAR_FACE_ON_DEG``: the linearisation is not trustworthy.
    """

    modes: tuple[PoseSummary, PoseSummary]
    shape: np.ndarray
    shape_covariance: np.ndarray
    sigma_px: float
    sigma_estimated: bool
    residuals_px: np.ndarray
    jacobian_shape: np.ndarray
    jacobian_K: np.ndarray | None
    branch_separation_deg: float
    near_face_on: bool
    method: str = ("GUM first order: analytic fit Jacobian (envelope theorem), central differences "
                   "through the closed-form solver, analytic angles")


def fit_shape(points: np.ndarray, sigma: float | None):
    """Geometric fit, its residuals, the noise used and the fit covariance."""
    e = geometric_fit(points)
    d, J = distance_jacobian(points, e)
    dof = len(points) - 5
    if sigma is None:
        if dof <= 0:
            raise SolverError("sigma cannot be estimated from 5 points (no residual degrees of freedom): give sigma")
        sigma_used, estimated = float(np.sqrt(np.sum(d * d) / dof)), True
    else:
        sigma_used, estimated = sigma, False
    JtJ = J.T @ J
    s = np.sqrt(np.diag(JtJ))
    try:
        cov = np.linalg.inv(JtJ / np.outer(s, s)) / np.outer(s, s) * sigma_used**2
    except np.linalg.LinAlgError as exc:
        raise SolverError("the ellipse fit is singular (points on too short an arc?)") from exc
    return e, d, sigma_used, estimated, 0.5 * (cov + cov.T)


def _shape_steps(e: np.ndarray) -> np.ndarray:
    a = float(shape_axes(e)[0])
    k = 0.5 * (e[2] + e[4])
    return _EPS13 * np.array([a, a, k, k, k])


def shape_jacobian(e: np.ndarray, K: np.ndarray, radius: float, ref: np.ndarray):
    """Pose vectors (2, 9) at ``e`` and d pose / d e (2, 9, 5), central differences."""
    h = _shape_steps(e)
    E = np.concatenate([e[None], e + np.diag(h), e - np.diag(h)])
    y = pose_chain.pose_vectors(E, K, radius, ref)
    J = (y[1:6] - y[6:11]) / (2 * h[:, None, None])  # (5, 2, 9)
    return y[0], np.transpose(J, (1, 2, 0))


def K_jacobian(e: np.ndarray, K: np.ndarray, radius: float, ref: np.ndarray) -> np.ndarray:
    """d pose / d (fx, fy, cx, cy, s) (2, 9, 5) at fixed conic, central differences."""
    where = [(0, 0), (1, 1), (0, 2), (1, 2), (0, 1)]
    h = _EPS13 * float(shape_axes(e)[0])
    J = np.empty((2, 9, 5))
    for j, ij in enumerate(where):
        Kp, Km = K.copy(), K.copy()
        Kp[ij] += h
        Km[ij] -= h
        yp = pose_chain.pose_vectors(e[None], Kp, radius, ref)[0]
        ym = pose_chain.pose_vectors(e[None], Km, radius, ref)[0]
        J[:, :, j] = (yp - ym) / (2 * h)
    return J


def linear(points_or_measurement, K, radius: float, sigma: float | None = None, *,
           K_covariance=None) -> LinearResult:
    """GUM first-order uncertainty of both closed-form poses of one circle.

    Parameters
    ----------
    points_or_measurement : (N, 2) array or ``estimate.Measurement``
        Undistorted edge points (pixels), N >= 5; or a measurement (its
        ``edges_undistorted`` that its fit used; its ``sigma_px`` when
        ``sigma`` is not given).
    K : (3, 3) array or calibration-like object
        Intrinsics (``docs/conventions.md``).
    radius : float
        Known circle radius (mm).
    sigma : float, optional
        Edge noise (px, per coordinate); estimated from the fit residuals when omitted.
    K_covariance : (4, 4) or (5, 5) array, optional
        Covariance of (fx, fy, cx, cy[, s]); taken from ``K.covariance`` when
        ``K`` is a calibration object that has one.

    Returns
    -------
    LinearResult

    Raises
    ------
    UncertaintyInputError
        Bad shapes or values; points that are no ellipse's (``estimate.fit_ellipse``'s checks).
    SolverError
        The fit or the closed form fails, or the propagation is not finite.

    References
    ----------
    JCGM 100:2008 (GUM), 5.1.2 (law of propagation of uncertainty) and 6.2
    (expanded uncertainty, k = 1.96 for 95 % under a Gaussian).
    Safaee-Rad et al., IEEE T-RA 8(5) 1992, Section III (the closed form).
    """
    points, sigma, K, Kc, radius = propagation_inputs(points_or_measurement, K, K_covariance, radius, sigma)
    checked_fit(points, sigma)
    e, d, s_used, estimated, cov_e = fit_shape(points, sigma)
    _, n0 = pose_chain.solve(e[None], K, radius)
    ref = n0[0]
    y, Je = shape_jacobian(e, K, radius, ref)
    cov = np.einsum("bij,jk,blk->bil", Je, cov_e, Je)
    JK = None
    if Kc is not None:
        JK = K_jacobian(e, K, radius, ref)
        JKk = JK[:, :, : len(Kc)]
        cov = cov + np.einsum("bij,jk,blk->bil", JKk, Kc, JKk)
    sep = float(np.rad2deg(np.arccos(np.clip(ref[0] @ ref[1], -1, 1))))
    modes = tuple(from_gaussian(y[b], cov[b], POSE_NAMES, extra={"branch": b}) for b in range(2))
    return LinearResult(modes, e, cov_e, s_used, estimated, d, Je, JK, sep, sep < NEAR_FACE_ON_DEG)
