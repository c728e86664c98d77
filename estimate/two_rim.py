"""Pose of a through-hole in a thick plate from both rims of its visible aperture.

The visible aperture (:mod:`estimate.aperture`) is bounded by an arc of the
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
from typing import Literal, NamedTuple

import numpy as np
from scipy.optimize import least_squares

from ._errors import DegenerateConicError, FitDidNotConvergeError, InsufficientDataError, InvalidInputError
from ._validate import as_finite_array, as_intrinsics, positive_scalar
from .aperture import BACK_RIM, DROPPED, FRONT_RIM, aperture_arcs, nonnegative_scalar
from .conic import Conic, ellipse_mask
from .ellipse_distance import ellipse_distance
from .fit_algebraic import fit_algebraic
from .geometry import Circle, plane_basis
from .position import circle_pose

Distance = Literal["orthogonal", "sampson"]

#: Points closer than this to a corner are not assigned to a rim: there both
#: rims pass within a few noise sigmas and the assignment is a guess.
CORNER_MARGIN_PX = 0.3
#: Fewest points an arc of the aperture's boundary must keep.
MIN_POINTS_PER_ARC = 3
_MAX_OUTER = 10
_CONTINUATION_STEPS = 4


# -- forward model: rim conics and their derivatives -------------------------------
def circle_cone(p: np.ndarray, n: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cone ``C(p, n)`` (3, 3) of a circle and its derivatives
    ``dC/dp_k`` and ``dC/dn_k`` (3, 3, 3), index k first."""
    E = np.eye(3)
    s = n @ p
    S = np.outer(p, n) + np.outer(n, p)
    nn = np.outer(n, n)
    m = p @ p - r * r
    C = s * s * E - s * S + m * nn
    en = E[:, :, None] * n[None, None, :] + n[None, :, None] * E[:, None, :]  # e_k n^T + n e_k^T
    ep = E[:, :, None] * p[None, None, :] + p[None, :, None] * E[:, None, :]  # e_k p^T + p e_k^T
    dC_dp = 2 * s * n[:, None, None] * E - n[:, None, None] * S - s * en + 2 * p[:, None, None] * nn
    dC_dn = 2 * s * p[:, None, None] * E - p[:, None, None] * S - s * ep + m * en
    return C, dC_dp, dC_dn


class _Chart(NamedTuple):
    """Parameters ``(cx, cy, cz, alpha, beta[, t])``: normal ``n0 + alpha u + beta v``."""

    n0: np.ndarray
    u: np.ndarray
    v: np.ndarray
    thickness: float  # used when t is not a parameter
    estimate_t: bool

    @classmethod
    def at(cls, normal: np.ndarray, thickness: float, estimate_t: bool) -> "_Chart":
        u, v = plane_basis(normal)
        return cls(np.asarray(normal, float), u, v, thickness, estimate_t)

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        n_raw = self.n0 + x[3] * self.u + x[4] * self.v
        return x[:3], n_raw, (x[5] if self.estimate_t else self.thickness)

    def start(self, center: np.ndarray, thickness: float) -> np.ndarray:
        return np.concatenate([center, [0.0, 0.0], [thickness] if self.estimate_t else []])


