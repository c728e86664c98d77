"""Levenberg-Marquardt on the normal equations, for the bundle adjustment.

The bundle has tens of thousands of residuals and at most ~100 unknowns, and
its Jacobian is analytic (``bundle.py``). MINPACK's ``lmder`` (scipy
``least_squares(method="lm")``) factors the whole m x n Jacobian by
Householder QR at every iteration: 0.43 s per iteration for 54,000 x 66 (10
views of 30 holes) on one core, most of a calibration's time. Here each
iteration forms ``JᵀJ`` and ``Jᵀr`` from the Jacobian's blocks
(``blocks.py``: 1-3 ms) and solves the n x n damped system: squaring the
condition number costs nothing that matters at these sizes (the scaled
normal matrix of a calibration is conditioned to 1e6-1e9, far from double
precision's 1e16).

The iteration is Moré's (1978): variables scaled by the running maximum of
the Jacobian's column norms (MINPACK's ``diag``, scipy's ``x_scale="jac"``),
the damping updated from the ratio of the actual to the predicted decrease
(Nielsen 1999's rule), and MINPACK's three termination tests: ``ftol``
(relative decrease of the cost, actual and predicted), ``xtol`` (relative
size of the scaled step, also when a step is rejected, so that a solver that
cannot move stops where it started: the caller then tests stationarity) and
``gtol`` (the largest cosine between the residuals and a Jacobian column).

References
----------
J. J. Moré, "The Levenberg-Marquardt algorithm: implementation and theory",
Numerical Analysis, Lecture Notes in Mathematics 630, 1978.
H. B. Nielsen, "Damping parameter in Marquardt's method", IMM-REP-1999-05,
DTU, 1999.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .blocks import BlockStructure, normal_equations

#: Smallest ratio of actual to predicted decrease at which a step is taken.
ACCEPT_RATIO = 1e-4
#: Initial damping relative to the scaled normal matrix's unit diagonal:
#: about Gauss-Newton's step, as MINPACK's first trust region (100 |D x0|)
#: allows; a start too far off for it costs a few rejected steps while the
#: damping grows (x2, x4, x8, ...).
INITIAL_DAMPING = 1e-9

MESSAGES = {
    0: "the maximum number of function evaluations is exceeded",
    1: "`gtol` termination condition is satisfied",
    2: "`ftol` termination condition is satisfied",
    3: "`xtol` termination condition is satisfied",
}


@dataclass
class LeastSquaresResult:
    """The last accepted point ``x``, its residuals ``fun`` and Jacobian
    ``jac``, the evaluations used, the termination ``status`` (0: budget
    spent; 1, 2, 3: the ``gtol``, ``ftol``, ``xtol`` test) and its message."""

    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    nfev: int
    njev: int
    status: int
    message: str


def _damped_step(H: np.ndarray, g: np.ndarray, damping: float) -> np.ndarray:
    """``-(H + damping I)^-1 g`` for the scaled normal matrix H."""
    A = H + damping * np.eye(len(g))
    try:
        return -np.linalg.solve(A, g)
    except np.linalg.LinAlgError:
        return -np.linalg.lstsq(A, g, rcond=None)[0]


def levenberg_marquardt(
    fun: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    max_nfev: int = 100,
    ftol: float = 1e-10,
    xtol: float = 1e-10,
    gtol: float = 1e-10,
    structure: BlockStructure | None = None,
) -> LeastSquaresResult:
    """Minimise ``|fun(x)|^2 / 2`` from ``x0`` (module docstring); ``jac(x)``
    is the dense (m, n) Jacobian of ``fun`` at ``x``, whose block
    ``structure`` (``calib.blocks``), where given, makes its normal
    equations cheap."""
    x = np.asarray(x0, dtype=np.float64).copy()
    r = fun(x)
    J = np.asarray(jac(x))
    nfev, njev = 1, 1
    cost = 0.5 * float(r @ r)
    scale = np.zeros(len(x))
    damping, nu = INITIAL_DAMPING, 2.0
    status = 0
    while nfev < max_nfev:
        H, g = normal_equations(J, r, structure)
        norms = np.sqrt(np.diag(H))
        scale = np.maximum(scale, np.where(norms > 0, norms, 1.0))
        rnorm = np.sqrt(2 * cost)
        if rnorm == 0 or np.max(np.abs(g) / (np.where(norms > 0, norms, 1.0) * rnorm)) <= gtol:
            status = 1
            break
        Hs, gs = H / np.outer(scale, scale), g / scale
        xnorm = float(np.linalg.norm(scale * x))
        while True:
            dz = _damped_step(Hs, gs, damping)
            x_new = x + dz / scale
            r_new = fun(x_new)
            nfev += 1
            cost_new = 0.5 * float(r_new @ r_new)
            predicted = -float(gs @ dz + 0.5 * dz @ (Hs @ dz))
            actual = cost - cost_new
            small_step = float(np.linalg.norm(dz)) <= xtol * (xnorm + xtol)
            if predicted > 0 and actual > ACCEPT_RATIO * predicted:
                rho = actual / predicted
                damping *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                nu = 2.0
                x, r = x_new, r_new
                J = np.asarray(jac(x))
                njev += 1
                if actual <= ftol * cost and predicted <= ftol * cost:
                    status = 2
                elif small_step:
                    status = 3
                cost = cost_new
                break
            damping *= nu
            nu *= 2.0
            if small_step:
                status = 3
                break
            if nfev >= max_nfev:
                break
        if status:
            break
    return LeastSquaresResult(x, r, J, nfev, njev, status, MESSAGES[status])


__all__ = ["levenberg_marquardt", "LeastSquaresResult"]
