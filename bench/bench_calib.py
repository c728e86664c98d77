"""Benchmark of calib: circle-aware calibration against OpenCV on ellipse centres.

Synthetic-edge mode (the default): each view's edge points are the exactly
projected, then distorted, boundary of every hole's visible aperture (front
rim for a thin plate, arcs of both rims for a 6 mm plate) plus 0.05 px
Gaussian noise (``calib.synthetic_views``); camera 1280 x 1024, fx = 2300
px, k1 = -0.12, k2 = 0.02; views at 650-900 mm, tilted 10-60 degrees. For
each plate it prints, for OpenCV's ``calibrateCamera`` on ellipse centres,
the corrected-centre iteration and the conic bundle (ours): the errors of
fx, fy, cx, cy, k1, k2 and of the view poses on one set, then over repeated
noise draws on fixed poses the mean error (bias), the RMS error and the
ratio of the RMS error to the mean reported standard deviation.

Rendered mode (``--rendered``, ``_calib_renders.py``): 10 Mitsuba views of
each plate (0 and 6 mm; 640 x 480, fx = 1900 px, k1 = -0.12, 650-900 mm,
10-60 degrees, 256 spp), the radiance cached, each noise draw applying the
chosen sensor afresh (``--sensors``: ``render.SENSOR_PRESETS`` or
``custom_8bit``, an 8-bit camera with 0.6 DN dark noise and an 8.255 DN
black level; temporal noise and a fresh fixed pattern); OpenCV's own
circle-grid pipeline (findCirclesGrid + calibrateCamera), OpenCV on our
first edges' ellipse centres, and ours (``calib.calibrate_images``' chain:
edges, the conic bundle, on the 6 mm plate edges again on the calibrated
rims). The renderer's sampling noise in the edge points is measured from a
second render of two views (``render_noise_px``) and, by default, added to
our edge noise model (``calib.calibrate_from_edges(extra_sigma_px=...)``):
it is frozen into the cached radiance, the same in every draw, and no real
camera has it.

Timing mode (``--timing``): CPU seconds of ``calib.calibrate_images`` on one
10-view set per plate, one core, split into detection, edges and bundle, with
the profile's top rows (``_calib_timing.py``); ``--timing-baseline DIR``
times an older tree of ``calib`` and ``estimate`` in DIR on the same set.

Every mode writes its section of ONE file, bench/results/bench_calib.json
(``synthetic``, ``rendered`` with one entry per run and its draws, ``timing``),
with the software versions, machine and command line; a stopped rendered
run resumes from its stored draws when run again with the same options and
code. BLAS runs on one thread (the machine is shared, and timings are per core).

Usage: ``python bench/bench_calib.py [--quick]``,
``python bench/bench_calib.py --rendered [--draws 10] [--jobs 2] [--plates 0 6]
[--sensors ccd_1990 imx264_alvium custom_8bit] [--view-set azimuth|axis]
[--window square|band|matched] [--weighting gls|ols] [--spp 256]
[--render-seed N] [--detector-noise-only] [--max-seconds S]`` or
``python bench/bench_calib.py --timing [--timing-baseline DIR]``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import fcntl  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

import calib  # noqa: E402
from calib import default_camera, random_poses, rodrigues, rotation_angle_deg, synthetic_views  # noqa: E402

PARAMS = ("fx", "fy", "cx", "cy", "k1", "k2")
METHODS = ("opencv", "centres", "conics")


def errors(cal: calib.Calibration, cam, rv, tv) -> dict:
    truth = {"fx": cam.K[0, 0], "fy": cam.K[1, 1], "cx": cam.K[0, 2], "cy": cam.K[1, 2], "k1": cam.dist_coeffs[0], "k2": cam.dist_coeffs[1]}
    vals = cal.camera_values
    out = {p: float(vals[p] - truth[p]) for p in PARAMS}
    rot = rotation_angle_deg(rodrigues(cal.rvecs), rodrigues(rv))
    out["rot_deg_max"] = float(rot.max())
    out["t_mm_max"] = float(np.linalg.norm(cal.tvecs - tv, axis=1).max())
    out["rms_px"] = cal.rms_px
    out["std"] = {p: cal.std.get(p, float("nan")) for p in PARAMS}
    return out


def run_plate(thickness: float, n_views: int, ppr: int, n_draws: int, seed: int) -> dict:
    plate = calib.Plate(thickness_mm=thickness)
    cam = default_camera()
    rng = np.random.default_rng(seed)
    rv, tv = random_poses(rng, n_views, plate, cam)
    single, draws = {}, {m: [] for m in METHODS}
    for d in range(n_draws):
        views = synthetic_views(np.random.default_rng(seed * 1000 + d), plate, cam, rv, tv, 0.05, ppr)
        for m in METHODS:
            t0 = time.perf_counter()
            e = errors(calib.calibrate(views, plate, model="k1k2", method=m), cam, rv, tv)
            e["seconds"] = time.perf_counter() - t0
            draws[m].append(e)
            if d == 0:
                single[m] = e
    summary = {}
    for m in METHODS:
        s = {}
        for p in PARAMS:
            err = np.array([e[p] for e in draws[m]])
            sd = np.array([e["std"][p] for e in draws[m]])
            rms = float(np.sqrt(np.mean(err**2)))
            s[p] = {
                "bias": float(err.mean()),
                "bias_se": float(err.std(ddof=1) / np.sqrt(len(err))) if len(err) > 1 else float("nan"),
                "rms_error": rms,
                "mean_reported_sigma": float(sd.mean()),
                "ratio_rms_to_sigma": rms / float(sd.mean()),
            }
        s["rot_deg_max_mean"] = float(np.mean([e["rot_deg_max"] for e in draws[m]]))
        s["t_mm_max_mean"] = float(np.mean([e["t_mm_max"] for e in draws[m]]))
        s["seconds_mean"] = float(np.mean([e["seconds"] for e in draws[m]]))
        summary[m] = s
    return {"thickness_mm": thickness, "n_views": n_views, "points_per_rim": ppr, "n_draws": n_draws, "single_set": single, "repeated": summary}


def print_plate(r: dict) -> None:
    print(f"\n== plate {r['thickness_mm']:g} mm, {r['n_views']} views, {r['points_per_rim']} pts/rim, sigma 0.05 px ==")
    print("one set: error (estimate - truth); pixels, k dimensionless; poses: worst view")
    print(f"{'method':<8}" + "".join(f"{p:>10}" for p in PARAMS) + f"{'rot deg':>10}{'t mm':>9}{'RMS px':>9}")
    for m, e in r["single_set"].items():
        print(f"{m:<8}" + "".join(f"{e[p]:>10.4f}" for p in PARAMS) + f"{e['rot_deg_max']:>10.4f}{e['t_mm_max']:>9.3f}{e['rms_px']:>9.4f}")
    print(f"over {r['n_draws']} noise draws: bias (se) | RMS error | RMS / reported sigma")
    for m, s in r["repeated"].items():
        cells = "  ".join(f"{p} {s[p]['bias']:+.4f}({s[p]['bias_se']:.4f})|{s[p]['rms_error']:.4f}|{s[p]['ratio_rms_to_sigma']:.2f}" for p in PARAMS)
        print(f"{m:<8} {cells}  [{s['seconds_mean']:.1f} s/cal]")


OUT = ROOT / "bench" / "results" / "bench_calib.json"


def update_results(section: str, key: str | None, value) -> None:
    """Put ``value`` at ``section`` (and ``key`` in it) of bench_calib.json,
    keeping the rest: read, change and write atomically under a lock (runs
    of different plates or sensors may write at once)."""
    from bench_render import run_record
    from experiments.store import atomic_write_text

    OUT.parent.mkdir(exist_ok=True)
    with open(OUT.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        data = json.loads(OUT.read_text()) if OUT.is_file() else {}
        if key is None:
            data[section] = value
        else:
            data.setdefault(section, {})[key] = value
        data.setdefault("runs", {})[section if key is None else f"{section}/{key}"] = run_record()
        atomic_write_text(OUT, json.dumps(data, indent=1, default=float))


def stored(section: str, key: str):
    if not OUT.is_file():
        return None
    return json.loads(OUT.read_text()).get(section, {}).get(key)


def main_rendered(args) -> None:
    from _calib_renders import SENSORS, RunConfig, run_rendered

    for T in args.plates:
        for sensor in args.sensors:
            if sensor not in SENSORS:
                raise SystemExit(f"unknown sensor {sensor!r}; known: {SENSORS}")
            cfg = RunConfig(thickness_mm=float(T), sensor=sensor, view_set=args.view_set, window=args.window,
                            weighting=args.weighting, spp=args.spp, render_seed=args.render_seed,
                            model_render_noise=not args.detector_noise_only)
            run_rendered(cfg, args.draws or (4 if args.quick else 10), args.jobs, stored("rendered", cfg.name),
                         lambda run, name=cfg.name: update_results("rendered", name, run), args.max_seconds)


def main_timing(args) -> None:
    from _calib_timing import time_plate

    out = {}
    for T in args.plates:
        r = time_plate(float(T))
        out[f"T{T:g}"] = r
        print(f"plate {T:g} mm: {r['cpu_s']:.1f} s CPU, split {r['split_cpu_s']}, rim passes {r['rim_passes']}", flush=True)
        for row in r["profile_top"][:12]:
            print(f"   {row['cumtime_s']:8.2f} s cum {row['tottime_s']:8.2f} s own {row['calls']:>8} {row['function']}")
    update_results("timing", None, out)
    if args.timing_baseline:
        # the baseline tree's packages first, then this tree's bench helpers and packages
        path = os.pathsep.join([args.timing_baseline, str(ROOT / "bench"), str(ROOT)])
        code = ("import json, sys; from _calib_timing import time_identifiable; "
                "print(json.dumps([time_identifiable(float(t)) for t in sys.argv[1:]]))")
        res = subprocess.run([sys.executable, "-c", code, *map(str, args.plates)],
                             capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=path))
        if res.returncode:
            out["before"] = {"code": args.timing_baseline, "error": res.stderr.strip().splitlines()[-1]}
        else:
            before = json.loads(res.stdout.strip().splitlines()[-1])
            same = []
            for r in before:
                print(f"before ({args.timing_baseline}), plate {r['thickness_mm']:g} mm, views {r['view_indices']}: "
                      f"{r['cpu_s']:.1f} s CPU")
                now = time_plate(r["thickness_mm"], profile=False, keep=r["view_indices"])
                print(f"after, the same views: {now['cpu_s']:.1f} s CPU, split {now['split_cpu_s']}")
                same.append(now)
            out["before"] = {"code": args.timing_baseline, "plates": before, "after_same_views": same}
    update_results("timing", None, out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer views, points and draws (a smoke run)")
    ap.add_argument("--draws", type=int, default=None)
    ap.add_argument("--rendered", action="store_true", help="the rendered-image mode")
    ap.add_argument("--timing", action="store_true", help="the timing mode")
    ap.add_argument("--timing-baseline", default=None, help="timing mode: a tree with older calib/ and estimate/ to time too")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes of the rendered mode")
    ap.add_argument("--plates", type=float, nargs="+", default=[0.0, 6.0], help="plate thicknesses (mm) of the rendered and timing modes")
    ap.add_argument("--sensors", nargs="+", default=["ccd_1990", "imx264_alvium", "custom_8bit"], help="rendered mode: sensors")
    ap.add_argument("--max-seconds", type=float, default=float("inf"), help="rendered mode: stop a run's draws after this long")
    ap.add_argument("--view-set", choices=("azimuth", "axis"), default="azimuth",
                    help="rendered mode: tilt axes every way (default) or within 15 deg of the camera's x axis")
    ap.add_argument("--window", choices=("square", "band", "matched"), default="matched",
                    help="rendered mode: our moment detector's window (estimate.moment_edges)")
    ap.add_argument("--weighting", choices=("gls", "ols"), default="gls", help="rendered mode: our bundle's weighting")
    ap.add_argument("--spp", type=int, default=256, help="rendered mode: samples per pixel of the (cached) renders")
    ap.add_argument("--render-seed", type=int, default=None, help="rendered mode: the renders' sampler seed (default 100 x the pose seed)")
    ap.add_argument("--detector-noise-only", action="store_true",
                    help="rendered mode: leave the measured render noise out of our noise model")
    args = ap.parse_args()
    if args.rendered:
        main_rendered(args)
        return
    if args.timing:
        main_timing(args)
        return
    n_views, ppr, draws = (6, 90, 6) if args.quick else (10, 180, 50)
    draws = args.draws or draws
    results = {"quick": args.quick, "camera": {"K": default_camera().K.tolist(), "dist": default_camera().dist_coeffs.tolist()}, "plates": []}
    for T in (0.0, 6.0):
        r = run_plate(T, n_views, ppr, draws, seed=7)
        print_plate(r)
        results["plates"].append(r)
    update_results("synthetic", None, results)
    print(f"\nwrote {OUT}")


if __name__ == "__main__":
    main()
