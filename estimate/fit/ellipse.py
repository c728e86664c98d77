"""The front door of ellipse fitting: :func:`fit_ellipse` and :class:`EllipseFit`.

Methods (one file each):

- ``"algebraic"``: normalised direct fit, Fitzgibbon 1999 / Halir-Flusser 1998
  (:mod:`estimate.fit.algebraic`); biased, always an ellipse.
- ``"hyper"``: Kanatani's hyper-renormalisation (:mod:`estimate.fit.hyper`);
  no bias to second order, KCR-efficient to first order.
- ``"geometric"`` (default): orthogonal-distance Levenberg-Marquardt with an
  analytic Jacobian (:mod:`estimate.fit.geometric`), initialised from hyper
  (or from the direct fit when hyper returns a non-ellipse); maximum
  likelihood for isotropic Gaussian edge noise.

Robust stages (:mod:`estimate.fit.robust`): ``"ransac"`` (five-point
RANSAC/LMedS selects the inliers, then the chosen method fits them and the
inliers are re-decided on the orthogonal distances), ``"huber"`` (IRLS
M-estimator, geometric method only), or ``"ransac+huber"``.

The covariance of ``(cu, cv, a, b, theta)`` is the first-order
``s^2 (J^T W J)^-1`` with ``J`` the orthogonal-distance Jacobian at the
fitted ellipse over the inliers and ``s = sigma_px`` when given, else the
residual estimate ``s^2 = sum w d^2 / (n - 5)``. For the geometric fit with
``s = sigma_px`` this is the Cramer-Rao (= KCR) bound at the estimate. For
"algebraic" and "hyper" it is the same first-order expression evaluated at
their ellipse (what an efficient estimator would achieve: right for hyper to
first order, optimistic for the biased direct fit). After a Huber stage it
is computed over the points within 3 sigma, unweighted.

Refusals (:class:`InsufficientDataError`) beyond the input checks: the fit
runs off to an ellipse 1000x larger than its points; a circle fits the
points within 3 sigma while they turn by less than ``min_arc_deg``; or the
first-order centre standard deviation exceeds the minor semi-axis (the arc
is too short for the noise: the first-order theory, and any number it
would give, no longer holds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DegenerateConicError, FitDidNotConvergeError, InsufficientDataError, InvalidInputError
from ..forward.conic import Conic, Ellipse
from ..validate import as_finite_array, positive_scalar
from .algebraic import fit_algebraic, hartley_normalization
from .distance import ellipse_distance
from .geometric import ellipse_residuals_and_jacobian, fit_geometric_params
from .hyper import fit_hyper
from .robust import huber_weights, ransac_inliers, robust_scale

METHODS = ("algebraic", "hyper", "geometric")
ROBUST = (None, "ransac", "huber", "ransac+huber")
#: Relative singular value below which centred points count as collinear.
COLLINEAR_RTOL = 1e-9
#: A fitted ellipse more than this many times larger than the extent of its
#: points is not determined by them (an arc too short, or nearly straight).
MAX_SIZE_RATIO = 1e3


@dataclass(frozen=True)
class EllipseFit:
    """Result of :func:`fit_ellipse`.

    Attributes
    ----------
    conic : Conic
        The fitted ellipse as a normalised conic.
    ellipse : Ellipse
        ``(cu, cv, a, b, theta)``, pixels and radians, ``a >= b``.
    covariance : ndarray, shape (5, 5)
        First-order covariance of ``(cu, cv, a, b, theta)``. For a circle
        (``a == b``) theta is undefined: its variance is ``inf``. With exactly
        five points and no ``sigma_px`` it is not estimable: all ``inf``.
    rms_px : float
        RMS orthogonal residual over the inliers.
    residuals_px : ndarray, shape (N,)
        Signed orthogonal distances of all input points (> 0 outside).
    inliers : ndarray of bool, shape (N,)
        Points used by the final fit.
    method : str
    n_iter : int
        Iterations of the final stage (LM steps, or renormalisation rounds).
    converged : bool
    arc_deg : float
        Angular coverage of the inliers in the ellipse's parametric angle
        (360 minus the largest gap), degrees.
    """

    conic: Conic
    ellipse: Ellipse
    covariance: np.ndarray
    rms_px: float
    residuals_px: np.ndarray
    inliers: np.ndarray
    method: str
    n_iter: int
    converged: bool
    arc_deg: float


# -- input checks --------------------------------------------------------------
def _check_points(points) -> np.ndarray:
    p = as_finite_array(points, "points", (None, 2))
    if len(p) < 5:
        raise InsufficientDataError(f"an ellipse needs at least 5 points, got {len(p)}")
    # Rows as complex numbers: the same count as np.unique(p, axis=0), 5x faster.
    n_unique = len(np.unique(np.ascontiguousarray(p).view(np.complex128)))
    if n_unique < 5:
        raise InsufficientDataError(f"an ellipse needs at least 5 distinct points, got {n_unique} (duplicated points)")
    s = np.linalg.svd(p - p.mean(axis=0), compute_uv=False)
    if s[1] <= COLLINEAR_RTOL * s[0]:
        raise InsufficientDataError(f"points are collinear (singular values {s[0]:.3g}, {s[1]:.3g})")
    return p


def _check_weights(weights, n: int) -> np.ndarray | None:
    if weights is None:
        return None
    w = as_finite_array(weights, "weights", (n,))
    if np.any(w < 0):
        raise InvalidInputError("weights must be >= 0")
    if np.count_nonzero(w) < 5:
        raise InsufficientDataError(f"at least 5 points need a positive weight, got {np.count_nonzero(w)}")
    return w


# -- helpers ---------------------------------------------------------------------
def _canonical(p: np.ndarray) -> np.ndarray:
    """Parameters with a >= b and theta in [0, pi)."""
    cu, cv, a, b, th = p
    if a < b:
        a, b, th = b, a, th + np.pi / 2
    th = float(th % np.pi)
    if np.isclose(th, np.pi, rtol=0, atol=1e-15):
        th = 0.0
    return np.array([cu, cv, a, b, th])


def _covariance(J: np.ndarray, w: np.ndarray, d: np.ndarray, sigma_px: float | None) -> np.ndarray:
    n = np.count_nonzero(w)
    if sigma_px is not None:
        s2 = sigma_px**2
    elif n > 5:
        s2 = float(np.sum(w * d * d)) / (n - 5)
    else:
        return np.full((5, 5), np.inf)
    H = (J * w[:, None]).T @ J
    evals = np.linalg.eigvalsh(H)
    if evals[0] > 1e-12 * evals[-1]:
        return s2 * np.linalg.inv(H)
    # theta undefined (a circle): invert the (cu, cv, a, b) block, theta variance inf.
    cov = np.zeros((5, 5))
    cov[:4, :4] = s2 * np.linalg.inv(H[:4, :4])
    cov[4, 4] = np.inf
    return cov


def _arc_deg(points: np.ndarray, e: Ellipse) -> float:
    c, s = np.cos(e.theta), np.sin(e.theta)
    du, dv = points[:, 0] - e.cu, points[:, 1] - e.cv
    t = np.sort(np.arctan2((-s * du + c * dv) / e.b, (c * du + s * dv) / e.a))
    gaps = np.diff(np.concatenate([t, t[:1] + 2 * np.pi]))
    return float(np.degrees(2 * np.pi - gaps.max()))


def _circle_turning(points: np.ndarray) -> tuple[float, float]:
    """Angle (degrees) the points subtend at the centre of their least-squares
    circle (Kasa: ``x^2 + y^2 + D x + E y + F = 0``, on normalised points),
    360 minus the largest gap, and the RMS distance (px) of the points to that
    circle. A circle (3 parameters) stays determined on arcs far too short for
    an ellipse (5): when the points are as close to it as to the ellipse, the
    arc's turning is what decides whether the ellipse is determined."""
    x, T = hartley_normalization(points)
    A = np.column_stack([x, np.ones(len(x))])
    sol, *_ = np.linalg.lstsq(A, -np.sum(x * x, axis=1), rcond=None)
    centre = -0.5 * sol[:2]
    r2 = float(centre @ centre - sol[2])
    rel = x - centre
    rms = float(np.sqrt(np.mean((np.hypot(rel[:, 0], rel[:, 1]) - np.sqrt(max(r2, 0.0))) ** 2))) / T[0, 0]
    ang = np.sort(np.arctan2(rel[:, 1], rel[:, 0]))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    return float(np.degrees(2 * np.pi - gaps.max())), rms


