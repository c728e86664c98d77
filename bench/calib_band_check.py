"""Calibration from the thin plate's rendered set with square, band and
matched moment windows (estimate.edges_band), on the same noise draws.

Per draw (the ccd_1990 sensor re-applied to the cached 64 spp renders, its
fixed pattern redrawn, as ``bench/_calib_renders.one_draw``): detect once,
then for each window ``calib.images.edge_view`` with
``edge_options = {"blur_px": 0, "window": w}`` and our conic bundle
(``calib.images.calibrate_detected``, its default weighting); the fx, fy,
cx, cy errors against the truth and the reported standard deviations.

``--band-correlation`` also calibrates each band and matched draw (rows
``<window>/band-corr``) with calib's window-overlap correlation of
neighbouring edge points (``calib.covariance.window_correlation``, the
shared pixels of two squares: ``(1 - |du|/w)(1 - |dv|/w)``) replaced by the band's
(the shared length of two strips along the boundary:
``1 - max(|du|, |dv|)/w``), to show what the reported std needs (a proposed
change to calib, not made here).

Prints a table and writes bench/results/calib_band_check.json (atomically).
Run: nice -n 5 .venv/bin/python bench/calib_band_check.py [--draws 4] [--band-correlation]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

import calib  # noqa: E402
import calib.covariance  # noqa: E402
import calib.whiten  # noqa: E402
import render  # noqa: E402
from _calib_render_set import rendered_set  # noqa: E402
from _calib_renders import ARCS, DRAW_SEED0, SEED, _errors, draw_sensor  # noqa: E402
from calib.images import calibrate_detected, detect_views, edge_view  # noqa: E402
from experiments.store import atomic_write_text  # noqa: E402

PARAMS = ("fx", "fy", "cx", "cy")
RESULTS = ROOT / "bench" / "results" / "calib_band_check.json"


def band_correlation(points: np.ndarray, window_px: float) -> np.ndarray:
    """Correlation of band-window edge points (n, 2): two strips along the
    boundary clipped by squares of side ``window_px`` share the fraction
    ``1 - max(|du|, |dv|) / window_px`` of their length."""
    d = np.abs(points[:, None, :] - points[None, :, :]) / window_px
    return np.clip(1.0 - np.max(d, axis=2), 0.0, None)


def _set_correlation(fn) -> None:
    calib.covariance.window_correlation = fn
    calib.whiten.window_correlation = fn


def run(n_draws: int, windows: tuple[str, ...], band_corr: bool, n_views: int) -> dict:
    views = rendered_set(0.0, n_views, 64, SEED)
    plate = calib.Plate(thickness_mm=0.0)
    square_corr = calib.covariance.window_correlation
    rows = {w: [] for w in windows}
    for draw in range(n_draws):
        images = [render.apply_sensor(v.radiance, draw_sensor(v.scene.sensor, draw), DRAW_SEED0 + 100 * draw + i)
                  for i, v in enumerate(views)]
        dets = detect_views(images, plate, x_axis_px=[v.x_axis_px for v in views], edge_options={"blur_px": 0.0})
        for w in windows:
            t0 = time.perf_counter()
            wd = [dataclasses.replace(d, options={**d.options, "window": w}) for d in dets]
            first = [edge_view(d) for d in wd]
            t_edges = time.perf_counter() - t0
            sig = np.concatenate([np.asarray(s) for v in first for s in (v.sigmas or {}).values()])
            for name, corr in ((w, square_corr), (w + "/band-corr", band_correlation)):
                if corr is band_correlation and (w == "square" or not band_corr):
                    continue
                _set_correlation(corr)
                try:
                    cal = calibrate_detected(wd, plate, model="k1k2", arcs=ARCS, first_views=first)
                finally:
                    _set_correlation(square_corr)
                e = _errors(cal.K, cal.dist_coeffs, cal.rvecs, cal.tvecs, views, cal.std, cal.rms_px)
                row = {"draw": draw, "edges_s": t_edges, "edge_sigma_px": float(np.sqrt(np.mean(sig**2))),
                       **{p: e[p] for p in PARAMS}, "std": {p: e["std"][p] for p in PARAMS}, "rms_px": e["rms_px"]}
                rows.setdefault(name, []).append(row)
                print(f"draw {draw} {name:17s} edges {t_edges:5.1f}s sigma {row['edge_sigma_px']:.4f} px  "
                      + "  ".join(f"{p} {row[p]:+.3f} ({row['std'][p]:.3f})" for p in PARAMS), flush=True)
    summary = {}
    for w, rs in rows.items():
        summary[w] = {p: {"rms_error": float(np.sqrt(np.mean([r[p] ** 2 for r in rs]))),
                          "mean_std": float(np.mean([r["std"][p] for r in rs]))} for p in PARAMS}
        summary[w]["edge_sigma_px"] = float(np.mean([r["edge_sigma_px"] for r in rs]))
        summary[w]["edges_s_per_view"] = float(np.mean([r["edges_s"] for r in rs]) / n_views)
    return {"draws": n_draws, "n_views": n_views, "band_correlation": band_corr, "rows": rows, "summary": summary}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=4)
    ap.add_argument("--views", type=int, default=10)
    ap.add_argument("--windows", default="square,band,matched")
    ap.add_argument("--band-correlation", action="store_true")
    args = ap.parse_args()
    if not 1 <= args.draws <= 6:
        ap.error("--draws must be 1-6 (a check, not the benchmark)")
    res = run(args.draws, tuple(args.windows.split(",")), args.band_correlation, args.views)
    print(f"\n{'window':17s} " + " ".join(f"{p + ' rms err':>11s} {p + ' std':>8s}" for p in PARAMS)
          + f" {'edge sd px':>10s} {'s/view':>7s}")
    for w, s in res["summary"].items():
        print(f"{w:17s} " + " ".join(f"{s[p]['rms_error']:11.3f} {s[p]['mean_std']:8.3f}" for p in PARAMS)
              + f" {s['edge_sigma_px']:10.4f} {s['edges_s_per_view']:7.1f}")
    atomic_write_text(RESULTS, json.dumps(res, indent=1))
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
