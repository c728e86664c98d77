"""Moment edges with square, band and matched windows (estimate.edges.moment.band).

Two sets, both with the ccd_1990 sensor (``render.apply_sensor``: shot,
dark and quantisation noise, DSNU, PRNU; 8 bits, ~0.8-1.4 DN of temporal
noise and ~1.9 DN of PRNU against ~190 DN of contrast), its fixed pattern
redrawn per draw as in ``bench/bench_calib.py`` (``draw_sensor``):

* ``area``: exactly area-sampled ellipses (the image of a 30 px hole at 10,
  30 and 50 deg of tilt; radiance = the pixel's coverage), the truth exact;
* ``rendered``: the thin plate's rendered calibration views (``bench/
  _calib_render_set.py``, 64 spp Mitsuba, cached radiance; 640 x 480, k1 =
  -0.12), every hole of views at 10, 32 and 54 deg; the truth is the
  sidecar's distorted front-rim boundary (2000 points per hole).

Per window, over draws of the sensor noise: the per-point RMS error along
the normal against the truth, split into its fixed part (the RMS over the
boundary of each ~1 px arc bin's mean over the draws: the render's and the
truth's own errors) and the scatter over the draws (pooled sd about those
means: the sensor noise's share); the RMS of the reported ``sigma_px`` and
the ratio scatter / sigma; the hole centre's scatter (RMS about the truth for ``area``, pooled sd
across draws for ``rendered``: its own bias from the rendered image is the
same for every draw), the mean |common_gain_px| of the inside level, and the
time per hole (3 passes, ``blur_px=0``).

Floors (issue 5): band and matched per-point scatter and centre scatter
>= 1.8x smaller than the square's, reported sigma within 15 % of the scatter.

``--clipped-levels`` tries a proposed change to the grey levels' estimate
(:func:`clipped_blob_levels`: the median and MAD of 8-bit pixels are whole
numbers of DN; the MAD is 1.5x the face's true sd on ccd_1990 frames), for
every window alike.

Measured (20 area draws, 4 rendered draws; scatter px square / band /
matched): area 0.0095 / 0.0042 / 0.0030 (2.3x, 3.1x), centre 0.0041 / 0.0021
/ 0.0014 (2.0x, 2.8x); rendered 0.0092 / 0.0041 / 0.0030 (2.3x, 3.1x),
centre 0.0042 / 0.0020 / 0.0015 (2.1x, 2.8x); time per hole 25-40 / 60-90 /
75-110 ms. Scatter / sigma 0.75-0.88 for every window: the levels' median and
MAD of 8-bit pixels (above); with ``--clipped-levels`` 1.02 / 0.95-0.97 /
0.91 (matched: the pixel variance interpolated linearly in the level
overstates a half-covered pixel's PRNU, which is quadratic in it). The
rendered set's fixed error (0.0056-0.0058 px, every window alike once the
levels are unbiased) is the 64 spp renders' sampling noise on the pixels
the boundary crosses (their radiance is a multiple of 1/64; every other
pixel is exactly 0 or 1), the same in every draw.

Prints the table and writes bench/results/bench_edges_band.json (atomically;
a ``--clipped-levels`` run goes into the same file, under
``clipped_levels_run``).
Run: nice -n 5 .venv/bin/python bench/bench_edges_band.py [--draws 20] [--rendered-draws 4] [--clipped-levels]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import render
import estimate.edges.moment.detector as moment_detector
from estimate import Conic, EstimateError, detect_holes, fit_ellipse, subpixel_edges
from estimate.edges.levels import Levels, band_pixels
from estimate.edges.levels import blob_levels as _BLOB_LEVELS
from estimate.edges.moment.area import window_ellipse_area
from experiments.store import atomic_write_text
from experiments.versions import run_record
from _calib_renders import draw_sensor  # the fixed pattern redrawn per draw, as bench_calib

ROOT = Path(__file__).resolve().parents[1]

WINDOWS = ("square", "band", "matched")
RESULTS = ROOT / "bench" / "results" / "bench_edges_band.json"
TILTS_AREA = (10.0, 30.0, 50.0)
RENDERED_VIEWS = (0, 4, 8)


def _normal_errors(xy, normals, tree, boundary):
    """Offset (px) of edge points from a dense truth boundary along their
    normals: the nearest boundary vertex (0.1 px apart or closer) projected."""
    _, i = tree.query(xy)
    return np.sum((xy - boundary[i]) * normals, axis=1)


def _hole(image, coarse, window, tree, boundary, hole):
    t = time.perf_counter()
    e = subpixel_edges(image, coarse, window=window, blur_px=0.0)
    dt = time.perf_counter() - t
    err = _normal_errors(e.xy, e.normals, tree, boundary)
    centre = np.asarray(fit_ellipse(e.xy).ellipse[:2])
    # A point's place on the boundary, in ~1 px bins of arc: the same window
    # in every draw (the passes' refitted ellipse may move a window by a pixel).
    c = boundary.mean(axis=0)
    radius = np.mean(np.linalg.norm(boundary - c, axis=1))
    bins = np.rint(np.arctan2(*(e.xy - c).T[::-1]) * radius).astype(int)
    return dict(err=err, sigma=np.asarray(e.sigma_px), centre=centre, bins=bins, hole=hole,
                gain=float(np.mean(np.abs(e.common_gain_px[:, 0]))), seconds=dt)


def _noise_and_bias(rows):
    """Per-point scatter over the draws (pooled sd of each (hole, arc bin)'s
    errors about their mean) and the RMS of those means (the fixed error:
    the render's and the truth's, the same in every draw)."""
    groups = {}
    for r in rows:
        for b, x in zip(r["bins"], r["err"]):
            groups.setdefault((r["hole"], int(b)), []).append(x)
    multi = [np.asarray(g) for g in groups.values() if len(g) > 1]
    dof = sum(len(g) - 1 for g in multi)
    var = sum(float(np.sum((g - g.mean()) ** 2)) for g in multi) / dof
    means = np.array([g.mean() for g in multi])
    n = np.array([len(g) for g in multi])
    return float(np.sqrt(var)), float(np.sqrt(max(np.mean(means**2 - var / n), 0.0)))


def _summary(rows, centre_mode):
    err = np.concatenate([r["err"] for r in rows])
    sig = np.concatenate([r["sigma"] for r in rows])
    scatter, bias = _noise_and_bias(rows)
    out = {"points": int(len(err)), "rms_px": float(np.sqrt(np.mean(err**2))), "scatter_px": scatter,
           "fixed_rms_px": bias, "sigma_rms_px": float(np.sqrt(np.mean(sig**2))),
           "gain_in": float(np.mean([r["gain"] for r in rows])),
           "ms_per_hole": float(1e3 * np.mean([r["seconds"] for r in rows]))}
    out["scatter_over_sigma"] = out["scatter_px"] / out["sigma_rms_px"]
    if centre_mode == "truth":
        c = np.array([r["centre"] - r["truth_centre"] for r in rows])
        out["centre_rms_px"] = float(np.sqrt(np.mean(np.sum(c**2, axis=1))))
    else:  # pooled sd about each hole's mean over the draws (2 coordinates)
        by = {}
        for r in rows:
            by.setdefault(r["hole"], []).append(r["centre"])
        dev = np.concatenate([np.asarray(v) - np.mean(v, axis=0) for v in by.values() if len(v) > 1])
        dof = sum(len(v) - 1 for v in by.values() if len(v) > 1)
        out["centre_rms_px"] = float(np.sqrt(np.sum(dev**2) / dof))
    return out


def area_set(n_draws: int) -> dict:
    """Area-sampled ellipses with the ccd_1990 sensor."""
    sensor = render.sensor_preset("ccd_1990")
    rows = {w: [] for w in WINDOWS}
    for tilt in TILTS_AREA:
        a, b = 30.0, 30.0 * np.cos(np.deg2rad(tilt))
        cu, cv = 60.37, 55.81
        conic = Conic.from_ellipse(cu, cv, a, b, 0.5)
        v, u = np.mgrid[0:112, 0:122]
        cover = window_ellipse_area(conic, np.column_stack([u.ravel(), v.ravel()]), 0).reshape(v.shape)
        radiance = np.clip(cover, 0.0, 1.0)  # rounding leaves -1e-17 outside
        boundary = conic.boundary_points(4000)
        tree = cKDTree(boundary)
        for k in range(n_draws):
            img = render.apply_sensor(radiance, draw_sensor(sensor, k), 1000 + k).astype(np.float64)
            coarse = detect_holes(img, expected_count=1).blobs[0]
            for w in WINDOWS:
                r = _hole(img, coarse, w, tree, boundary, tilt)
                r["truth_centre"] = np.array([cu, cv])
                rows[w].append(r)
    return {w: _summary(rows[w], "truth") for w in WINDOWS}


def rendered_set_rows(n_draws: int) -> dict:
    """The thin plate's rendered views with sensor-noise draws."""
    from _calib_render_set import rendered_set

    views = rendered_set(0.0, 10, 64, 5)
    rows = {w: [] for w in WINDOWS}
    for vi in RENDERED_VIEWS:
        view = views[vi]
        truth = render.frame_truth(view.scene, n_points=2000)
        bounds = [h.front_boundary_px for h in truth.holes]
        centres = np.array([b.mean(axis=0) for b in bounds])
        trees = [cKDTree(b) for b in bounds]
        for k in range(n_draws):
            img = render.apply_sensor(view.radiance, draw_sensor(view.scene.sensor, k),
                                      7000 + 100 * vi + k).astype(np.float64)
            det = detect_holes(img, expected_count=len(bounds))
            for blob in det.blobs:
                j = int(np.argmin(np.linalg.norm(centres - blob.centroid, axis=1)))
                for w in WINDOWS:
                    try:
                        r = _hole(img, blob, w, trees[j], bounds[j], (vi, j))
                    except EstimateError:
                        continue
                    rows[w].append(r)
    return {w: _summary(rows[w], "draws") for w in WINDOWS}