def rim_conics(x: np.ndarray, chart: _Chart, radius: float, Kinv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unnormalised conics (2, 3, 3) of the front and back rim at parameters
    ``x`` and their derivatives (2, P, 3, 3)."""
    c, n_raw, t = chart.unpack(x)
    norm = np.linalg.norm(n_raw)
    nh = n_raw / norm
    b = c - t * nh
    Cf, dCf_dp, dCf_dn = circle_cone(c, n_raw, radius)
    Cb, dCb_dp, dCb_dn = circle_cone(b, n_raw, radius)
    db_dn = -t * (np.eye(3) - np.outer(nh, nh)) / norm  # (3 k, 3 j): d b_k / d n_j
    dCb_dn = dCb_dn + np.einsum("kab,kj->jab", dCb_dp, db_dn)
    dn = np.stack([chart.u, chart.v])  # d n_raw / d(alpha, beta)
    d_front = [dCf_dp, np.einsum("kab,qk->qab", dCf_dn, dn)]
    d_back = [dCb_dp, np.einsum("kab,qk->qab", dCb_dn, dn)]
    if chart.estimate_t:
        d_front.append(np.zeros((1, 3, 3)))
        d_back.append(np.einsum("kab,k->ab", dCb_dp, -nh)[None])
    C = np.stack([Cf, Cb])
    dC = np.stack([np.concatenate(d_front), np.concatenate(d_back)])
    Q = Kinv.T @ C @ Kinv
    dQ = Kinv.T @ dC @ Kinv
    return Q, dQ


# -- distances ------------------------------------------------------------------------
def _homogeneous(points: np.ndarray) -> np.ndarray:
    return np.column_stack([points, np.ones(len(points))])


def _signed_distance(points: np.ndarray, Q: np.ndarray, dQ: np.ndarray | None, distance: Distance):
    """Signed distances (M,) (> 0 outside) of points to the conic ``Q`` and their
    derivatives (M, P) for the conic derivatives ``dQ`` (P, 3, 3)."""
    h = _homogeneous(points)
    if distance == "orthogonal":
        d, feet = ellipse_distance(points, Conic(Q))
        hf = _homogeneous(feet)
        if dQ is None:
            return d, None
        grad = 2 * np.linalg.norm((hf @ Q)[:, :2], axis=1)
        return d, np.einsum("ma,pab,mb->mp", hf, dQ, hf) / grad[:, None]
    q = h @ Q
    val = np.einsum("ma,ma->m", h, q)
    w = q[:, :2]
    nw = np.linalg.norm(w, axis=1)
    d = val / (2 * nw)
    if dQ is None:
        return d, None
    dQh = np.einsum("pab,mb->mpa", dQ, h)
    dval = np.einsum("ma,mpa->mp", h, dQh)
    dnw = np.einsum("ma,mpa->mp", w, dQh[:, :, :2]) / nw[:, None]
    return d, dval / (2 * nw[:, None]) - (val / (2 * nw * nw))[:, None] * dnw


# -- splitting the boundary into its two rims ---------------------------------------
class RimSplit(NamedTuple):
    """Per-point rim labels (:data:`FRONT_RIM`, :data:`BACK_RIM`, or
    :data:`DROPPED` within the corner margin), the signed distances (N, 2)
    to the front and back rim (px, > 0 outside), the corners (k, 2), and
    how many points were dropped."""

    labels: np.ndarray
    distances: np.ndarray
    corners: np.ndarray
    n_dropped: int


def split_rims(
    points,
    front_conic: Conic,
    back_conic: Conic,
    corner_margin_px: float = CORNER_MARGIN_PX,
    distance: Distance = "orthogonal",
) -> RimSplit:
    """Assign edge points to the front-rim or the back-rim arc of an aperture.

    The aperture is ``{F_front <= 0} & {F_back <= 0}``, so its signed distance
    is ``max(d_front, d_back)`` (exactly inside; outside, except in the wedges
    beyond the corners): each point goes to the rim that attains the maximum.
    For a point inside both ellipses, as on a boundary with small noise, that
    is the nearer rim. Points within ``corner_margin_px`` of a corner are
    ambiguous and labelled :data:`DROPPED`.

    Parameters
    ----------
    points : (N, 2) array
        Undistorted pixel points.
    front_conic, back_conic : Conic
        Rim images at the current pose.
    corner_margin_px : float
        Radius around each corner in which points are dropped.
    distance : {"orthogonal", "sampson"}
        Exact orthogonal distance or Sampson's first-order approximation.
    """
    pts = as_finite_array(points, "points", (None, 2))
    margin = nonnegative_scalar(corner_margin_px, "corner_margin_px")
    _check_distance(distance)
    d = np.column_stack(
        [_signed_distance(pts, conic.matrix, None, distance)[0] for conic in (front_conic, back_conic)]
    )
    if front_conic == back_conic:  # thickness 0: one ellipse, one rim
        return RimSplit(np.full(len(pts), FRONT_RIM, np.int8), d, np.empty((0, 2)), 0)
    corners = aperture_arcs(front_conic, back_conic)[2]
    labels = np.where(d[:, 0] >= d[:, 1], FRONT_RIM, BACK_RIM).astype(np.int8)
    if len(corners):
        near = np.min(np.linalg.norm(pts[:, None, :] - corners[None], axis=2), axis=1) < margin
        labels[near] = DROPPED
    return RimSplit(labels, d, corners, int(np.sum(labels == DROPPED)))


def _check_distance(distance: str) -> None:
    if distance not in ("orthogonal", "sampson"):
        raise InvalidInputError(f"distance must be 'orthogonal' or 'sampson', got {distance!r}")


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
    chart: _Chart
    labels: np.ndarray
    residuals: np.ndarray
    n_iter: int
    n_nfev: int
    converged: bool


def _residuals(x, pts, labels, chart, radius, Kinv, distance):
    Q, dQ = rim_conics(x, chart, radius, Kinv)
    r = np.empty(len(pts))
    J = np.empty((len(pts), len(x)))
    for rim in (FRONT_RIM, BACK_RIM):
        sel = labels == rim
        if np.any(sel):
            # Sampson's distance is defined for any conic, so the LM may pass through poses
            # whose rim images are not ellipses; the exact distance needs an ellipse.
            if distance == "orthogonal" and not ellipse_mask(Q[rim] / np.linalg.norm(Q[rim])):
                raise DegenerateConicError("a rim's image is not an ellipse at this pose")
            r[sel], J[sel] = _signed_distance(pts[sel], Q[rim], dQ[rim], distance)
    return r, J


def _labels_at(x, chart, radius, Kinv, pts, margin, distance) -> np.ndarray:
    Q, _ = rim_conics(x, chart, radius, Kinv)
    if chart.unpack(x)[2] == 0:
        return np.full(len(pts), FRONT_RIM, np.int8)
    return split_rims(pts, Conic(Q[0]), Conic(Q[1]), margin, distance).labels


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
            self.x, self.value = x.copy(), _residuals(x, *self.args)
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
    chart = _Chart.at(start.normal, thickness, estimate_t)
    x = chart.start(start.center, thickness)
    labels = _labels_at(x, chart, radius, Kinv, pts, margin, "sampson")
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
        chart = _Chart.at(n_raw / np.linalg.norm(n_raw), thickness, estimate_t)
        x = chart.start(c, t)
        new = _labels_at(x, chart, radius, Kinv, pts, margin, "sampson")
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
    r, _ = _residuals(x, pts[keep], labels[keep], chart, radius, Kinv, distance)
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
    _check_distance(distance)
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


def _circles(sol: _Solution, radius: float) -> tuple[Circle, Circle]:
    c, n_raw, t = sol.chart.unpack(sol.x)
    n = n_raw / np.linalg.norm(n_raw)
    return Circle(c, n, radius), Circle(c - t * n, n, radius)


def _result(best, other, rms, order, pts, Kinv, radius, sigma, distance) -> TwoRimFit:
    keep = best.labels != DROPPED
    _, J = _residuals(best.x, pts[keep], best.labels[keep], best.chart, radius, Kinv, distance)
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


def common_mode_covariance(fit: TwoRimFit, points, K, gains, sigmas, distance: Distance = "orthogonal") -> np.ndarray:
    """Parameter covariance (P, P) from errors common to all points of a fit.

    Each of k common errors (e.g. a grey level the edge detector estimated
    once for the whole boundary) with standard deviation ``sigmas[j]`` moves
    every point along its normal by ``gains[:, j]`` per unit error, so it
    changes the residuals by ``g_j`` together; to first order the fit moves
    by ``-(J^T J)^-1 J^T g_j``, and the covariance is
    ``sum_j sigma_j^2 dx_j dx_j^T`` (the errors independent of each other
    and of the points' own noise, so it adds to :attr:`TwoRimFit.covariance`).

    Parameters
    ----------
    fit : TwoRimFit
        The fit, on exactly ``points``.
    points : (N, 2) array
        The points it was fitted to (undistorted pixels).
    K : (3, 3) array
        Intrinsics.
    gains : (N, k) array
        Shift (px) of each point along its outward normal per unit error.
    sigmas : (k,) array
        Standard deviations of the k errors.
    """
    pts = as_finite_array(points, "points", (None, 2))
    g = as_finite_array(gains, "gains", (len(pts), None))
    sig = as_finite_array(sigmas, "sigmas", (g.shape[1],))
    u, v = fit.normal_basis
    w = fit.front.normal - (fit.front.normal @ u) * u - (fit.front.normal @ v) * v
    chart = _Chart(w / np.linalg.norm(w), u, v, fit.thickness_mm, fit.thickness_sigma_mm is not None)
    keep = fit.labels != DROPPED
    _, J = _residuals(fit.params, pts[keep], fit.labels[keep], chart, fit.front.radius,
                      np.linalg.inv(as_intrinsics(K)), distance)
    dx = np.linalg.lstsq(J, g[keep] * sig[None, :], rcond=None)[0]  # (P, k)
    return dx @ dx.T


__all__ = ["TwoRimFit", "common_mode_covariance", "RimSplit", "fit_two_rim_pose", "split_rims", "circle_cone", "rim_conics"]
