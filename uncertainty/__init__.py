"""uncertainty: honest uncertainties for the closed-form pose of a circle.

Three methods on the same measuring chain (undistorted edge points ->
geometric ellipse fit -> conic -> the two poses of Safaee-Rad et al. 1992):

* :func:`posterior`: Bayesian, emcee ensembles (one per branch) with DE moves,
  run to convergence (:mod:`uncertainty.convergence`); near face-on, where
  the two modes touch, one merged mode (:mod:`uncertainty.merge`), sampled
  by one unrestricted ensemble when that is known in advance
  (:mod:`uncertainty.joint`); prior
  uniform in tilt by default (:mod:`uncertainty.priors`);
* :func:`linear`: GUM first-order propagation (JCGM 100:2008);
* :func:`monte_carlo`: GUM Supplement 1 adaptive Monte Carlo (JCGM 101:2008,
  7.9) with the Section 8 validation of the first-order result.

Each gives, per branch, a :class:`PoseSummary`: estimate, standard
uncertainties, full covariance and 95 % coverage intervals of the centre,
the unit normal and the paper's angles alpha, beta, gamma. Imports
:mod:`estimate` only (never ``render`` or ``experiments``).
"""

from ._errors import ConvergenceWarning, PriorSupportError, SolverError, UncertaintyError, UncertaintyInputError
from .angles import POSE_NAMES, paper_angles, pose_vector, tilt
from .convergence import ConvergenceReport, gelman_rubin, run_until_converged
from .linear import LinearResult, linear
from .monte_carlo import MonteCarloResult, Validation, monte_carlo, numerical_tolerance
from .merge import MERGE_SD
from .posterior import Mode, PosePosterior, posterior
from .priors import NORMAL_PRIORS, PosePrior
from .summary import PoseSummary, from_gaussian, from_samples, shortest_interval

__all__ = [name for name in dir() if not name.startswith("_")]
from .plots import corner_plot, trace_plot  # noqa: E402

__all__ = [name for name in dir() if not name.startswith("_")]
