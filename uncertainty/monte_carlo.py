"""GUM Supplement 1 (JCGM 101:2008) propagation by Monte Carlo: re-noise,
re-fit, re-solve.

Model
-----
The true boundary points are taken as the foot points, on the fitted
ellipse, of the measured edge points; each Monte Carlo trial adds isotropic
Gaussian noise ``N(0, sigma^2 I)`` to them (``sigma`` given, or its residual
estimate held fixed), re-fits the ellipse geometrically (the same fit as
:func:`uncertainty.linear`, started at the nominal fit), and re-solves both
closed-form poses; with a calibration covariance each trial also draws
(fx, fy, cx, cy[, s]) from ``N(K, cov)``. Solutions are assigned to the
branches by their normals' closeness to the nominal branches.

Adaptive stopping (JCGM 101, 7.9): trials are run in batches of ``M``; after
each batch ``h >= 2`` the standard deviations of the per-batch means,
standard uncertainties and interval ends, divided by ``sqrt(h)``, must all be
below ``delta / 2``, where ``delta`` is the numerical tolerance of the
standard uncertainty at ``ndig`` significant digits (7.9.2: u = c 10^l with c
an ndig-digit integer, delta = 10^l / 2). 7.9.4 asks for M = max(J, 10^4),
J = 100 / (1 - p) = 2000; ``batch_size`` may be set lower for speed, which
the result records.

Validation (JCGM 101, Section 8): the GUM interval ``y +- U`` is validated
against the Monte Carlo (probabilistically symmetric) interval when
``d_low = |y - U - y_low|`` and ``d_high = |y + U - y_high|`` are both at
most ``delta``.

Left out: the uncertainty of an estimated sigma (its N - 5 degrees of
freedom), the calibration's effect on the undistortion of the points.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from . import pose_chain
from .shapes import distances, geometric_fit
from ._errors import ConvergenceWarning, SolverError, UncertaintyInputError
from ._inputs import propagation_inputs
from .angles import POSE_NAMES
from .linear import LinearResult, linear
from .summary import PoseSummary, from_samples


@dataclass(frozen=True)
class Validation:
    """JCGM 101 Section 8 comparison of GUM and Monte Carlo, per parameter (9,)."""

    d_low: np.ndarray
    d_high: np.ndarray
    tolerance: np.ndarray
    validated: np.ndarray


@dataclass(frozen=True)
class MonteCarloResult:
    """GUM-S1 result.

    Attributes
    ----------
    modes : tuple of PoseSummary
        One per branch; estimate = Monte Carlo mean, probabilistically
        symmetric 95 % intervals.
    samples : (M, 2, 9) array
        The pose vectors of every trial.
    n_trials, n_batches, batch_size : int
    stabilised : bool
        Whether the 7.9 rule was met within ``max_trials``.
    tolerance : (9,) array
        delta of 7.9.2 per parameter (from branch 0's uncertainties).
    validation : tuple of Validation
        Section 8 check per branch against :func:`uncertainty.linear`.
    """

    modes: tuple[PoseSummary, PoseSummary]
    samples: np.ndarray
    n_trials: int
    n_batches: int
    batch_size: int
    stabilised: bool
    tolerance: np.ndarray
    validation: tuple[Validation, Validation]
    linear: LinearResult
    sigma_px: float


def numerical_tolerance(u: np.ndarray, ndig: int) -> np.ndarray:
    """delta of JCGM 101 7.9.2: u = c 10^l with c an ndig-digit integer, delta = 10^l / 2."""
    u = np.asarray(u, dtype=np.float64)
    with np.errstate(divide="ignore"):
        l = np.floor(np.log10(np.where(u > 0, u, 1e-300))) - (ndig - 1)
    return 0.5 * 10.0**l


def _batch_stats(y: np.ndarray) -> np.ndarray:
    """(4, 2, 9): mean, std, 2.5 % and 97.5 % quantiles of one batch (M, 2, 9)."""
    lo, hi = np.quantile(y, [0.025, 0.975], axis=0)
    return np.stack([y.mean(axis=0), y.std(axis=0, ddof=1), lo, hi])


#: Largest fraction of trials whose re-fit may stay at the nominal ellipse (every step
#: rejected: the re-noised points are no ellipse's) before the output counts as degenerate.
MAX_STUCK_FRACTION = 0.01
#: Fewest distinct values, as a fraction of the trials, of every output (below: degenerate).
MIN_DISTINCT_FRACTION = 0.01


def _run_batch(rng, foot, e, K, Kc, sigma, radius, ref, M) -> tuple[np.ndarray, int]:
    """Pose vectors (M, 2, 9) of one batch and how many re-fits stayed at the nominal ellipse."""
    pts = foot[None] + rng.normal(0.0, sigma, (M,) + foot.shape)
    shapes = geometric_fit(pts, e)
    stuck = int(np.count_nonzero(np.all(shapes == e, axis=-1)))
    Ks = K
    if Kc is not None:
        draws = rng.multivariate_normal(np.zeros(len(Kc)), Kc, size=M)
        Ks = np.broadcast_to(K, (M, 3, 3)).copy()
        for j, ij in enumerate([(0, 0), (1, 1), (0, 2), (1, 2), (0, 1)][: len(Kc)]):
            Ks[:, ij[0], ij[1]] += draws[:, j]
    return pose_chain.pose_vectors(shapes, Ks, radius, ref), stuck


def _check_not_degenerate(samples: np.ndarray, stuck: int) -> None:
    """Raise :class:`SolverError` when the output distribution is degenerate: re-fits
    that could not leave the nominal ellipse, or an output with almost no distinct values."""
    n = len(samples)
    if stuck > MAX_STUCK_FRACTION * n:
        raise SolverError(f"degenerate Monte Carlo output: {stuck} of {n} re-fits stayed at the nominal ellipse "
                          "(the re-noised points are no ellipse's: the noise is too large for this ellipse)")
    flat = samples.reshape(n, -1)
    distinct = np.array([len(np.unique(flat[:, k])) for k in range(flat.shape[1])])
    if np.any(distinct < MIN_DISTINCT_FRACTION * n):
        raise SolverError(f"degenerate Monte Carlo output: an output has only {distinct.min()} distinct values "
                          f"in {n} trials")


def monte_carlo(points_or_measurement, K, radius: float, sigma: float | None = None, *,
                K_covariance=None, ndig: int = 2, batch_size: int = 10_000, max_trials: int = 200_000,
                seed=None) -> MonteCarloResult:
    """GUM Supplement 1 adaptive Monte Carlo uncertainty of both closed-form poses.

    Parameters
    ----------
    points_or_measurement, K, radius, sigma, K_covariance
        As :func:`uncertainty.linear`.
    ndig : int
        Significant digits of the standard uncertainties the adaptive rule
        must stabilise (JCGM 101, 7.9.2); 1 or 2 (each digit more asks for
        about 100 times the trials).
    batch_size : int
        Trials per batch (JCGM 101 7.9.4 recommends 10^4).
    max_trials : int
        Budget; a :class:`ConvergenceWarning` with the numbers is issued when
        the rule is not met within it.
    seed : int or numpy Generator, optional

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    UncertaintyInputError
        As :func:`uncertainty.linear`; ``ndig`` not 1 or 2; batch sizes out of range.
    SolverError
        As :func:`uncertainty.linear`; a degenerate output distribution (re-fits
        stuck at the nominal ellipse, or fewer than 1 % distinct values).

    References
    ----------
    JCGM 101:2008, Evaluation of measurement data -- Supplement 1 to the GUM:
    propagation of distributions using a Monte Carlo method, 7.9 (adaptive
    procedure) and 8 (validation of the GUM uncertainty framework).
    """
    points, sigma, K, Kc, radius = propagation_inputs(points_or_measurement, K, K_covariance, radius, sigma)
    if isinstance(ndig, bool) or not isinstance(ndig, (int, np.integer)) or ndig not in (1, 2):
        raise UncertaintyInputError(f"ndig must be 1 or 2 (JCGM 101 7.9.2 significant digits), got {ndig!r}")
    if batch_size < 10 or max_trials < 2 * batch_size:
        raise UncertaintyInputError(f"need batch_size >= 10 and max_trials >= 2 batch_size; got "
                                    f"{batch_size}, {max_trials}")
    rng = np.random.default_rng(seed)
    lin = linear(points, K, radius, sigma, K_covariance=Kc)
    e, sigma_used = lin.shape, lin.sigma_px
    _, foot, _ = distances(points, e, with_foot=True)
    ref = np.stack([m.estimate[3:6] for m in lin.modes])
    batches, stats = [], []
    stabilised, stuck = False, 0
    while len(batches) * batch_size < max_trials:
        y, k = _run_batch(rng, foot, e, K, Kc, sigma_used, radius, ref, batch_size)
        stuck += k
        _check_not_degenerate(y, k)
        batches.append(y)
        stats.append(_batch_stats(y))
        h = len(stats)
        if h < 2:
            continue
        S = np.stack(stats)  # (h, 4, 2, 9)
        s = S.std(axis=0, ddof=1) / np.sqrt(h)
        u_all = np.concatenate(batches).std(axis=0, ddof=1)  # (2, 9)
        delta = numerical_tolerance(u_all, ndig)
        if np.all(2 * s <= delta[None]):
            stabilised = True
            break
    samples = np.concatenate(batches)
    if not np.all(np.isfinite(samples)):
        raise SolverError("a Monte Carlo trial produced a non-finite pose")
    _check_not_degenerate(samples, stuck)
    u_all = samples.std(axis=0, ddof=1)
    delta = numerical_tolerance(u_all, ndig)
    if not stabilised:
        S = np.stack(stats)
        worst = float(np.max(2 * S.std(axis=0, ddof=1) / np.sqrt(len(stats)) / delta[None]))
        warnings.warn(f"JCGM 101 7.9 adaptive rule not met after {len(samples)} trials ({len(stats)} batches of "
                      f"{batch_size}): the worst 2 s / delta is {worst:.3g} (needs <= 1 at ndig = {ndig})",
                      ConvergenceWarning, stacklevel=2)
    modes = tuple(from_samples(samples[:, b], POSE_NAMES, extra={"branch": b}) for b in range(2))
    vals = []
    for b in range(2):
        g = lin.modes[b]
        d_low = np.abs(g.interval[:, 0] - modes[b].interval[:, 0])
        d_high = np.abs(g.interval[:, 1] - modes[b].interval[:, 1])
        vals.append(Validation(d_low, d_high, delta[b], (d_low <= delta[b]) & (d_high <= delta[b])))
    return MonteCarloResult(modes, samples, len(samples), len(stats), batch_size, stabilised, delta[0],
                            tuple(vals), lin, sigma_used)
