"""uncertainty: honest uncertainties for the closed-form pose of a circle.

Three methods on the same measuring chain (undistorted edge points ->
geometric ellipse fit -> conic -> the two poses of Safaee-Rad et al. 1992):

* :func:`posterior`: Bayesian, one emcee chain run to convergence
  (:mod:`uncertainty.convergence`) with pilot-fitted independence moves
  (:mod:`uncertainty.proposal`); both branch modes read off it by the mirror
  symmetry of the closed form (:mod:`uncertainty.mirror`); near face-on,
  where the two modes touch, one merged mode (:mod:`uncertainty.merge`);
  prior uniform in tilt by default (:mod:`uncertainty.priors`);
  :func:`posteriors` runs many circles (a plate's holes) in worker processes;
* :func:`linear`: GUM first-order propagation (JCGM 100:2008);
* :func:`monte_carlo`: GUM Supplement 1 adaptive Monte Carlo (JCGM 101:2008,
  7.9) with the Section 8 validation of the first-order result.

Each gives, per branch, a :class:`PoseSummary`: estimate, standard
uncertainties, full covariance and 95 % coverage intervals of the centre,
the unit normal and the paper's angles alpha, beta, gamma. What each leaves
out and what validates it: ``docs/uncertainty.md``. Frames and units:
``docs/conventions.md``. Imports :mod:`estimate` only (never ``render`` or
``experiments``).
"""

from .shapes import (
    FOOT_ITERATIONS,
    algebraic_fit,
    conic_to_shape,
    distance_jacobian,
    distances,
    foot_iterations_for,
    geometric_fit,
    shape_axes,
    shape_to_conic,
)
from ._errors import ConvergenceWarning, PriorSupportError, SolverError, UncertaintyError, UncertaintyInputError
from .angles import POSE_NAMES, paper_angles, pose_vector, tilt
from .batch import posteriors
from .convergence import ConvergenceReport, autocorr_time, gelman_rubin, run_until_converged
from .linear import LinearResult, linear
from .merge import MERGE_SD, merge_modes, mixture_indices, touching
from .mode import MERGED_BRANCH, Mode
from .monte_carlo import MonteCarloResult, Validation, monte_carlo, numerical_tolerance
from .plots import corner_plot, trace_plot
from .posterior import PosePosterior, posterior
from .priors import NORMAL_PRIORS, PosePrior
from .summary import PoseSummary, from_gaussian, from_samples, shortest_interval

__all__ = [
    # the three methods and their results
    "posterior", "posteriors", "PosePosterior", "Mode", "MERGED_BRANCH",
    "linear", "LinearResult",
    "monte_carlo", "MonteCarloResult", "Validation", "numerical_tolerance",
    # what every method reports
    "PoseSummary", "from_gaussian", "from_samples", "shortest_interval",
    "POSE_NAMES", "paper_angles", "pose_vector", "tilt",
    # priors, convergence, merged modes
    "PosePrior", "NORMAL_PRIORS",
    "ConvergenceReport", "autocorr_time", "gelman_rubin", "run_until_converged",
    "MERGE_SD", "merge_modes", "mixture_indices", "touching",
    # the batched ellipse geometry (vectorised over stacks of point sets)
    "FOOT_ITERATIONS", "algebraic_fit", "conic_to_shape", "distance_jacobian", "distances",
    "foot_iterations_for", "geometric_fit", "shape_axes", "shape_to_conic",
    # figures
    "corner_plot", "trace_plot",
    # errors and warnings
    "UncertaintyError", "UncertaintyInputError", "PriorSupportError", "SolverError", "ConvergenceWarning",
]
