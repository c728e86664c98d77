"""Ellipse fitting to edge points (the paper's Section V-B-1, step 4).

The front door :func:`fit_ellipse` (``ellipse.py``: :class:`EllipseFit`,
with covariance) over the direct algebraic fit (``algebraic.py``),
Kanatani's hyper-renormalisation (``hyper.py``) and the geometric
(orthogonal-distance) fit (``geometric.py``), with robust options
(``robust.py``: RANSAC, Huber); the exact orthogonal distance of a point to
an ellipse (``distance.py``); and Kanatani's KCR lower bound on any fit's
error (``kcr.py``); and ellipses in the regular shape parameters
(cu, cv, p, q, r), vectorised over stacks of point sets (``batched.py``:
the distances, their Jacobian and the geometric fit that :mod:`uncertainty`
propagates and samples).
"""

from .algebraic import fit_algebraic
from .batched import (
    SHAPE_FOOT_ITERATIONS,
    conic_to_shape,
    fit_shape_algebraic,
    fit_shapes_geometric,
    shape_axes,
    shape_distance_jacobian,
    shape_distances,
    shape_foot_iterations,
    shape_to_conic,
)
from .distance import ellipse_distance, foot_points_local
from .ellipse import EllipseFit, fit_ellipse
from .geometric import ellipse_residuals_and_jacobian
from .hyper import fit_hyper
from .kcr import conic_vector, kanatani_error, kcr_bound, kcr_centre_bound, kcr_rms

__all__ = [
    "EllipseFit", "fit_ellipse", "fit_algebraic", "fit_hyper", "ellipse_distance", "foot_points_local",
    "ellipse_residuals_and_jacobian", "conic_vector", "kanatani_error", "kcr_bound", "kcr_centre_bound", "kcr_rms",
    "SHAPE_FOOT_ITERATIONS", "conic_to_shape", "shape_to_conic", "shape_axes", "shape_foot_iterations",
    "shape_distances", "shape_distance_jacobian", "fit_shape_algebraic", "fit_shapes_geometric",
]
