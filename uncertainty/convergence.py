"""Running an emcee ensemble to convergence, and judging it.

Rule (Sokal 1997; emcee's autocorrelation guidance, Foreman-Mackey et al.
2013 and the emcee documentation "Autocorrelation analysis & convergence"):
run in chunks; after each, estimate the integrated autocorrelation time tau
of every parameter (``emcee.autocorr.integrated_time`` on the
walker-averaged chain, Sokal's automatic window c = 5); stop when the chain
is longer than ``factor`` (50) tau for every parameter *and* every tau moved
by less than ``tau_rtol`` since the previous chunk. Then discard a burn-in of
3 max(tau) (the walkers start in a small ball, not in the typical set) and
thin by tau_min / 2. The effective sample size is
``n_walkers (n_steps - burn_in) / tau``. A :class:`ConvergenceWarning` with
the numbers is issued when the budget ends first.

R-hat (Gelman & Rubin 1992, split form of Gelman et al. 2013, BDA3 11.4):
over independent, independently seeded runs; values below ~1.01 indicate
that the runs sample the same distribution.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import fft

from ._errors import ConvergenceWarning


@dataclass(frozen=True)
class ConvergenceReport:
    """Numbers behind a chain: tau (D,) in steps, mean acceptance fraction and
    its range over walkers, effective sample size (D,), burn-in and thinning
    (steps), and R-hat (D,) when independent runs were made."""

    converged: bool
    n_steps: int
    n_walkers: int
    burn_in: int
    thin: int
    tau: np.ndarray
    acceptance_fraction: float
    acceptance_range: tuple[float, float]
    ess: np.ndarray
    factor: float
    tau_rtol: float
    rhat: np.ndarray | None = None
    message: str = ""


def autocorr_time(chain: np.ndarray, c: float = 5.0) -> np.ndarray:
    """Integrated autocorrelation time (D,) of a chain (steps, walkers, D).

    The estimator of ``emcee.autocorr.integrated_time`` (tol = 0): each walker's
    normalised autocorrelation function by FFT, averaged over walkers, summed
    to ``tau(M) = 2 sum_{t <= M} rho(t) - 1`` and cut at Sokal's window, the
    smallest ``M >= c tau(M)``. Identical to emcee's to round-off
    (tests/uncertainty/test_methods.py), but with every walker and parameter
    in one real FFT of a fast length instead of one complex FFT per series: emcee's loop cost
    about a sixth of a posterior's time (32 walkers x 5 parameters, every
    100 steps)."""
    x = np.asarray(chain, dtype=np.float64)
    n_t = x.shape[0]
    # any length >= 2 n_t - 1 gives the linear (not circular) autocorrelation exactly
    n_fft = fft.next_fast_len(2 * n_t - 1, real=True)
    f = fft.rfft(x - x.mean(axis=0), n=n_fft, axis=0)
    acf = fft.irfft(f.real**2 + f.imag**2, n=n_fft, axis=0)[:n_t]
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = (acf / acf[0]).mean(axis=1)  # (n_t, D)
    taus = 2.0 * np.cumsum(rho, axis=0) - 1.0
    m = np.arange(n_t)[:, None] < c * taus
    window = np.where(m.any(axis=0), np.argmin(m, axis=0), n_t - 1)
    return taus[window, np.arange(x.shape[2])]


def run_until_converged(sampler, p0: np.ndarray, *, chunk: int = 250, max_steps: int = 20_000,
                        factor: float = 50.0, tau_rtol: float = 0.05, label: str = "") -> ConvergenceReport:
    """Advance ``sampler`` (an ``emcee.EnsembleSampler``) from ``p0`` until the rule above holds."""
    state, tau_old, converged = p0, None, False
    tau = np.full(sampler.ndim, np.inf)
    while sampler.iteration < max_steps:
        state = sampler.run_mcmc(state, min(chunk, max_steps - sampler.iteration), progress=False)
        tau = autocorr_time(sampler.get_chain())
        long_enough = np.all(sampler.iteration > factor * tau)
        stable = tau_old is not None and np.all(np.abs(tau - tau_old) < tau_rtol * tau)
        tau_old = tau
        if long_enough and stable:
            converged = True
            break
    n = sampler.iteration
    burn = int(min(np.ceil(3 * np.max(tau)), n // 2))
    thin = max(1, int(0.5 * np.min(tau)))
    acc = sampler.acceptance_fraction
    ess = sampler.nwalkers * (n - burn) / tau
    msg = (f"{label}chain of {n} steps x {sampler.nwalkers} walkers: tau = {np.round(tau, 1).tolist()} steps, "
           f"n / tau_max = {n / np.max(tau):.1f} (needs > {factor:g}), acceptance {np.mean(acc):.2f}, "
           f"ESS min {np.min(ess):.0f}")
    if not converged:
        warnings.warn("not converged within the budget: " + msg, ConvergenceWarning, stacklevel=3)
    return ConvergenceReport(converged, n, sampler.nwalkers, burn, thin, tau, float(np.mean(acc)),
                             (float(np.min(acc)), float(np.max(acc))), ess, factor, tau_rtol, None, msg)


def gelman_rubin(chains: np.ndarray) -> np.ndarray:
    """Split R-hat (D,) of m independent chains (m, n, D) (BDA3 eq. 11.4)."""
    chains = np.asarray(chains, dtype=np.float64)
    m, n, _ = chains.shape
    half = n // 2
    split = np.concatenate([chains[:, :half], chains[:, half:2 * half]], axis=0)  # (2m, half, D)
    means = split.mean(axis=1)
    W = split.var(axis=1, ddof=1).mean(axis=0)
    B = half * means.var(axis=0, ddof=1)
    var_plus = (half - 1) / half * W + B / half
    return np.sqrt(var_plus / W)
