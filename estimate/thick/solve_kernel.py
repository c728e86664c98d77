"""The two-rim pose fit of one start, compiled (:func:`solve_from`, behind
:func:`estimate.thick.pose.fit_two_rim_pose`).

The same alternation as :mod:`estimate.thick.pose` describes: assign each
point to the rim whose (Sampson) distance attains the aperture's (corners'
neighbourhoods dropped, :func:`rim_labels`), solve with the assignment fixed
by Levenberg-Marquardt on Sampson's distances, re-centre the chart on the
new normal, re-assign, until the assignment settles (a point that keeps
changing rim is dropped); then polish with the exact orthogonal distances.

The Levenberg-Marquardt (:func:`levenberg_marquardt`) replaces
``scipy.optimize.least_squares(method="lm", x_scale="jac")``: the normal
equations scaled by the Jacobian's column norms (MINPACK's ``x_scale``,
never decreasing), Nielsen's damping update, a step accepted when it does
not raise the cost beyond rounding, and converged when the scaled step is
below :data:`XTOL` of the scaled parameters (or the gradient below
:data:`GTOL`): the same optimum to ~1e-12 relative. Why compiled (numba):
a 6 mm plate's 30 holes ask for ~260 such fits of ~10 solves each; through
``least_squares`` and numpy every solve cost ~0.6 ms of call overhead, 1.5 s
of the plate's 3.9 s.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .corners_kernel import STATUS_NOT_ELLIPSE, STATUS_OK, aperture_corners
from .distance_kernel import ellipse_params, orthogonal_point, rim_conics_kernel, sampson_point

#: Labels, as :mod:`estimate.thick.aperture`'s.
FRONT, BACK, DROPPED = 0, 1, -1
#: Convergence: the scaled step below this fraction of the scaled parameters,
#: or the scaled gradient below :data:`GTOL` of the residual's norm.
XTOL = 1e-12
GTOL = 1e-14
#: Function evaluations of one solve, per parameter (MINPACK's default).
MAX_NFEV_PER_PARAMETER = 100
#: Re-assignments of the points between the rims (as the numpy fit's).
MAX_OUTER = 10
FEWEST_PER_ARC = 3

#: Outcomes of :func:`solve_from`.
OK = 0
NOT_ELLIPSE = 1
NO_OVERLAP = 2
TOO_FEW_POINTS = 3
TOO_FEW_ON_ARC = 4
NO_BACK_ARC = 5


@numba.njit(cache=True)
def plane_basis_of(normal):
    """The unit normal and (u, v) spanning the plane orthogonal to it, as
    :func:`estimate.forward.geometry.plane_basis` (scalar code throughout this
    module: numba compiles array expressions several times slower)."""
    norm = math.sqrt(normal[0] ** 2 + normal[1] ** 2 + normal[2] ** 2)
    n = np.empty(3)
    for k in range(3):
        n[k] = normal[k] / norm
    # u = helper x n with helper e_x (|n_x| < 0.9) or e_y.
    u = np.empty(3)
    if abs(n[0]) < 0.9:
        u[0], u[1], u[2] = 0.0, -n[2], n[1]
    else:
        u[0], u[1], u[2] = n[2], 0.0, -n[0]
    un = math.sqrt(u[0] ** 2 + u[1] ** 2 + u[2] ** 2)
    for k in range(3):
        u[k] /= un
    v = np.empty(3)
    v[0] = n[1] * u[2] - n[2] * u[1]
    v[1] = n[2] * u[0] - n[0] * u[2]
    v[2] = n[0] * u[1] - n[1] * u[0]
    return n, u, v


@numba.njit(cache=True)
def _recentred(x, n0, u, v, thickness, estimate_t):
    """The parameters and chart re-centred on the normal at ``x`` (alpha =
    beta = 0), as :meth:`estimate.thick.model.PoseChart.at` of it."""
    n_raw = np.empty(3)
    for k in range(3):
        n_raw[k] = n0[k] + x[3] * u[k] + x[4] * v[k]
    n0, u, v = plane_basis_of(n_raw)
    y = np.zeros(x.size)
    for k in range(3):
        y[k] = x[k]
    if estimate_t:
        y[5] = x[5]
    return y, n0, u, v


@numba.njit(cache=True)
def rim_labels(x, n0, u, v, thickness, estimate_t, radius, Kinv, pts, margin, labels):
    """Each point's rim at parameters ``x`` (:func:`estimate.thick.model.split_rims`
    on Sampson's distances) into ``labels``; returns the status of the
    rims' corners (:func:`estimate.thick.corners_kernel.aperture_corners`)."""
    Q, _ = rim_conics_kernel(x, n0, u, v, thickness, estimate_t, radius, Kinv)
    t = x[5] if estimate_t else thickness
    if t == 0:
        for i in range(labels.size):
            labels[i] = FRONT
        return STATUS_OK
    none, J = np.empty((0, 3, 3)), np.empty((1, 0))
    status, corners = aperture_corners(Q[0], Q[1])
    if status != STATUS_OK:
        return status
    for i in range(pts.shape[0]):
        df = sampson_point(pts[i, 0], pts[i, 1], Q[0], none, J, i * 0)
        db = sampson_point(pts[i, 0], pts[i, 1], Q[1], none, J, i * 0)
        labels[i] = FRONT if df >= db else BACK
        for j in range(corners.shape[0]):
            if math.hypot(pts[i, 0] - corners[j, 0], pts[i, 1] - corners[j, 1]) < margin:
                labels[i] = DROPPED
    return STATUS_OK


