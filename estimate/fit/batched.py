"""Ellipses in the regular shape parameters, vectorised over stacks (what
:mod:`uncertainty` propagates and samples): conic <-> ellipse, the
signed orthogonal distance of points to a stack of ellipses, and the
geometric (orthogonal-distance) fit whose covariance :func:`uncertainty.linear`
propagates.

Shape parameters ``e = (cu, cv, p, q, r)``: the ellipse is
``F(x) = (x - c)^T A (x - c) = 1`` with ``c = (cu, cv)`` (pixels) and
``A = [[p, q], [q, r]]`` (1 / px^2) positive definite. Unlike (a, b, theta)
this parameterisation stays regular for a circle (a face-on view), where
theta is undefined.

Distance derivatives use the envelope theorem: at the foot point X of a point
P, ``d(P) = N . (P - X)`` with N the outward unit normal, and for any shape
parameter ``dd/de = (dF/de)(X) / |grad F(X)|`` (the foot point's own motion
is tangent and drops out at first order). The fit is Gauss-Newton /
Levenberg-Marquardt on these analytic derivatives.

Why this module beside ``estimate.fit_ellipse`` / ``estimate.ellipse_distance``:
the start of the fit *is* estimate's direct fit (``estimate.fit_algebraic``,
Halir-Flusser), and the minimiser is the same (tests: equal to
``estimate.fit_ellipse(points, method="geometric")`` within 2e-8 of the fit's
standard deviation, residuals within 1e-8 px of estimate's exact Eberly
distance). What estimate lacks is a fit *vectorised over a stack of point
sets* and the distance Jacobian in the regular ``(cu, cv, p, q, r)``
parameters: the Monte Carlo of :func:`uncertainty.monte_carlo` re-fits
thousands of re-noised point sets per circle, and the posterior evaluates
the distances for every walker at once. Measured (one thread, 80 points,
1000 re-noised sets of a 30 deg circle): 5 800 fits/s batched against 280
fits/s calling ``estimate.fit_ellipse`` per set (620/s calling this fit per
set), so the 2 000-20 000 trials of one Monte Carlo take 0.3-3.5 s instead of
7-70 s.
"""

from __future__ import annotations

import numpy as np

from ..errors import DegenerateConicError, EstimateError, FitDidNotConvergeError
from .algebraic import fit_algebraic
from .distance import foot_points_local

#: Newton iterations of the foot-point solve. Started at the point's
#: elliptic angle, the error after k steps is ~ (d/b)^(2^k); 3 steps reach (checked against 10 in the tests)
#: round-off for points within a few pixels of ellipses a few pixels wide.
SHAPE_FOOT_ITERATIONS = 3