def _check_determined(e: Ellipse, cov: np.ndarray) -> None:
    """Refuse a fit whose centre is not determined by the points: a centre
    standard deviation above the minor semi-axis (too short an arc for the
    noise), or a centre variance that is NaN or negative (the first-order
    covariance of a fit at a saddle, e.g. a far-off ellipse through one
    branch of a hyperbola). An all-``inf`` covariance (five points, no
    ``sigma_px``: not estimable, documented) passes."""
    var_centre = float(cov[0, 0] + cov[1, 1])
    if np.isnan(var_centre) or var_centre < 0:
        raise InsufficientDataError(
            f"the points do not determine the ellipse: the centre's first-order variance is {var_centre:.3g} px^2 "
            "(not positive: the fit is at a saddle, not a minimum)"
        )
    sd_centre = float(np.sqrt(var_centre))
    if np.isfinite(sd_centre) and sd_centre > e.b:
        raise InsufficientDataError(
            f"arc too short for this noise: the centre's first-order standard deviation "
            f"({sd_centre:.3g} px) exceeds the minor semi-axis ({e.b:.3g} px)"
        )


#: The direct (algebraic) fit always returns an ellipse; when the best
#: unconstrained conic (hyper) is not one and explains the points this many
#: times better (RMS Sampson distance), the points are not an ellipse's.
#: Measured: hyperbola points (40 x 25 px, 0.2 px noise) 9.5x (one branch)
#: and 170x (both); true ellipses (300 random cases: 8-60 px, arcs of
#: 30-360 deg, 0.05-1 px noise) whose hyper conic is no ellipse: at most 4.0x.
NOT_AN_ELLIPSE_RATIO = 6.0