@numba.njit(cache=True)
def rim_residuals_into(x, pts, labels, n0, u, v, thickness, estimate_t, radius, Kinv, orthogonal, r, J):
    """Signed distances ``r`` (m,) of the points to their rims and their
    Jacobian ``J`` (m, P) at ``x`` (:func:`estimate.thick.model.rim_residuals`);
    False where an orthogonal distance's rim is not an ellipse or a value is
    not finite."""
    Q, dQ = rim_conics_kernel(x, n0, u, v, thickness, estimate_t, radius, Kinv)
    ell = np.zeros((2, 6))
    if orthogonal:
        for rim in range(2):
            needed = False
            for i in range(labels.size):
                if labels[i] == rim:
                    needed = True
                    break
            if needed:
                cu, cv, a, b, c, s, ok = ellipse_params(Q[rim])
                if not ok:
                    return False
                ell[rim, 0], ell[rim, 1], ell[rim, 2], ell[rim, 3], ell[rim, 4], ell[rim, 5] = cu, cv, a, b, c, s
    for i in range(pts.shape[0]):
        rim = labels[i]
        if orthogonal:
            r[i] = orthogonal_point(pts[i, 0], pts[i, 1], Q[rim], dQ[rim], ell[rim], J, i)
        else:
            r[i] = sampson_point(pts[i, 0], pts[i, 1], Q[rim], dQ[rim], J, i)
        if not math.isfinite(r[i]):
            return False
    for i in range(J.shape[0]):
        for k in range(J.shape[1]):
            if not math.isfinite(J[i, k]):
                return False
    return True


@numba.njit(cache=True)
def _cholesky_solve(A, b, x):
    """x with A x = b for a small symmetric A, factorised in place of its
    lower triangle; False where A is not positive definite."""
    n = b.size
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 0.0:
            return False
        A[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / A[j, j]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]
    return True


@numba.njit(cache=True)
def _normal_equations(J, r, H, g):
    """H = J^T J and g = J^T r in place; returns r^T r."""
    m, P = J.shape
    for a in range(P):
        g[a] = 0.0
        for b in range(P):
            H[a, b] = 0.0
    cost = 0.0
    for i in range(m):
        cost += r[i] * r[i]
        for a in range(P):
            g[a] += J[i, a] * r[i]
            for b in range(a, P):
                H[a, b] += J[i, a] * J[i, b]
    for a in range(P):
        for b in range(a):
            H[a, b] = H[b, a]
    return cost


