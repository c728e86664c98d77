"""Ellipse fitting against Kanatani's KCR bound, side by side with OpenCV and scikit-image.

Points: ``n`` points equally spaced in the parametric angle on a generic
ellipse (centre (412.3, 287.6) px, semi-axes 30 x 20 px, i.e. a circle seen
at a 48 degree tilt, major axis at 0.6 rad), over the full ellipse or a
120-degree arc, plus isotropic Gaussian noise sigma in {0.02, 0.05, 0.1,
0.5} px; ``trials`` draws each (one seeded generator, the same noisy points
for every method). Per method and configuration:

- ``rms_conic / kcr``: RMS of Kanatani's error (component of the unit conic
  vector orthogonal to the truth, f0 = 600 px) over the KCR floor
  ``sqrt(tr V_KCR)`` for the same points and sigma;
- ``rms_centre / kcr``: RMS centre error over ``sqrt(tr V_KCR[centre])``;
- ``bias``: |mean Kanatani error| / KCR floor, and |mean centre error| (px);
- ``fail``: fraction of trials that raised or returned a non-ellipse
  (excluded from the RMS);
- ``fits/s``: single-threaded throughput (wall clock on a shared machine).

A noise-free row gives the largest orthogonal distance (px) of the true
points to each fitted ellipse. Writes ``bench/results/bench_ellipse.json``.

Run: ``python bench/bench_ellipse.py`` (1000 trials) or ``--quick`` (100).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
import warnings
from pathlib import Path

import cv2
import numpy as np

from experiments.versions import run_record
import skimage
import skimage.measure

from estimate import Conic, conic_vector, ellipse_distance, fit_ellipse, kanatani_error, kcr_rms

TRUTH = (412.3, 287.6, 30.0, 20.0, 0.6)
SIGMAS = (0.02, 0.05, 0.1, 0.5)
#: About one point per pixel of arc length (a 1-px edge sampling), plus a denser
#: 120-degree arc (four per pixel) that shows where the first-order regime returns.
ARCS = {"full": (360.0, 100), "arc120": (120.0, 50), "arc120x4": (120.0, 200)}
FLOORS = {"full": 1.05, "arc120": 1.2, "arc120x4": 1.2}
OUT = Path(__file__).parent / "results" / "bench_ellipse.json"


def truth_points(arc_deg: float, n: int, start: float = 0.3) -> np.ndarray:
    t = start + np.linspace(0.0, np.radians(arc_deg), n, endpoint=arc_deg < 360)
    cu, cv, a, b, th = TRUTH
    c, s = np.cos(th), np.sin(th)
    x, y = a * np.cos(t), b * np.sin(t)
    return np.column_stack([cu + c * x - s * y, cv + s * x + c * y])


def _cv2_box(fn):
    def fit(p: np.ndarray) -> Conic:
        (cx, cy), (w, h), ang = fn(p.astype(np.float32))
        return Conic.from_ellipse(cx, cy, w / 2, h / 2, np.radians(ang))

    return fit


def _skimage(p: np.ndarray) -> Conic:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if hasattr(skimage.measure.EllipseModel, "from_estimate"):
            m = skimage.measure.EllipseModel.from_estimate(p)
            if not m:
                raise RuntimeError("EllipseModel failed")
            (xc, yc), (a, b), th = m.center, m.axis_lengths, m.theta
        else:  # scikit-image < 0.26
            m = skimage.measure.EllipseModel()
            if not m.estimate(p):
                raise RuntimeError("EllipseModel failed")
            xc, yc, a, b, th = m.params
    return Conic.from_ellipse(xc, yc, a, b, th)


METHODS = {
    "circlepose geometric": lambda p: fit_ellipse(p, "geometric").conic,
    "circlepose hyper": lambda p: fit_ellipse(p, "hyper").conic,
    "circlepose algebraic": lambda p: fit_ellipse(p, "algebraic").conic,
    "cv2.fitEllipse": _cv2_box(cv2.fitEllipse),
    "cv2.fitEllipseAMS": _cv2_box(cv2.fitEllipseAMS),
    "cv2.fitEllipseDirect": _cv2_box(cv2.fitEllipseDirect),
    "skimage EllipseModel": _skimage,
}


def run_config(arc_name: str, sigma: float, trials: int, rng: np.random.Generator) -> dict:
    arc_deg, n = ARCS[arc_name]
    P = truth_points(arc_deg, n)
    conic_true = Conic.from_ellipse(*TRUTH)
    theta_true = conic_vector(conic_true)
    kcr_conic, kcr_centre = kcr_rms(P, conic_true, sigma)
    noisy = P[None] + rng.normal(0.0, sigma, (trials,) + P.shape)
    rows = {}
    for name, fit in METHODS.items():
        errs, cerrs, fails = [], [], 0
        t0 = time.perf_counter()
        for q in noisy:
            try:
                c = fit(q)
                if not c.is_ellipse:
                    raise RuntimeError("not an ellipse")
                e = c.to_ellipse()
            except Exception:  # noqa: BLE001 - a failure of any kind is counted
                fails += 1
                continue
            errs.append(kanatani_error(conic_vector(c), theta_true))
            cerrs.append((e.cu - TRUTH[0], e.cv - TRUTH[1]))
        dt = time.perf_counter() - t0
        errs, cerrs = np.array(errs).reshape(-1, 6), np.array(cerrs).reshape(-1, 2)
        ok = len(errs) > 0
        rows[name] = {
            "rms_conic_over_kcr": float(np.sqrt(np.mean(np.sum(errs**2, 1))) / kcr_conic) if ok else None,
            "rms_centre_over_kcr": float(np.sqrt(np.mean(np.sum(cerrs**2, 1))) / kcr_centre) if ok else None,
            "bias_conic_over_kcr": float(np.linalg.norm(errs.mean(0)) / kcr_conic) if ok else None,
            "bias_centre_px": float(np.linalg.norm(cerrs.mean(0))) if ok else None,
            "failure_rate": fails / trials,
            "fits_per_s": trials / dt,
        }
    return {"arc": arc_name, "arc_deg": arc_deg, "n_points": n, "sigma_px": sigma, "trials": trials,
            "kcr_conic": kcr_conic, "kcr_centre_px": kcr_centre, "methods": rows}


def noise_free() -> dict:
    out = {}
    for arc_name, (arc_deg, n) in {**ARCS, "arc90": (90.0, 40)}.items():
        P = truth_points(arc_deg, n)
        out[arc_name] = {}
        for name, fit in METHODS.items():
            try:
                out[arc_name][name] = float(np.max(np.abs(ellipse_distance(P, fit(P))[0])))
            except Exception as exc:  # noqa: BLE001
                out[arc_name][name] = f"failed: {type(exc).__name__}"
    return out


def distance_bench(n: int = 100_000, repeats: int = 5) -> dict:
    """Throughput and accuracy of ellipse_distance on points at known distances
    (x(t) + d n(t) with d in (-0.9 b^2/a, 50) px, exact by construction)."""
    rng = np.random.default_rng(1)
    cu, cv, a, b, th = TRUTH
    out = {}
    for name, (lo, hi) in {"near (|d| < 1 px)": (-1.0, 1.0), "wide (-0.9 b^2/a .. 50 px)": (-0.9 * b * b / a, 50.0)}.items():
        t, d = rng.uniform(0, 2 * np.pi, n), rng.uniform(lo, hi, n)
        x, y = a * np.cos(t), b * np.sin(t)
        nx, ny = np.cos(t) / a, np.sin(t) / b
        nn = np.hypot(nx, ny)
        lx, ly = x + d * nx / nn, y + d * ny / nn
        c, s = np.cos(th), np.sin(th)
        P = np.column_stack([cu + c * lx - s * ly, cv + s * lx + c * ly])
        t0 = time.perf_counter()
        for _ in range(repeats):
            dist, _ = ellipse_distance(P, TRUTH)
        dt = (time.perf_counter() - t0) / repeats
        out[name] = {"n_points": n, "seconds": dt, "points_per_s": n / dt, "max_abs_error_px": float(np.max(np.abs(dist - d)))}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="100 trials per configuration")
    ap.add_argument("--trials", type=int, default=None)
    ap.add_argument("--seed", type=int, default=20240601)
    args = ap.parse_args()
    trials = args.trials or (100 if args.quick else 1000)
    rng = np.random.default_rng(args.seed)

    nf = noise_free()
    print("noise-free: max orthogonal distance of the true points to the fit (px)")
    for arc, rows in nf.items():
        print(f"  {arc:7s} " + "  ".join(f"{k.split()[-1]}={v:.1e}" if isinstance(v, float) else f"{k}={v}" for k, v in rows.items()))

    dist = distance_bench()
    print("ellipse_distance on 1e5 points at known distances:")
    for k, v in dist.items():
        print(f"  {k:28s} {v['seconds'] * 1e3:7.1f} ms  ({v['points_per_s']:.2e} points/s)  max error {v['max_abs_error_px']:.1e} px")

    configs = []
    hdr = f"{'arc':7s} {'sigma':>5s} {'method':22s} {'conic/KCR':>9s} {'centre/KCR':>10s} {'bias/KCR':>8s} {'bias px':>8s} {'fail':>5s} {'fits/s':>7s}"
    print(hdr)
    for arc in ARCS:
        for sigma in SIGMAS:
            cfg = run_config(arc, sigma, trials, rng)
            configs.append(cfg)
            print(f"{arc:7s} {sigma:5.2f} KCR floors: conic {cfg['kcr_conic']:.3e}, centre {cfg['kcr_centre_px']:.3e} px")
            for name, r in cfg["methods"].items():
                f = lambda x, fmt: "-" if x is None else format(x, fmt)  # noqa: E731
                print(f"{arc:7s} {sigma:5.2f} {name:22s} {f(r['rms_conic_over_kcr'], '9.3f')} "
                      f"{f(r['rms_centre_over_kcr'], '10.3f')} {f(r['bias_conic_over_kcr'], '8.3f')} "
                      f"{f(r['bias_centre_px'], '8.1e')} {r['failure_rate']:5.3f} {r['fits_per_s']:7.0f}")

    checks = []
    for cfg in configs:
        g = cfg["methods"]["circlepose geometric"]
        floor = FLOORS[cfg["arc"]]
        ok = g["rms_conic_over_kcr"] <= floor and g["rms_centre_over_kcr"] <= floor and g["failure_rate"] == 0
        checks.append({"arc": cfg["arc"], "sigma_px": cfg["sigma_px"], "floor": floor, "pass": bool(ok)})
    nf_ok = all(isinstance(nf[a]["circlepose geometric"], float) and nf[a]["circlepose geometric"] < 1e-9 for a in nf)
    checks.append({"noise_free_below_1e-9_px": bool(nf_ok)})
    print("floors:", "PASS" if all(c.get("pass", c.get("noise_free_below_1e-9_px")) for c in checks) else "FAIL",
          [c for c in checks if not c.get("pass", c.get("noise_free_below_1e-9_px"))])

    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps({
        "run": run_record(),
        "truth_ellipse": dict(zip(["cu", "cv", "a", "b", "theta"], TRUTH)),
        "f0_px": 600.0, "trials": trials, "seed": args.seed, "quick": trials < 1000,
        "versions": {"numpy": np.__version__, "opencv": cv2.__version__, "skimage": skimage.__version__,
                     "python": platform.python_version()},
        "noise_free_max_distance_px": nf, "ellipse_distance": dist, "configs": configs, "floors": checks,
    }, indent=1))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
