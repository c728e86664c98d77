"""Holes of unknown radius from two views along the optical axis, on rendered frames.

Frames: the paper's plate (6 x 5 holes of 25 mm at 37 mm pitch), thin and
6 mm thick, inclined 15 degrees with the hole grid's centre on the axis at
864 mm, seen by the paper's camera (640 x 480, fx = fy = 1900 px, k1 =
-0.15) from 864 + h mm and then from 864 mm: the camera moved by h along its
own axis (``render.moved_along_axis``), h from 0.2 % to 20 % of the
distance; the ccd_1990 sensor applied ``--trials`` times to each pair of
radiances rendered once (64 spp).

Per hole (``experiments.beyond.two_views``): the two-view chain
(``estimate.measure_two_views``: gradient edges, the closed form of eq. 48
with the acceptable-root rule on noisy data, the two-frame maximum-likelihood
fit, on a thick plate with both rims), its radius error against the truth
(12.5 mm) and its bound (the fit's covariance: the Cramer-Rao bound for the
edge noise at the estimate), the closed form's radius error, the rule's
flags and the typed failures. ``--stage`` reruns with a calibrated stage
whose reading has an sd of 0.05 mm (the chain is given h + e, e ~ N(0, 0.05)):
its total uncertainty includes the stage's share.

The floors of the issue: RMS / CRB <= 1.5 for h from 2 % to 20 %, thin and
6 mm plates; the point below which the method is not usable (relative RMS
radius error over 1 %, or failures of the root rule) is printed.

Frames and trials are stored as they finish under .cache/bench_two_view/
(a rerun resumes); prints the table and writes bench/results/bench_two_view.json.
Run: nice -n 10 .venv/bin/python bench/bench_two_view.py [--quick] [--trials 3] [--stage]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

from experiments.beyond import BeyondConfig, run_two_views, usable_limit
from experiments.store import atomic_write_text
from experiments.versions import run_record

ROOT = Path(__file__).resolve().parents[1]

STAGE_SD_MM = 0.05


def floors(rows: list[dict]) -> dict:
    graded = [r for r in rows if 0.02 <= r["h_fraction"] <= 0.2 and "ratio" in r]
    return {"rms_within_1.5_crb_2_to_20_percent": all(r["ratio"] <= 1.5 for r in graded),
            "failing": [f"{r['thickness_mm']:g} mm h/d {r['h_fraction']:g}" for r in graded if r["ratio"] > 1.5]}


def _print(rows, title):
    print(title)
    print(f"{'t mm':>4} {'h/d':>6} {'h mm':>7} {'n':>4} {'rms':>8} {'crb':>8} {'ratio':>5} {'tot ratio':>9} {'mean':>8} "
          f"{'closed rms':>10} {'closed r':>8} {'weak':>4} {'agree':>5} {'none':>4} {'ambig':>5} {'n>5deg':>6}")
    for r in rows:
        if "rms_error_mm" not in r:
            print(f"{r['thickness_mm']:4.0f} {r['h_fraction']:6.3f} {r['h_mm']:7.2f} {r['n_holes']:4d}  no hole "
                  f"measured; failures {r['failures']}")
            continue
        print(f"{r['thickness_mm']:4.0f} {r['h_fraction']:6.3f} {r['h_mm']:7.2f} {r['n_holes']:4d} "
              f"{r['rms_error_mm']:8.4f} {r['rms_crb_mm']:8.4f} {r['ratio']:5.2f} {r['ratio_total']:9.2f} "
              f"{r['mean_error_mm']:8.4f} {r['closed_form_rms_error_mm']:10.4f} {r['closed_form_mean_radius_mm']:8.3f} "
              f"{r['flags']['weak']:4d} {r['flags']['branches_agree']:5d} {r['failures']['NoAcceptableSolutionError']:4d} "
              f"{r['failures']['AmbiguousSolutionError']:5d} {r['n_gross_normal']:6d}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="h/d 2/5/20 %%, one trial")
    ap.add_argument("--trials", type=int, default=None)
    ap.add_argument("--spp", type=int, default=None)
    ap.add_argument("--stage", action="store_true", help=f"also a stage reading with an sd of {STAGE_SD_MM} mm")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "bench_two_view.json"))
    args = ap.parse_args(argv)
    cfg = BeyondConfig.full()
    if args.quick:
        cfg = dataclasses.replace(cfg, h_fractions=(0.02, 0.05, 0.2), two_view_trials=1)
    cfg = dataclasses.replace(cfg, two_view_trials=args.trials or cfg.two_view_trials, spp=args.spp or cfg.spp)
    store = ROOT / ".cache" / "bench_two_view"
    t0 = time.perf_counter()
    rows = run_two_views(cfg, store)
    _print(rows, "stage reading exact (its sd 0.01 mm in the budget)")
    limits = {t: usable_limit(rows, t) for t in cfg.thicknesses_mm}
    print("usable from h/d:", limits)
    record = {"config": cfg.to_dict(), "rows": rows, "usable_h_fraction": {str(k): v for k, v in limits.items()},
              "floors": floors(rows)}
    if args.stage:
        scfg = dataclasses.replace(cfg, sigma_h_mm=STAGE_SD_MM)
        srows = run_two_views(scfg, store, stage_error=True)
        _print(srows, f"stage reading with an sd of {STAGE_SD_MM} mm")
        record["stage_rows"] = srows
    print("floors:", json.dumps(record["floors"]))
    record.update(seconds=time.perf_counter() - t0, run=run_record(argv))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(record, indent=1))
    print("wrote", args.out)


if __name__ == "__main__":
    main()
