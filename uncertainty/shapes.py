"""The ellipse geometry the propagation uses, in the regular shape parameters
``e = (cu, cv, p, q, r)`` (:mod:`estimate.fit.batched`, vectorised over
stacks of point sets), under the names this package's modules use, with
the fits' failures raised as :class:`uncertainty.SolverError` (the error
every function of this package promises for a fit that fails).
"""

from __future__ import annotations

import numpy as np

from estimate import EstimateError
from estimate import SHAPE_FOOT_ITERATIONS as FOOT_ITERATIONS
from estimate import conic_to_shape, fit_shape_algebraic, fit_shapes_geometric, shape_axes, shape_to_conic
from estimate import shape_distance_jacobian as distance_jacobian
from estimate import shape_distances as distances
from estimate import shape_foot_iterations as foot_iterations_for

from ._errors import SolverError


def algebraic_fit(points: np.ndarray) -> np.ndarray:
    """:func:`estimate.fit_shape_algebraic`; its failures as :class:`SolverError`."""
    try:
        return fit_shape_algebraic(points)
    except EstimateError as exc:
        raise SolverError(str(exc)) from exc


def geometric_fit(points: np.ndarray, start: np.ndarray | None = None, *, iterations: int = 50,
                  tol: float = 1e-10) -> np.ndarray:
    """:func:`estimate.fit_shapes_geometric` (points (..., N, 2), start (..., 5));
    its failures as :class:`SolverError`."""
    try:
        return fit_shapes_geometric(points, start, iterations=iterations, tol=tol)
    except EstimateError as exc:
        raise SolverError(str(exc)) from exc


__all__ = ["FOOT_ITERATIONS", "algebraic_fit", "geometric_fit", "conic_to_shape", "shape_to_conic", "shape_axes",
           "distances", "distance_jacobian", "foot_iterations_for"]
