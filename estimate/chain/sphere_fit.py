"""A sphere of known radius fitted to its outline's edge points (3 parameters).

The outline of a sphere (centre ``c``, radius ``r``, camera frame) is the
image of its enveloping cone (the paper's eqs. 52-54, vertex at the centre
of projection)::

    Q(c) = K^-T ((|c|^2 - r^2) I - c c^T) K^-1,      dQ/dc_k = K^-T (2 c_k I - e_k c^T - c e_k^T) K^-1,

negative inside. A general ellipse fit followed by the closed form
(:func:`estimate.sphere_center`, which averages the two nearly equal
eigenvalues of the measured cone) spends two of its five parameters on
shapes no sphere makes; this fit has the sphere's three, so it is the
maximum-likelihood estimate for the edge points' noise: generalised least
squares of the signed orthogonal distances ``d_i(c)`` (exact, with the
envelope theorem's derivative ``(x_f^T dQ x_f) / |grad F(x_f)|`` at the foot
points, :func:`estimate.thick.model.rim_signed_distance`) under their
covariance ``Sigma = diag(s_i^2) + G G^T`` (each point's own noise times its
correlation factor, and the noise common to all of them:
:func:`estimate.chain.edge_noise.noise_whitening`). Its covariance ``(J^T Sigma^-1 J)^-1`` is the
Cramer-Rao bound of the centre for that noise, evaluated at the estimate.
Frames and units: ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..errors import DegenerateConicError, FitDidNotConvergeError, InsufficientDataError
from ..forward.conic import ellipse_mask
from ..forward.geometry import Sphere
from ..thick.model import rim_signed_distance
from ..validate import as_finite_array, as_intrinsics, positive_scalar
from .edge_noise import noise_whitening

#: Fewest points: the sphere has three parameters; a few more keep the fit honest.
MIN_SPHERE_POINTS = 6


@dataclass(frozen=True, eq=False)
class SphereFit:
    """Result of :func:`fit_sphere_outline`.

    Attributes
    ----------
    sphere : Sphere
        The fitted sphere (camera frame, mm).
    covariance : (3, 3) ndarray
        First-order covariance of its centre (mm^2): the Cramer-Rao bound for
        the points' noise model at the estimate.
    residuals_px : (N,) ndarray
        Signed orthogonal distances of the points to the fitted outline (px).
    chi2 : float
        Whitened residual sum of squares (``N - 3`` expected).
    n_points : int
    """

    sphere: Sphere
    covariance: np.ndarray
    residuals_px: np.ndarray
    chi2: float
    n_points: int

    @property
    def rms_px(self) -> float:
        return float(np.sqrt(np.mean(self.residuals_px**2)))

    @property
    def chi2_per_dof(self) -> float:
        return self.chi2 / max(self.n_points - 3, 1)


def sphere_outline_conic(center, radius: float, Kinv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The outline conic (3, 3, unnormalised, negative inside) of a sphere and
    its derivatives in the centre (3, 3, 3), index of the coordinate first."""
    c = np.asarray(center, dtype=np.float64)
    E = np.eye(3)
    C = (c @ c - radius * radius) * E - np.outer(c, c)
    dC = 2.0 * c[:, None, None] * E - (E[:, :, None] * c[None, None, :] + c[None, :, None] * E[:, None, :])
    return Kinv.T @ C @ Kinv, Kinv.T @ dC @ Kinv


def outline_distances(points: np.ndarray, K: np.ndarray, radius: float, center) -> tuple[np.ndarray, np.ndarray]:
    """Signed orthogonal distances (N,) px, > 0 outside, of pinhole points to
    the outline of the sphere (``center``, ``radius``; camera frame, mm) and
    their derivatives (N, 3) in the centre (px / mm)."""
    Q, dQ = sphere_outline_conic(center, radius, np.linalg.inv(K))
    if not ellipse_mask(Q / np.linalg.norm(Q)):
        raise DegenerateConicError("the sphere's outline is not an ellipse at this centre")
    return rim_signed_distance(points, Q, dQ, "orthogonal")


def _residuals(c, pts, radius, K, W):
    d, J = outline_distances(pts, K, radius, c)
    return d, J, W @ d, W @ J


def fit_sphere_outline(points, K, radius: float, start, sigma_px=1.0, gains: np.ndarray | None = None) -> SphereFit:
    """The sphere of known ``radius`` (mm) whose outline best fits ``points``.

    Parameters
    ----------
    points : (N, 2) array
        Undistorted (pinhole) pixel points on the outline.
    K : (3, 3) array
        Intrinsics.
    radius : float
        The sphere's radius (mm).
    start : Sphere or (3,) array
        Starting centre (camera frame, mm), e.g. :func:`estimate.sphere_center`
        of a general ellipse fit.
    sigma_px : float or (N,) array
        Each point's noise sd along its normal (px), already inflated by its
        correlation with its neighbours.
    gains : (N, k) array, optional
        The points' shifts (px) per unit of k independent errors common to
        them (:attr:`estimate.EdgePoints.common_gain_px` times its sds).

    Raises
    ------
    InsufficientDataError
        Fewer than :data:`MIN_SPHERE_POINTS` points.
    FitDidNotConvergeError
        The fit did not converge or left the sphere behind the camera.
    """
    pts = as_finite_array(points, "points", (None, 2))
    if len(pts) < MIN_SPHERE_POINTS:
        raise InsufficientDataError(f"a sphere's outline fit needs {MIN_SPHERE_POINTS} points, got {len(pts)}")
    r = positive_scalar(radius, "radius")
    K = as_intrinsics(K)
    c0 = as_finite_array(start.center if isinstance(start, Sphere) else start, "start", (3,))
    s = np.broadcast_to(np.asarray(sigma_px, dtype=np.float64), (len(pts),))
    W = noise_whitening(s, gains)
    try:
        sol = least_squares(lambda c: _residuals(c, pts, r, K, W)[2], c0,
                            jac=lambda c: _residuals(c, pts, r, K, W)[3], method="lm", x_scale="jac",
                            xtol=1e-12, ftol=1e-12)
    except DegenerateConicError as exc:
        raise FitDidNotConvergeError(f"sphere outline fit left the ellipses: {exc}") from exc
    c = sol.x
    if not sol.success or c[2] <= r:
        raise FitDidNotConvergeError(f"sphere outline fit did not converge ({sol.message}; centre {c.round(3)})")
    d, _, wd, wJ = _residuals(c, pts, r, K, W)
    cov = np.linalg.inv(wJ.T @ wJ)
    return SphereFit(Sphere(c, r), 0.5 * (cov + cov.T), d, float(wd @ wd), len(pts))


__all__ = ["SphereFit", "fit_sphere_outline", "sphere_outline_conic", "outline_distances", "MIN_SPHERE_POINTS"]