def _print(name, summ):
    print(f"\n{name}")
    print(f"{'window':8s} {'points':>7s} {'rms px':>7s} {'fixed':>7s} {'scatter':>8s} {'sigma':>7s} {'sc/sig':>7s}"
          f" {'centre px':>9s} {'x sq pts':>8s} {'x sq ctr':>8s} {'|g_in|':>7s} {'ms/hole':>7s}")
    sq = summ["square"]
    for w, s in summ.items():
        s["gain_points"] = sq["scatter_px"] / s["scatter_px"]
        s["gain_centre"] = sq["centre_rms_px"] / s["centre_rms_px"]
        print(f"{w:8s} {s['points']:7d} {s['rms_px']:7.4f} {s['fixed_rms_px']:7.4f} {s['scatter_px']:8.4f}"
              f" {s['sigma_rms_px']:7.4f} {s['scatter_over_sigma']:7.3f} {s['centre_rms_px']:9.4f}"
              f" {s['gain_points']:8.2f} {s['gain_centre']:8.2f} {s['gain_in']:7.4f} {s['ms_per_hole']:7.0f}")


def clipped_blob_levels(image, conic, inner_px, outer_px):
    """``estimate.edges.levels.blob_levels`` with the levels and noise sds as the
    mean and std of the pixels within 5 robust sds of the median (the MAD's,
    at least the data's quantisation step: a neighbouring hole's light in
    the outer band stays out) instead of the median and 1.4826 MAD: on 8-bit
    images both are whole numbers of DN, so the ccd_1990 face's 0.98 DN sd
    reads 1.48 DN, the back light's 2.4 DN reads 1.48 or 2.97, and the levels
    are off by up to 0.5 DN, the same in every draw (a proposed change to
    estimate/edges/levels.py, tried here)."""
    lv = _BLOB_LEVELS(image, conic, inner_px, outer_px)  # its checks and counts
    kept = []
    for x in band_pixels(image, conic, inner_px, outer_px):
        med = np.median(x)
        steps = np.diff(np.unique(x))
        step = float(steps.min()) if steps.size else 0.0
        scale = max(1.4826 * float(np.median(np.abs(x - med))), step)
        kept.append(x[np.abs(x - med) <= 5.0 * scale])
    ins, out = kept
    return Levels(float(np.mean(ins)), float(np.mean(out)), float(np.std(ins)), float(np.std(out)),
                  lv.n_inside, lv.n_outside)


