"""Symmetric eigendecomposition of stacks of 3x3 matrices by cyclic Jacobi.

Why not ``numpy.linalg.eigh``: on stacks of 3x3 matrices it loops over LAPACK
calls, 0.09 s per 1e5 matrices here (more than half of ``circle_poses``'
budget for the 1e6 circles/s floor). Jacobi rotations vectorised over the
stack, on contiguous per-entry arrays, are faster, and Jacobi computes small
eigenvalues to high *relative* accuracy (Demmel & Veselic 1992), which is
what the cone's small eigenvalue lambda3 needs. Results agree with ``eigh``
to ~1e-15 (tests/estimate/test_solver_eigh3.py; speed in bench/bench_pose.py).
"""

from __future__ import annotations

import numpy as np

_MAX_SWEEPS = 10


def eigh3(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (..., 3) in ascending order and orthonormal eigenvectors
    (..., 3, 3) (columns) of symmetric matrices A (..., 3, 3)."""
    A = np.asarray(A, dtype=np.float64)
    shape = A.shape[:-2]
    flat = A.reshape(-1, 9)
    # a[i][j] as contiguous 1-D arrays (the upper triangle; symmetry is kept by hand)
    a = {(i, j): flat[:, 3 * i + j].copy() for i in range(3) for j in range(i, 3)}
    n = flat.shape[0]
    v = [[np.full(n, float(i == j)) for j in range(3)] for i in range(3)]  # v[row][col]
    scale = sum(x * x for x in a.values())
    tiny = (np.finfo(float).eps ** 2) * scale
    _sweep_until_converged(a, v, tiny)
    d = (a[0, 0], a[1, 1], a[2, 2])
    # Ascending order by comparisons on the three diagonals: cheaper than
    # argsort + take_along_axis on the (n, 3, 3) stack (measured 3x).
    lo = np.where(d[0] <= d[1], np.where(d[0] <= d[2], 0, 2), np.where(d[1] <= d[2], 1, 2))
    hi = np.where(d[0] > d[1], np.where(d[0] > d[2], 0, 2), np.where(d[1] > d[2], 1, 2))
    hi = np.where(hi == lo, (lo + 1) % 3, hi)  # all three equal
    mid = 3 - lo - hi
    w = np.empty((n, 3))
    V = np.empty((n, 3, 3))
    for k, idx in enumerate((lo, mid, hi)):
        w[:, k] = _pick(d, idx)
        for row in range(3):
            V[:, row, k] = _pick(v[row], idx)
    return w.reshape(shape + (3,)), V.reshape(shape + (3, 3))


def _sweep_until_converged(a: dict, v: list, tiny: np.ndarray) -> None:
    """Cyclic Jacobi sweeps, in place, until every matrix's off-diagonal mass
    is below ``tiny``. Once fewer than half the matrices still need a sweep,
    the rest continue on that subset only (after 3 sweeps ~25 % of the cones
    need a 4th: measured)."""
    for _ in range(_MAX_SWEEPS):
        off = a[0, 1] ** 2 + a[0, 2] ** 2 + a[1, 2] ** 2
        todo = off > tiny
        n_todo = int(np.count_nonzero(todo))
        if n_todo == 0:
            return
        if n_todo < 0.5 * todo.size:
            idx = np.flatnonzero(todo)
            sub_a = {k: x[idx] for k, x in a.items()}
            sub_v = [[x[idx] for x in row] for row in v]
            _sweep_until_converged(sub_a, sub_v, tiny[idx])
            for k, x in a.items():
                x[idx] = sub_a[k]
            for row, sub_row in zip(v, sub_v):
                for x, sx in zip(row, sub_row):
                    x[idx] = sx
            return
        for p, q in ((0, 1), (0, 2), (1, 2)):
            _rotate(a, v, p, q)


def _pick(items, idx: np.ndarray) -> np.ndarray:
    """items[idx[i]][i] for three 1-D arrays ``items`` and an index array."""
    return np.where(idx == 0, items[0], np.where(idx == 1, items[1], items[2]))


def _rotate(a: dict, v: list, p: int, q: int) -> None:
    """One Jacobi rotation zeroing a[p, q] (Golub & Van Loan, Alg. 8.5.1-8.5.2)."""
    r = 3 - p - q  # the remaining index
    apq = a[p, q]
    d = a[q, q] - a[p, p]
    # t = tan(rotation angle), the smaller root of t^2 + 2 t d / (2 apq) - 1 = 0,
    # written without dividing by apq: apq = 0 gives t = 0, d = 0 gives t = +-1.
    # sqrt, not hypot: entries are O(1) (callers pass unit-norm matrices or
    # small ones), and sqrt is ~3x cheaper on stacks
    t = (2.0 * apq) * np.copysign(1.0, d) / (np.abs(d) + np.sqrt(d * d + 4.0 * apq * apq) + 1e-300)
    c = 1.0 / np.sqrt(1.0 + t * t)
    s = t * c
    a[p, p] = a[p, p] - t * apq
    a[q, q] = a[q, q] + t * apq
    a[p, q] = np.zeros_like(apq)  # a fresh array: entries are replaced, never mutated
    rp, rq = (min(r, p), max(r, p)), (min(r, q), max(r, q))
    arp, arq = a[rp], a[rq]
    a[rp] = c * arp - s * arq
    a[rq] = s * arp + c * arq
    for row in v:
        vp, vq = row[p], row[q]
        row[p] = c * vp - s * vq
        row[q] = s * vp + c * vq
