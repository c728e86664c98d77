"""Signed distances of points to one rim's image conic and their Jacobian,
compiled (:func:`conic_distances`, behind
:func:`estimate.thick.model.rim_signed_distance`).

The same model as :mod:`estimate.thick.model`: the orthogonal distance
(the ellipse's centre, axes and angle from the conic, Eberly's foot points:
:func:`estimate.fit.foot_kernel.foot_point`) with ``dd/dq = (x_f^T dQ/dq
x_f) / |grad F(x_f)|`` at the foot, or Sampson's ``F / |grad F|`` with its
derivative. Why compiled (numba): a 6 mm plate's pose fits evaluate these
~16 000 times on ~100 points each; in numpy every evaluation went through
the conic's checks, its ellipse parameters and einsums (0.4 ms each, 7 s of
the plate's 12 s).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..fit.foot_kernel import foot_point
from ..forward.conic import DEGENERATE_RTOL

_F0_ROUNDING = 64 * np.finfo(float).eps


@numba.njit(cache=True)
def _ellipse_of(Q):
    """(cu, cv, a, b, cos theta, sin theta) of the conic Q (any scale and
    sign), and whether it is a real, non-degenerate ellipse (as
    :func:`estimate.forward.conic.ellipse_mask`)."""
    p, q, r = Q[0, 0], Q[0, 1], Q[1, 1]
    det2 = p * r - q * q
    if det2 == 0:
        return 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, False
    bu, bv = Q[0, 2], Q[1, 2]
    cu = -(r * bu - q * bv) / det2
    cv = -(p * bv - q * bu) / det2
    f0 = Q[2, 2] + bu * cu + bv * cv
    if abs(f0) <= _F0_ROUNDING * (abs(Q[2, 2]) + abs(bu * cu) + abs(bv * cv)):
        return 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, False  # a point or a segment
    half_tr = 0.5 * (p + r)
    disc = math.sqrt(max(half_tr * half_tr - det2, 0.0))
    # Eigenvalues of Q[:2, :2]; the ellipse needs both of the sign opposite to f0.
    mu_hi = half_tr + (disc if half_tr >= 0 else -disc)
    mu_lo = det2 / mu_hi
    if not (mu_lo * mu_hi > 0 and f0 * mu_hi < 0):
        return 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, False
    # |mu| small: the major axis. Its eigenvector (q, mu - p) or (mu - r, q).
    mu_major = mu_lo if abs(mu_lo) < abs(mu_hi) else mu_hi
    mu_minor = mu_hi if abs(mu_lo) < abs(mu_hi) else mu_lo
    vx, vy = q, mu_major - p
    wx, wy = mu_major - r, q
    if wx * wx + wy * wy > vx * vx + vy * vy:
        vx, vy = wx, wy
    nv = math.hypot(vx, vy)
    if nv == 0:
        vx, vy, nv = (1.0, 0.0, 1.0) if abs(p - mu_major) <= abs(r - mu_major) else (0.0, 1.0, 1.0)
    a = math.sqrt(-f0 / mu_major)
    b = math.sqrt(-f0 / mu_minor)
    # As estimate.forward.conic.ellipse_mask: a minor axis not negligible.
    return cu, cv, a, b, vx / nv, vy / nv, b > DEGENERATE_RTOL * (1.0 + math.hypot(cu, cv))


@numba.njit(cache=True)
def _orthogonal(points, Q, dQ, with_jacobian):
    n, P = points.shape[0], dQ.shape[0]
    d = np.empty(n)
    J = np.zeros((n, P))
    cu, cv, a, b, c, s, ok = _ellipse_of(Q)
    if not ok:
        return d, J, False
    for i in range(n):
        du, dv = points[i, 0] - cu, points[i, 1] - cv
        y0, y1 = c * du + s * dv, -s * du + c * dv
        x0, x1 = foot_point(y0, y1, a, b)
        dist = math.hypot(y0 - x0, y1 - x1)
        d[i] = dist if (y0 / a) ** 2 + (y1 / b) ** 2 > 1.0 else -dist
        if with_jacobian:
            h0, h1 = cu + c * x0 - s * x1, cv + s * x0 + c * x1  # the foot in the image
            g0 = Q[0, 0] * h0 + Q[0, 1] * h1 + Q[0, 2]
            g1 = Q[1, 0] * h0 + Q[1, 1] * h1 + Q[1, 2]
            grad = 2.0 * math.hypot(g0, g1)
            for k in range(P):
                D = dQ[k]
                val = (h0 * (D[0, 0] * h0 + D[0, 1] * h1 + D[0, 2]) + h1 * (D[1, 0] * h0 + D[1, 1] * h1 + D[1, 2])
                       + (D[2, 0] * h0 + D[2, 1] * h1 + D[2, 2]))
                J[i, k] = val / grad
    return d, J, True


@numba.njit(cache=True)
def _sampson(points, Q, dQ, with_jacobian):
    n, P = points.shape[0], dQ.shape[0]
    d = np.empty(n)
    J = np.zeros((n, P))
    for i in range(n):
        x, y = points[i, 0], points[i, 1]
        q0 = Q[0, 0] * x + Q[1, 0] * y + Q[2, 0]
        q1 = Q[0, 1] * x + Q[1, 1] * y + Q[2, 1]
        q2 = Q[0, 2] * x + Q[1, 2] * y + Q[2, 2]
        val = x * q0 + y * q1 + q2
        nw = math.hypot(q0, q1)
        d[i] = val / (2.0 * nw)
        if with_jacobian:
            for k in range(P):
                D = dQ[k]
                e0 = D[0, 0] * x + D[0, 1] * y + D[0, 2]
                e1 = D[1, 0] * x + D[1, 1] * y + D[1, 2]
                e2 = D[2, 0] * x + D[2, 1] * y + D[2, 2]
                dval = x * e0 + y * e1 + e2
                dnw = (q0 * e0 + q1 * e1) / nw
                J[i, k] = dval / (2.0 * nw) - val / (2.0 * nw * nw) * dnw
    return d, J, True


def conic_distances(points: np.ndarray, Q: np.ndarray, dQ: np.ndarray | None, orthogonal: bool):
    """Signed distances (M,) (px, > 0 outside) of points (M, 2) to the conic
    ``Q`` (3, 3, negative inside), their derivatives (M, P) for the conic
    derivatives ``dQ`` (P, 3, 3) (None: no Jacobian), and whether the
    distance is defined (the orthogonal one needs a real ellipse)."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    Q = np.ascontiguousarray(Q, dtype=np.float64)
    with_j = dQ is not None
    D = np.ascontiguousarray(dQ, dtype=np.float64) if with_j else np.zeros((0, 3, 3))
    d, J, ok = (_orthogonal if orthogonal else _sampson)(pts, Q, D, with_j)
    return d, (J if with_j else None), ok