def conic_to_shape(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shape parameters (..., 5) of conics (..., 3, 3) and a validity mask (real ellipse)."""
    Q = np.asarray(Q, dtype=np.float64)
    A, B, C = Q[..., 0, 0], Q[..., 0, 1], Q[..., 1, 1]
    D, E, F = Q[..., 0, 2], Q[..., 1, 2], Q[..., 2, 2]
    det = A * C - B * B
    with np.errstate(divide="ignore", invalid="ignore"):
        cu = (B * E - C * D) / det
        cv = (B * D - A * E) / det
        f0 = F + D * cu + E * cv  # value at the centre
        scale = -1.0 / f0
        valid = (det > 0) & np.isfinite(f0) & (f0 * (A + C) < 0)
    e = np.stack([cu, cv, A * scale, B * scale, C * scale], axis=-1)
    return e, valid


def shape_to_conic(e: np.ndarray) -> np.ndarray:
    """Conic matrices (..., 3, 3), unnormalised, of shape parameters (..., 5)."""
    e = np.asarray(e, dtype=np.float64)
    cu, cv, p, q, r = (e[..., k] for k in range(5))
    D = -(p * cu + q * cv)
    E = -(q * cu + r * cv)
    F = p * cu * cu + 2 * q * cu * cv + r * cv * cv - 1.0
    return np.stack([np.stack([p, q, D], -1), np.stack([q, r, E], -1), np.stack([D, E, F], -1)], -2)


def shape_axes(e: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Semi-axes a >= b, and cos/sin of the major axis' angle, of shape parameters (..., 5)."""
    p, q, r = e[..., 2], e[..., 3], e[..., 4]
    half = 0.5 * (p + r)
    disc = np.sqrt(0.25 * (p - r) ** 2 + q * q)
    mu_small, mu_large = half - disc, half + disc
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = 1.0 / np.sqrt(mu_small), 1.0 / np.sqrt(mu_large)
    phi = 0.5 * np.arctan2(2 * q, p - r) + 0.5 * np.pi  # major axis: eigenvector of the small eigenvalue
    return a, b, np.cos(phi), np.sin(phi)


def shape_foot_iterations(axis_ratio: float) -> int:
    """Newton iterations of the foot-point solve that reach ~1e-7 px for ellipses
    of minor/major ``axis_ratio`` and points up to ~3 px off the curve: the
    elliptic-angle start is exact for a circle and its error grows with the
    eccentricity. Measured against 6 iterations (80 points at 5x the 0.2 px
    bench noise, 5 seeds): 1 iteration 1e-14 px at 5 deg tilt and 1e-10 px at
    20 deg (b/a >= 0.94); 2 iterations 1e-14 px at 40 deg and 3e-7 px at 60 deg
    (b/a >= 0.5); beyond that :data:`SHAPE_FOOT_ITERATIONS`."""
    if axis_ratio >= 0.94:
        return 1
    if axis_ratio >= 0.5:
        return 2
    return SHAPE_FOOT_ITERATIONS


#: Newton step (rad of elliptic angle) below which a foot point counts as
#: converged: the distance's error is second order in it, < 1e-9 px here.
_FOOT_STEP_TOL = 1e-6


def _unconverged_feet(x, y, a, b, ab, ct, st, fx, fy, d):
    """Mask of the foot points (at elliptic angle t, ``ct, st = cos t, sin t``,
    foot ``(fx, fy) = (a ct, b st)``, signed distance ``d``) that the few Newton
    steps did not get right, to be re-solved by estimate's exact Eberly root
    finding: a Newton step still above :data:`_FOOT_STEP_TOL` (tested as
    ``|g| < tol |g'|``, no division), a foot in another quadrant than its
    point (Newton jumped to the far side), or a point inside the ellipse deeper
    than the smallest radius of curvature b^2/a (past the evolute several feet
    are stationary and Newton may pick a wrong one; at a converged foot the
    offset is along the normal, so "inside deeper than b^2/a" is
    ``d < -b^2/a``). Measured (tests/uncertainty/test_ellipse.py): with 3
    steps alone 3 % of the points 3 px off an ellipse of b/a = 0.34 (70 deg)
    landed on the far side (distance error ~50 px); with this check the error
    is < 1e-9 px at any eccentricity. Near-circles never trigger it, so the
    posterior's cost is unchanged at moderate tilts."""
    g = st * (ab * ct - x * a) + y * b * ct
    gp = ab * (ct * ct - st * st) - x * fx - y * fy
    return ~(np.abs(g) < _FOOT_STEP_TOL * np.abs(gp)) | (fx * x < 0) | (fy * y < 0) | (d < -b * b / a)


def _foot_distances(t, x, y, a, b):
    """cos t, sin t, the foot (a cos t, b sin t), the unit outward normal there
    and the signed distance of (x, y), ellipse-local frame."""
    ct, st = np.cos(t), np.sin(t)
    fx, fy = a * ct, b * st
    nx, ny = ct / a, st / b
    norm = np.hypot(nx, ny)
    nx, ny = nx / norm, ny / norm
    return ct, st, fx, fy, nx, ny, nx * (x - fx) + ny * (y - fy)


def shape_distances(points: np.ndarray, e: np.ndarray, *, with_foot: bool = False, iterations: int = SHAPE_FOOT_ITERATIONS):
    """Signed orthogonal distances (..., N) of points (N, 2) or (..., N, 2) to
    ellipses with shape parameters (..., 5); positive outside.

    With ``with_foot`` also returns the foot points (..., N, 2) and the outward
    unit normals there (..., N, 2), image frame. ``iterations``: Newton steps of
    the foot-point solve (:func:`shape_foot_iterations` picks fewer for near-circles);
    feet they leave unconverged are re-solved exactly (:func:`_unconverged_feet`).
    """
    a, b, c, s = (x[..., None] for x in shape_axes(e))
    dx = points[..., 0] - e[..., 0:1]
    dy = points[..., 1] - e[..., 1:2]
    x = c * dx + s * dy
    y = -s * dx + c * dy
    t = np.arctan2(a * y, b * x)
    ab = a * a - b * b
    for _ in range(iterations):
        ct, st = np.cos(t), np.sin(t)
        g = ab * st * ct - x * a * st + y * b * ct
        gp = ab * (ct * ct - st * st) - x * a * ct - y * b * st
        t = t - g / np.where(gp != 0, gp, 1e-300)
    # the check and the distance share one cos/sin of the final angle (the check cost ~20 % of a
    # posterior's log-probability when it recomputed them)
    ct, st, fx, fy, nx, ny, d = _foot_distances(t, x, y, a, b)
    bad = _unconverged_feet(x, y, a, b, ab, ct, st, fx, fy, d)
    if np.any(bad):
        ab_full = np.broadcast_arrays(a, b, x)
        X0, X1 = foot_points_local(x[bad], y[bad], ab_full[0][bad], ab_full[1][bad])
        t = t.copy()
        t[bad] = np.arctan2(X1 / ab_full[1][bad], X0 / ab_full[0][bad])
        ct, st, fx, fy, nx, ny, d = _foot_distances(t, x, y, a, b)
    if not with_foot:
        return d
    foot = np.stack([e[..., 0:1] + c * fx - s * fy, e[..., 1:2] + s * fx + c * fy], -1)
    normal = np.stack([c * nx - s * ny, s * nx + c * ny], -1)
    return d, foot, normal


def shape_distance_jacobian(points: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distances (..., N) and their analytic Jacobian (..., N, 5) with respect
    to the shape parameters (envelope theorem, see module docstring)."""
    d, X, _ = shape_distances(points, e, with_foot=True)
    xc = X[..., 0] - e[..., 0:1]
    yc = X[..., 1] - e[..., 1:2]
    p, q, r = e[..., 2:3], e[..., 3:4], e[..., 4:5]
    gx = 2 * (p * xc + q * yc)
    gy = 2 * (q * xc + r * yc)
    gn = np.hypot(gx, gy)
    J = np.stack([-gx, -gy, xc * xc, 2 * xc * yc, yc * yc], -1) / gn[..., None]
    return d, J


def fit_shape_algebraic(points: np.ndarray) -> np.ndarray:
    """Shape parameters (5,) of the direct least-squares ellipse of one point
    set: ``estimate.fit_algebraic`` (Fitzgibbon, Pilu & Fisher 1999 in Halir &
    Flusser's 1998 form, on Hartley-normalised points), the start of
    :func:`fit_shapes_geometric`. Its failures become :class:`estimate.DegenerateConicError` (no ellipse) or :class:`estimate.FitDidNotConvergeError`."""
    try:
        conic = fit_algebraic(points)
    except EstimateError as exc:
        raise DegenerateConicError(f"no ellipse fits the edge points: {exc}") from exc
    e, valid = conic_to_shape(conic.matrix)
    if not valid:
        raise DegenerateConicError("the direct ellipse fit returned a non-ellipse")
    return e


def fit_shapes_geometric(points: np.ndarray, start: np.ndarray | None = None, *, iterations: int = 50,
                  tol: float = 1e-10) -> np.ndarray:
    """Orthogonal-distance (geometric) ellipse fit, vectorised over a stack of
    point sets: points (..., N, 2), start (..., 5) (default: the algebraic
    fit, single set only). Levenberg-Marquardt with per-set damping on the
    analytic Jacobian of :func:`shape_distance_jacobian`. Returns shape parameters
    (..., 5). Raises :class:`estimate.DegenerateConicError` (no ellipse) or :class:`estimate.FitDidNotConvergeError` when a fit leaves the ellipses."""
    points = np.asarray(points, dtype=np.float64)
    e = fit_shape_algebraic(points) if start is None else np.array(np.broadcast_to(start, points.shape[:-2] + (5,)))
    lam = np.full(e.shape[:-1], 1e-3)
    rejects = np.zeros(e.shape[:-1], dtype=int)
    done = np.zeros(e.shape[:-1], dtype=bool)
    d, J = shape_distance_jacobian(points, e)
    cost = np.sum(d * d, axis=-1)
    for _ in range(iterations):
        JtJ = np.einsum("...ni,...nj->...ij", J, J)
        g = np.einsum("...ni,...n->...i", J, d)
        scale = np.sqrt(np.einsum("...ii->...i", JtJ))
        scale = np.where(scale > 0, scale, 1.0)
        Js = JtJ / (scale[..., :, None] * scale[..., None, :])
        Js = Js + lam[..., None, None] * np.eye(5)
        step = -np.linalg.solve(Js, (g / scale)[..., None])[..., 0] / scale
        trial = e + step
        _, valid = conic_to_shape(shape_to_conic(trial))
        valid &= (trial[..., 2] > 0) & (trial[..., 2] * trial[..., 4] > trial[..., 3] ** 2)
        d_new, J_new = shape_distance_jacobian(points, np.where(valid[..., None], trial, e))
        cost_new = np.where(valid, np.sum(d_new * d_new, axis=-1), np.inf)
        better = cost_new < cost
        e = np.where(better[..., None], trial, e)
        d = np.where(better[..., None], d_new, d)
        J = np.where(better[..., None, None], J_new, J)
        rel = np.where(better, (cost - cost_new) / np.maximum(cost, 1e-300), 0.0)
        cost = np.where(better, cost_new, cost)
        lam = np.where(better, lam / 10, lam * 10)
        rejects = np.where(better, 0, rejects + 1)
        # done: a step that no longer lowers the cost by `tol`, or three rejected steps in a row (round-off)
        done |= (better & (rel < tol)) | (rejects >= 3)
        if np.all(done):
            break
    if not np.all(np.isfinite(e)):
        raise FitDidNotConvergeError("the geometric ellipse fit diverged")
    return e


__all__ = ["SHAPE_FOOT_ITERATIONS", "conic_to_shape", "shape_to_conic", "shape_axes", "shape_foot_iterations",
           "shape_distances", "shape_distance_jacobian", "fit_shape_algebraic", "fit_shapes_geometric"]
