"""Speed and accuracy of the closed-form solver (issue 2).

Prints a table and writes bench/results/bench_pose.json:
- circles per second for ``estimate.circle_poses`` on N = 1e5 exact conics
  (one core: BLAS threads pinned to 1) and for a per-call loop of
  ``estimate.circle_pose``;
- the worst centre (relative) and normal (rad) errors of the better branch on
  1e4 exact random conics (tilts 0-85 degrees, 10-300 px images, random K with
  skew), and on the same set through OpenCV-free plain numpy projection.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import estimate as E  # noqa: E402
from experiments.store import atomic_write_text  # noqa: E402
from experiments.versions import run_record
from experiments.synthetic import best_branch_errors, random_circles, random_intrinsics  # noqa: E402


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="smaller sizes for development")
    args = ap.parse_args()
    n_batch = 10_000 if args.quick else 100_000
    n_loop = 500 if args.quick else 5_000
    n_acc = 2_000 if args.quick else 10_000

    rng = np.random.default_rng(0)
    K = random_intrinsics(rng)
    centers, normals, radii = random_circles(rng, n_batch, fx=K[0, 0])
    Q = E.project_circles(centers, normals, radii, K)

    t_batch = best_of(lambda: E.circle_poses(Q, K, radii), 5)
    conics = [E.Conic(q) for q in Q[:n_loop]]
    t_loop = best_of(lambda: [E.circle_pose(c, K, r) for c, r in zip(conics, radii[:n_loop])], 2)

    worst_c, worst_n, p99_c = 0.0, 0.0, []
    for seed in range(max(1, n_acc // 1000)):
        r2 = np.random.default_rng(100 + seed)
        K2 = random_intrinsics(r2, skew=True)
        c, n, r = random_circles(r2, 1000, fx=K2[0, 0])
        poses = E.circle_poses(E.project_circles(c, n, r, K2), K2, r)
        dc, dn = best_branch_errors(poses.centers, poses.normals, c, n)
        worst_c, worst_n = max(worst_c, dc.max()), max(worst_n, dn.max())
        p99_c.append(np.percentile(dc, 99))

    rows = [
        ("circle_poses batched, N=%d" % n_batch, n_batch / t_batch, "circles/s", ">= 1e6"),
        ("circle_pose per call, N=%d" % n_loop, n_loop / t_loop, "circles/s", ""),
        ("batched / per-call speed-up", (n_batch / t_batch) / (n_loop / t_loop), "x", ""),
        ("worst centre error, %d exact conics" % n_acc, worst_c, "relative", "< 1e-9"),
        ("worst normal error", worst_n, "rad", "< 1e-9"),
    ]
    print(f"{'quantity':45s} {'value':>12s}  {'unit':10s} floor")
    for name, val, unit, floor in rows:
        print(f"{name:45s} {val:12.4g}  {unit:10s} {floor}")
    out = {
        "batched_circles_per_s": n_batch / t_batch,
        "per_call_circles_per_s": n_loop / t_loop,
        "worst_center_rel_error": worst_c,
        "worst_normal_error_rad": worst_n,
        "p99_center_rel_error": float(np.max(p99_c)),
        "n_batch": n_batch, "n_loop": n_loop, "n_accuracy": n_acc, "quick": args.quick,
        "numpy": np.__version__, "python": platform.python_version(), "machine": platform.machine(),
        "run": run_record(),
    }
    path = Path(__file__).resolve().parent / "results" / "bench_pose.json"
    atomic_write_text(path, json.dumps(out, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
