"""Bayesian posterior of a circle's pose from its edge points (emcee).

One chain over the whole parameter space (:mod:`uncertainty.model`) gives
both closed-form branches (Safaee-Rad et al. 1992, eq. 31): every sample's
own conic has two poses with the same likelihood and prior density, so each
sample, mirrored, is a draw of the other branch's mode
(:mod:`uncertainty.mirror`); mode b is the posterior *conditional on branch
b*, and the modes are reported separately, never pooled. Near face-on
(tilts below about 5 degrees, where the tilt enters the conic only
quadratically) the two modes meet: ``merged`` says that they touch (a
mode's phi1 mean within ``merge_sd`` = 3 posterior sd of the fitted
conic's mirror plane) and ``merged_mode`` is then their union, the one mode
reported (:meth:`PosePosterior.nearest`, :attr:`PosePosterior.reported`);
why and the measured effect on coverage: :mod:`uncertainty.merge`.

Mode weights: from one image both branches give exactly the same conic and,
with the symmetric prior, the same prior density, so their evidence ratio is
1 and the weights are 50/50 unless something else is known: explicit
``weights``; a ``reference_normal`` with an angular sd (a prior on the
plate's side, the common normal of a coplanar set from
``estimate.select_coplanar``, or a second view's normal), which weighs mode b
by a von Mises-Fisher density ``exp(kappa n_b . ref)``, ``kappa = 1 / sd^2``,
evaluated at the mode means (the modes are much narrower than sd); or a
``second_view`` (the camera moved by h along its own +z), which resolves the
branch (``estimate.solve_two_views``) and adds its points to the likelihood:
one mode, weight 1, and the radius may then be unknown and sampled.

Sampler: emcee (Foreman-Mackey et al. 2013). The ensemble starts spread
like the Laplace (Gauss-Newton) posterior at the closed form; a short pilot
fits the proposals of independence Metropolis-Hastings moves (Tierney 1994):
a Student-t in the pose and one in the image conic's coefficients mapped
through the closed form (:mod:`uncertainty.proposal`), mixed with
differential-evolution moves (ter Braak 2006; Nelson et al. 2014). Away from
face-on these decorrelate in about two steps (tau 1.7-2.7 against 13-17 for
DE moves alone), so the chain that meets the same rule (longer than 50 tau,
tau stable to 10 %; :mod:`uncertainty.convergence`) is 100-200 steps long
instead of 750-900. ``moves="de"`` keeps DE moves alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import emcee
import numpy as np

import estimate

from .shapes import distance_jacobian, foot_iterations_for, geometric_fit, shape_axes, shape_to_conic
from ._errors import PriorSupportError, SolverError, UncertaintyInputError
from ._inputs import checked_fit, edge_points, intrinsics, optional_positive, points_and_sigma, positive
from .angles import POSE_NAMES, pose_vector
from .convergence import ConvergenceReport, gelman_rubin, run_until_converged
from .merge import MERGE_SD, merge_modes, touching, will_touch
from .mirror import branch_samples, folded
from .mode import Mode
from .model import PoseModel, View
from .priors import PosePrior
from .linear import fit_shape
from .proposal import ConicProposal, StudentT, fitted, laplace_covariance, mixture_density, mixture_move
from .summary import from_samples

#: Steps of the pilot run that fits the independence proposal (discarded, like a burn-in).
PILOT_STEPS = 40
#: Below this pilot acceptance of the independence move the main chain mixes it 50/50 with DE moves.
GOOD_ACCEPTANCE = 0.4
MOVES = ("auto", "de", "stretch")


@dataclass(frozen=True)
class PosePosterior:
    """The modes (one per branch, each conditional on its branch; or one with a
    second view), whether they touch (``merged``), their union when they do
    (``merged_mode``, :mod:`uncertainty.merge`), the evidence ratio of the
    modes from the images alone, the wall-clock seconds of all sampling, and
    the prior. Both branch modes are read off one chain (:mod:`uncertainty.mirror`)
    and share its raw chain and convergence report."""

    modes: tuple[Mode, ...]
    merged: bool
    evidence_ratio: float
    seconds: float
    prior: PosePrior
    merged_mode: Mode | None = None

    @property
    def weights(self) -> np.ndarray:
        return np.array([m.weight for m in self.modes])

    @property
    def reported(self) -> tuple[Mode, ...]:
        """What to report: the merged mode alone when the modes touch, else the modes."""
        return (self.merged_mode,) if self.merged and self.merged_mode is not None else self.modes

    def nearest(self, normal) -> Mode:
        """The reported mode (:attr:`reported`) whose mean normal is closest to
        ``normal``: the merged mode whenever the modes touch, since then the
        image does not tell the branches apart and neither half alone is a mode."""
        n = np.asarray(normal, dtype=np.float64)
        return max(self.reported, key=lambda m: float(m.summary.estimate[3:6] @ n))


def _cone_frame(e: np.ndarray, K: np.ndarray, branch0_normal: np.ndarray) -> np.ndarray:
    """Columns (m, w, d0): d0 the cone axis towards the camera, m the branch-separating direction."""
    lam, T1 = estimate.cone_canonical_form(estimate.camera_cones(shape_to_conic(e)[None], K))
    e1, e3 = T1[0, :, 0], T1[0, :, 2]
    d0 = -e3 if e3[2] > 0 else e3
    m = e1 - (e1 @ d0) * d0
    m /= np.linalg.norm(m)
    if m @ branch0_normal < 0:
        m = -m
    return np.column_stack([m, np.cross(d0, m), d0])


def _start(model: PoseModel, proposal: StudentT, n_walkers: int, rng) -> np.ndarray:
    """Walkers (n_walkers, D) drawn from the Laplace proposal inside the prior's support
    (an ensemble already spread like the posterior: no expansion phase)."""
    if not np.isfinite(model(proposal.mean[None])[0]):
        raise PriorSupportError(
            f"the closed-form start {dict(zip(model.names, np.round(proposal.mean, 6).tolist()))} lies outside "
            f"the prior {model.prior} (or gives no ellipse)")
    out = np.empty((0, model.ndim))
    if n_walkers == 0:
        return out
    for _ in range(50):
        trial = proposal.sample(rng, 2 * n_walkers)
        out = np.concatenate([out, trial[np.isfinite(model(trial))]])
        if len(out) >= n_walkers:
            return out[:n_walkers]
    raise PriorSupportError("could not place the start ensemble inside the prior's support")


def _de_moves():
    # ter Braak (2006): gamma = 2.38 / sqrt(2 D) mostly, gamma = 1 now and then (jumps between modes).
    # emcee's DESnookerMove is left out: on this problem it under-disperses the posterior (sd 25 % low
    # against the Laplace and GUM values).
    return [(emcee.moves.DEMove(), 0.9), (emcee.moves.DEMove(gamma0=1.0), 0.1)]


def _sampler(model: PoseModel, n_walkers: int, moves, rng) -> emcee.EnsembleSampler:
    sampler = emcee.EnsembleSampler(n_walkers, model.ndim, model, vectorize=True, moves=moves)
    # emcee 3 draws from its own RandomState; seed it from ours so runs are reproducible
    sampler.random_state = np.random.RandomState(int(rng.integers(2**31))).get_state()
    return sampler


def _run_chain(model: PoseModel, theta0: np.ndarray, sigma0: float, rng, opts, label: str, conic=None,
               fold=None):
    """One chain to convergence: the raw chain (steps, W, D) and its report.

    ``moves="auto"``: a pilot of :data:`PILOT_STEPS` steps from the Laplace
    ensemble, with independence moves from the Laplace Student-t and, for
    one view, from the fit's first-order conic (``conic``,
    :class:`uncertainty.proposal.ConicProposal`), mixed 50/50 with DE moves.
    The main chain's independence mixture is a pose-space Student-t fitted
    to the pilot's second half (folded onto branch 0 by ``fold`` where the
    modes are apart) and the conic proposal, 30/70 where the modes are apart
    and 90/10 where they touch; it is mixed with DE moves 90/10 when its
    acceptance predicted from the pilot's last walkers reaches
    :data:`GOOD_ACCEPTANCE`, else 60/40. The pilot is discarded; the main
    chain is judged by the rule of
    :func:`uncertainty.convergence.run_until_converged` as it stands (longer
    than ``factor`` tau, tau stable) and loses its own burn-in.
    """
    W = opts["n_walkers"]
    laplace = StudentT(theta0, laplace_covariance(model, theta0, sigma0))
    p0 = _start(model, laplace, W, rng)
    kind = opts["moves"]
    pilot_note = ""
    if kind == "auto":
        first = [(0.5, laplace)] + ([(0.5, conic)] if conic is not None else [])
        pilot = _sampler(model, W, [(mixture_move(first), 0.5), (emcee.moves.DEMove(), 0.5)], rng)
        state = pilot.run_mcmc(p0, PILOT_STEPS, progress=False)
        p0 = state.coords
        chain = pilot.get_chain()[PILOT_STEPS // 2:].reshape(-1, model.ndim)
        # the conic draws visit both modes: fit the pose-space t to one of them (the pilot folded onto branch 0)
        one = fold(chain) if fold is not None else chain
        # where the modes touch the conic draws fit badly at the fold (their density vanishes there):
        # mostly the pose-space t (measured on 8 face-on cases, 30 px, 120 points, 0.1 px: tau 4.5 against 6.6)
        share_t = 0.3 if fold is not None else 0.9
        refit = [(share_t, fitted(one))] + ([(1 - share_t, conic)] if conic is not None else [])
        move = mixture_move(refit)
        acc = _predicted_acceptance(model, refit, state, rng)
        share = 0.9 if acc >= GOOD_ACCEPTANCE else 0.6
        moves = [(move, share), (emcee.moves.DEMove(), 1.0 - share)]
        pilot_note = (f" after a pilot of {PILOT_STEPS} steps (predicted independence acceptance {acc:.2f}; "
                      f"independence share {share:g})")
    elif kind == "de":
        moves = _de_moves()
    elif kind == "stretch":
        moves = emcee.moves.StretchMove()
    else:
        raise UncertaintyInputError(f"moves must be one of {MOVES}, got {kind!r}")
    sampler = _sampler(model, W, moves, rng)
    rep = run_until_converged(sampler, p0, chunk=opts["chunk"], max_steps=opts["max_steps"],
                              factor=opts["factor"], tau_rtol=opts["tau_rtol"], label=label)
    if pilot_note:
        rep = ConvergenceReport(rep.converged, rep.n_steps, rep.n_walkers, rep.burn_in, rep.thin, rep.tau,
                                rep.acceptance_fraction, rep.acceptance_range, rep.ess, rep.factor,
                                rep.tau_rtol, None, rep.message + pilot_note)
    return sampler.get_chain(), rep


def _predicted_acceptance(model: PoseModel, components, state, rng) -> float:
    """Mean Metropolis-Hastings acceptance of the independence mixture from the
    pilot's last walkers: ``E min(1, w(y) / w(x))``, ``w = p / g``, over the
    walkers x and as many fresh draws y (one log-probability call)."""
    w = np.array([c[0] for c in components], dtype=np.float64)
    w /= w.sum()
    x = state.coords
    random = np.random.RandomState(int(rng.integers(2**31)))
    which = random.choice(len(w), size=len(x), p=w)
    y = x.copy()
    for k, (_, comp) in enumerate(components):
        rows = np.flatnonzero(which == k)
        draw = comp.sample(random, len(rows)) if len(rows) else None
        if draw is None:
            continue
        draw, ok = draw if isinstance(draw, tuple) else (draw, np.ones(len(rows), dtype=bool))
        y[rows[ok]] = draw[ok]
    log_g = mixture_density(components)
    lw_x = state.log_prob - log_g(x)
    lw_y = model(y) - log_g(y)
    with np.errstate(invalid="ignore", over="ignore"):
        ratio = np.exp(np.minimum(lw_y[:, None] - lw_x[None, :], 0.0))
    return float(np.nanmean(np.where(np.isfinite(ratio), ratio, 0.0)))


def _chains(model: PoseModel, theta0, sigma0, rng, opts, label: str, conic=None, fold=None):
    """``n_runs`` independent chains: flat post-burn-in samples, the first raw
    chain, and one report (R-hat across the runs when there are several)."""
    runs = [_run_chain(model, theta0, sigma0, rng, opts, label, conic, fold) for _ in range(opts["n_runs"])]
    flat = [chain[r.burn_in::r.thin].reshape(-1, model.ndim) for chain, r in runs]
    reports = [r for _, r in runs]
    rhat = None
    if len(runs) > 1:
        n = min(len(f) for f in flat)
        rhat = gelman_rubin(np.stack([f[:n] for f in flat]))
    r0 = reports[0]
    report = ConvergenceReport(all(r.converged for r in reports), r0.n_steps, r0.n_walkers, r0.burn_in,
                               r0.thin, np.max([r.tau for r in reports], axis=0),
                               float(np.mean([r.acceptance_fraction for r in reports])), r0.acceptance_range,
                               np.sum([r.ess for r in reports], axis=0), r0.factor, r0.tau_rtol, rhat,
                               "; ".join(r.message for r in reports))
    return np.concatenate(flat), runs[0][0], report


def _summary(samples: np.ndarray, names, phi1: np.ndarray, branch: int, interval: str, **extra):
    return from_samples(samples, names, kind=interval,
                        extra={"branch": branch, "phi1_mean": float(phi1.mean()), "phi1_std": float(phi1.std()),
                               **extra})


def _weights(normals: np.ndarray, weights, reference_normal, reference_sd_deg) -> np.ndarray:
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (2,) or np.any(w < 0) or not np.all(np.isfinite(w)) or w.sum() <= 0:
            raise UncertaintyInputError(f"weights must be two non-negative numbers, got {weights!r}")
        return w / w.sum()
    if reference_normal is not None:
        ref = np.asarray(reference_normal, dtype=np.float64)
        if ref.shape != (3,) or not np.all(np.isfinite(ref)) or np.linalg.norm(ref) == 0:
            raise UncertaintyInputError("reference_normal must be a finite non-zero 3-vector")
        ref = ref / np.linalg.norm(ref)
        kappa = 1.0 / np.deg2rad(positive(reference_sd_deg if reference_sd_deg is not None else 5.0,
                                          "reference_sd_deg")) ** 2
        z = kappa * (normals @ ref)
        w = np.exp(z - z.max())
        return w / w.sum()
    return np.array([0.5, 0.5])


def posterior(points_or_measurement, K, radius: float | None = None, sigma: float | None = None, *,
              second_view=None, prior: PosePrior | None = None, weights=None, reference_normal=None,
              reference_sd_deg: float | None = None, n_walkers: int = 32, chunk: int = 25,
              max_steps: int = 20_000, factor: float = 50.0, tau_rtol: float = 0.1, n_runs: int = 1,
              moves: str = "auto", interval: str = "symmetric", merge_sd: float = MERGE_SD,
              seed=None) -> PosePosterior:
    """emcee posterior of a circle's pose from its undistorted edge points.

    Parameters
    ----------
    points_or_measurement : (N, 2) array or ``estimate.Measurement``
        Undistorted edge points (px), N >= 5; or a measurement, whose
        ``edges_undistorted`` (the points its fit used, ``used``) are taken, and
        whose ``sigma_px`` is the edge noise when ``sigma`` is not given.
    K : (3, 3) array or calibration-like object
        Intrinsics (``docs/conventions.md``).
    radius : float, optional
        Known radius (mm). Required unless ``second_view`` is given.
    sigma : float, optional
        Edge noise (px per coordinate); sampled as a nuisance (log-uniform prior)
        when neither it nor a measurement's ``sigma_px`` is given.
    second_view : tuple (points2, h) or (points2, K2, h), optional
        The same circle after the camera moved by h mm along its own +z
        (``estimate.circle_pose_two_views``): resolves the branch; allows an unknown radius.
    prior : PosePrior, optional
        Support and shape of the priors (:mod:`uncertainty.priors`); default ``PosePrior()``.
    weights, reference_normal, reference_sd_deg
        What else is known about the branch (module docstring); default 50/50.
    n_walkers, chunk, max_steps, factor, tau_rtol
        Ensemble size and convergence rule (:func:`uncertainty.convergence.run_until_converged`).
    n_runs : int
        Independent, independently seeded chains; > 1 gives R-hat.
    moves : {"auto", "de", "stretch"}
        ``"auto"``: pilot-fitted Student-t independence moves mixed with DE
        moves (:mod:`uncertainty.proposal`); ``"de"``: DE moves alone;
        ``"stretch"``: the affine-invariant stretch move.
    interval : {"symmetric", "shortest"}
        Kind of the 95 % coverage intervals.
    merge_sd : float
        The modes touch, and are reported merged, when a mode's phi1 mean is
        within this many posterior sd of the mirror plane (:mod:`uncertainty.merge`);
        0 never merges.
    seed : int or numpy Generator, optional

    Returns
    -------
    PosePosterior

    Raises
    ------
    UncertaintyInputError
        Fewer than 5 points, non-finite points, points that are no ellipse's
        (a hyperbola, too short an arc: ``estimate.fit_ellipse``'s checks),
        sigma <= 0, radius <= 0.
    PriorSupportError
        A closed-form branch lies outside the prior's support.
    SolverError
        The closed form fails on the fitted ellipse.

    References
    ----------
    Foreman-Mackey, Hogg, Lang & Goodman, PASP 125, 306 (2013), emcee.
    ter Braak, Stat. Comput. 16, 239 (2006); Nelson, Ford & Payne, ApJS 210, 11 (2014): DE moves.
    Tierney, Ann. Stat. 22, 1701 (1994): independence Metropolis-Hastings.
    Sokal (1997), Monte Carlo methods in statistical mechanics. Gelman & Rubin, Stat. Sci. 7, 457 (1992).
    """
    points, sigma = points_and_sigma(points_or_measurement, sigma)
    K = intrinsics(K)
    radius = optional_positive(radius, "radius")
    prior = prior if prior is not None else PosePrior()
    try:
        merge_sd = float(merge_sd)
    except (TypeError, ValueError) as exc:
        raise UncertaintyInputError(f"merge_sd must be a number >= 0, got {merge_sd!r}") from exc
    if not (np.isfinite(merge_sd) and merge_sd >= 0):
        raise UncertaintyInputError(f"merge_sd must be a finite number >= 0, got {merge_sd!r}")
    if n_walkers < 8 or n_runs < 1:
        raise UncertaintyInputError(f"need n_walkers >= 8 and n_runs >= 1, got {n_walkers}, {n_runs}")
    if moves not in MOVES:
        raise UncertaintyInputError(f"moves must be one of {MOVES}, got {moves!r}")
    if radius is None and second_view is None:
        raise UncertaintyInputError("radius is unknown: give it, or give a second_view to sample it")
    checked_fit(points, sigma)
    rng = np.random.default_rng(seed)
    opts = dict(n_walkers=n_walkers, chunk=chunk, max_steps=max_steps, factor=factor, tau_rtol=tau_rtol,
                n_runs=n_runs, moves=moves)
    t0 = time.perf_counter()
    e = geometric_fit(points)
    d, _ = distance_jacobian(points, e)
    sigma0 = sigma if sigma is not None else float(np.sqrt(np.sum(d * d) / max(len(points) - 5, 1)))
    views = [View(points, K, np.zeros(3))]
    a, b, _, _ = shape_axes(e)
    # the posterior's ellipses stay within a few sd of the fit: its axis ratio sets the foot-point iterations
    foot = foot_iterations_for(float(b / a))
    if second_view is None:
        return _one_view(points, K, e, views, foot, radius, sigma, sigma0, prior, weights, reference_normal,
                         reference_sd_deg, interval, merge_sd, rng, opts, t0)
    return _two_views(points, K, e, views, second_view, radius, sigma, sigma0, prior, interval, rng, opts, t0)


def _one_view(points, K, e, views, foot, radius, sigma, sigma0, prior, weights, reference_normal,
              reference_sd_deg, interval, merge_sd, rng, opts, t0) -> PosePosterior:
    """Both branch modes of one view from one chain (:mod:`uncertainty.mirror`)."""
    try:
        poses = estimate.circle_poses(shape_to_conic(e)[None], K, radius)
    except estimate.EstimateError as exc:
        raise SolverError(f"closed-form pose failed: {exc}") from exc
    centers, normals = poses.centers[0], poses.normals[0]
    frame = _cone_frame(e, K, normals[0])
    w = _weights(normals, weights, reference_normal, reference_sd_deg)
    model = PoseModel(views, frame, prior, radius=radius, sigma=sigma, half=0, foot_iterations=foot)
    theta0 = model.pack(normals[0], centers[0], sigma=sigma0)[0]
    theta0[0] = max(theta0[0], 1e-9)
    # the mirror construction (and the 50/50 weights) rest on both branches lying inside the prior
    _start(model, StudentT(model.pack(normals[1], centers[1], sigma=sigma0)[0], np.eye(model.ndim)), 0, rng)
    nuisance = None if sigma is not None else StudentT(theta0[5:], np.diag([1.0 / (2 * model.n_points)]))
    conic = ConicProposal.from_fit(model, e, fit_shape(points, sigma0)[4], nuisance)
    # separated modes: the pose-space proposal is fitted to the pilot folded onto branch 0
    apart = not will_touch(theta0[0], np.sqrt(laplace_covariance(model, theta0, sigma0)[0, 0]), merge_sd)
    fold = (lambda th: folded(model, th, normals)) if apart else None
    theta, chain, report = _chains(model, theta0, sigma0, rng, opts, "", conic, fold)
    names = POSE_NAMES + (("sigma_px",) if sigma is None else ())
    seconds = time.perf_counter() - t0
    modes = []
    for b, (samples, phi1) in enumerate(branch_samples(model, theta, normals)):
        if len(samples) < 2:
            raise PriorSupportError(f"branch {b}: (almost) every posterior sample lies outside the prior {prior}")
        start = pose_vector(centers[b], normals[b])
        modes.append(Mode(b, float(w[b]), _summary(samples, names, phi1, b, interval), samples, chain,
                          model.names, start, report, 0.5 * seconds))
    merged = touching(modes, merge_sd)
    union = merge_modes(modes, w, rng, interval=interval) if merged else None
    return PosePosterior(tuple(modes), merged, 1.0, time.perf_counter() - t0, prior, union)


def _two_views(points, K, e, views, second_view, radius, sigma, sigma0, prior, interval, rng, opts,
               t0) -> PosePosterior:
    """One mode: the second view along the optical axis resolves the branch."""
    if len(second_view) == 2:
        points2, h = second_view
        K2 = K
    else:
        points2, K2, h = second_view
    points2, K2 = edge_points(points2), intrinsics(K2)
    try:
        h = float(h)
    except (TypeError, ValueError) as exc:
        raise UncertaintyInputError(f"second_view's h must be a number, got {h!r}") from exc
    if not np.isfinite(h) or h == 0:
        raise UncertaintyInputError(f"second_view's h must be finite and non-zero, got {h!r}")
    if not np.array_equal(K2, K):
        raise UncertaintyInputError("second_view with different intrinsics is not supported")
    checked_fit(points2, sigma)
    e2 = geometric_fit(points2)
    try:
        sol = estimate.solve_two_views(estimate.Conic(shape_to_conic(e)), estimate.Conic(shape_to_conic(e2)), K, h)
    except estimate.EstimateError as exc:
        raise SolverError(f"two-view solution failed: {exc}") from exc
    circle = sol.circle
    views.append(View(points2, K2, np.array([0.0, 0.0, -h])))
    frame = _cone_frame(e, K, circle.normal)
    model = PoseModel(views, frame, prior, radius=radius, sigma=sigma, half=0)
    center = circle.center if radius is None else circle.center * radius / circle.radius
    theta0 = model.pack(circle.normal, center, radius=circle.radius, sigma=sigma0)[0]
    theta, chain, report = _chains(model, theta0, sigma0, rng, opts, "two views: ")
    n, c, rad, sig = model.unpack(theta)
    cols, names = [pose_vector(c, n)], list(POSE_NAMES)
    if sigma is None:
        cols.append(sig[:, None])
        names.append("sigma_px")
    if radius is None:
        cols.append(rad[:, None])
        names.append("radius_mm")
    samples = np.concatenate(cols, axis=1)
    phi1 = theta[:, 0]
    start = pose_vector(center, circle.normal)
    mode = Mode(sol.branch1, 1.0, _summary(samples, names, phi1, sol.branch1, interval), samples, chain,
                model.names, start, report, time.perf_counter() - t0)
    return PosePosterior((mode,), False, float("nan"), time.perf_counter() - t0, prior)
