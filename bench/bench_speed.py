"""CPU time of the measuring chain against a plain OpenCV chain, one core.

Frames: ``render.default_scene`` at 20 deg (6 x 5 holes of 25 mm, 864 mm,
640 x 480, fx = 1900 px, k1 = -0.15, the ccd_1990 sensor, 64 spp), plates
of 0 and 6 mm, rendered once (cached under ``.cache/bench_speed``). On each,
in this process and on one core (BLAS and OpenCV threads 1): the CPU time
(``time.process_time``, best of ``--repeats``) of ``estimate.measure`` with
the moment and the gradient detector, and of the OpenCV chain a user would
write (``bench_chain.opencv_baseline``: Otsu, ``cv2.findContours``,
undistortion of the contour, ``cv2.fitEllipse``, the closed form); their
ratio; and the profile's top rows (cProfile, by own time) of one call each.

Compiled kernels: numba (``cache=True``) for the moment window's root
(``estimate.edges.moment.offsets``), Eberly's foot points
(``estimate.fit.foot_kernel``) and the two-rim model's conics and distances
(``estimate.thick.distance_kernel``): scalar loops over points with early
exits, which numpy cannot express without temporaries per iteration. The
compile cost is paid once per machine (the cache under ``__pycache__``):
``cold_start`` times, in a fresh interpreter with an empty cache, the
import plus the first ``measure`` of a small frame, and the same with the
cache filled.

Floors (the issue): thin plate within 2x of the OpenCV chain's CPU time, 6 mm
plate within 4x, for both detectors.

Prints the table and writes bench/results/bench_speed.json.
Run: nice -n 10 .venv/bin/python bench/bench_speed.py [--repeats 3] [--no-cold-start]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import cProfile  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import pickle  # noqa: E402
import pstats  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

import render  # noqa: E402
from bench_chain import opencv_baseline  # noqa: E402
from bench_render import run_record  # noqa: E402
from estimate import measure  # noqa: E402
from experiments.store import atomic_write_text  # noqa: E402

RESULTS = ROOT / "bench" / "results" / "bench_speed.json"
CACHE = ROOT / ".cache" / "bench_speed"
TILT_DEG, SPP, SEED = 20.0, 64, 1
FLOORS = {0.0: 2.0, 6.0: 4.0}
PROFILE_ROWS = 15

COLD_START = """
import time
t0 = time.perf_counter()
import render, estimate
scene = render.default_scene(tilt_deg=20.0, thickness_mm={t})
frame = render.render(scene, spp=16, seed=0)
t1 = time.perf_counter()
estimate.measure(frame.image, scene.camera.intrinsics, scene.plate, detector="{det}")
t2 = time.perf_counter()
estimate.measure(frame.image, scene.camera.intrinsics, scene.plate, detector="{det}")
print(t2 - t1, time.perf_counter() - t2)
"""


def frame(thickness: float):
    """The 20 deg frame of a plate, rendered once and cached."""
    path = CACHE / f"t{thickness:g}_tilt{TILT_DEG:g}_spp{SPP}_seed{SEED}.pkl"
    if path.exists():
        return pickle.loads(path.read_bytes())
    scene = render.default_scene(tilt_deg=TILT_DEG, thickness_mm=thickness)
    out = (scene, render.render(scene, spp=SPP, seed=SEED))
    CACHE.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(out))
    tmp.replace(path)
    return out


def cpu_seconds(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def profile_rows(fn) -> list[dict]:
    pr = cProfile.Profile()
    pr.enable()
    fn()
    pr.disable()
    st = pstats.Stats(pr, stream=io.StringIO())
    rows = sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:PROFILE_ROWS]
    return [{"function": f"{Path(f).name}:{line}({name})", "calls": int(nc), "tottime_s": round(tt, 4),
             "cumtime_s": round(ct, 4)} for (f, line, name), (cc, nc, tt, ct, _) in rows]


def cold_start(thickness: float, detector: str) -> dict:
    """Seconds of the first and second ``measure`` in a fresh interpreter,
    with an empty numba cache and then with the cache it filled."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
        code = COLD_START.format(t=thickness, det=detector)
        for key in ("empty_cache", "filled_cache"):
            res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
            if res.returncode != 0:
                raise RuntimeError(f"cold start ({key}) failed:\n{res.stderr[-3000:]}")
            first, second = (float(x) for x in res.stdout.split())
            out[key] = {"first_measure_s": first, "second_measure_s": second}
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-cold-start", action="store_true")
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    rows = []
    print(f"{'plate':>5} {'detector':<9} {'ours s':>7} {'opencv s':>8} {'ratio':>6} {'floor':>5}")
    for thickness in (0.0, 6.0):
        scene, fr = frame(thickness)
        cam, plate = scene.camera.intrinsics, scene.plate
        K, dist, r = scene.camera.K, scene.camera.distortion, scene.plate.hole_radius_mm
        t_cv = cpu_seconds(lambda: opencv_baseline(fr.image, K, dist, r), args.repeats)
        for det in ("moment", "gradient"):
            run = lambda: measure(fr.image, cam, plate, detector=det)  # noqa: E731
            run()  # the first call loads the compiled kernels
            t_ours = cpu_seconds(run, args.repeats)
            row = {"thickness_mm": thickness, "detector": det, "measure_cpu_s": t_ours, "opencv_cpu_s": t_cv,
                   "ratio": t_ours / t_cv, "floor": FLOORS[thickness], "within_floor": t_ours / t_cv <= FLOORS[thickness],
                   "profile_top": profile_rows(run)}
            if not args.no_cold_start:
                row["cold_start"] = cold_start(thickness, det)
            rows.append(row)
            print(f"{thickness:5g} {det:<9} {t_ours:7.3f} {t_cv:8.3f} {row['ratio']:6.1f} {row['floor']:5.1f}",
                  flush=True)
    for row in rows:
        print(f"\nprofile, {row['thickness_mm']:g} mm, {row['detector']} (own time, s):")
        for p in row["profile_top"][:8]:
            print(f"  {p['tottime_s']:7.3f} {p['cumtime_s']:7.3f} {p['calls']:7d}  {p['function']}")
        if "cold_start" in row:
            print("  cold start:", json.dumps(row["cold_start"]))
    payload = {"run": run_record(), "frame": {"tilt_deg": TILT_DEG, "spp": SPP, "seed": SEED, "sensor": "ccd_1990"},
               "kernels": "numba (cache=True)", "results": rows,
               "floors": {f"{r['thickness_mm']:g}mm/{r['detector']}": r["within_floor"] for r in rows}}
    atomic_write_text(args.out, json.dumps(payload, indent=1))
    print("wrote", args.out)


if __name__ == "__main__":
    main()
