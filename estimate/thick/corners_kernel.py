"""Where two ellipses cross, compiled: the corners of a through-hole's
visible aperture (:func:`trig_roots`, behind
:func:`estimate.thick.aperture.intersection_angles`, and
:func:`aperture_corners` for the pose fit's rim assignment).

With one ellipse parametrised as ``p(phi) = c + R diag(a, b) (cos phi, sin
phi)`` the other conic's value along it is the trigonometric polynomial
``f(phi) = k0 + k1 cos phi + k2 sin phi + k3 cos 2 phi + k4 sin 2 phi``
(:mod:`estimate.thick.aperture`); its real roots are the crossings. They are
bracketed by the sign changes of ``f`` at :data:`SAMPLES` angles and each
polished by Newton's method kept inside its bracket (bisection otherwise)
to machine precision. Two crossings closer than ``2 pi / SAMPLES`` rad (a
near-tangency, where the two corners merge) show no sign change between
them and are not reported; the aperture's corners lie about half a turn
apart.

Why compiled (numba) and not the quartic in ``z = exp(i phi)`` through
``np.roots``: the pose fit of a 6 mm plate asks for the corners of ~10 000
rim pairs; ``np.roots`` (an eigenvalue problem of a 4 x 4 companion matrix)
and its Newton polish cost ~0.2 ms of small-array calls each.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .distance_kernel import ellipse_params, sandwich

#: Angles at which ``f`` is sampled for sign changes.
SAMPLES = 256
#: Steps of the bracketed Newton iteration (it stops at machine precision
#: long before).
MAX_STEPS = 80
#: Two roots closer than this (rad) are one (as ``intersection_angles`` did).
DUPLICATE_RAD = 1e-9

_PHI = 2.0 * np.pi * np.arange(SAMPLES) / SAMPLES
#: cos, sin, cos 2, sin 2 of the sample angles.
_TABLE = np.ascontiguousarray(np.stack([np.cos(_PHI), np.sin(_PHI), np.cos(2 * _PHI), np.sin(2 * _PHI)]))

STATUS_OK = 0
#: A rim's image is not an ellipse.
STATUS_NOT_ELLIPSE = 1
#: The two ellipses' interiors do not overlap.
STATUS_NO_OVERLAP = 2


@numba.njit(cache=True)
def _trig(k, phi):
    c1, s1 = math.cos(phi), math.sin(phi)
    c2, s2 = math.cos(2.0 * phi), math.sin(2.0 * phi)
    f = k[0] + k[1] * c1 + k[2] * s1 + k[3] * c2 + k[4] * s2
    df = -k[1] * s1 + k[2] * c1 - 2.0 * k[3] * s2 + 2.0 * k[4] * c2
    return f, df


@numba.njit(cache=True)
def _polish(k, lo, hi, f_lo):
    """The root of the trigonometric polynomial ``k`` in [lo, hi], where it
    changes sign (``f_lo`` its value at ``lo``): Newton from the bracket's
    middle, bisection where a step would leave the bracket."""
    x = 0.5 * (lo + hi)
    for _ in range(MAX_STEPS):
        f, df = _trig(k, x)
        if f == 0.0:
            return x
        if (f > 0.0) == (f_lo > 0.0):
            lo, f_lo = x, f
        else:
            hi = x
        step = f / df if df != 0.0 else math.inf
        nxt = x - step
        if not (nxt > lo and nxt < hi):
            nxt = 0.5 * (lo + hi)
        if abs(nxt - x) <= 4e-16 * max(abs(x), 1.0) or hi - lo <= 4e-16 * max(abs(hi), 1.0):
            return nxt
        x = nxt
    return x


@numba.njit(cache=True)
def trig_roots(k):
    """Sorted roots in [0, 2 pi) of ``k0 + k1 cos + k2 sin + k3 cos 2 + k4 sin 2``
    (``k`` (5,), any scale) where it changes sign (module docstring)."""
    scale = 0.0
    for j in range(5):
        scale = max(scale, abs(k[j]))
    roots = np.empty(8)
    n = 0
    if scale == 0.0 or not math.isfinite(scale):
        return roots[:0]
    kk = np.empty(5)
    for j in range(5):
        kk[j] = k[j] / scale
    step = 2.0 * math.pi / SAMPLES
    f_first = kk[0] + kk[1] + kk[3]
    f0 = f_first
    for j in range(SAMPLES):
        jn = j + 1 if j + 1 < SAMPLES else 0
        f1 = (kk[0] + kk[1] * _TABLE[0, jn] + kk[2] * _TABLE[1, jn] + kk[3] * _TABLE[2, jn]
              + kk[4] * _TABLE[3, jn]) if jn > 0 else f_first
        if (f0 > 0.0) != (f1 > 0.0) and n < 8:
            phi = _polish(kk, j * step, (j + 1) * step, f0) % (2.0 * math.pi)
            # Insertion: the roots stay sorted.
            i = n
            while i > 0 and roots[i - 1] > phi:
                roots[i] = roots[i - 1]
                i -= 1
            roots[i] = phi
            n += 1
        f0 = f1
    # A root on a sample is found from both of its intervals.
    m = 0
    for j in range(n):
        nxt = roots[j + 1] if j + 1 < n else roots[0] + 2.0 * math.pi
        if n == 1 or nxt - roots[j] > DUPLICATE_RAD:
            roots[m] = roots[j]
            m += 1
    return roots[:m]


@numba.njit(cache=True)
def ellipse_frame_of(Q):
    """The 3 x 3 map ``M`` with ``[p(phi), 1] = M (cos phi, sin phi, 1)`` of the
    ellipse ``Q`` (any scale and sign) and whether it is one."""
    cu, cv, a, b, c, s, ok = ellipse_params(Q)
    M = np.zeros((3, 3))
    M[0, 0], M[0, 1], M[0, 2] = a * c, -b * s, cu
    M[1, 0], M[1, 1], M[1, 2] = a * s, b * c, cv
    M[2, 2] = 1.0
    return M, ok


@numba.njit(cache=True)
def trig_coefficients(M, Q_other):
    """(k0, k1c, k1s, k2c, k2s) of the conic ``Q_other`` along the ellipse ``M``."""
    G = np.empty((3, 3))
    sandwich(M, Q_other, G)
    k = np.empty(5)
    k[0] = 0.5 * (G[0, 0] + G[1, 1]) + G[2, 2]
    k[1], k[2] = 2.0 * G[0, 2], 2.0 * G[1, 2]
    k[3], k[4] = 0.5 * (G[0, 0] - G[1, 1]), G[0, 1]
    return k


@numba.njit(cache=True)
def _value(Q, x, y):
    return (Q[0, 0] * x * x + 2.0 * Q[0, 1] * x * y + Q[1, 1] * y * y + 2.0 * Q[0, 2] * x + 2.0 * Q[1, 2] * y
            + Q[2, 2])


@numba.njit(cache=True)
def _same_conic(Qf, Qb):
    """Whether the two conics (ellipses) agree to 1e-15 at unit Frobenius norm,
    negative at their centres (``np.allclose`` of :class:`estimate.Conic`'s
    matrices, as :func:`estimate.aperture_arcs` tests a thickness of 0)."""
    nf, nb = 0.0, 0.0
    for i in range(3):
        for j in range(3):
            nf += Qf[i, j] ** 2
            nb += Qb[i, j] ** 2
    cu, cv, _, _, _, _, _ = ellipse_params(Qf)
    sf = (-1.0 if _value(Qf, cu, cv) > 0 else 1.0) / math.sqrt(nf)
    cu, cv, _, _, _, _, _ = ellipse_params(Qb)
    sb = (-1.0 if _value(Qb, cu, cv) > 0 else 1.0) / math.sqrt(nb)
    for i in range(3):
        for j in range(3):
            if abs(Qf[i, j] * sf - Qb[i, j] * sb) > 1e-15:
                return False
    return True


@numba.njit(cache=True)
def aperture_corners(Qf, Qb):
    """Status (:data:`STATUS_OK`, :data:`STATUS_NOT_ELLIPSE`,
    :data:`STATUS_NO_OVERLAP`) and the corners (k, 2) of the aperture
    ``{Qf <= 0} & {Qb <= 0}`` of two rim images (any scale; negative inside),
    as :func:`estimate.aperture_arcs` finds them: none where the two conics
    are the same (a thickness of 0) or one lies inside the other."""
    Mf, ok_f = ellipse_frame_of(Qf)
    Mb, ok_b = ellipse_frame_of(Qb)
    empty = np.empty((0, 2))
    if not (ok_f and ok_b):
        return STATUS_NOT_ELLIPSE, empty
    if _same_conic(Qf, Qb):
        return STATUS_OK, empty
    phi = trig_roots(trig_coefficients(Mf, Qb))
    if phi.size == 0:
        sf = 1.0 if _value(Qf, Mf[0, 2], Mf[1, 2]) < 0 else -1.0
        sb = 1.0 if _value(Qb, Mb[0, 2], Mb[1, 2]) < 0 else -1.0
        front_inside = sb * _value(Qb, Mf[0, 0] + Mf[0, 2], Mf[1, 0] + Mf[1, 2]) < 0
        back_inside = sf * _value(Qf, Mb[0, 0] + Mb[0, 2], Mb[1, 0] + Mb[1, 2]) < 0
        return (STATUS_OK if (front_inside or back_inside) else STATUS_NO_OVERLAP), empty
    corners = np.empty((phi.size, 2))
    for j in range(phi.size):
        c, s = math.cos(phi[j]), math.sin(phi[j])
        corners[j, 0] = Mf[0, 0] * c + Mf[0, 1] * s + Mf[0, 2]
        corners[j, 1] = Mf[1, 0] * c + Mf[1, 1] * s + Mf[1, 2]
    return STATUS_OK, corners


__all__ = ["trig_roots", "aperture_corners", "ellipse_frame_of", "trig_coefficients", "SAMPLES", "STATUS_OK",
           "STATUS_NOT_ELLIPSE", "STATUS_NO_OVERLAP"]