def floors(results: dict) -> dict:
    out = {}
    for name, summ in results.items():
        for w in ("band", "matched"):
            s = summ[w]
            out[f"{name}/{w}"] = {"points_1.8x": s["gain_points"] >= 1.8, "centre_1.8x": s["gain_centre"] >= 1.8,
                                  "sigma_within_15pct": abs(s["scatter_over_sigma"] - 1) <= 0.15}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=20, help="sensor draws per area-sampled ellipse")
    ap.add_argument("--rendered-draws", type=int, default=4, help="sensor draws per rendered view (0: skip)")
    ap.add_argument("--clipped-levels", action="store_true",
                    help="the levels' noise sds from sigma-clipped std, not MAD (see clipped_blob_levels)")
    args = ap.parse_args()
    if args.clipped_levels:
        moment_detector.blob_levels = clipped_blob_levels
    if args.draws < 1 or args.rendered_draws == 1 or args.rendered_draws < 0:
        ap.error("--draws must be >= 1 and --rendered-draws 0 or >= 2 (the centre's scatter is over draws)")
    t0 = time.perf_counter()
    results = {"area": area_set(args.draws)}
    _print(f"area-sampled ellipses, a = 30 px, tilts {TILTS_AREA} deg, {args.draws} draws each (centre: RMS vs truth)",
           results["area"])
    if args.rendered_draws > 0:
        results["rendered"] = rendered_set_rows(args.rendered_draws)
        _print(f"rendered thin plate, views {RENDERED_VIEWS}, {args.rendered_draws} draws"
               " (centre: pooled sd over draws)", results["rendered"])
    fl = floors(results)
    print("\nfloors:", json.dumps(fl))
    payload = {"clipped_levels": args.clipped_levels, "draws": args.draws, "rendered_draws": args.rendered_draws,
               "results": results, "floors": fl, "seconds": time.perf_counter() - t0}
    # one file: a --clipped-levels run is kept beside the default one, under its own key
    doc = json.loads(RESULTS.read_text()) if RESULTS.is_file() else {}
    payload["run"] = run_record()
    if args.clipped_levels:
        doc["clipped_levels_run"] = payload
    else:
        doc = {**payload, **({"clipped_levels_run": doc["clipped_levels_run"]} if "clipped_levels_run" in doc else {})}
    atomic_write_text(RESULTS, json.dumps(doc, indent=1))
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
