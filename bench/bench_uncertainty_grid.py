"""Coverage and cost of the three uncertainty methods across the operating range.

Grid (144 cells): ellipse semi-major axis 15, 30, 60, 150 px; 30, 120 or 500
edge points; full arcs or 120-degree arcs; edge noise sigma 0.02, 0.1, 0.5 px
per coordinate (Gaussian, known); tilts uniform in 1-5 or 5-70 deg. Camera
fx = fy = 1900 px, principal point (960, 600); circle r = 10 mm at depth
fx r / a x U(0.9, 1.1), up to 10 deg off axis, normal at a random azimuth
about the line of sight. Points at uniformly random arc length along the
exact image ellipse (``estimate.project_circle``): along the whole ellipse,
or along a 120-degree span of its parametric angle starting at a random
angle; never evenly in the circle's own angle, which would tell the branch.

Per trial: :func:`uncertainty.posterior` (the reported mode nearest the
truth's normal: the merged mode where the two touch), :func:`uncertainty.linear`
(GUM) and :func:`uncertainty.monte_carlo` (GUM-S1, ndig 1, two batches of 1000:
2000 trials, below JCGM 101 7.9.4's 10^4, for time: the 2.5 % and 97.5 %
quantiles of 2000 draws are within 0.35 % of their probability, and
the bench scores coverage, not the digits of u; recorded) (the branch nearest
the truth), and whether each 95 % interval holds the truth for the centre
(cx, cy, cz), the normal (nx, ny, nz) and the paper's angles (alpha, beta,
gamma). A trial whose points the methods refuse (``estimate.fit_ellipse``'s
checks: too short an arc for the noise) counts as refused, for all three.
CPU seconds per call (process time, one BLAS thread per worker).

Default cells (200 trials): the centre of the grid (30 px, 120 points, full
arc, 0.1 px) and every one-factor change of it, at both tilt ranges (18
cells); the other 126 cells get 100. Trials run in rounds (``--plan``; by default every cell to
10, 20, 50, 100, then the default cells to 200) so that an interrupted run has
every cell at some n; the file keeps every trial and a rerun resumes from
them (atomic writes).

    nice -n 10 .venv/bin/python bench/bench_uncertainty_grid.py [--workers 2] [--plan all:10,...] [--cells PATTERN]
    .venv/bin/python bench/bench_uncertainty_grid.py --figure-only

Speed: numpy only, no JIT. Profiled (bench/bench_uncertainty.py --profile),
the posterior's time was the number of sequential ensemble steps the 50 tau
rule needs (750-900 at tau 13-17 with DE moves alone) times a per-step cost
that is mostly numpy call overhead at 32 walkers x 30-500 points; a compiled
log-probability (numba, Dr.Jit) would cut the second factor by perhaps 2-3x
and not the first. The independence proposals of :mod:`uncertainty.proposal`
cut the first to 100-200 steps (tau about 2) wherever the modes are apart,
and one chain serves both branches (:mod:`uncertainty.mirror`).

Writes bench/results/bench_uncertainty_grid.json and
bench/results/bench_uncertainty_grid.png (coverage heat map per method),
prints a table. A cell's method is "consistent" when every quantity's
coverage lies inside the two-sided 99.9 % binomial acceptance region of a
true 95 % at that cell's n (the spread an honest method shows: at n = 100
one quantity of an honest method lies outside 93-97 % about a third of the
time, so 93-97 % in every cell and quantity is not a test at these n).
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import platform
import sys
import time
import warnings
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from itertools import product
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core per worker: the timing is per core

import numpy as np  # noqa: E402
from scipy.stats import binom  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

import estimate  # noqa: E402
import uncertainty as U  # noqa: E402
from experiments import atomic_write_text  # noqa: E402

OUT = ROOT / "bench" / "results" / "bench_uncertainty_grid.json"
FIGURE = OUT.with_suffix(".png")
K = np.array([[1900.0, 0.0, 960.0], [0.0, 1900.0, 600.0], [0.0, 0.0, 1.0]])
RADIUS = 10.0
SIZES = (15, 30, 60, 150)
POINTS = (30, 120, 500)
ARCS = (360, 120)
NOISES = (0.02, 0.1, 0.5)
TILTS = ((1.0, 5.0), (5.0, 70.0))
CENTRE = (30, 120, 360, 0.1)
QUANTITIES = ("cx", "cy", "cz", "nx", "ny", "nz", "alpha", "beta", "gamma")
METHODS = ("posterior", "linear", "monte_carlo")
MC = dict(ndig=1, batch_size=1000, max_trials=2000)
POSTERIOR = dict(max_steps=6000)
#: Rounds (which cells, up to how many trials): the full plan; ``--plan`` runs another order.
PLAN = "all:10,all:20,all:50,all:100,default:200"


def cell_name(size, n_points, arc, sigma, tilt) -> str:
    return f"a{size}_n{n_points}_{'full' if arc == 360 else f'arc{arc}'}_s{sigma:g}_t{tilt[0]:g}-{tilt[1]:g}"


def cells() -> list[dict]:
    out = []
    for size, n_points, arc, sigma, tilt in product(SIZES, POINTS, ARCS, NOISES, TILTS):
        key = (size, n_points, arc, sigma)
        default = sum(a != b for a, b in zip(key, CENTRE)) <= 1
        out.append({"name": cell_name(size, n_points, arc, sigma, tilt), "size_px": size, "n_points": n_points,
                    "arc_deg": arc, "sigma_px": sigma, "tilt_deg": list(tilt), "default": default,
                    "target_n": 200 if default else 100})
    return out


def random_circle(rng, a_px: float, tilt_range) -> estimate.Circle:
    """r = 10 mm, semi-major about ``a_px``, tilt uniform in ``tilt_range`` about the line of sight."""
    z = K[0, 0] * RADIUS / a_px * rng.uniform(0.9, 1.1)
    off, az = np.deg2rad(rng.uniform(0, 10)), rng.uniform(0, 2 * np.pi)
    c = z * np.array([np.tan(off) * np.cos(az), np.tan(off) * np.sin(az), 1.0])
    los = -c / np.linalg.norm(c)
    u, v = estimate.plane_basis(los)
    t, phi = np.deg2rad(rng.uniform(*tilt_range)), rng.uniform(0, 2 * np.pi)
    return estimate.Circle(c, np.cos(t) * los + np.sin(t) * (np.cos(phi) * u + np.sin(phi) * v), RADIUS)


def arc_points(conic: estimate.Conic, n: int, arc_deg: float, rng) -> np.ndarray:
    """``n`` exact points at uniformly random arc length along the ellipse, or
    along an ``arc_deg`` span of its parametric angle from a random start."""
    el = conic.to_ellipse()
    t0 = rng.uniform(0, 2 * np.pi)
    t = t0 + np.linspace(0, np.deg2rad(arc_deg), 8192, endpoint=arc_deg < 360)
    c, s = np.cos(el.theta), np.sin(el.theta)
    x, y = el.a * np.cos(t), el.b * np.sin(t)
    dense = np.column_stack([el.cu + c * x - s * y, el.cv + s * x + c * y])
    seg = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    target = rng.uniform(0, cum[-1], n)
    k = np.clip(np.searchsorted(cum, target) - 1, 0, len(seg) - 1)
    # linear in t between neighbours: the chord's error is < 1e-6 px at 8192 samples
    tt = t[k] + (target - cum[k]) / seg[k] * (t[k + 1] - t[k])
    x, y = el.a * np.cos(tt), el.b * np.sin(tt)
    return np.column_stack([el.cu + c * x - s * y, el.cv + s * x + c * y])


def truth_vector(circle) -> np.ndarray:
    return U.pose_vector(circle.center, circle.normal)


def _covers(summary, truth) -> list[bool]:
    return summary.contains(truth)[:9].tolist()


def trial(cell: dict, index: int) -> dict:
    seed = 1_000_003 * (cells_index(cell["name"]) + 1) + index
    rng = np.random.default_rng(seed)
    circle = random_circle(rng, cell["size_px"], cell["tilt_deg"])
    exact = arc_points(estimate.project_circle(circle, K), cell["n_points"], cell["arc_deg"], rng)
    sigma = cell["sigma_px"]
    pts = exact + rng.normal(0.0, sigma, exact.shape)
    truth = truth_vector(circle)
    row = {"index": index, "seed": seed, "tilt_deg": float(np.rad2deg(U.tilt(circle.normal, circle.center)))}
    calls = {
        "linear": lambda: U.linear(pts, K, RADIUS, sigma),
        "monte_carlo": lambda: U.monte_carlo(pts, K, RADIUS, sigma, seed=seed, **MC),
        "posterior": lambda: U.posterior(pts, K, RADIUS, sigma, seed=seed, **POSTERIOR),
    }
    for method, call in calls.items():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", U.ConvergenceWarning)
            t0 = time.process_time()
            try:
                res = call()
            except U.UncertaintyInputError as exc:
                row[method] = {"refused": str(exc)[:160], "cpu_s": time.process_time() - t0}
                continue
            except U.UncertaintyError as exc:
                row[method] = {"failed": f"{type(exc).__name__}: {str(exc)[:160]}", "cpu_s": time.process_time() - t0}
                continue
            cpu = time.process_time() - t0
        if method == "posterior":
            mode = res.nearest(circle.normal)
            summary = mode.summary
            extra = {"merged": bool(res.merged), "converged": bool(mode.convergence.converged),
                     "n_steps": int(mode.convergence.n_steps), "tau_max": float(np.max(mode.convergence.tau)),
                     "acceptance": round(float(mode.convergence.acceptance_fraction), 3)}
        else:
            b = int(np.argmax([m.estimate[3:6] @ circle.normal for m in res.modes]))
            summary = res.modes[b]
            extra = {"stabilised": bool(res.stabilised), "n_trials": int(res.n_trials)} if method == "monte_carlo" else {}
        z = (summary.estimate[:9] - truth) / np.where(summary.std[:9] > 0, summary.std[:9], np.inf)
        row[method] = {"covers": _covers(summary, truth), "cpu_s": cpu, "z": np.round(z, 3).tolist(),
                       "warnings": [str(w.message)[:120] for w in caught], **extra}
    return row


_CELL_INDEX = {c["name"]: k for k, c in enumerate(cells())}


def cells_index(name: str) -> int:
    return _CELL_INDEX[name]


def _job(args):
    cell, index = args
    return cell["name"], trial(cell, index)


def acceptance_region(n: int, p: float = 0.95, level: float = 0.999) -> tuple[float, float]:
    """Coverage fractions an honest 95 % method shows at n trials, two-sided ``level``."""
    lo = binom.ppf((1 - level) / 2, n, p) / n
    hi = binom.isf((1 - level) / 2, n, p) / n
    return float(lo), float(hi)


def summarise(cell: dict, rows: list[dict]) -> dict:
    res = {"n": len(rows)}
    for method in METHODS:
        ok = [r[method] for r in rows if "covers" in r.get(method, {})]
        refused = sum("refused" in r.get(method, {}) for r in rows)
        failed = sum("failed" in r.get(method, {}) for r in rows)
        entry = {"n_scored": len(ok), "refused": refused, "failed": failed}
        if ok:
            cov = np.mean([o["covers"] for o in ok], axis=0)
            entry["coverage"] = dict(zip(QUANTITIES, np.round(cov, 4).tolist()))
            lo, hi = acceptance_region(len(ok))
            entry["acceptance_region_99.9"] = [lo, hi]
            entry["consistent"] = bool(np.all((cov >= lo) & (cov <= hi)))
            entry["in_93_97"] = bool(np.all((cov >= 0.93) & (cov <= 0.97)))
        cpu = [r[method]["cpu_s"] for r in rows if method in r]
        entry["cpu_s_median"] = float(np.median(cpu)) if cpu else None
        entry["cpu_s_p90"] = float(np.percentile(cpu, 90)) if cpu else None
        if method == "posterior" and ok:
            entry["converged_fraction"] = float(np.mean([o["converged"] for o in ok]))
            entry["merged_fraction"] = float(np.mean([o["merged"] for o in ok]))
            entry["n_steps_median"] = float(np.median([o["n_steps"] for o in ok]))
            entry["tau_max_median"] = float(np.median([o["tau_max"] for o in ok]))
        if method == "monte_carlo" and ok:
            entry["stabilised_fraction"] = float(np.mean([o["stabilised"] for o in ok]))
        res[method] = entry
    return res


def _machine() -> dict:
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu_model": model, "cores": os.cpu_count(), "python": platform.python_version()}


def _versions() -> dict:
    import emcee
    import scipy

    return {"numpy": np.__version__, "scipy": scipy.__version__, "emcee": emcee.__version__}


def load() -> dict:
    if OUT.exists():
        return json.loads(OUT.read_text())
    return {"trials": {}}


def set_output(path: str) -> None:
    """Write the results (and the figure beside them) to ``bench/results/<path>``."""
    global OUT, FIGURE
    OUT = ROOT / "bench" / "results" / Path(path).name
    FIGURE = OUT.with_suffix(".png")


def save(data: dict, grid: list[dict], args, t0: float) -> None:
    data["summary"] = {c["name"]: {**{k: c[k] for k in ("size_px", "n_points", "arc_deg", "sigma_px", "tilt_deg",
                                                          "default", "target_n")},
                                   **summarise(c, data["trials"].get(c["name"], []))}
                       for c in grid if data["trials"].get(c["name"])}
    data["meta"] = {"machine": _machine(), "versions": _versions(), "command": " ".join(sys.argv),
                    "camera_K": K.tolist(), "radius_mm": RADIUS, "monte_carlo": MC, "posterior": POSTERIOR,
                    "workers": args.workers, "wall_s_this_run": time.time() - t0,
                    "complete": all(len(data["trials"].get(c["name"], [])) >= c["target_n"] for c in grid)}
    atomic_write_text(OUT, json.dumps(data, indent=0, allow_nan=False))


def run(args) -> dict:
    grid = [c for c in cells() if fnmatch.fnmatch(c["name"], args.cells)]
    data = load()
    t0, last = time.time(), time.time()
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        for step in args.plan.split(","):
            which, target = step.split(":")
            target = int(target)
            todo = []
            # default cells first, then the cells with the fewest trials: an interrupted round is spread evenly
            for c in sorted(grid, key=lambda c: (not c["default"], len(data["trials"].get(c["name"], [])))):
                if which == "default" and not c["default"]:
                    continue
                have = {r["index"] for r in data["trials"].get(c["name"], [])}
                todo += [(c, i) for i in range(min(target, c["target_n"])) if i not in have]
            pending = set()
            jobs = iter(todo)
            for job in jobs:
                pending.add(pool.submit(_job, job))
                if len(pending) >= 4 * args.workers:
                    done, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for f in done:
                        name, row = f.result()
                        data["trials"].setdefault(name, []).append(row)
                    if time.time() - last > 60:
                        save(data, grid, args, t0)
                        last = time.time()
                        print(f"round {step}: {sum(len(v) for v in data['trials'].values())} trials stored, "
                              f"{time.time() - t0:.0f} s", file=sys.stderr, flush=True)
            for f in pending:
                name, row = f.result()
                data["trials"].setdefault(name, []).append(row)
            save(data, grid, args, t0)
            print(f"round {step} done, {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    return data


def table(data: dict) -> None:
    s = data["summary"]
    m = data["meta"]["machine"]
    print(f"coverage of nominal 95 % intervals, worst quantity per method (min-max over {', '.join(QUANTITIES)});"
          f" CPU s per circle (median / p90) on {m['cpu_model']}, {m['cores']} cores, one core per worker")
    print(f"{'cell':<30}{'n':>5}  {'posterior':>13} {'ok':>3}  {'GUM':>13} {'ok':>3}  {'GUM-S1':>13} {'ok':>3}"
          f"  {'post cpu':>11}  {'conv':>5} {'refused':>7}")
    for name, r in s.items():
        cols = []
        for method in METHODS:
            e = r[method]
            if "coverage" in e:
                v = list(e["coverage"].values())
                cols.append(f"{min(v):6.3f}-{max(v):.3f} {'y' if e['consistent'] else 'n':>3}")
            else:
                cols.append(f"{'-':>13} {'-':>3}")
        p = r["posterior"]
        cpu = f"{p['cpu_s_median']:.2f}/{p['cpu_s_p90']:.2f}" if p["cpu_s_median"] is not None else "-"
        print(f"{name:<30}{r['n']:>5}  {cols[0]}  {cols[1]}  {cols[2]}  {cpu:>11}  "
              f"{p.get('converged_fraction', float('nan')):5.2f} {p['refused']:>7}")


def markdown(data: dict) -> str:
    """Every cell that ran, every quantity, the three methods: a markdown table."""
    head = ("| cell | n | method | " + " | ".join(QUANTITIES) + " | CPU s median / p90 | refused |\n"
            "|---|---|---|" + "---|" * len(QUANTITIES) + "---|---|\n")
    lines = []
    for name, r in data["summary"].items():
        for method, label in zip(METHODS, ("posterior", "GUM", "GUM-S1")):
            e = r[method]
            cov = e.get("coverage")
            vals = " | ".join(f"{cov[q]:.3f}" for q in QUANTITIES) if cov else " | ".join("-" for _ in QUANTITIES)
            cpu = f"{e['cpu_s_median']:.3f} / {e['cpu_s_p90']:.3f}" if e["cpu_s_median"] is not None else "-"
            mark = "" if e.get("consistent", True) else " (x)"
            lines.append(f"| {name} | {e['n_scored']} | {label}{mark} | {vals} | {cpu} | {e['refused']} |")
    return head + "\n".join(lines) + "\n"


def figure(data: dict, path: Path = FIGURE) -> Path:
    """Heat map per method: rows (arc, noise, tilt), columns (size, points); colour and text:
    the coverage of the quantity farthest from 0.95; a cross where the method is not consistent."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(product(ARCS, NOISES, TILTS))
    cols = list(product(SIZES, POINTS))
    fig, axes = plt.subplots(3, 1, figsize=(13, 22), sharex=True)
    for ax, method, title in zip(axes, METHODS, ("posterior", "GUM (linear)", "GUM-S1 (Monte Carlo)")):
        img = np.full((len(rows), len(cols)), np.nan)
        for i, (arc, sigma, tilt) in enumerate(rows):
            for j, (size, n_points) in enumerate(cols):
                r = data["summary"].get(cell_name(size, n_points, arc, sigma, tilt))
                if not r or "coverage" not in r[method]:
                    continue
                v = np.array(list(r[method]["coverage"].values()))
                img[i, j] = v[np.argmax(np.abs(v - 0.95))]
                ax.text(j, i, f"{v.min():.2f}-{v.max():.2f}\nn={r[method]['n_scored']}", ha="center", va="center",
                        fontsize=7, color="w" if abs(img[i, j] - 0.95) > 0.03 else "k",
                        fontweight="bold" if not r[method]["consistent"] else "normal")
        im = ax.imshow(img, cmap="RdBu", vmin=0.75, vmax=1.0 + 0.0, aspect="auto")
        im.set_norm(matplotlib.colors.TwoSlopeNorm(vcenter=0.95, vmin=0.75, vmax=1.0))
        ax.set_xticks(range(len(cols)), [f"{a}px\n{n}pt" for a, n in cols], fontsize=7)
        ax.set_yticks(range(len(rows)), [f"{'full' if a == 360 else f'{a}deg arc'} s={s:g} t={t[0]:g}-{t[1]:g}"
                                         for a, s, t in rows], fontsize=7)
        ax.set_title(title, fontsize=11)
    fig.suptitle("coverage of the nominal 95 % intervals of cx, cy, cz, nx, ny, nz, alpha, beta, gamma per cell:\n"
                 "colour: the quantity farthest from 95 %; text: min-max over the quantities, trials scored;\n"
                 "bold: outside the 99.9 % binomial band of an honest 95 % method at that n", fontsize=10)
    fig.colorbar(im, ax=axes, shrink=0.4, label="coverage of the nominal 95 % interval")
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    os.chmod(path, 0o644)
    return path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--plan", default=PLAN, help=f"rounds 'cells:n,...' with cells 'all' or 'default' (default {PLAN})")
    ap.add_argument("--cells", default="*", help="glob over cell names, e.g. 'a30_n120_full_*'")
    ap.add_argument("--figure-only", action="store_true")
    ap.add_argument("--out", default=OUT.name, help="results file under bench/results/")
    ap.add_argument("--markdown", metavar="PATH", help="also write the full coverage table (markdown) to PATH")
    args = ap.parse_args()
    set_output(args.out)
    data = load() if args.figure_only else run(args)
    table(data)
    if args.markdown:
        Path(args.markdown).write_text(markdown(data))
    print(f"-> {OUT.relative_to(ROOT)}, {figure(data, FIGURE).relative_to(ROOT)}")


if __name__ == "__main__":
    main()