def _check_direct_fit_is_an_ellipse(points: np.ndarray, conic: Conic) -> None:
    """Refuse the direct fit's ellipse through points that a hyperbola or a
    parabola explains far better (module constant above)."""
    free, _, _ = fit_hyper(points, max_iter=1)
    if free.is_ellipse:
        return
    rms_free = float(np.sqrt(np.mean(free.sampson_distance(points) ** 2)))
    rms_ellipse = float(np.sqrt(np.mean(conic.sampson_distance(points) ** 2)))
    if rms_ellipse > NOT_AN_ELLIPSE_RATIO * max(rms_free, 1e-9):
        raise InsufficientDataError(
            f"the points are not an ellipse's: the best conic through them is a {free.describe()} "
            f"(rms {rms_free:.3g} px), the direct fit's ellipse is {rms_ellipse:.3g} px off"
        )


def _initial_conic(points: np.ndarray, weights: np.ndarray | None) -> tuple[Conic, int, bool]:
    """Hyper fit, or the direct fit when hyper is not an ellipse."""
    if weights is None:
        # One round (HyperLS weights W = 1) is an ample start for LM: the
        # renormalisation rounds would only move it by O(sigma^2).
        conic, _, _ = fit_hyper(points, max_iter=1)
        if conic.is_ellipse:
            return conic, 0, True
    conic = fit_algebraic(points, weights)
    if not conic.is_ellipse:
        raise InsufficientDataError("no ellipse fits the points (the direct fit is degenerate)")
    return conic, 0, True


def _check_size(e: Ellipse, points: np.ndarray) -> None:
    extent = float(np.max(np.ptp(points, axis=0)))
    if e.a > MAX_SIZE_RATIO * extent:
        raise InsufficientDataError(
            f"arc too short to define an ellipse: the fit has a = {e.a:.3g} px for points spanning {extent:.3g} px"
        )


