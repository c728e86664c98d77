"""The chain's grey levels against the sensor's black level, gain and noise.

The edge detectors take each hole's inside and outside grey levels from
bands of its pixels (``estimate.edges.levels``); on an 8-bit frame with
sub-DN dark noise a median of those pixels snaps to a whole DN while the
edge model needs the pixels' mean, so a black level a quarter DN off a
whole number moved every edge ~0.01 px outward (thin plate: -0.34 to -0.43
mm of depth). This bench sweeps the black level over one DN (offsets
0, 0.25, 0.5, 0.75 DN added to each sensor's own) on several cameras and
checks that no offset moves the depth or widens the per-hole scatter.

Geometries: ``render.default_scene`` (6 x 5 holes of 25 mm, 864 mm,
640 x 480, k1 = -0.15), plates of 0 and 6 mm, tilts 20 and 45 deg, at
fx = fy = 1500 px and 1900 px; the noise-free radiance of each is rendered
once (cached under ``.cache/bench_levels``) and digitised by each sensor
many times (``render.apply_sensor``, one seed per draw).

Sensors (each with its optics):

* ``issue8`` (fx 1500): 8 bits, dark noise 0.6 DN, black level 8 DN, the
  open hole at ~212 DN (the report's camera; its black level 8.255 DN is
  offset 0.255);
* ``issue8_lowgain`` (fx 1900): the same at 0.6 x the gain (the hole at
  ~130 DN; dark noise 0.36 DN: the quantisation then dominates);
* ``ccd_1990`` (fx 1900): the project's default camera (8 bits, black
  level 10 DN, ~0.8 DN dark noise, 0.5 DN DSNU);
* ``imx264_alvium`` (fx 1500): a 12-bit data-sheet preset (black level
  9.62 DN).

Per sensor, geometry and offset, over the holes of ``--seeds`` draws: the
mean depth error (mm; floor +-0.1), RMS/CRB of the normal and the depth
(floor 1.3; the bound for the frame's whole edge noise, the detector's
per-point sigma and the renderer's own sampling noise measured from a
second render (:func:`render_noise_px`), in quadrature; the detector-only
ratios beside them), and the per-hole scatter (the sd of the depth errors about
each frame's mean, mm) and its ratio to the offset-0 scatter (floor: no
offset widens it by more than 1.3x).

Prints the table and writes bench/results/bench_levels.json (atomically,
after every row; ``--resume`` keeps the rows already written).
Run: nice -n 10 .venv/bin/python bench/bench_levels.py [--seeds 3] [--detectors moment gradient] [--quick]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import render
from bench_render import run_record
from estimate import EstimateError, measure
from experiments.store import atomic_write_text

ROOT = Path(__file__).resolve().parents[1]

RESULTS = ROOT / "bench" / "results" / "bench_levels.json"
CACHE = ROOT / ".cache" / "bench_levels"
OFFSETS_DN = (0.0, 0.25, 0.5, 0.75)
SPP = 64
RENDER_SEED = 1
#: Floors of the issue: |mean depth error| <= 0.1 mm, RMS/CRB <= 1.3, scatter <= 1.3x the offset-0 scatter.
FLOOR_DEPTH_MM, FLOOR_RATIO, FLOOR_SCATTER = 0.1, 1.3, 1.3


def issue_sensor(gain_factor: float = 1.0) -> render.SensorModel:
    """The report's 8-bit camera: the open hole (radiance 1) at ~212 DN over a
    black level of 8 DN, 0.6 DN of dark noise, small DSNU and PRNU; with
    ``gain_factor`` the system gain (and so the dark noise in DN) scaled."""
    k = 204.3 / 18000.0 * gain_factor  # DN per electron: 18000 e- at radiance 1
    return render.SensorModel(preset="custom", bits=8, quantum_efficiency=0.6, photons_per_radiance=18000.0 / 0.6,
                              saturation_capacity_e=24000.0, system_gain_dn_per_e=k,
                              dark_noise_e=0.6 / (204.3 / 18000.0), dsnu_e=0.15 / (204.3 / 18000.0), prnu=0.004,
                              black_level_dn=8.0, fixed_pattern_seed=8255)


SENSORS = {
    "issue8": (lambda: issue_sensor(1.0), 1500.0),
    "issue8_lowgain": (lambda: issue_sensor(0.6), 1900.0),
    "ccd_1990": (lambda: render.sensor_preset("ccd_1990"), 1900.0),
    "imx264_alvium": (lambda: render.sensor_preset("imx264_alvium"), 1500.0),
}


def geometry(thickness: float, tilt: float, fx: float):
    """The scene of one geometry (its sensor is replaced per draw)."""
    scene = render.default_scene(tilt_deg=tilt, thickness_mm=thickness)
    return replace(scene, camera=replace(scene.camera, fx=fx, fy=fx))


def radiance(scene, key: str, seed: int = RENDER_SEED) -> np.ndarray:
    """The scene's noise-free radiance, rendered once and cached."""
    path = CACHE / f"{key}_spp{SPP}_seed{seed}.npy"
    if path.exists():
        return np.load(path)
    rad, _ = render.render_radiance(scene, SPP, seed)
    CACHE.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npy")
    np.save(tmp, rad)
    tmp.replace(path)
    return rad


