"""Coverage of the nominal 95 % intervals of the three methods of
:mod:`uncertainty`, on synthetic circles with exact ground truth.

Trials: random tilts (angle of the normal to the line of sight) uniform in
5-70 deg (200 by default) and 1-5 deg (300), reported separately; circle
r = 10 mm at 250-400 mm, up to 10 deg off axis, K of
experiments/synthetic/arcs.py; 80 points at random arc length on the
exactly projected ellipse, Gaussian edge noise sigma = 0.2 px per coordinate
(known). The mode scored is ``PosePosterior.nearest(truth normal)``: the
branch nearest the truth (as a coplanar set or second view would pick), or
the merged mode where the two touch (:mod:`uncertainty.merge`); for GUM and
Monte Carlo the branch nearest the truth. Monte Carlo: JCGM 101 7.9 with
ndig = 1 and batches of 1000 (below 7.9.4's M = max(J, 10^4), for time; the
rule tests the precision of the pooled values, which depends on h M, not on
M; what 10^4 changes is measured by ``--mc-batch-check``).

    .venv/bin/python bench/bench_uncertainty.py [--quick] [--workers 2] [--n-high N] [--n-low N] [--out F]
    .venv/bin/python bench/bench_uncertainty.py --prior-check
    .venv/bin/python bench/bench_uncertainty.py --mc-batch-check
    .venv/bin/python bench/bench_uncertainty.py --profile after

``--profile LABEL`` profiles one posterior call (cProfile) on the tests'
synthetic cases at 30 and 3 deg tilt and stores its CPU time and top rows
under ``profile_LABEL`` (the "before" rows were made by running this
function on the code before the one-chain sampler; see docs/uncertainty.md).

Both branch modes come from one chain (:mod:`uncertainty.mirror`).
``posterior_cpu_s`` is the CPU time of one
:func:`uncertainty.posterior` call (both branches, to convergence) in a
worker with one BLAS thread: the per-core timing (run it with ``--workers 1``
on a quiet machine; ``bench/bench_uncertainty_grid.py`` times every cell of
its grid the same way). A range with more than 200 trials
also reports its first 200 (``first_200``: the trials of a default-size run).

The first (about 35 min with 2 workers on a loaded 2-core machine) writes
everything, including, per trial, the coverage of the half-mode on the truth's
side (what was scored before merged modes were reported as one) and of the
isotropic prior (importance reweighting of the default uniform-tilt prior's
samples by sin tilt); the second reruns the posterior on the 1-5 deg trials
and adds the coverage of the prior matched to the trials' distribution
(:func:`prior_check`): the diagnostic of whether a shortfall near face-on is
the prior's. Each trial row also keeps the standardised errors
``z = (estimate - truth) / u`` of every method. The third compares, on a few 5-70 deg trials, the Monte Carlo
intervals of batches of 1000 with those of 7.9.4's 10^4 (in units of the 7.9.2
tolerance delta) and adds ``mc_batch_check`` to the results file.
BLAS threads are pinned to one (OMP_NUM_THREADS=1) unless set.

Writes bench/results/bench_uncertainty.json (atomically) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core per worker: the timing floor is per core

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

import uncertainty as U  # noqa: E402
from experiments.store import atomic_write_text  # noqa: E402
from experiments.versions import run_record
from experiments.synthetic import K_SYNTH, synthetic_case  # noqa: E402

PARAMS = ("cx", "cy", "cz", "alpha", "beta", "gamma")
IDX = [U.POSE_NAMES.index(p) for p in PARAMS]
SIGMA = 0.2
#: Ranges run with more trials also report the first FIRST of them (the trials of a default 5-70 deg run).
FIRST = 200


def _z(summary, truth) -> list[float]:
    """Standardised errors (estimate - truth) / u per parameter (diagnoses a miss: bias or width)."""
    return np.round((summary.estimate - truth)[IDX] / summary.std[IDX], 4).tolist()


def trial(seed: int, tilt: float) -> dict:
    circle, pts, _ = synthetic_case(seed, tilt, n_points=80, sigma=SIGMA)
    truth = U.pose_vector(circle.center, circle.normal)
    out = {"seed": seed, "tilt_deg": tilt}
    lin = U.linear(pts, K_SYNTH, 10.0, SIGMA)
    b = int(np.argmax([m.estimate[3:6] @ circle.normal for m in lin.modes]))
    out["linear"] = lin.modes[b].contains(truth)[IDX].tolist()
    out["z_linear"] = _z(lin.modes[b], truth)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always", U.ConvergenceWarning)
        mc = U.monte_carlo(pts, K_SYNTH, 10.0, SIGMA, ndig=1, batch_size=1000, max_trials=20_000, seed=seed)
        t0 = time.process_time()
        post = U.posterior(pts, K_SYNTH, 10.0, SIGMA, seed=seed)
        out["posterior_cpu_s"] = time.process_time() - t0
        out["warnings"] = [str(x.message)[:200] for x in w]
    out["monte_carlo"] = mc.modes[b].contains(truth)[IDX].tolist()
    out["z_monte_carlo"] = _z(mc.modes[b], truth)
    out["mc_trials"] = mc.n_trials
    out["mc_validated"] = bool(np.all(mc.validation[b].validated[IDX]))
    mode = post.nearest(circle.normal)
    out["posterior"] = mode.summary.contains(truth)[IDX].tolist()
    out["z_posterior"] = _z(mode.summary, truth)
    out["posterior_wall_s"] = post.seconds
    out["merged"] = post.merged
    out["scored_mode"] = "merged" if mode.branch == -1 else f"branch {mode.branch}"
    # the half-mode of the truth's side, for the record (what was scored before the modes were merged)
    half = max(post.modes, key=lambda m: float(m.summary.estimate[3:6] @ circle.normal))
    out["posterior_half_mode"] = half.summary.contains(truth)[IDX].tolist()
    # the isotropic prior's coverage, by importance reweighting the default (uniform-tilt) prior's samples
    s = mode.samples
    out["posterior_isotropic_prior"] = _weighted_contains(
        s[:, IDX], _prior_ratio(s, "isotropic", post.prior.normal), truth[IDX]).tolist()
    out["phi1_sd_ratio"] = float(min(abs(m.summary.extra["phi1_mean"]) / m.summary.extra["phi1_std"]
                                     for m in post.modes))
    out["converged"] = all(m.convergence.converged for m in post.modes)
    out["tau_max"] = float(max(np.max(m.convergence.tau) for m in post.modes))
    return out


def summarise(rows: list[dict]) -> dict:
    res = {"n": len(rows)}
    for method in ("posterior", "monte_carlo", "linear", "posterior_half_mode", "posterior_isotropic_prior"):
        cov = np.mean([r[method] for r in rows], axis=0)
        res[method] = dict(zip(PARAMS, np.round(cov, 4).tolist()))
    res["posterior_cpu_s_median"] = float(np.median([r["posterior_cpu_s"] for r in rows]))
    res["posterior_wall_s_median"] = float(np.median([r["posterior_wall_s"] for r in rows]))
    res["posterior_cpu_s_p90"] = float(np.percentile([r["posterior_cpu_s"] for r in rows], 90))
    res["merged_fraction"] = float(np.mean([r["merged"] for r in rows]))
    # binomial standard error of a coverage fraction at the nominal 95 %: what "outside 93-97 %" means at this n
    res["coverage_se_at_95"] = float(np.sqrt(0.95 * 0.05 / len(rows)))
    res["converged_fraction"] = float(np.mean([r["converged"] for r in rows]))
    res["mc_validated_fraction"] = float(np.mean([r["mc_validated"] for r in rows]))
    return res


def _weighted_contains(values: np.ndarray, w: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Whether ``truth`` (P,) lies in the weighted equal-tailed 95 % interval of samples (M, P)."""
    out = np.empty(values.shape[1], dtype=bool)
    for j in range(values.shape[1]):
        order = np.argsort(values[:, j])
        cdf = np.cumsum(w[order]) / w.sum()
        lo, hi = values[order, j][np.searchsorted(cdf, [0.025, 0.975])]
        out[j] = lo <= truth[j] <= hi
    return out