@numba.njit(cache=True)
def _cone(p, n, r, C, dC_dp, dC_dn):
    """The cone ``C(p, n)`` of a circle and its derivatives (k first), as
    :func:`estimate.thick.model.circle_cone`, into the given arrays."""
    s = n[0] * p[0] + n[1] * p[1] + n[2] * p[2]
    m = p[0] * p[0] + p[1] * p[1] + p[2] * p[2] - r * r
    for a in range(3):
        for b in range(3):
            dab = 1.0 if a == b else 0.0
            S = p[a] * n[b] + n[a] * p[b]
            C[a, b] = s * s * dab - s * S + m * n[a] * n[b]
            for k in range(3):
                dka = 1.0 if k == a else 0.0
                dkb = 1.0 if k == b else 0.0
                en = dka * n[b] + n[a] * dkb
                ep = dka * p[b] + p[a] * dkb
                dC_dp[k, a, b] = 2 * s * n[k] * dab - n[k] * S - s * en + 2 * p[k] * n[a] * n[b]
                dC_dn[k, a, b] = 2 * s * p[k] * dab - p[k] * S - s * ep + m * en


@numba.njit(cache=True)
def _sandwich(Kinv, M, out):
    """out = Kinv^T M Kinv (3 x 3)."""
    for a in range(3):
        for b in range(3):
            acc = 0.0
            for i in range(3):
                for j in range(3):
                    acc += Kinv[i, a] * M[i, j] * Kinv[j, b]
            out[a, b] = acc


@numba.njit(cache=True)
def rim_conics_kernel(x, n0, u, v, thickness, estimate_t, radius, Kinv):
    """Unnormalised conics (2, 3, 3) of the front and back rim at pose
    parameters ``x`` on the chart (n0, u, v) and their derivatives
    (2, P, 3, 3) (:func:`estimate.thick.model.rim_conics`)."""
    P = 6 if estimate_t else 5
    c = x[:3].copy()
    n_raw = n0 + x[3] * u + x[4] * v
    t = x[5] if estimate_t else thickness
    norm = math.sqrt(n_raw[0] ** 2 + n_raw[1] ** 2 + n_raw[2] ** 2)
    nh = n_raw / norm
    b = c - t * nh
    Cf, Cb = np.empty((3, 3)), np.empty((3, 3))
    dCf_dp, dCf_dn = np.empty((3, 3, 3)), np.empty((3, 3, 3))
    dCb_dp, dCb_dn = np.empty((3, 3, 3)), np.empty((3, 3, 3))
    _cone(c, n_raw, radius, Cf, dCf_dp, dCf_dn)
    _cone(b, n_raw, radius, Cb, dCb_dp, dCb_dn)
    # d b_k / d n_j = -t (I - nh nh^T)_kj / |n|: the back cone's total derivative in n.
    tot = dCb_dn.copy()
    for j in range(3):
        for k in range(3):
            db = -t * ((1.0 if k == j else 0.0) - nh[k] * nh[j]) / norm
            tot[j] += dCb_dp[k] * db
    dC = np.zeros((2, P, 3, 3))
    for rim in range(2):
        dp = dCf_dp if rim == 0 else dCb_dp
        dn = dCf_dn if rim == 0 else tot
        for k in range(3):
            dC[rim, k] = dp[k]
        for k in range(3):
            dC[rim, 3] += dn[k] * u[k]
            dC[rim, 4] += dn[k] * v[k]
    if estimate_t:
        for k in range(3):
            dC[1, 5] -= dCb_dp[k] * nh[k]
    Q = np.empty((2, 3, 3))
    dQ = np.empty((2, P, 3, 3))
    _sandwich(Kinv, Cf, Q[0])
    _sandwich(Kinv, Cb, Q[1])
    for rim in range(2):
        for q in range(P):
            _sandwich(Kinv, dC[rim, q], dQ[rim, q])
    return Q, dQ

__all__ = ["conic_distances", "rim_conics_kernel"]
