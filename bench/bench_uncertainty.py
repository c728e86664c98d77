"""Coverage of the nominal 95 % intervals of the three methods of
:mod:`uncertainty`, on synthetic circles with exact ground truth.

Trials: random tilts (angle of the normal to the line of sight) uniform in
5-70 deg (200) and 1-5 deg (100), reported separately; circle r = 10 mm at
250-400 mm, up to 10 deg off axis, K of tests/test_uncertainty_synth.py;
80 points at random arc length on the exactly projected ellipse, Gaussian
edge noise sigma = 0.2 px per coordinate (known). The branch scored is the one
nearest the truth (as a coplanar set or second view would pick). Monte Carlo:
JCGM 101 7.9 with ndig = 1 and batches of 1000 (below 7.9.4's 10^4, for time).

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_uncertainty.py [--quick]
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_uncertainty.py --prior-check

The first (about 25 min on a loaded 2-core machine) writes everything; the
second reruns the posterior on the 1-5 deg trials and adds, beside the
isotropic prior's coverage, that of the prior matched to the trials'
distribution (importance reweighting, :func:`prior_check`): the diagnostic of
whether a shortfall near face-on is the prior's. Each trial row also keeps the
standardised errors ``z = (estimate - truth) / u`` of every method.

Writes bench/results/bench_uncertainty.json and prints a table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import uncertainty as U  # noqa: E402
from test_uncertainty_synth import K_SYNTH, synthetic_case  # noqa: E402

PARAMS = ("cx", "cy", "cz", "alpha", "beta", "gamma")
IDX = [U.POSE_NAMES.index(p) for p in PARAMS]
SIGMA = 0.2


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
    out["converged"] = all(m.convergence.converged for m in post.modes)
    out["tau_max"] = float(max(np.max(m.convergence.tau) for m in post.modes))
    return out


def summarise(rows: list[dict]) -> dict:
    res = {"n": len(rows)}
    for method in ("posterior", "monte_carlo", "linear"):
        cov = np.mean([r[method] for r in rows], axis=0)
        res[method] = dict(zip(PARAMS, np.round(cov, 4).tolist()))
    res["posterior_cpu_s_median"] = float(np.median([r["posterior_cpu_s"] for r in rows]))
    res["posterior_wall_s_median"] = float(np.median([r["posterior_wall_s"] for r in rows]))
    res["merged_fraction"] = float(np.mean([r["merged"] for r in rows]))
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


def prior_check(tilts: np.ndarray, seed0: int, tilt_range_deg=(1.0, 5.0)) -> dict:
    """Near face-on the tilt enters the conic quadratically, the likelihood alone
    hardly bounds it, and the prior shapes the credible intervals. The posterior's
    isotropic prior is flat in the tangent plane of the normal; the trials draw
    the tilt uniformly in ``tilt_range_deg`` (a density proportional to
    1 / sin(tilt) per unit area on the sphere, zero outside). Importance
    reweighting the posterior samples by that ratio gives the posterior under
    the prior the truths were drawn from, whose intervals must cover at the
    nominal rate (simulation-based calibration, Talts et al. 2018) if the
    likelihood and the sampler are right."""
    lo, hi = np.deg2rad(tilt_range_deg)
    iso, matched, ess = [], [], []
    for i, t in enumerate(tilts):
        circle, pts, _ = synthetic_case(seed0 + i, float(t), n_points=80, sigma=SIGMA)
        truth = U.pose_vector(circle.center, circle.normal)[IDX]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", U.ConvergenceWarning)
            mode = U.posterior(pts, K_SYNTH, 10.0, SIGMA, seed=seed0 + i).nearest(circle.normal)
        s = mode.samples
        tl = U.tilt(s[:, 3:6], s[:, 0:3])
        w = np.where((tl >= lo) & (tl <= hi), 1.0 / np.sin(tl), 0.0)
        iso.append(_weighted_contains(s[:, IDX], np.ones(len(s)), truth))
        matched.append(_weighted_contains(s[:, IDX], w, truth))
        ess.append(w.sum() ** 2 / np.sum(w * w))
    return {"n": len(tilts), "isotropic_prior": dict(zip(PARAMS, np.round(np.mean(iso, axis=0), 4).tolist())),
            "matched_prior": dict(zip(PARAMS, np.round(np.mean(matched, axis=0), 4).tolist())),
            "reweighted_ess_median": float(np.median(ess))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="20 + 10 trials instead of 200 + 100")
    ap.add_argument("--prior-check", action="store_true",
                    help="only the posterior on the 1-5 deg trials, isotropic vs trial-matched prior "
                         "(adds 'prior_check' to the results file)")
    ap.add_argument("--replicate", type=int, default=0,
                    help="with --prior-check: an independent set of trials (other tilts and seeds)")
    args = ap.parse_args()
    n_hi, n_lo = (20, 10) if args.quick else (200, 100)
    rng = np.random.default_rng(2024 + args.replicate)
    ranges = {"5-70 deg": rng.uniform(5, 70, n_hi), "1-5 deg": rng.uniform(1, 5, n_lo)}
    if args.prior_check:
        out = ROOT / "bench" / "results" / "bench_uncertainty.json"
        res = prior_check(ranges["1-5 deg"], 1000 + 100_000 * args.replicate)
        data = json.loads(out.read_text()) if out.exists() else {}
        key = "prior_check_1-5 deg" + (f"_replicate_{args.replicate}" if args.replicate else "")
        data.setdefault("summary", {})[key] = res
        out.write_text(json.dumps(data, indent=1))
        print(f"1-5 deg posterior coverage, n = {res['n']} (reweighted ESS median {res['reweighted_ess_median']:.0f})")
        print(f"{'prior':<12}" + "".join(f"{p:>8}" for p in PARAMS))
        for k in ("isotropic_prior", "matched_prior"):
            print(f"{k[:-6]:<12}" + "".join(f"{res[k][p]:>8.3f}" for p in PARAMS))
        return
    report, all_rows = {"quick": args.quick, "sigma_px": SIGMA, "n_points": 80}, {}
    t0 = time.time()
    for k, (name, tilts) in enumerate(ranges.items()):
        rows = [trial(1000 * k + i, float(t)) for i, t in enumerate(tilts)]
        all_rows[name] = rows
        report[name] = summarise(rows)
        # where first-order / MC miss: coverage in tilt bins
        bins = [1, 2, 3, 5, 10, 20, 40, 70]
        per_bin = {}
        for lo, hi in zip(bins[:-1], bins[1:]):
            sel = [r for r in rows if lo <= r["tilt_deg"] < hi]
            if sel:
                per_bin[f"{lo}-{hi}"] = {m: float(np.mean([r[m] for r in sel])) for m in ("posterior", "monte_carlo", "linear")}
                per_bin[f"{lo}-{hi}"]["n"] = len(sel)
        report[name]["by_tilt_all_params"] = per_bin
    report["wall_s"] = time.time() - t0
    out = ROOT / "bench" / "results" / "bench_uncertainty.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"summary": report, "trials": all_rows}, indent=1))
    print(f"coverage of nominal 95 % intervals ({'quick' if args.quick else 'full'}), per parameter")
    for name in ranges:
        r = report[name]
        print(f"\n{name}: n = {r['n']}, posterior median {r['posterior_cpu_s_median']:.2f} s CPU "
              f"({r['posterior_wall_s_median']:.2f} s wall) both branches; merged {r['merged_fraction']:.2f}, "
              f"converged {r['converged_fraction']:.2f}, MC validates GUM {r['mc_validated_fraction']:.2f}")
        print(f"{'method':<12}" + "".join(f"{p:>8}" for p in PARAMS))
        for m in ("posterior", "monte_carlo", "linear"):
            print(f"{m:<12}" + "".join(f"{r[m][p]:>8.3f}" for p in PARAMS))
        for b, v in r["by_tilt_all_params"].items():
            print(f"  tilt {b:>6} deg (n={v['n']}): post {v['posterior']:.3f}  mc {v['monte_carlo']:.3f}  lin {v['linear']:.3f}")
    print(f"\nwall {report['wall_s']:.0f} s -> {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
