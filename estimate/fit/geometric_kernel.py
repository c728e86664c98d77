"""The geometric ellipse fit's Levenberg-Marquardt, compiled
(:func:`levenberg_marquardt`, behind
:func:`estimate.fit.geometric.fit_geometric_params`), and its residuals and
Jacobian (:func:`residuals_into`, behind
:func:`estimate.fit.geometric.ellipse_residuals_and_jacobian`).

The same iteration as :mod:`estimate.fit.geometric` describes, step for
step: Marquardt's diagonal scaling plus ``1e-12 trace(H)``, the damping
divided by 10 after an accepted step and multiplied by 10 after a rejected
one, the Gauss-Newton step (a least-squares solve: the pseudo-inverse of
``H`` with numpy's default cut-off, from :func:`_symmetric_eigen`) as the
convergence test, and the same rounding-floor exits. Why compiled (numba):
the chain fits ~30 ellipses per frame in ~4 iterations each; in numpy
every iteration's foot points, Jacobian, normal equations and two 5 x 5
solves cost ~0.1 ms of small-array calls.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .foot_kernel import foot_point

#: Steps below this fraction of the ellipse's size (~ sqrt(eps)) change the cost
#: by less than its rounding (as :mod:`estimate.fit.geometric`'s).
COST_FLOOR = 1e-8
_EPS = float(np.finfo(float).eps)


@numba.njit(cache=True)
def residuals_into(points, p, d, J):
    """Signed orthogonal distances ``d`` (N,) of the points (N, 2) to the
    ellipse ``p = (cu, cv, a, b, theta)`` and their Jacobian ``J`` (N, 5)."""
    cu, cv, a, b, th = p[0], p[1], p[2], p[3], p[4]
    c, s = math.cos(th), math.sin(th)
    for i in range(points.shape[0]):
        du, dv = points[i, 0] - cu, points[i, 1] - cv
        y0, y1 = c * du + s * dv, -s * du + c * dv
        x0, x1 = foot_point(y0, y1, a, b)
        m0, m1 = x0 / a**2, x1 / b**2
        norm = math.hypot(m0, m1)
        m0, m1 = m0 / norm, m1 / norm
        d[i] = m0 * (y0 - x0) + m1 * (y1 - x1)
        J[i, 0] = -(c * m0 - s * m1)
        J[i, 1] = -(s * m0 + c * m1)
        J[i, 2] = -m0 * x0 / a
        J[i, 3] = -m1 * x1 / b
        J[i, 4] = m0 * x1 - m1 * x0


@numba.njit(cache=True)
def _symmetric_eigen(A):
    """Eigenvalues (n,) and eigenvectors (columns, n x n) of a small symmetric
    matrix by cyclic Jacobi rotations."""
    n = A.shape[0]
    M = np.empty((n, n))
    V = np.zeros((n, n))
    for i in range(n):
        V[i, i] = 1.0
        for j in range(n):
            M[i, j] = A[i, j]
    for _ in range(60):
        off = 0.0
        for i in range(n):
            for j in range(i + 1, n):
                off += M[i, j] * M[i, j]
        if off == 0.0:
            break
        for p in range(n):
            for q in range(p + 1, n):
                if M[p, q] == 0.0:
                    continue
                tau = (M[q, q] - M[p, p]) / (2.0 * M[p, q])
                t = (1.0 if tau >= 0 else -1.0) / (abs(tau) + math.sqrt(1.0 + tau * tau))
                cs = 1.0 / math.sqrt(1.0 + t * t)
                sn = t * cs
                for k in range(n):
                    mkp, mkq = M[k, p], M[k, q]
                    M[k, p], M[k, q] = cs * mkp - sn * mkq, sn * mkp + cs * mkq
                for k in range(n):
                    mpk, mqk = M[p, k], M[q, k]
                    M[p, k], M[q, k] = cs * mpk - sn * mqk, sn * mpk + cs * mqk
                for k in range(n):
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p], V[k, q] = cs * vkp - sn * vkq, sn * vkp + cs * vkq
    w = np.empty(n)
    for i in range(n):
        w[i] = M[i, i]
    return w, V


@numba.njit(cache=True)
def _least_squares_step(H, g):
    """``-lstsq(H, g)`` for a symmetric positive semi-definite ``H``: its
    pseudo-inverse with numpy's default cut-off (``n eps`` of the largest
    eigenvalue) applied to ``g``."""
    w, V = _symmetric_eigen(H)
    n = g.size
    top = 0.0
    for i in range(n):
        top = max(top, abs(w[i]))
    cut = n * _EPS * top
    step = np.zeros(n)
    for k in range(n):
        if abs(w[k]) > cut:
            proj = 0.0
            for i in range(n):
                proj += V[i, k] * g[i]
            for i in range(n):
                step[i] -= V[i, k] * proj / w[k]
    return step


@numba.njit(cache=True)
def _solve_step(A, g):
    """``-A^-1 g`` by Gaussian elimination with partial pivoting; False where
    ``A`` is singular."""
    n = g.size
    M = np.empty((n, n))
    x = np.empty(n)
    for i in range(n):
        x[i] = -g[i]
        for j in range(n):
            M[i, j] = A[i, j]
    for k in range(n):
        piv = k
        for i in range(k + 1, n):
            if abs(M[i, k]) > abs(M[piv, k]):
                piv = i
        if M[piv, k] == 0.0:
            return x, False
        if piv != k:
            for j in range(n):
                M[k, j], M[piv, j] = M[piv, j], M[k, j]
            x[k], x[piv] = x[piv], x[k]
        for i in range(k + 1, n):
            f = M[i, k] / M[k, k]
            for j in range(k, n):
                M[i, j] -= f * M[k, j]
            x[i] -= f * x[k]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= M[i, j] * x[j]
        x[i] = s / M[i, i]
    return x, True


@numba.njit(cache=True)
def _step_size_px(delta, p):
    return max(max(max(abs(delta[0]), abs(delta[1])), max(abs(delta[2]), abs(delta[3]))),
               abs(delta[4]) * max(abs(p[2]), abs(p[3])))


@numba.njit(cache=True)
def _weighted_cost(w, d):
    cost = 0.0
    for i in range(d.size):
        cost += w[i] * d[i] * d[i]
    return cost


@numba.njit(cache=True)
def levenberg_marquardt(points, p0, w, max_iter, tol):
    """Levenberg-Marquardt on the orthogonal distances from ``p0`` (module
    docstring): the parameters (5,), the residuals (N,) and Jacobian (N, 5)
    there, the iterations and whether it converged."""
    n = points.shape[0]
    sw, p, p_new = np.empty(n), np.empty(5), np.empty(5)
    for i in range(n):
        sw[i] = math.sqrt(w[i])
    for k in range(5):
        p[k] = p0[k]
    d, J = np.empty(n), np.empty((n, 5))
    residuals_into(points, p, d, J)
    cost = _weighted_cost(w, d)
    d_new, J_new = np.empty(n), np.empty((n, 5))
    H, g, A = np.empty((5, 5)), np.empty(5), np.empty((5, 5))
    lam = 1e-3
    for it in range(1, max_iter + 1):
        for a in range(5):
            g[a] = 0.0
            for b in range(5):
                H[a, b] = 0.0
        for i in range(n):
            for a in range(5):
                ja = J[i, a] * sw[i]
                g[a] += ja * d[i] * sw[i]
                for b in range(5):
                    H[a, b] += ja * J[i, b] * sw[i]
        trace = 0.0
        for a in range(5):
            trace += H[a, a]
        gn = _least_squares_step(H, g)
        scale = max(1.0, max(abs(p[2]), abs(p[3])))
        if _step_size_px(gn, p) <= tol * scale:
            # The undamped Gauss-Newton step is below the tolerance: take it and stop.
            for k in range(5):
                p[k] += gn[k]
            residuals_into(points, p, d, J)
            return p, d, J, it, True
        while True:
            for a in range(5):
                for b in range(5):
                    A[a, b] = H[a, b]
                A[a, a] += lam * (H[a, a] + 1e-12 * trace)
            delta, solved = _solve_step(A, g)
            if not solved:
                delta = _least_squares_step(A, g)
            for k in range(5):
                p_new[k] = p[k] + delta[k]
            accepted = False
            if p_new[2] > 0 and p_new[3] > 0:
                residuals_into(points, p_new, d_new, J_new)
                cost_new = _weighted_cost(w, d_new)
                accepted = cost_new <= cost * (1.0 + 1e-15)
            if accepted:
                break
            if _step_size_px(gn, p) <= COST_FLOOR * scale:
                # A cost comparison cannot resolve steps below sqrt(eps) of the
                # scale: take the Gauss-Newton step.
                for k in range(5):
                    p[k] += gn[k]
                residuals_into(points, p, d, J)
                return p, d, J, it, True
            lam *= 10.0
            if lam > 1e16:
                # No descent at the floating-point floor: converged if the gradient vanishes there.
                gg = 0.0
                for a in range(5):
                    gg += g[a] * g[a]
                gnorm = math.sqrt(gg) / (math.sqrt(trace * max(cost, 1e-300)) + 1e-300)
                return p, d, J, it, gnorm < 1e-10 or cost < 1e-28
        step = _step_size_px(delta, p)
        p, p_new = p_new, p
        d, d_new = d_new, d
        J, J_new = J_new, J
        cost = cost_new
        lam = max(lam / 10.0, 1e-12)
        if step <= tol * max(1.0, max(abs(p[2]), abs(p[3]))):
            return p, d, J, it, True
    return p, d, J, max_iter, False


__all__ = ["levenberg_marquardt", "residuals_into", "COST_FLOOR"]