@numba.njit(cache=True)
def levenberg_marquardt(x0, pts, labels, n0, u, v, thickness, estimate_t, radius, Kinv, orthogonal):
    """Minimise the sum of squared rim distances of the assigned points over
    the parameters from ``x0`` (module docstring). Returns (x, evaluations,
    status): status 1 converged, 0 out of evaluations, -1 no finite
    residuals at ``x0``."""
    m, P = pts.shape[0], x0.size
    x, x_new = np.empty(P), np.empty(P)
    for k in range(P):
        x[k] = x0[k]
    r, J = np.empty(m), np.empty((m, P))
    r_new, J_new = np.empty(m), np.empty((m, P))
    H, g, A = np.empty((P, P)), np.empty(P), np.empty((P, P))
    D, gs, z = np.zeros(P), np.empty(P), np.empty(P)
    if not rim_residuals_into(x, pts, labels, n0, u, v, thickness, estimate_t, radius, Kinv, orthogonal, r, J):
        return x, 1, -1
    nfev = 1
    lam, nu = 1e-3, 2.0
    max_nfev = MAX_NFEV_PER_PARAMETER * P
    cost = _normal_equations(J, r, H, g)
    while nfev < max_nfev:
        xnorm, gmax = 0.0, 0.0
        for k in range(P):
            D[k] = max(D[k], math.sqrt(H[k, k]))
            if D[k] == 0.0:
                D[k] = 1.0
            xnorm += (D[k] * x[k]) ** 2
            gmax = max(gmax, abs(g[k]) / (D[k] * math.sqrt(max(cost, 1e-300))))
            gs[k] = -g[k] / D[k]
        xnorm = math.sqrt(xnorm)
        if gmax <= GTOL:
            return x, nfev, 1
        while True:
            for a in range(P):
                for b in range(P):
                    A[a, b] = H[a, b] / (D[a] * D[b])
                A[a, a] += lam
            if not _cholesky_solve(A, gs, z):
                lam *= nu
                nu *= 2.0
                if lam > 1e16:
                    return x, nfev, 0
                continue
            znorm, gd, dHd = 0.0, 0.0, 0.0
            for a in range(P):
                znorm += z[a] * z[a]
                x_new[a] = x[a] + z[a] / D[a]
                gd += g[a] * z[a] / D[a]
                for b in range(P):
                    dHd += z[a] / D[a] * H[a, b] * z[b] / D[b]
            znorm = math.sqrt(znorm)
            good = rim_residuals_into(x_new, pts, labels, n0, u, v, thickness, estimate_t, radius, Kinv, orthogonal,
                                      r_new, J_new)
            nfev += 1
            cost_new = math.inf
            if good:
                cost_new = 0.0
                for i in range(m):
                    cost_new += r_new[i] * r_new[i]
            if cost_new <= cost * (1.0 + 4e-16):
                pred = -(2.0 * gd + dHd)
                rho = (cost - cost_new) / pred if pred > 0 else 0.0
                x, x_new = x_new, x
                r, r_new = r_new, r
                J, J_new = J_new, J
                lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                nu = 2.0
                cost = _normal_equations(J, r, H, g)
                if znorm <= XTOL * (xnorm + XTOL):
                    return x, nfev, 1
                break
            if znorm <= XTOL * (xnorm + XTOL):
                return x, nfev, 1  # no descent at the rounding floor: converged
            lam *= nu
            nu *= 2.0
            if nfev >= max_nfev or lam > 1e16:
                return x, nfev, (1 if lam > 1e16 else 0)
    return x, nfev, 0


@numba.njit(cache=True)
def _count(labels, rim):
    n = 0
    for i in range(labels.size):
        if labels[i] == rim:
            n += 1
    return n


@numba.njit(cache=True)
def _check_arcs(labels, P, estimate_t):
    front, back = _count(labels, FRONT), _count(labels, BACK)
    if front + back <= P:
        return TOO_FEW_POINTS
    if (0 < front < FEWEST_PER_ARC) or (0 < back < FEWEST_PER_ARC):
        return TOO_FEW_ON_ARC
    if estimate_t and (front == 0 or back == 0):
        return NO_BACK_ARC
    return OK


@numba.njit(cache=True)
def _kept(pts, labels):
    """The points not dropped and their labels."""
    n = labels.size - _count(labels, DROPPED)
    kp, kl = np.empty((n, 2)), np.empty(n, np.int8)
    j = 0
    for i in range(labels.size):
        if labels[i] != DROPPED:
            kp[j, 0], kp[j, 1], kl[j] = pts[i, 0], pts[i, 1], labels[i]
            j += 1
    return kp, kl


