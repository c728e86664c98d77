"""Pose of a through-hole in a thick plate from both rims of its visible aperture.

The visible aperture (:mod:`estimate.thick.aperture`) is bounded by an arc of the
front-rim image and an arc of the back-rim image. Both are functions of one
circle pose and the thickness t: with front-rim centre ``c``, unit normal
``n`` (facing the camera) and radius ``r``, the back rim is centred at
``b = c - t n``. The image conic of a circle (centre ``p``, normal ``n``) is
``Q = K^-T C(p, n) K^-1`` with the cone of its rays (rays ``d`` that meet the
plane ``n.(X - p) = 0`` at distance r from ``p``)::

    C(p, n) = (n.p)^2 I - (n.p) (p n^T + n p^T) + (|p|^2 - r^2) n n^T,

negative inside (at ``d = p`` it is ``-(n.p)^2 r^2``) and homogeneous of
degree 2 in ``n``, so the unnormalised normal may be used. The fit minimises

    sum_i d(x_i, Q_rim(i))^2   over   (c, alpha, beta[, t]),

with ``d`` the signed orthogonal distance (:func:`estimate.ellipse_distance`;
Sampson's first-order distance on request), ``n ~ n0 + alpha u + beta v`` with
``(u, v) = plane_basis(n0)`` and ``rim(i)`` the rim of the boundary nearest to
the point at the current pose (:func:`split_rims`), re-evaluated between
Levenberg-Marquardt solves until it no longer changes. The Jacobian is
analytic: ``dd/dq = (x_f^T dQ/dq x_f) / |grad F(x_f)|`` at the foot point
``x_f`` (exact by the envelope theorem; the Sampson form is differentiated
directly). With ``t = 0`` the two rims coincide and the fit is the geometric
single-ellipse fit followed by the closed-form pose (both branches then fit
equally well); with ``t > 0`` the two branches of the closed form predict the
back rim on different sides and their residuals differ.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import least_squares

from ..errors import DegenerateConicError, FitDidNotConvergeError, InsufficientDataError, InvalidInputError
from ..fit.algebraic import fit_algebraic
from ..forward.geometry import Circle
from ..solver.position import circle_pose
from ..validate import as_finite_array, as_intrinsics, nonnegative_scalar, positive_scalar
from .aperture import BACK_RIM, DROPPED, FRONT_RIM
from .model import CORNER_MARGIN_PX, Distance, PoseChart, check_distance, rim_labels_at, rim_residuals

#: Fewest points an arc of the aperture's boundary must keep.
MIN_POINTS_PER_ARC = 3
_MAX_OUTER = 10
_CONTINUATION_STEPS = 4


# -- the fit ----------------------------------------------------------------------------
@dataclass(frozen=True)
class TwoRimFit:
    """Result of :func:`fit_two_rim_pose`.

    Attributes
    ----------
    front, back : Circle
        The front rim (the pose) and the back rim ``center - t normal``.
    thickness_mm, thickness_sigma_mm : float, float or None
        The thickness used or estimated, and its standard deviation when estimated.
    params, covariance : (P,), (P, P) arrays
        ``(cx, cy, cz [mm], alpha, beta [rad][, t [mm]])`` at the solution, with
        ``alpha``, ``beta`` small rotations of the normal towards the rows of
        :attr:`normal_basis`; covariance ``s^2 (J^T J)^-1`` with ``s = sigma_px``
        if given, else the residual standard deviation.
    normal_basis : (2, 3) array
        The tangent directions ``(u, v)`` of alpha and beta.
    rms_px : float
        RMS distance of the assigned points to their rims.
    labels : (N,) int8 array
        :data:`FRONT_RIM`, :data:`BACK_RIM` or :data:`DROPPED` per input point.
    n_dropped, n_iter, n_nfev, converged
        Points dropped near corners; rim re-assignments; function evaluations;
        whether the assignment settled and every solve converged.
    other_branch, other_branch_rms_px : Circle or None, float or None
        The fit started from the other closed-form branch, and its RMS (None
        when ``initial`` was given or the view is face-on).
    """

    front: Circle
    back: Circle
    thickness_mm: float
    thickness_sigma_mm: float | None
    params: np.ndarray
    covariance: np.ndarray
    normal_basis: np.ndarray
    rms_px: float
    labels: np.ndarray
    n_dropped: int
    n_iter: int
    n_nfev: int
    converged: bool
    other_branch: Circle | None
    other_branch_rms_px: float | None

    @property
    def sigma_center_mm(self) -> np.ndarray:
        """Standard deviations (3,) of the front-rim centre (mm)."""
        return np.sqrt(np.diag(self.covariance)[:3])

    @property
    def sigma_normal_deg(self) -> float:
        """RMS angular standard deviation of the normal, sqrt(var alpha + var beta) (deg)."""
        return float(np.rad2deg(np.sqrt(self.covariance[3, 3] + self.covariance[4, 4])))


class _Solution(NamedTuple):
    x: np.ndarray
    chart: PoseChart
    labels: np.ndarray
    residuals: np.ndarray
    n_iter: int
    n_nfev: int
    converged: bool


def _check_arcs(labels: np.ndarray, n_params: int, estimate_t: bool) -> None:
    counts = {rim: int(np.sum(labels == rim)) for rim in (FRONT_RIM, BACK_RIM)}
    if counts[FRONT_RIM] + counts[BACK_RIM] <= n_params:
        raise InsufficientDataError(
            f"{counts[FRONT_RIM] + counts[BACK_RIM]} assigned edge points cannot determine {n_params} parameters"
        )
    present = [rim for rim in counts if counts[rim] > 0]
    # Both arcs exist on an oblique view; each must be sampled for its rim to constrain the pose.
    for rim in present:
        if counts[rim] < MIN_POINTS_PER_ARC:
            name = "front" if rim == FRONT_RIM else "back"
            raise InsufficientDataError(
                f"the {name}-rim arc has {counts[rim]} points; at least {MIN_POINTS_PER_ARC} are needed"
            )
    if estimate_t and len(present) < 2:
        raise InsufficientDataError("estimating the thickness needs points on both the front and the back rim")


class _Cached:
    """Residuals and Jacobian of one assignment, computed once per parameter vector
    (least_squares asks for them in separate calls)."""

    def __init__(self, pts, labels, chart, radius, Kinv, distance):
        self.args = (pts, labels, chart, radius, Kinv, distance)
        self.x, self.value = None, None

    def __call__(self, x):
        if self.x is None or not np.array_equal(x, self.x):
            self.x, self.value = x.copy(), rim_residuals(x, *self.args)
        return self.value

    def fun(self, x):
        return self(x)[0]

    def jac(self, x):
        return self(x)[1]


def _lm(x, pts, labels, chart, radius, Kinv, distance):
    keep = labels != DROPPED
    model = _Cached(pts[keep], labels[keep], chart, radius, Kinv, distance)
    tol = 1e-14  # the residuals are sub-pixel: run to machine precision
    return least_squares(model.fun, x, jac=model.jac, method="lm", x_scale="jac", xtol=tol, ftol=tol, gtol=tol)


def _solve(pts, Kinv, radius, start: Circle, thickness, estimate_t, margin, distance) -> _Solution:
    chart = PoseChart.at(start.normal, thickness, estimate_t)
    x = chart.start(start.center, thickness)
    labels = rim_labels_at(x, chart, radius, Kinv, pts, margin, "sampson")
    previous = None
    n_nfev, ok, settled = 0, True, False
    # Alternate: solve with the assignment fixed (Sampson distances, cheap), re-assign.
    for outer in range(1, _MAX_OUTER + 1):
        _check_arcs(labels, len(x), estimate_t)
        sol = _lm(x, pts, labels, chart, radius, Kinv, "sampson")
        n_nfev += sol.nfev
        ok = ok and sol.status > 0
        c, n_raw, t = chart.unpack(sol.x)
        # Re-centre the chart on the new normal so that alpha, beta stay small.
        chart = PoseChart.at(n_raw / np.linalg.norm(n_raw), thickness, estimate_t)
        x = chart.start(c, t)
        new = rim_labels_at(x, chart, radius, Kinv, pts, margin, "sampson")
        if previous is not None:
            # A point that keeps changing rim is as ambiguous as one at a corner.
            new[(new != labels) & (labels != previous)] = DROPPED
        if np.array_equal(new, labels):
            settled = True
            break
        previous, labels = labels, new
    if distance == "orthogonal":
        # Polish with the exact distance from the Sampson optimum (a few evaluations).
        sol = _lm(x, pts, labels, chart, radius, Kinv, "orthogonal")
        n_nfev += sol.nfev
        ok = ok and sol.status > 0
        x = sol.x
    keep = labels != DROPPED
    r, _ = rim_residuals(x, pts[keep], labels[keep], chart, radius, Kinv, distance)
    return _Solution(x, chart, labels, r, outer, n_nfev, ok and settled)


def _refine(pts, Kinv, radius, start, thickness, estimate_t, margin, distance) -> _Solution:
    """Refine one start; if it fails, creep up on the thickness from 0 (the
    single-ellipse pose is the exact t = 0 solution) in steps of t / 4."""
    try:
        if estimate_t:
            # From a poor start a free t runs away: fit the pose at the nominal t first.
            start = _circles(_solve(pts, Kinv, radius, start, thickness, False, margin, "sampson"), radius)[0]
        return _solve(pts, Kinv, radius, start, thickness, estimate_t, margin, distance)
    except (DegenerateConicError, InsufficientDataError):
        for k in range(1, _CONTINUATION_STEPS + (1 if estimate_t else 0)):
            sol = _solve(pts, Kinv, radius, start, thickness * k / _CONTINUATION_STEPS, False, margin, "sampson")
            start = _circles(sol, radius)[0]
        return _solve(pts, Kinv, radius, start, thickness, estimate_t, margin, distance)


def _start_circles(pts, K, radius, initial) -> list[Circle]:
    if initial is not None:
        if not isinstance(initial, Circle):
            raise InvalidInputError(f"initial must be an estimate.Circle, got {type(initial).__name__}")
        return [initial]
    conic = fit_algebraic(pts)
    if not conic.is_ellipse:
        raise DegenerateConicError(f"the single-ellipse fit of the points is a {conic.describe()}")
    a, b = circle_pose(conic, K, radius)
    return [a] if a == b else [a, b]


def fit_two_rim_pose(
    points,
    K,
    radius_mm: float,
    thickness_mm: float,
    initial: Circle | None = None,
    *,
    sigma_px: float | None = None,
    estimate_thickness: bool = False,
    corner_margin_px: float = CORNER_MARGIN_PX,
    distance: Distance = "orthogonal",
) -> TwoRimFit:
    """Fit a through-hole's pose to the edge points of its visible aperture.

    Model (module docstring): each point lies on the image of the front rim
    ``(c, n, r)`` or of the back rim ``(c - t n, n, r)``; minimise the sum of
    squared orthogonal distances to the assigned rims over ``c`` (3), ``n``
    (2 angles) and, if ``estimate_thickness``, ``t``.

    Parameters
    ----------
    points : (N, 2) array
        Edge points of one aperture, undistorted pixels.
    K : (3, 3) array
        Intrinsics.
    radius_mm : float
        Hole radius r > 0 (mm).
    thickness_mm : float
        Plate thickness t >= 0 (mm); the initial value when estimated (> 0).
    initial : Circle, optional
        Starting front rim. By default both branches of the closed form
        (:func:`estimate.circle_pose`) on a direct single-ellipse fit are
        refined and the one with the smaller residual is kept.
    sigma_px : float, optional
        Known edge noise (px) for the covariance; otherwise the residual
        standard deviation ``sqrt(sum r^2 / (m - P))`` is used.
    estimate_thickness : bool
        Estimate t as a sixth parameter.
    corner_margin_px : float
        Points this close to a corner are not used (see :func:`split_rims`).
    distance : {"orthogonal", "sampson"}
        Exact orthogonal distance (default) or Sampson's approximation.

    Returns
    -------
    TwoRimFit

    Raises
    ------
    InvalidInputError
        Non-finite or mis-shaped input, radius <= 0, thickness < 0, sigma <= 0,
        or ``estimate_thickness`` with a zero initial thickness.
    InsufficientDataError
        Too few points overall or on an arc.
    FitDidNotConvergeError
        No branch could be refined (the pose left the region where both rims
        image as ellipses).
    """
    pts = as_finite_array(points, "points", (None, 2))
    K = as_intrinsics(K)
    radius = positive_scalar(radius_mm, "radius_mm")
    thickness = nonnegative_scalar(thickness_mm, "thickness_mm")
    sigma = None if sigma_px is None else positive_scalar(sigma_px, "sigma_px")
    margin = nonnegative_scalar(corner_margin_px, "corner_margin_px")
    check_distance(distance)
    if estimate_thickness and thickness == 0:
        raise InvalidInputError("estimate_thickness needs a positive initial thickness_mm")
    n_params = 6 if estimate_thickness else 5
    if len(pts) <= n_params:
        raise InsufficientDataError(f"{len(pts)} points cannot determine {n_params} parameters")
    Kinv = np.linalg.inv(K)
    solutions, failures = [], []
    for start in _start_circles(pts, K, radius, initial):
        try:
            solutions.append(_refine(pts, Kinv, radius, start, thickness, estimate_thickness, margin, distance))
        except (DegenerateConicError, InsufficientDataError) as exc:
            # One branch may wander off (its rims stop overlapping, or one arc empties)
            # while the other fits: only when every start fails is the input at fault.
            failures.append(exc)
    if not solutions:
        if all(isinstance(e, InsufficientDataError) for e in failures):
            raise failures[0]
        raise FitDidNotConvergeError(f"no branch could be refined: {'; '.join(map(str, failures))}")
    rms = [float(np.sqrt(np.mean(s.residuals**2))) for s in solutions]
    order = np.argsort(rms)
    best = solutions[order[0]]
    other = solutions[order[1]] if len(solutions) > 1 else None
    return _result(best, other, rms, order, pts, Kinv, radius, sigma, distance)


def two_rim_fit_at(points, K, radius_mm: float, thickness_mm: float, circle: Circle, *,
                   sigma_px: float | None = None, corner_margin_px: float = CORNER_MARGIN_PX,
                   distance: Distance = "orthogonal") -> TwoRimFit:
    """The :class:`TwoRimFit` of a given pose, not refined: the rims' labels,
    residuals and covariance ``s^2 (J^T J)^-1`` at ``circle`` (the front rim)
    for the points (N, 2, undistorted pixels), as :func:`fit_two_rim_pose`
    reports them at its optimum.

    For a pose that already is the points' least-squares fit: on a thin plate
    (``thickness_mm = 0``) the closed form on the geometric ellipse fit is
    (the circle's image has the ellipse's five degrees of freedom), where a
    refit only repeats it (0.6 s of the thin plate's 30 holes)."""
    pts = as_finite_array(points, "points", (None, 2))
    K = as_intrinsics(K)
    radius = positive_scalar(radius_mm, "radius_mm")
    thickness = nonnegative_scalar(thickness_mm, "thickness_mm")
    sigma = None if sigma_px is None else positive_scalar(sigma_px, "sigma_px")
    if not isinstance(circle, Circle):
        raise InvalidInputError(f"circle must be an estimate.Circle, got {type(circle).__name__}")
    check_distance(distance)
    Kinv = np.linalg.inv(K)
    chart = PoseChart.at(circle.normal, thickness, False)
    x = chart.start(circle.center, thickness)
    labels = rim_labels_at(x, chart, radius, Kinv, pts, nonnegative_scalar(corner_margin_px, "corner_margin_px"),
                           "sampson")
    _check_arcs(labels, len(x), False)
    keep = labels != DROPPED
    r, _ = rim_residuals(x, pts[keep], labels[keep], chart, radius, Kinv, distance)
    sol = _Solution(x, chart, labels, r, 0, 0, True)
    return _result(sol, None, [float(np.sqrt(np.mean(r**2)))], [0], pts, Kinv, radius, sigma, distance)


def _circles(sol: _Solution, radius: float) -> tuple[Circle, Circle]:
    c, n_raw, t = sol.chart.unpack(sol.x)
    n = n_raw / np.linalg.norm(n_raw)
    return Circle(c, n, radius), Circle(c - t * n, n, radius)


def _result(best, other, rms, order, pts, Kinv, radius, sigma, distance) -> TwoRimFit:
    keep = best.labels != DROPPED
    _, J = rim_residuals(best.x, pts[keep], best.labels[keep], best.chart, radius, Kinv, distance)
    m, P = J.shape
    s2 = sigma**2 if sigma is not None else float(best.residuals @ best.residuals) / max(m - P, 1)
    # Pseudo-inverse guards an exactly face-on, thickness-0 view, where no parameter is lost
    # but round-off can make J^T J numerically rank-deficient.
    cov = s2 * np.linalg.pinv(J.T @ J)
    front, back = _circles(best, radius)
    t = float(best.chart.unpack(best.x)[2])
    return TwoRimFit(
        front=front,
        back=back,
        thickness_mm=t,
        thickness_sigma_mm=float(np.sqrt(cov[5, 5])) if best.chart.estimate_t else None,
        params=best.x,
        covariance=cov,
        normal_basis=np.stack([best.chart.u, best.chart.v]),
        rms_px=rms[order[0]],
        labels=best.labels,
        n_dropped=int(np.sum(best.labels == DROPPED)),
        n_iter=best.n_iter,
        n_nfev=best.n_nfev,
        converged=best.converged,
        other_branch=None if other is None else _circles(other, radius)[0],
        other_branch_rms_px=None if other is None else rms[order[1]],
    )


__all__ = ["TwoRimFit", "fit_two_rim_pose", "two_rim_fit_at", "MIN_POINTS_PER_ARC"]