def _prior_ratio(samples: np.ndarray, target: str, current: str, tilt_range_deg=None) -> np.ndarray:
    """Importance weights (M,) taking pose samples (M, 9) from the prior on the
    normal ``current`` to ``target`` (``"isotropic"``, ``"uniform_tilt"``, or
    ``"matched"``: uniform in tilt on ``tilt_range_deg`` only): densities per
    solid angle 1, 1 / sin t, 1 / sin t on the range."""
    t = U.tilt(samples[:, 3:6], samples[:, 0:3])
    sin_t = np.maximum(np.sin(t), 1e-12)
    dens = {"isotropic": np.ones_like(t), "uniform_tilt": 1.0 / sin_t}
    if tilt_range_deg is not None:
        lo, hi = np.deg2rad(tilt_range_deg)
        dens["matched"] = np.where((t >= lo) & (t <= hi), 1.0 / sin_t, 0.0)
    return dens[target] / dens[current]


def prior_check(tilts: np.ndarray, seed0: int, tilt_range_deg=(1.0, 5.0)) -> dict:
    """Near face-on the tilt enters the conic quadratically, the likelihood alone
    hardly bounds it, and the prior shapes the credible intervals. The isotropic
    prior is flat in the tangent plane of the normal; the trials draw the tilt
    uniformly in ``tilt_range_deg`` (a density proportional to 1 / sin(tilt) per
    unit area on the sphere, zero outside), as the default uniform-tilt prior
    does on the whole cap. Importance
    reweighting the posterior samples by that ratio gives the posterior under
    the prior the truths were drawn from, whose intervals must cover at the
    nominal rate (simulation-based calibration, Talts et al. 2018) if the
    likelihood and the sampler are right. The default prior (uniform in tilt
    on the whole cap) differs from the matched one only outside the range."""
    iso, matched, default, ess = [], [], [], []
    for i, t in enumerate(tilts):
        circle, pts, _ = synthetic_case(seed0 + i, float(t), n_points=80, sigma=SIGMA)
        truth = U.pose_vector(circle.center, circle.normal)[IDX]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", U.ConvergenceWarning)
            post = U.posterior(pts, K_SYNTH, 10.0, SIGMA, seed=seed0 + i)
        s = post.nearest(circle.normal).samples
        w = _prior_ratio(s, "matched", post.prior.normal, tilt_range_deg)
        default.append(_weighted_contains(s[:, IDX], np.ones(len(s)), truth))
        iso.append(_weighted_contains(s[:, IDX], _prior_ratio(s, "isotropic", post.prior.normal), truth))
        matched.append(_weighted_contains(s[:, IDX], w, truth))
        ess.append(w.sum() ** 2 / np.sum(w * w))
    return {"n": len(tilts), "default_prior": dict(zip(PARAMS, np.round(np.mean(default, axis=0), 4).tolist())),
            "isotropic_prior": dict(zip(PARAMS, np.round(np.mean(iso, axis=0), 4).tolist())),
            "matched_prior": dict(zip(PARAMS, np.round(np.mean(matched, axis=0), 4).tolist())),
            "reweighted_ess_median": float(np.median(ess))}