def render_noise_px(scene, key: str, detector: str) -> float:
    """The renderer's sampling noise in the detector's edge points (px): the
    chain on the noise-free radiance of two renders (sampler seeds
    ``RENDER_SEED`` and the next); the points of the same window differ by
    the two renders' noise, so their RMS distance over sqrt(2) is one
    render's. Monte Carlo pixel noise sits on the edge pixels, where the
    detector's noise estimate (from the grey levels' spread) cannot see it;
    the radiance is rendered once per geometry, so it is the same in every
    sensor draw: a fixed error per hole that the bound must count."""
    pts = []
    for seed in (RENDER_SEED, RENDER_SEED + 1):
        ms = measure(radiance(scene, key, seed), scene.camera.intrinsics, scene.plate, detector=detector)
        pts.append(np.concatenate([m.edges.xy for m in ms]))
    gap, _ = cKDTree(pts[1]).query(pts[0])
    same = gap < 0.1
    return float(np.sqrt(np.mean(gap[same] ** 2) / 2))


def hole_errors(image, scene, truth, detector, render_sigma_px: float = 0.0):
    """Per measured (unrejected) hole: depth error (mm), normal error (deg),
    their CRBs for the frame's whole edge noise (the detector's per-point
    sigma and the renderer's ``render_sigma_px`` in quadrature: the CRBs
    scale with the per-point sd), and the CRBs of the detector's sigma alone."""
    ms = measure(image, scene.camera.intrinsics, scene.plate, detector=detector)
    rows = []
    for m in ms:
        if m.selected is None or m.rejected is not None:
            continue
        h = truth.hole(*m.hole)
        ang = np.rad2deg(np.arccos(np.clip(m.selected.normal @ h.front.normal, -1, 1)))
        k = np.sqrt(1.0 + (render_sigma_px / m.sigma_px) ** 2)
        rows.append((m.selected.center[2] - h.front.center[2], ang, k * m.sigma_depth_mm, k * m.sigma_normal_deg,
                     m.sigma_depth_mm, m.sigma_normal_deg))
    return np.array(rows)


def summarise(per_frame: list[np.ndarray]) -> dict:
    allr = np.concatenate(per_frame)
    dz, ang, cz, cn, cz0, cn0 = allr.T
    scatter = np.sqrt(np.mean(np.concatenate([(f[:, 0] - f[:, 0].mean()) ** 2 for f in per_frame])))
    return {"n": len(allr), "depth_mean_mm": float(dz.mean()), "depth_rms_mm": float(np.sqrt(np.mean(dz**2))),
            "scatter_mm": float(scatter),
            "ratio_depth": float(np.sqrt(np.mean(dz**2)) / np.sqrt(np.mean(cz**2))),
            "ratio_normal": float(np.sqrt(np.mean(ang**2)) / np.sqrt(np.mean(cn**2))),
            "ratio_depth_sensor_only": float(np.sqrt(np.mean(dz**2)) / np.sqrt(np.mean(cz0**2))),
            "ratio_normal_sensor_only": float(np.sqrt(np.mean(ang**2)) / np.sqrt(np.mean(cn0**2))),
            "normal_median_deg": float(np.median(ang))}


