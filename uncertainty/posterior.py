"""Bayesian posterior of a circle's pose from its edge points (emcee).

One ensemble per closed-form branch (Safaee-Rad et al. 1992, eq. 31), each
started in a small ball around its branch and restricted to its half of the
mirror plane between the two solutions (``sign(phi1)``, :mod:`uncertainty.model`),
so that each mode is the posterior *conditional on its branch*; the modes are
reported separately and never pooled. Near face-on (tilts below about 5
degrees, where the tilt enters the conic only quadratically) the two modes
meet at the mirror plane and the plane cuts one blob in two: ``merged`` says
that they touch (a mode's phi1 mean within ``merge_sd`` = 3 posterior sd of
the plane) and ``merged_mode`` is then their union, the one mode reported
(:meth:`PosePosterior.nearest`, :attr:`PosePosterior.reported`); why and
the measured effect on coverage: :mod:`uncertainty.merge`. When the modes
will touch (decided before sampling from the closed-form phi1 and its
Laplace sd) one unrestricted ensemble samples both halves instead, and the
half-modes are its samples split by the sign of phi1: :mod:`uncertainty.joint`.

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

Sampler: emcee (Foreman-Mackey et al. 2013) with differential-evolution
moves (ter Braak 2006; Nelson et al. 2014): ``DEMove`` with ter Braak's
gamma = 2.38 / sqrt(2 D) (90 %) and gamma = 1 (10 %), which on this problem mix about 3x faster than the
affine-invariant stretch move (Goodman & Weare 2010), which also fails to
converge at small tilts. Convergence: :mod:`uncertainty.convergence`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import estimate

from ._ellipse import distance_jacobian, foot_iterations_for, geometric_fit, shape_axes, shape_to_conic
from ._errors import PriorSupportError, SolverError, UncertaintyInputError
from ._inputs import edge_points, intrinsics, optional_positive, positive
from .angles import POSE_NAMES, pose_vector
from .convergence import ConvergenceReport, gelman_rubin, run_until_converged
from .joint import split as split_joint, will_touch
from .merge import MERGE_SD, MERGED_BRANCH, merge_modes, touching
from .model import PoseModel, View
from .priors import PosePrior
from .summary import PoseSummary, from_samples

#: Start-ball scale, as a fraction of the Laplace (Gauss-Newton) posterior sd.
BALL_FRACTION = 0.1


@dataclass(frozen=True)
class Mode:
    """One branch's posterior: ``summary`` over POSE_NAMES (+ sigma_px,
    radius_mm when sampled), the flat post-burn-in ``samples`` of those, the
    raw ``chain`` (steps, walkers, D) of the sampled ``param_names`` (for
    trace plots), the closed-form ``start`` pose vector, and ``convergence``."""

    branch: int
    weight: float
    summary: PoseSummary
    samples: np.ndarray
    chain: np.ndarray
    param_names: tuple[str, ...]
    start: np.ndarray
    convergence: ConvergenceReport
    seconds: float


@dataclass(frozen=True)
class PosePosterior:
    """The modes (one per branch, each conditional on its branch; or one with a
    second view), whether they touch (``merged``), their union when they do
    (``merged_mode``, :mod:`uncertainty.merge`), the evidence ratio of the
    modes from the images alone, the wall-clock seconds of all sampling, and
    whether the modes were read off one unrestricted ensemble (``joint``,
    :mod:`uncertainty.joint`: then each half-mode is that ensemble's samples
    on its side of the mirror plane and shares its chain and convergence report)."""

    modes: tuple[Mode, ...]
    merged: bool
    evidence_ratio: float
    seconds: float
    prior: PosePrior
    merged_mode: Mode | None = None
    joint: bool = False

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


def _laplace_sd(model: PoseModel, theta0: np.ndarray, sigma: float) -> np.ndarray:
    """Diagonal of a regularised Gauss-Newton posterior covariance at theta0 (pose parameters only)."""
    D = model.ndim
    h = np.where(np.arange(D) < 2, 1e-6, 1e-6 * max(1.0, float(np.linalg.norm(theta0[2:5]))))
    T = np.concatenate([theta0 + np.diag(h), theta0 - np.diag(h)])
    r = model.residuals(T)
    J = ((r[:D] - r[D:]) / (2 * h[:, None])).T  # (N, D)
    cap = np.where(np.arange(D) < 2, 0.05, 0.05 * float(np.linalg.norm(theta0[2:5])))
    J = np.nan_to_num(J)
    H = J.T @ J / sigma**2 + np.diag(1.0 / cap**2)
    return np.sqrt(np.diag(np.linalg.inv(H)))


def _start_ball(model: PoseModel, theta0: np.ndarray, sd: np.ndarray, n_walkers: int, rng) -> np.ndarray:
    """Walkers (n_walkers, D) in small balls (BALL_FRACTION x the Laplace sd) around
    ``theta0`` (D,), or around each row of ``theta0`` (k, D) in turn (the joint
    face-on ensemble starts on both branches, :mod:`uncertainty.joint`)."""
    centres = np.atleast_2d(theta0)
    for c in centres:
        if not np.isfinite(model(c[None])[0]):
            raise PriorSupportError(
                f"the closed-form start {dict(zip(model.names, np.round(c, 6).tolist()))} lies outside the prior "
                f"{model.prior} (or gives no ellipse)")
    which = np.arange(n_walkers) % len(centres)
    out = np.empty((n_walkers, model.ndim))
    todo = np.arange(n_walkers)
    for _ in range(100):
        trial = centres[which[todo]] + BALL_FRACTION * sd * rng.standard_normal((len(todo), model.ndim))
        if model.half:
            trial[:, 0] = model.half * np.abs(trial[:, 0])
        ok = np.isfinite(model(trial))
        out[todo[ok]] = trial[ok]
        todo = todo[~ok]
        if len(todo) == 0:
            return out
    raise PriorSupportError("could not place the start ball inside the prior's support")


def _moves(kind: str):
    import emcee

    if kind == "de":
        # ter Braak (2006): gamma = 2.38 / sqrt(2 D) mostly, gamma = 1 now and then (jumps between modes).
        # emcee's DESnookerMove is left out: on this problem it under-disperses the posterior (sd 25 % low
        # against the Laplace and GUM values, tests/test_uncertainty_posterior.py).
        return [(emcee.moves.DEMove(), 0.9), (emcee.moves.DEMove(gamma0=1.0), 0.1)]
    if kind == "stretch":
        return emcee.moves.StretchMove()
    raise UncertaintyInputError(f"moves must be 'de' or 'stretch', got {kind!r}")


def _sample_mode(model: PoseModel, theta0, sigma0, branch, weight, rng, opts) -> Mode:
    import emcee

    t0 = time.perf_counter()
    sd = _laplace_sd(model, np.atleast_2d(theta0)[0], sigma0)
    if model.sigma is None:
        sd = np.concatenate([sd[:5], [1.0 / np.sqrt(2 * model._n_points)], sd[6:]]) if len(sd) > 5 else sd
    runs, reports = [], []
    for run in range(opts["n_runs"]):
        p0 = _start_ball(model, theta0, sd, opts["n_walkers"], rng)
        sampler = emcee.EnsembleSampler(opts["n_walkers"], model.ndim, model, vectorize=True,
                                        moves=_moves(opts["moves"]))
        # emcee 3 draws from its own RandomState; seed it from ours so runs are reproducible
        sampler.random_state = np.random.RandomState(int(rng.integers(2**31))).get_state()
        rep = run_until_converged(sampler, p0, chunk=opts["chunk"], max_steps=opts["max_steps"],
                                  factor=opts["factor"], tau_rtol=opts["tau_rtol"], label=f"branch {branch}: ")
        runs.append(sampler.get_chain())
        reports.append(rep)
    rep = reports[0]
    flat = []
    for chain, r in zip(runs, reports):
        flat.append(chain[r.burn_in::r.thin].reshape(-1, model.ndim))
    rhat = None
    if len(runs) > 1:
        n = min(len(f) for f in flat)
        rhat = gelman_rubin(np.stack([f[:n] for f in flat]))
    theta = np.concatenate(flat)
    n, c, rad, sig = model.unpack(theta)
    cols, names = [pose_vector(c, n)], list(POSE_NAMES)
    if model.sigma is None:
        cols.append(sig[:, None])
        names.append("sigma_px")
    if model.radius is None:
        cols.append(rad[:, None])
        names.append("radius_mm")
    samples = np.concatenate(cols, axis=1)
    summary = from_samples(samples, names, kind=opts["interval"],
                           extra={"branch": branch, "phi1_mean": float(theta[:, 0].mean()),
                                  "phi1_std": float(theta[:, 0].std())})
    tau = np.max([r.tau for r in reports], axis=0)
    report = ConvergenceReport(all(r.converged for r in reports), rep.n_steps, rep.n_walkers, rep.burn_in,
                               rep.thin, tau, float(np.mean([r.acceptance_fraction for r in reports])),
                               rep.acceptance_range, np.sum([r.ess for r in reports], axis=0), rep.factor,
                               rep.tau_rtol, rhat, "; ".join(r.message for r in reports))
    n0, c0, _, _ = model.unpack(np.atleast_2d(theta0))
    n0 = n0.mean(axis=0)  # several starts (the joint face-on run): the pose between them
    start = pose_vector(c0.mean(axis=0), n0 / np.linalg.norm(n0))
    return Mode(branch, weight, summary, samples, runs[0], model.names, start, report, time.perf_counter() - t0)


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
              reference_sd_deg: float | None = None, n_walkers: int = 32, chunk: int = 100,
              max_steps: int = 20_000, factor: float = 50.0, tau_rtol: float = 0.1, n_runs: int = 1,
              moves: str = "de", interval: str = "symmetric", merge_sd: float = MERGE_SD,
              joint: bool | None = None, seed=None) -> PosePosterior:
    """emcee posterior of a circle's pose from its undistorted edge points.

    Parameters
    ----------
    points_or_measurement : (N, 2) array or measurement-like object
        Undistorted edge points (px), N >= 5, or an object with ``edge_points_undistorted``.
    K : (3, 3) array or calibration-like object
        Intrinsics.
    radius : float, optional
        Known radius (mm). Required unless ``second_view`` is given.
    sigma : float, optional
        Edge noise (px per coordinate); sampled as a nuisance (log-uniform prior) when omitted.
    second_view : tuple (points2, h) or (points2, K2, h), optional
        The same circle after the camera moved by h mm along its own +z
        (``estimate.circle_pose_two_views``): resolves the branch; allows an unknown radius.
    prior : PosePrior, optional
        Support of the priors (:mod:`uncertainty.priors`); default ``PosePrior()``.
    weights, reference_normal, reference_sd_deg
        What else is known about the branch (module docstring); default 50/50.
    n_walkers, chunk, max_steps, factor, tau_rtol
        Ensemble size and convergence rule (:func:`uncertainty.convergence.run_until_converged`).
    n_runs : int
        Independent, independently seeded ensembles per mode; > 1 gives R-hat.
    moves : {"de", "stretch"}
    interval : {"symmetric", "shortest"}
        Kind of the 95 % coverage intervals.
    merge_sd : float
        The modes touch, and are reported merged, when a mode's phi1 mean is
        within this many posterior sd of the mirror plane (:mod:`uncertainty.merge`);
        0 never merges.
    joint : bool, optional
        Near face-on, sample both halves with one unrestricted ensemble and
        split it by the sign of phi1 (:mod:`uncertainty.joint`). None (default):
        when the a-priori rule :func:`uncertainty.joint.will_touch` says the
        modes will touch; False: always two half-space ensembles; True: try the
        joint ensemble first (two ensembles after all when its halves do not touch).
    seed : int or numpy Generator, optional

    Returns
    -------
    PosePosterior

    Raises
    ------
    UncertaintyInputError
        Fewer than 5 points, non-finite points, sigma <= 0, radius <= 0.
    PriorSupportError
        A closed-form branch lies outside the prior's support.
    SolverError
        No ellipse fits the points.

    References
    ----------
    Foreman-Mackey, Hogg, Lang & Goodman, PASP 125, 306 (2013), emcee.
    ter Braak, Stat. Comput. 16, 239 (2006); Nelson, Ford & Payne, ApJS 210, 11 (2014): DE moves.
    Goodman & Weare, CAMCoS 5, 65 (2010). Sokal (1997), Monte Carlo methods in statistical mechanics.
    Gelman & Rubin, Stat. Sci. 7, 457 (1992).
    """
    points = edge_points(points_or_measurement)
    K = intrinsics(K)
    sigma = optional_positive(sigma, "sigma")
    radius = optional_positive(radius, "radius")
    prior = prior if prior is not None else PosePrior()
    try:
        merge_sd = float(merge_sd)
    except (TypeError, ValueError) as exc:
        raise UncertaintyInputError(f"merge_sd must be a number >= 0, got {merge_sd!r}") from exc
    if not (np.isfinite(merge_sd) and merge_sd >= 0):
        raise UncertaintyInputError(f"merge_sd must be a finite number >= 0, got {merge_sd!r}")
    if joint is not None and not isinstance(joint, (bool, np.bool_)):
        raise UncertaintyInputError(f"joint must be None, True or False, got {joint!r}")
    if n_walkers < 8 or n_runs < 1:
        raise UncertaintyInputError(f"need n_walkers >= 8 and n_runs >= 1, got {n_walkers}, {n_runs}")
    if radius is None and second_view is None:
        raise UncertaintyInputError("radius is unknown: give it, or give a second_view to sample it")
    rng = np.random.default_rng(seed)
    opts = dict(n_walkers=n_walkers, chunk=chunk, max_steps=max_steps, factor=factor, tau_rtol=tau_rtol,
                n_runs=n_runs, moves=moves, interval=interval)
    e = geometric_fit(points)
    d, _ = distance_jacobian(points, e)
    sigma0 = sigma if sigma is not None else float(np.sqrt(np.sum(d * d) / max(len(points) - 5, 1)))
    views = [View(points, K, np.zeros(3))]
    a, b, _, _ = shape_axes(e)
    # the posterior's ellipses stay within a few sd of the fit: its axis ratio sets the foot-point iterations
    foot = foot_iterations_for(float(b / a))
    t0 = time.perf_counter()
    if second_view is None:
        try:
            poses = estimate.circle_poses(shape_to_conic(e)[None], K, radius)
        except estimate.EstimateError as exc:
            raise SolverError(f"closed-form pose failed: {exc}") from exc
        centers, normals = poses.centers[0], poses.normals[0]
        frame = _cone_frame(e, K, normals[0])
        w = _weights(normals, weights, reference_normal, reference_sd_deg)
        models = [PoseModel(views, frame, prior, radius=radius, sigma=sigma, half=h, foot_iterations=foot)
                  for h in (1, -1, 0)]
        thetas = [models[b].pack(normals[b], centers[b], sigma=sigma0)[0] for b in (0, 1)]
        for th, half in zip(thetas, (1, -1)):
            th[0] = half * max(abs(th[0]), 1e-9)
        if joint is None:
            joint = will_touch(thetas[0][0], _laplace_sd(models[2], thetas[0], sigma0)[0], merge_sd)
        if joint:
            # near face-on: one ensemble over both halves, started on both branches (uncertainty.joint)
            whole = _sample_mode(models[2], np.stack(thetas), sigma0, MERGED_BRANCH, 1.0, rng, opts)
            phi1 = models[2].angles_of(whole.samples[:, 3:6])[:, 0]
            starts = [models[b].unpack(thetas[b][None]) for b in (0, 1)]
            starts = np.stack([pose_vector(c[0], n[0]) for n, c, _, _ in starts])
            halves, union = split_joint(whole, phi1, w, starts, rng, merge_sd=merge_sd, interval=interval)
            if union is not None:
                return PosePosterior(halves, True, 1.0, time.perf_counter() - t0, prior, union, joint=True)
        modes = [_sample_mode(models[b], thetas[b], sigma0, b, float(w[b]), rng, opts) for b in (0, 1)]
        merged = touching(modes, merge_sd)
        union = merge_modes(modes, w, rng, interval=interval) if merged else None
        return PosePosterior(tuple(modes), merged, 1.0, time.perf_counter() - t0, prior, union)
    # --- two views: the branch is resolved, one mode
    if len(second_view) == 2:
        points2, h = second_view
        K2 = K
    else:
        points2, K2, h = second_view
    points2, K2, h = edge_points(points2), intrinsics(K2), float(h)
    if not np.isfinite(h) or h == 0:
        raise UncertaintyInputError(f"second_view's h must be finite and non-zero, got {h!r}")
    e2 = geometric_fit(points2)
    try:
        sol = estimate.solve_two_views(estimate.Conic(shape_to_conic(e)), estimate.Conic(shape_to_conic(e2)),
                                       K, h) if K2 is K or np.array_equal(K2, K) else None
    except estimate.EstimateError as exc:
        raise SolverError(f"two-view solution failed: {exc}") from exc
    if sol is None:
        raise UncertaintyInputError("second_view with different intrinsics is not supported")
    circle = sol.circle
    views.append(View(points2, K2, np.array([0.0, 0.0, -h])))
    r_model = radius
    frame = _cone_frame(e, K, circle.normal)
    model = PoseModel(views, frame, prior, radius=r_model, sigma=sigma, half=0)
    theta0 = model.pack(circle.normal, circle.center if radius is None else circle.center * radius / circle.radius,
                        radius=circle.radius, sigma=sigma0)[0]
    mode = _sample_mode(model, theta0, sigma0, sol.branch1, 1.0, rng, opts)
    return PosePosterior((mode,), False, float("nan"), time.perf_counter() - t0, prior)