# -- the front door ------------------------------------------------------------
def fit_ellipse(
    points,
    method: str = "geometric",
    *,
    robust: str | None = None,
    sigma_px: float | None = None,
    weights=None,
    max_iter: int = 500,
    tol: float = 1e-12,
    strict: bool = True,
    min_arc_deg: float = 45.0,
    inlier_threshold_px: float | None = None,
    seed: int = 0,
) -> EllipseFit:
    """Fit an ellipse to pixel points.

    Model: points ``q_i = x(t_i) + n_i`` on the ellipse
    ``x(t) = c + R(theta) [a cos t, b sin t]`` with isotropic Gaussian noise
    ``n_i ~ N(0, sigma^2 / w_i I)``. ``"geometric"`` minimises
    ``sum w_i d_i^2`` over the orthogonal distances ``d_i`` (maximum
    likelihood); ``"hyper"`` and ``"algebraic"`` solve algebraic problems
    (see the module docstring).

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Edge points (u, v) in pixels, N >= 5, not collinear.
    method : {"geometric", "hyper", "algebraic"}
    robust : {None, "ransac", "huber", "ransac+huber"}
        Outlier handling; ``"huber"`` needs the geometric method.
    sigma_px : float, optional
        Known point noise (px): scales the covariance and sets the RANSAC
        and Huber scales. Otherwise they are estimated from the residuals.
    weights : array_like, shape (N,), optional
        Relative inverse variances of the points (geometric and algebraic).
    max_iter, tol : int, float
        LM limits: converged when a step moves the ellipse by less than
        ``tol * max(1, a)`` px.
    strict : bool
        Raise :class:`FitDidNotConvergeError` on non-convergence (default);
        otherwise return with ``converged=False``.
    min_arc_deg : float
        Points that a circle fits within 3 sigma must subtend at least this
        angle (degrees) at its centre (how far the boundary turns), else
        :class:`InsufficientDataError`: the ellipse's two extra parameters are
        not supported by the data. 0 disables. Independently,
        a fit whose first-order centre standard deviation exceeds its minor
        semi-axis raises it too (too short an arc for the noise).
    inlier_threshold_px : float, optional
        RANSAC inlier distance; default ``3 sigma`` (given or estimated).
    seed : int
        Seed of RANSAC's sampling (results are deterministic).

    Returns
    -------
    EllipseFit

    Raises
    ------
    InvalidInputError
        Wrong shapes, non-finite values, unknown method or robust option.
    InsufficientDataError
        Fewer than 5 (distinct) points, collinear points, too short an arc.
    FitDidNotConvergeError
        The LM iteration did not converge (when ``strict``).

    References
    ----------
    Fitzgibbon, Pilu, Fisher, TPAMI 1999; Halir, Flusser, WSCG 1998;
    Kanatani, Rangarajan, CSDA 2011; Ahn, Rauh, Warnecke, Pattern Recognition
    2001; Sturm, Gargallo, ACCV 2007.
    """
    if method not in METHODS:
        raise InvalidInputError(f"method must be one of {METHODS}, got {method!r}")
    if robust not in ROBUST:
        raise InvalidInputError(f"robust must be one of {ROBUST}, got {robust!r}")
    if robust is not None and "huber" in robust and method != "geometric":
        raise InvalidInputError("the Huber stage needs method='geometric'")
    if int(max_iter) < 1:
        raise InvalidInputError(f"max_iter must be >= 1, got {max_iter}")
    pts = _check_points(points)
    w_user = _check_weights(weights, len(pts))
    sigma = None if sigma_px is None else positive_scalar(sigma_px, "sigma_px")
    thr = None if inlier_threshold_px is None else positive_scalar(inlier_threshold_px, "inlier_threshold_px")
    if thr is None and sigma is not None:
        thr = 3.0 * sigma
    w_all = np.ones(len(pts)) if w_user is None else w_user

    inliers = np.ones(len(pts), dtype=bool)
    if robust is not None and "ransac" in robust:
        inliers, _ = ransac_inliers(pts, thr, np.random.default_rng(seed))

    n_iter, converged = 0, True
    for _round in range(5):  # re-decide the RANSAC inliers on orthogonal distances
        sub, w_sub = pts[inliers], w_all[inliers]
        if method == "algebraic":
            conic, n_iter, converged = fit_algebraic(sub, None if w_user is None else w_sub), 0, True
            _check_direct_fit_is_an_ellipse(sub, conic)
        elif method == "hyper":
            if w_user is not None:
                raise InvalidInputError("weights are not supported by the hyper fit")
            conic, n_iter, converged = fit_hyper(sub)
            if not conic.is_ellipse:
                raise InsufficientDataError(f"the hyper fit is not an ellipse ({conic.describe()}): arc too short or points not on an ellipse")
        else:
            conic, n_iter, converged = _initial_conic(sub, None if w_user is None else w_sub)
        p = np.array(conic.to_ellipse(), dtype=float)
        if method == "geometric":
            p, n_iter, converged = _geometric(pts, inliers, w_all, p, robust, sigma, max_iter, tol)
            if not (p[2] > 0 and p[3] > 0 and np.all(np.isfinite(p))):
                raise InsufficientDataError("the geometric fit degenerated (semi-axis -> 0)")
        # Residuals and Jacobian of every point at once (the distances do not
        # depend on the parametrisation; the covariance needs the canonical one).
        d_all, J_all = ellipse_residuals_and_jacobian(pts, _canonical(p))
        if robust is None or "ransac" not in robust:
            break
        scale = sigma if sigma is not None else float(np.sqrt(np.mean(d_all[inliers] ** 2)))
        new = np.abs(d_all) <= (thr if thr is not None else 3.0 * scale)
        if np.array_equal(new, inliers) or new.sum() < 6:
            break
        inliers = new

    if robust == "huber":
        scale = sigma if sigma is not None else robust_scale(d_all)
        inliers = np.abs(d_all) <= (thr if thr is not None else 3.0 * scale)

    p = _canonical(p)
    e = Ellipse(*(float(x) for x in p))
    _check_size(e, pts[inliers])  # a fit running off to infinity: the arc's fault, not the solver's
    if not converged and strict:
        raise FitDidNotConvergeError(f"{method} fit did not converge in {n_iter} iterations (tol = {tol})")
    d_in, J = d_all[inliers], J_all[inliers]
    turning, circle_rms = _circle_turning(pts[inliers])
    noise = sigma if sigma is not None else float(np.sqrt(np.mean(d_in**2)))
    if turning < min_arc_deg and circle_rms < 3.0 * noise:
        raise InsufficientDataError(
            f"arc too short to define an ellipse: the points turn by {turning:.1f} deg (< min_arc_deg = "
            f"{min_arc_deg}) and a circle fits them within the noise ({circle_rms:.3g} px vs {noise:.3g} px)"
        )
    cov = _covariance(J, w_all[inliers], d_in, sigma)
    _check_determined(e, cov)
    arc = _arc_deg(pts[inliers], e)
    try:
        conic = Conic.from_ellipse(*e)
    except InvalidInputError as exc:  # pragma: no cover - guarded by the checks above
        raise DegenerateConicError(str(exc)) from exc
    rms = float(np.sqrt(np.mean(d_all[inliers] ** 2)))
    return EllipseFit(conic, e, cov, rms, d_all, inliers, method, int(n_iter), bool(converged), arc)


def _geometric(pts, inliers, w_all, p0, robust, sigma, max_iter, tol):
    """LM on the inliers, with Huber IRLS when asked; returns (params, n_iter, converged)."""
    sub, w_sub = pts[inliers], w_all[inliers]
    if robust is None or "huber" not in robust:
        sol = fit_geometric_params(sub, p0, w_sub, max_iter, tol)
        return sol.params, sol.n_iter, sol.converged
    p, total = p0, 0
    w_prev, inner_converged = None, False
    while total < max_iter:
        d, _ = ellipse_distance(sub, p)
        scale = sigma if sigma is not None else max(robust_scale(d), 1e-12)
        w_h = huber_weights(d, scale)
        if inner_converged and np.max(np.abs(w_h - w_prev)) < 1e-9:
            return p, total, True
        # A few LM steps per reweighting: the weights, not LM, set the pace.
        sol = fit_geometric_params(sub, p, w_sub * w_h, min(5, max_iter - total), tol)
        p, total, w_prev, inner_converged = sol.params, total + sol.n_iter, w_h, sol.converged
    return p, total, False
