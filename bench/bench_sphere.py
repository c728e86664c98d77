"""Balls from their outlines on rendered frames: centre error against the truth and the Cramer-Rao bound.

Frames: one ball per frame (``render.sphere_scene``), silhouetted against
the back light or lit by a uniform field, radii 5-30 mm at 300-1000 mm, off
the optical axis where the outline fits, seen by the paper's camera (640 x
480, fx = fy = 1900 px, k1 = -0.15, pinhole) and the ccd_1990 sensor; each
of the ``--trials`` trials applies the sensor (``render.apply_sensor``) to
its own render (64 spp, its own sampler seed): the renderer's sampling noise
varies between trials like the sensor's, and the bound counts it: the limb
points of two of the renders differ by it (0.012 px at 64 spp on a 38 px
silhouette), an independent variance per point beside the detector's
(``experiments.beyond.spheres``; the sensor-only bound is in the JSON as
``rms_crb_sensor_mm``). One render for all trials had made it a bias common
to the trials and outside the bound: 2-4x the bound on 38 px silhouettes. Variants at two of the
grid's geometries: other sensors (imx264_alvium, cmos_modern), no lens
distortion, and a thin lens (f/4 focused at 450 mm: a defocus disc of ~1.3 px
at 500 mm, the limb detector's disc kernel).

Per trial (``experiments.beyond.spheres``): the sphere chain
(``estimate.measure_spheres``: limb edges, undistortion, the three-parameter
outline fit), its bound (the Cramer-Rao bound of the centre for the limb
points' noise, at the truth), the same chain with the holes' gradient
detector, and the OpenCV peer (Otsu, findContours, fitEllipse, the closed
form). Per geometry: median and RMS of the centre error's length, the RMS
bound, the ratio; the floors of the issue: RMS / CRB <= 1.5 everywhere, and
a median centre error under 0.1 mm at r = 20 mm, 500 mm.

Frames and trials are stored as they finish under .cache/bench_sphere/
(a rerun resumes); prints the table and writes bench/results/bench_sphere.json.
Run: nice -n 10 .venv/bin/python bench/bench_sphere.py [--quick] [--trials 8]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

from experiments.beyond import BeyondConfig, run_spheres
from experiments.store import atomic_write_text
from experiments.versions import run_record

ROOT = Path(__file__).resolve().parents[1]

VARIANTS = {
    "imx264_alvium": {"sensor": "imx264_alvium"},
    "cmos_modern": {"sensor": "cmos_modern"},
    "no distortion": {"distortion": (0.0,) * 5},
    "thin lens f/4": {"f_number": 4.0, "focus_distance_mm": 450.0, "limb_kernel": "disc"},
}
VARIANT_GEOMETRIES = {"sphere_radii_mm": (10.0, 20.0), "sphere_distances_mm": (500.0,)}


def floors(rows: list[dict]) -> dict:
    ratio_ok = all(r["ratio"] <= 1.5 for r in rows)
    paper = [r for r in rows if r["radius_mm"] == 20.0 and r["distance_mm"] == 500.0]
    return {"rms_within_1.5_crb": ratio_ok, "paper_scale_median_under_0.1mm": all(r["median_error_mm"] < 0.1 for r in paper),
            "failing": [f"{r.get('variant', 'main')} r={r['radius_mm']:g} d={r['distance_mm']:g} {r['lighting']}"
                        for r in rows if r["ratio"] > 1.5]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="radii 10/20 at 500/1000 mm, 3 trials, no variants")
    ap.add_argument("--trials", type=int, default=None)
    ap.add_argument("--spp", type=int, default=None)
    ap.add_argument("--no-variants", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "bench_sphere.json"))
    args = ap.parse_args(argv)
    cfg = BeyondConfig.full()
    if args.quick:
        cfg = dataclasses.replace(cfg, sphere_radii_mm=(10.0, 20.0), sphere_distances_mm=(500.0, 1000.0),
                                  sphere_trials=3)
    cfg = dataclasses.replace(cfg, sphere_trials=args.trials or cfg.sphere_trials, spp=args.spp or cfg.spp)
    store = ROOT / ".cache" / "bench_sphere"
    t0 = time.perf_counter()
    rows = [dict(r, variant="main") for r in run_spheres(cfg, store)]
    if not (args.quick or args.no_variants):
        for name, change in VARIANTS.items():
            vcfg = dataclasses.replace(cfg, **VARIANT_GEOMETRIES, **change)
            rows += [dict(r, variant=name) for r in run_spheres(vcfg, store)]
    print(f"{'variant':<14} {'r':>3} {'d':>5} {'lighting':<10} {'R px':>6} {'n':>2} {'median':>8} {'rms':>8} {'crb':>8} "
          f"{'ratio':>5} {'z ratio':>7} {'closed':>8} {'gradient':>8} {'opencv':>8} {'s':>5}")
    for r in rows:
        print(f"{r['variant']:<14} {r['radius_mm']:3.0f} {r['distance_mm']:5.0f} {r['lighting']:<10} "
              f"{r['outline_radius_px']:6.1f} {r['n']:2d} {r['median_error_mm']:8.4f} {r['rms_error_mm']:8.4f} "
              f"{r['rms_crb_mm']:8.4f} {r['ratio']:5.2f} {r['depth_ratio']:7.2f} {r['closed_form_median_error_mm']:8.4f} "
              f"{r['gradient_median_error_mm']:8.4f} {r['opencv_median_error_mm']:8.3f} {r['seconds']:5.1f}")
    ok = floors(rows)
    print("floors:", json.dumps(ok))
    record = {"config": cfg.to_dict(), "variants": {k: {kk: list(v) if isinstance(v, tuple) else v
                                                        for kk, v in c.items()} for k, c in VARIANTS.items()},
              "rows": rows, "floors": ok, "seconds": time.perf_counter() - t0, "run": run_record(argv)}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(record, indent=1))
    print("wrote", args.out)


if __name__ == "__main__":
    main()