def _trial_args(args: tuple[int, float]) -> dict:
    return trial(*args)


def _table(rows: list[dict]) -> dict:
    """Coverage (all parameters pooled) in tilt bins: where first order and Monte Carlo miss."""
    bins = [1, 2, 3, 5, 7, 10, 20, 40, 70]
    per_bin = {}
    for lo, hi in zip(bins[:-1], bins[1:]):
        sel = [r for r in rows if lo <= r["tilt_deg"] < hi]
        if sel:
            per_bin[f"{lo}-{hi}"] = {m: float(np.mean([r[m] for r in sel]))
                                     for m in ("posterior", "monte_carlo", "linear", "posterior_half_mode")}
            per_bin[f"{lo}-{hi}"]["merged"] = float(np.mean([r["merged"] for r in sel]))
            per_bin[f"{lo}-{hi}"]["n"] = len(sel)
    return per_bin


def mc_batch_check(tilts: np.ndarray, n: int = 8) -> dict:
    """JCGM 101 7.9.4 asks for batches of M = max(J, 10^4); the bench uses 1000.
    On ``n`` trials, the interval ends of both, as |difference| / delta (7.9.2,
    ndig = 1), and the trials each used."""
    diffs, trials = [], {1000: [], 10_000: []}
    for i, t in enumerate(tilts[:n]):
        _, pts, _ = synthetic_case(i, float(t), n_points=80, sigma=SIGMA)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", U.ConvergenceWarning)
            res = {M: U.monte_carlo(pts, K_SYNTH, 10.0, SIGMA, ndig=1, batch_size=M, max_trials=20 * M, seed=i)
                   for M in (1000, 10_000)}
        for M, r in res.items():
            trials[M].append(r.n_trials)
        d = np.abs(res[1000].modes[0].interval[IDX] - res[10_000].modes[0].interval[IDX]) / res[10_000].tolerance[IDX, None]
        diffs.append(d.max(axis=1))
    diffs = np.array(diffs)
    return {"n": len(diffs), "max_abs_interval_end_difference_over_delta": dict(zip(PARAMS, np.round(diffs.max(0), 3).tolist())),
            "median_abs_interval_end_difference_over_delta": dict(zip(PARAMS, np.round(np.median(diffs, 0), 3).tolist())),
            "median_trials_batch_1000": float(np.median(trials[1000])),
            "median_trials_batch_10000": float(np.median(trials[10_000]))}