def floors(rows: list[dict]) -> dict:
    bad = []
    for r in rows:
        if "error" in r:
            bad.append(f"{r['key']}: {r['error']}")
            continue
        why = []
        if abs(r["depth_mean_mm"]) > FLOOR_DEPTH_MM:
            why.append(f"mean dz {r['depth_mean_mm']:+.3f}")
        if max(r["ratio_depth"], r["ratio_normal"]) > FLOOR_RATIO:
            why.append(f"RMS/CRB {max(r['ratio_depth'], r['ratio_normal']):.2f}")
        if r.get("scatter_vs_offset0", 1.0) > FLOOR_SCATTER:
            why.append(f"scatter x{r['scatter_vs_offset0']:.2f}")
        if why:
            bad.append(f"{r['key']}: " + ", ".join(why))
    return {"depth_within_0.1mm": not any("mean dz" in b for b in bad),
            "ratio_within_1.3": not any("RMS/CRB" in b for b in bad),
            "scatter_within_1.3x": not any("scatter" in b for b in bad),
            "errors": not any(": " in b and "Error" in b for b in bad), "failing": bad}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3, help="sensor draws per sensor, geometry and offset")
    ap.add_argument("--detectors", nargs="+", default=["moment", "gradient"])
    ap.add_argument("--sensors", nargs="+", default=list(SENSORS))
    ap.add_argument("--thickness", type=float, nargs="+", default=[0.0, 6.0])
    ap.add_argument("--tilts", type=float, nargs="+", default=[20.0, 45.0])
    ap.add_argument("--offsets", type=float, nargs="+", default=list(OFFSETS_DN))
    ap.add_argument("--quick", action="store_true", help="the issue's camera, thin plate, 20 deg, moment, 2 seeds")
    ap.add_argument("--resume", action="store_true", help="keep the rows of --out already written")
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args(argv)
    if args.quick:
        args.sensors, args.thickness, args.tilts, args.detectors, args.seeds = ["issue8"], [0.0], [20.0], ["moment"], 2
    done = {}
    if args.resume and Path(args.out).exists():
        done = {r["key"]: r for r in json.loads(Path(args.out).read_text())["results"]}
    rows = []
    print(f"{'sensor':<15} {'t':>2} {'tilt':>4} {'fx':>5} {'det':<8} {'offset':>6} {'black':>7} {'n':>4} "
          f"{'dz mean':>8} {'scatter':>7} {'x off0':>6} {'RMS/CRB z':>9} {'n':>5} {'nrm med':>7} {'s':>5}")
    t_all = time.perf_counter()
    for name in args.sensors:
        make, fx = SENSORS[name]
        base = make()
        for thickness in args.thickness:
            for tilt in args.tilts:
                scene = geometry(thickness, tilt, fx)
                rad = radiance(scene, f"t{thickness:g}_tilt{tilt:g}_fx{fx:g}")
                truth = render.frame_truth(scene)
                for det in args.detectors:
                    scatter0 = None
                    geo = f"t{thickness:g}_tilt{tilt:g}_fx{fx:g}"
                    extra = render_noise_px(scene, geo, det)
                    for off in args.offsets:
                        key = f"{name}/t{thickness:g}/tilt{tilt:g}/fx{fx:g}/{det}/off{off:g}"
                        if key in done:
                            r = done[key]
                        else:
                            sensor = replace(base, black_level_dn=base.black_level_dn + off)
                            t0 = time.process_time()
                            try:
                                per = [hole_errors(render.apply_sensor(rad, sensor, 100 + s), scene, truth, det,
                                                   extra) for s in range(args.seeds)]
                                r = summarise(per)
                                r["render_sigma_px"] = extra
                            except EstimateError as exc:
                                r = {"error": f"{type(exc).__name__}: {exc}"}
                            r.update(key=key, sensor=name, thickness_mm=thickness, tilt_deg=tilt, fx=fx,
                                     detector=det, offset_dn=off, black_level_dn=sensor.black_level_dn,
                                     bits=sensor.bits, seeds=args.seeds,
                                     cpu_s_per_frame=(time.process_time() - t0) / args.seeds)
                        if "error" not in r:
                            if scatter0 is None:
                                scatter0 = r["scatter_mm"]
                            r["scatter_vs_offset0"] = r["scatter_mm"] / scatter0
                        rows.append(r)
                        if "error" in r:
                            print(f"{name:<15} {thickness:2g} {tilt:4g} {fx:5g} {det:<8} {off:6.2f} failed: {r['error']}")
                        else:
                            print(f"{name:<15} {thickness:2g} {tilt:4g} {fx:5g} {det:<8} {off:6.2f} "
                                  f"{r['black_level_dn']:7.3f} {r['n']:4d} {r['depth_mean_mm']:+8.3f} "
                                  f"{r['scatter_mm']:7.3f} {r['scatter_vs_offset0']:6.2f} {r['ratio_depth']:9.2f} "
                                  f"{r['ratio_normal']:5.2f} {r['normal_median_deg']:7.3f} "
                                  f"{r['cpu_s_per_frame']:5.1f}", flush=True)
                        payload = {"run": run_record(), "spp": SPP, "offsets_dn": args.offsets, "results": rows,
                                   "floors": floors(rows)}
                        atomic_write_text(args.out, json.dumps(payload, indent=1))
    fl = floors(rows)
    print("floors:", json.dumps(fl, indent=1))
    print(f"{time.perf_counter() - t_all:.0f} s; wrote {args.out}")


if __name__ == "__main__":
    main()