@numba.njit(cache=True)
def solve_from(pts, Kinv, radius, c_start, n_start, thickness, estimate_t, margin, orthogonal, x, chart, labels,
               r, J):
    """One start of the two-rim fit (module docstring), into ``x`` (P,) the
    parameters, ``chart`` (3, 3) its rows (n0, u, v), ``labels`` (N,), and
    the kept points' residuals and Jacobian there into the first rows of
    ``r`` (N,) and ``J`` (N, P). Returns (status, re-assignments,
    evaluations, converged, kept points): status :data:`OK` or why it
    failed; converged: every solve converged and the assignment settled
    (one exit: numba compiles each return's tuple)."""
    n0, u, v = plane_basis_of(n_start)
    P = x.size
    for k in range(P):
        x[k] = thickness if k == 5 else (c_start[k] if k < 3 else 0.0)
    N = pts.shape[0]
    new = np.empty(N, np.int8)
    previous = np.empty(N, np.int8)
    has_previous = False
    # The distances as runtime values: numba compiles a callee once per
    # literal argument.
    distances = np.array([False, orthogonal])
    status = _label_status(rim_labels(x, n0, u, v, thickness, estimate_t, radius, Kinv, pts, margin, labels))
    nfev, ok, settled, outer = 0, True, False, 0
    while status == OK and outer < MAX_OUTER:
        outer += 1
        status = _check_arcs(labels, P, estimate_t)
        if status != OK:
            break
        kp, kl = _kept(pts, labels)
        y, n_ev, st = levenberg_marquardt(x, kp, kl, n0, u, v, thickness, estimate_t, radius, Kinv, distances[0])
        nfev += n_ev
        ok = ok and st > 0
        y, n0, u, v = _recentred(y, n0, u, v, thickness, estimate_t)
        for k in range(P):
            x[k] = y[k]
        status = _label_status(rim_labels(x, n0, u, v, thickness, estimate_t, radius, Kinv, pts, margin, new))
        if status != OK:
            break
        same = True
        for i in range(N):
            if has_previous and new[i] != labels[i] and labels[i] != previous[i]:
                new[i] = DROPPED  # a point that keeps changing rim
            same = same and new[i] == labels[i]
        if same:
            settled = True
            break
        for i in range(N):
            previous[i], labels[i] = labels[i], new[i]
        has_previous = True
    if status == OK and orthogonal:
        kp, kl = _kept(pts, labels)
        y, n_ev, st = levenberg_marquardt(x, kp, kl, n0, u, v, thickness, estimate_t, radius, Kinv, distances[1])
        nfev += n_ev
        for k in range(P):
            x[k] = y[k]
        if st < 0:
            status = NOT_ELLIPSE
        ok = ok and st > 0
    for k in range(3):
        chart[0, k], chart[1, k], chart[2, k] = n0[k], u[k], v[k]
    n_kept = 0
    if status == OK:
        kp, kl = _kept(pts, labels)
        n_kept = kp.shape[0]
        rk, Jk = np.empty(n_kept), np.empty((n_kept, P))
        if not rim_residuals_into(x, kp, kl, n0, u, v, thickness, estimate_t, radius, Kinv, orthogonal, rk, Jk):
            status = NOT_ELLIPSE
        for i in range(n_kept):
            r[i] = rk[i]
            for k in range(P):
                J[i, k] = Jk[i, k]
    return status, outer, nfev, ok and settled, n_kept


@numba.njit(cache=True)
def _label_status(corner_status):
    """:func:`solve_from`'s status of :func:`rim_labels`'s."""
    if corner_status == STATUS_OK:
        return OK
    return NOT_ELLIPSE if corner_status == STATUS_NOT_ELLIPSE else NO_OVERLAP


__all__ = ["solve_from", "levenberg_marquardt", "rim_labels", "rim_residuals_into", "plane_basis_of", "OK",
           "NOT_ELLIPSE", "NO_OVERLAP", "TOO_FEW_POINTS", "TOO_FEW_ON_ARC", "NO_BACK_ARC"]
