"""Thick-plate holes: naive single-ellipse closed form vs the two-rim fit.

Exactly projected visible-aperture boundaries (estimate.visible_aperture)
of the paper's geometry (r = 12.5 mm, t = 6 mm, ~864 mm, fx = 1900 px, holes
anywhere in a 640 x 480 image), 200 points evenly spaced in arc length, plus
isotropic Gaussian noise sigma = 0.05 px per coordinate. Per tilt, N trials:

(a) naive: one geometric (Sampson) ellipse fitted to the whole boundary, then
    the closed form (the two-rim fit with t = 0, which is exactly that), with
    the branch nearer the truth (an oracle: the naive method cannot choose);
(b) two-rim fit, t known (branch chosen by the residual);
(c) two-rim fit, t estimated (started at t = 5 mm).

Prints the table and writes bench/results/bench_two_rim.json.
Run: .venv/bin/python bench/bench_two_rim.py [--trials 100]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from experiments.versions import run_record

from estimate import EstimateError, fit_two_rim_pose, visible_aperture
from experiments.synthetic.thick_plate import (
    K,
    RADIUS_MM,
    THICKNESS_MM,
    center_error_mm,
    normal_error_deg,
    random_hole,
)

ROOT = Path(__file__).resolve().parents[1]

TILTS_DEG = [10, 20, 30, 40, 45, 50, 60]
SIGMA_PX = 0.05
N_POINTS = 200
T_START_MM = 5.0


def _stats(x) -> dict:
    x = np.asarray(x, float)
    return {"median": float(np.median(x)), "rms": float(np.sqrt(np.mean(x**2))), "max": float(np.max(x))}


def run_tilt(tilt: float, trials: int, rng: np.random.Generator, distance: str = "sampson") -> dict:
    rec = {k: {"normal_deg": [], "center_mm": []} for k in ("naive", "known_t", "estimated_t")}
    failures = 0
    branch_ok, rms_ratio, t_err, t_sig, n_sig, n_dropped, times = [], [], [], [], [], [], []
    for _ in range(trials):
        truth = random_hole(rng, tilt)
        pts = visible_aperture(truth, THICKNESS_MM, K, n=N_POINTS).points
        pts = pts + rng.normal(0, SIGMA_PX, pts.shape)
        naive = fit_two_rim_pose(pts, K, RADIUS_MM, 0.0, distance=distance)
        best = min((naive.front, naive.other_branch), key=lambda c: normal_error_deg(c, truth))
        rec["naive"]["normal_deg"].append(normal_error_deg(best, truth))
        rec["naive"]["center_mm"].append(center_error_mm(best, truth))
        t0 = time.perf_counter()
        known = fit_two_rim_pose(pts, K, RADIUS_MM, THICKNESS_MM, sigma_px=SIGMA_PX, distance=distance)
        times.append(time.perf_counter() - t0)
        try:
            est = fit_two_rim_pose(pts, K, RADIUS_MM, T_START_MM, sigma_px=SIGMA_PX, estimate_thickness=True,
                                   distance=distance)
        except EstimateError:
            failures += 1
            est = None
        for key, fit in (("known_t", known), ("estimated_t", est)):
            if fit is None:
                continue
            rec[key]["normal_deg"].append(normal_error_deg(fit.front, truth))
            rec[key]["center_mm"].append(center_error_mm(fit.front, truth))
        branch_ok.append(normal_error_deg(known.front, truth) < normal_error_deg(known.other_branch, truth))
        rms_ratio.append(known.other_branch_rms_px / known.rms_px)
        n_sig.append(known.sigma_normal_deg)
        n_dropped.append(known.n_dropped)
        if est is not None:
            t_err.append(est.thickness_mm - THICKNESS_MM)
            t_sig.append(est.thickness_sigma_mm)
    out = {k: {m: _stats(v) for m, v in d.items()} for k, d in rec.items()}
    out["known_t"]["predicted_sigma_normal_deg"] = float(np.mean(n_sig))
    out["branch_by_residual_correct"] = float(np.mean(branch_ok))
    out["other_branch_rms_ratio_median"] = float(np.median(rms_ratio))
    out["thickness"] = {
        "bias_mm": float(np.mean(t_err)),
        "rms_error_mm": float(np.sqrt(np.mean(np.square(t_err)))),
        "predicted_sigma_mm": float(np.mean(t_sig)),
    }
    out["estimated_t_failures"] = failures
    out["points_dropped_near_corners_mean"] = float(np.mean(n_dropped))
    out["known_t_fit_ms_median"] = 1e3 * float(np.median(times))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--orthogonal-trials", type=int, default=20, help="trials at 30 deg with the exact distance")
    args = ap.parse_args()
    rng = np.random.default_rng(20240601)
    results = {
        "config": {
            "radius_mm": RADIUS_MM, "thickness_mm": THICKNESS_MM, "depth_mm": 864.0, "K": K.tolist(),
            "image": [640, 480], "sigma_px": SIGMA_PX, "n_points": N_POINTS, "trials": args.trials,
            "t_start_mm": T_START_MM, "distance": "sampson", "seed": 20240601,
        },
        "tilts": {},
    }
    hdr = (f"{'tilt':>4} | {'naive n(deg) c(mm)':>22} | {'2-rim t known n c':>22} | {'2-rim t est. n c':>22} |"
           f" {'t rms/sigma (mm)':>16} | branch ok | other/best rms")
    print(f"median (rms) errors, {args.trials} trials per tilt, sigma = {SIGMA_PX} px")
    print(hdr)
    print("-" * len(hdr))
    for tilt in TILTS_DEG:
        r = run_tilt(tilt, args.trials, rng)
        results["tilts"][str(tilt)] = r
        cells = []
        for k in ("naive", "known_t", "estimated_t"):
            n, c = r[k]["normal_deg"], r[k]["center_mm"]
            cells.append(f"{n['median']:6.3f} ({n['rms']:6.3f}) {c['median']:5.2f}")
        th = r["thickness"]
        print(f"{tilt:4d} | " + " | ".join(f"{c:>22}" for c in cells)
              + f" | {th['rms_error_mm']:6.3f} / {th['predicted_sigma_mm']:6.3f} | {r['branch_by_residual_correct']:9.2f} |"
              f" {r['other_branch_rms_ratio_median']:6.2f} | fail(t est) {r['estimated_t_failures']}")
    if args.orthogonal_trials:
        r = run_tilt(30, args.orthogonal_trials, np.random.default_rng(7), distance="orthogonal")
        s = run_tilt(30, args.orthogonal_trials, np.random.default_rng(7), distance="sampson")
        results["orthogonal_vs_sampson_30deg"] = {"orthogonal": r, "sampson": s, "trials": args.orthogonal_trials}
        print(f"30 deg, {args.orthogonal_trials} trials, known t, rms normal error: orthogonal "
              f"{r['known_t']['normal_deg']['rms']:.4f} deg vs Sampson {s['known_t']['normal_deg']['rms']:.4f} deg; "
              f"fit time {r['known_t_fit_ms_median']:.0f} vs {s['known_t_fit_ms_median']:.0f} ms")
    out = ROOT / "bench" / "results" / "bench_two_rim.json"
    results["run"] = run_record()
    out.write_text(json.dumps(results, indent=1))
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
