"""First-order propagation through the whole measuring chain, written once:
central differences of a chain's outputs in its inputs, and the covariance
they carry.

Used for the calibration's covariance (each calibrated parameter moved by
half its standard deviation, the chain from the edge points to the pose run
again: :mod:`experiments.measure.budget`, :mod:`experiments.section_vb.circles`)
and for the edge detector's offset (Type B: every point of an arc moved
outward; :mod:`experiments.measure.budget`). GUM, JCGM 100:2008, 5.1.2: the
law of propagation of uncertainty, ``cov(y) = J cov(x) J^T``, with the
sensitivities ``J`` by central differences (truncation error O(h^2)).
"""

from __future__ import annotations

from typing import Callable, Iterable

import numpy as np

#: A parameter's central-difference step is this fraction of its standard
#: deviation: small enough for the chain to stay linear over it, large
#: enough to stand well above the fits' convergence tolerance.
STEP_FRACTION = 0.5
#: Relative step (times max(|value|, 1)) of a parameter without a standard deviation.
EXACT_STEP = 1e-6


def parameter_steps(values: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """Central-difference steps (n,): :data:`STEP_FRACTION` times each
    parameter's standard deviation, :data:`EXACT_STEP` relative where it has
    none (zero or not finite)."""
    values = np.asarray(values, dtype=np.float64)
    sd = np.asarray(sd, dtype=np.float64)
    ok = np.isfinite(sd) & (sd > 0)
    return np.where(ok, STEP_FRACTION * np.where(ok, sd, 0.0), EXACT_STEP * np.maximum(np.abs(values), 1.0))


def central_jacobian(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, steps: np.ndarray,
                     progress: Callable[[Iterable], Iterable] | None = None) -> np.ndarray:
    """``d f / d x`` (m, n) at ``x`` (n,) by central differences with the
    steps (n,); ``f`` returns an (m,) vector. ``progress`` (e.g. ``tqdm``)
    wraps the loop over the parameters."""
    x = np.asarray(x, dtype=np.float64)
    steps = np.asarray(steps, dtype=np.float64)
    cols = []
    index = range(len(x)) if progress is None else progress(range(len(x)))
    for j in index:
        up, down = x.copy(), x.copy()
        up[j] += steps[j]
        down[j] -= steps[j]
        cols.append((np.asarray(f(up), float) - np.asarray(f(down), float)) / (2.0 * steps[j]))
    return np.column_stack(cols) if cols else np.zeros((0, 0))


def propagated_covariance(J: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """``J cov J^T``, symmetrised."""
    out = J @ np.asarray(cov, float) @ J.T
    return 0.5 * (out + out.T)


__all__ = ["STEP_FRACTION", "EXACT_STEP", "parameter_steps", "central_jacobian", "propagated_covariance"]