def profile(top: int = 15) -> dict:
    """CPU seconds and the ``top`` rows (by own time) of cProfile for one posterior call per case."""
    import cProfile
    import pstats

    out = {}
    for tilt in (30.0, 3.0):
        _, pts, _ = synthetic_case(1, tilt, n_points=80, sigma=SIGMA)
        U.posterior(pts, K_SYNTH, 10.0, SIGMA, seed=6)  # warm: imports, caches
        prof = cProfile.Profile()
        t0 = time.process_time()
        prof.enable()
        U.posterior(pts, K_SYNTH, 10.0, SIGMA, seed=7)
        prof.disable()
        cpu = time.process_time() - t0
        stats = pstats.Stats(prof)
        rows = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:top]
        out[f"tilt_{tilt:g}_deg"] = {
            "cpu_s_profiled": round(cpu, 4),
            "top_by_tottime": [{"function": f"{Path(f).name}:{line}({name})", "ncalls": nc, "tottime_s": round(tt, 4),
                                "cumtime_s": round(ct, 4)} for (f, line, name), (_, nc, tt, ct, _) in rows]}
    return out


def _update_results(key: str, value: dict) -> Path:
    out = ROOT / "bench" / "results" / "bench_uncertainty.json"
    data = json.loads(out.read_text()) if out.exists() else {}
    data.setdefault("summary", {})[key] = value
    data["run"] = run_record()
    return atomic_write_text(out, json.dumps(data, indent=1))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="20 + 20 trials instead of --n-high + --n-low")
    ap.add_argument("--n-high", type=int, default=200, help="trials at 5-70 deg (default 200)")
    ap.add_argument("--n-low", type=int, default=300, help="trials at 1-5 deg (default 300)")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (one BLAS thread each)")
    ap.add_argument("--out", default="bench_uncertainty.json",
                    help="results file under bench/results/ (e.g. a separate one-core timing run)")
    ap.add_argument("--prior-check", action="store_true",
                    help="only the posterior on the 1-5 deg trials, isotropic vs trial-matched prior "
                         "(adds 'prior_check' to the results file)")
    ap.add_argument("--replicate", type=int, default=0,
                    help="with --prior-check: an independent set of trials (other tilts and seeds)")
    ap.add_argument("--profile", metavar="LABEL", help="only profile one posterior call at 30 and 3 deg "
                    "(adds 'profile_LABEL' to the results file)")
    ap.add_argument("--mc-batch-check", action="store_true",
                    help="only Monte Carlo with batches of 1000 against 10^4 on 8 trials at 5-70 deg")
    args = ap.parse_args()
    n_hi, n_lo = (20, 20) if args.quick else (args.n_high, args.n_low)
    rng = np.random.default_rng(2024 + args.replicate)
    ranges = {"5-70 deg": rng.uniform(5, 70, n_hi), "1-5 deg": rng.uniform(1, 5, n_lo)}
    if args.profile:
        res = profile()
        _update_results(f"profile_{args.profile}", res)
        for case, r in res.items():
            print(f"{case}: {r['cpu_s_profiled']:.3f} s CPU (profiled)")
            for row in r["top_by_tottime"][:8]:
                print(f"  {row['tottime_s']:8.4f} {row['cumtime_s']:8.4f} {row['ncalls']:>7} {row['function']}")
        return
    if args.mc_batch_check:
        res = mc_batch_check(ranges["5-70 deg"])
        _update_results("mc_batch_check", res)
        print(json.dumps(res, indent=1))
        return
    if args.prior_check:
        res = prior_check(ranges["1-5 deg"], 1000 + 100_000 * args.replicate)
        _update_results("prior_check_1-5 deg" + (f"_replicate_{args.replicate}" if args.replicate else ""), res)
        print(f"1-5 deg posterior coverage, n = {res['n']} (reweighted ESS median {res['reweighted_ess_median']:.0f})")
        print(f"{'prior':<12}" + "".join(f"{p:>8}" for p in PARAMS))
        for k in ("default_prior", "isotropic_prior", "matched_prior"):
            print(f"{k[:-6]:<12}" + "".join(f"{res[k][p]:>8.3f}" for p in PARAMS))
        return
    report, all_rows = {"quick": args.quick, "sigma_px": SIGMA, "n_points": 80, "workers": args.workers,
                        "complete": False}, {}
    out = ROOT / "bench" / "results" / Path(args.out).name
    old = json.loads(out.read_text()).get("summary", {}) if out.exists() else {}
    for key in [k for k in old if k == "mc_batch_check" or k.startswith("profile_")]:  # other runs' diagnostics
        if key in old:
            report[key] = old[key]
    t0 = time.time()
    seeds = {name: 1000 * k for k, name in enumerate(ranges)}
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        # near face-on first; the file is rewritten after each range (``complete`` says whether both are in)
        for name in sorted(ranges, key=lambda r: r != "1-5 deg"):
            jobs = [(seeds[name] + i, float(t)) for i, t in enumerate(ranges[name])]
            rows = []
            for row in pool.map(_trial_args, jobs, chunksize=2):
                rows.append(row)
                if len(rows) % 25 == 0:
                    print(f"{name}: {len(rows)}/{len(jobs)} trials, {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
            all_rows[name] = rows
            report[name] = summarise(rows)
            report[name]["by_tilt_all_params"] = _table(rows)
            if len(rows) > FIRST:
                # the trials of the default-size run (same tilts and seeds: the tilt draws are sequential)
                report[name][f"first_{FIRST}"] = summarise(rows[:FIRST])
            report["complete"] = len(all_rows) == len(ranges)
            report["wall_s"] = time.time() - t0
            # other runs kept in the same file (e.g. "timing_1core": a one-worker timing run's summary)
            kept = {k: v for k, v in (json.loads(out.read_text()) if Path(out).is_file() else {}).items()
                    if k not in ("summary", "trials")}
            atomic_write_text(out, json.dumps({"summary": report, "trials": all_rows, **kept, "run": run_record()},
                                              indent=1))
    print(f"coverage of nominal 95 % intervals ({'quick' if args.quick else 'full'}), per parameter")
    for name in ranges:
        r = report[name]
        print(f"\n{name}: n = {r['n']}, posterior median {r['posterior_cpu_s_median']:.2f} s CPU "
              f"({r['posterior_wall_s_median']:.2f} s wall) both branches; merged {r['merged_fraction']:.2f}, "
              f"converged {r['converged_fraction']:.2f}, MC validates GUM {r['mc_validated_fraction']:.2f}")
        print(f"  posterior CPU s p90 {r['posterior_cpu_s_p90']:.2f}; coverage s.e. at 95 %: {r['coverage_se_at_95']:.3f}")
        print(f"{'method':<26}" + "".join(f"{p:>8}" for p in PARAMS))
        for m in ("posterior", "monte_carlo", "linear", "posterior_half_mode", "posterior_isotropic_prior"):
            print(f"{m:<26}" + "".join(f"{r[m][p]:>8.3f}" for p in PARAMS))
        if f"first_{FIRST}" in r:
            f = r[f"first_{FIRST}"]
            for m in ("posterior", "monte_carlo"):
                print(f"{m + f' (first {FIRST})':<26}" + "".join(f"{f[m][p]:>8.3f}" for p in PARAMS))
        for b, v in r["by_tilt_all_params"].items():
            print(f"  tilt {b:>6} deg (n={v['n']:>3}, merged {v['merged']:.2f}): post {v['posterior']:.3f}  "
                  f"mc {v['monte_carlo']:.3f}  lin {v['linear']:.3f}  (half-mode {v['posterior_half_mode']:.3f})")
    print(f"\nwall {report['wall_s']:.0f} s -> {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
