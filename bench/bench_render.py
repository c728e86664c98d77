"""Benchmark of render/: speed against Mitsuba's own sensor, edge accuracy of
the ground truth, and photon transfer of every sensor preset.

Photon transfer (EMVA 1288 4.0 Linear, eq. 6): pairs of 640 x 480 flat fields
at 10 levels from dark to 67.5 % of saturation; the temporal variance (half
the variance of a pair's difference) against the mean, fitted by a line whose
slope is the system gain K; the dark noise from the dark pair,
``sigma_d = sqrt(sigma_y.dark^2 - 1/12) / K``; the dark mean against the black
level. Each recovered value is reported with its standard error (from the
fit's covariance, and sqrt(2 / n) for a variance of n pixels), the bound a
perfect model reaches on this sample.

Prints tables and writes bench/results/bench_render.json with the software
versions, the machine (cores, CPU model) and the command line.
``--quick`` uses fewer spp levels for the timing (the edge and PTC parts are
the same), for development; ``--timing-only`` / ``--ptc-only`` re-measure one
part and keep the stored others (``measured`` in the JSON says which parts
this run measured).
Run: nice -n 10 .venv/bin/python bench/bench_render.py
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import time
from pathlib import Path

import numpy as np

import render
from experiments import atomic_write_text, run_record
from render.edge_check import edge_offsets_px


def peak_rss_gib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def timing(spps) -> list[dict]:
    scene = render.default_scene(distortion=(0.0,))  # the peer sensor has no distortion
    render.render_radiance(scene, spp=1, seed=0)  # warm up: kernels, plugin registration
    render.render_radiance(scene, spp=1, seed=0, peer=True)
    rows = []
    for spp in spps:
        # interleaved repeats, best of each: on a shared machine the minimum is
        # the least disturbed measurement of either sensor
        t = {"custom": np.inf, "perspective": np.inf}
        for _ in range(3 if spp <= 64 else 2):
            for name, peer in (("custom", False), ("perspective", True)):
                t0 = time.perf_counter()
                render.render_radiance(scene, spp=spp, seed=1, peer=peer)
                t[name] = min(t[name], time.perf_counter() - t0)
        rows.append({"spp": spp, "custom_s": t["custom"], "perspective_s": t["perspective"],
                     "ratio": t["custom"] / t["perspective"], "peak_rss_gib": peak_rss_gib()})
        print(f"{spp:5d} spp  custom {t['custom']:7.2f} s  perspective {t['perspective']:7.2f} s  "
              f"ratio {t['custom'] / t['perspective']:5.3f}  peak RSS {peak_rss_gib():5.2f} GiB", flush=True)
    return rows


def _edge_scene(tilt, dist, thickness):
    s = render.default_scene(tilt_deg=tilt, thickness_mm=thickness, distortion=dist)
    s = s.with_plate(wall_reflectance=0.0).with_camera(width=320, height=240, cx=159.5, cy=119.5, fx=950.0, fy=950.0)
    return s


def edge_accuracy(spps) -> list[dict]:
    rows = []
    cases = [("thin face-on", 0.0, (0.0,), 0.0), ("thin face-on k1", 0.0, (-0.15,), 0.0),
             ("thin 45deg", 45.0, (0.0,), 0.0), ("thin 45deg k1", 45.0, (-0.15,), 0.0),
             ("6mm 25deg aperture k1", 25.0, (-0.15,), 6.0)]
    for name, tilt, dist, thick in cases:
        s = _edge_scene(tilt, dist, thick)
        truth = render.frame_truth(s)
        for spp in spps:
            radiance, info = render.render_radiance(s, spp=spp, seed=7)
            offs = np.concatenate([edge_offsets_px(radiance / s.light.back_radiance, h.aperture_boundary_px)
                                   for h in truth.holes])
            offs = offs[np.isfinite(offs)]
            r = {"case": name, "tilt_deg": tilt, "k1": dist[0], "thickness_mm": thick, "spp": spp,
                 "rms_px": float(np.sqrt(np.mean(offs**2))), "mean_px": float(np.mean(offs)),
                 "max_abs_px": float(np.max(np.abs(offs))), "arcs": int(len(offs)),
                 "polygon_sides": info["polygon_sides"], "polygon_error_px": info["polygon_error_px"]}
            rows.append(r)
            print(f"{name:24s} {spp:4d} spp  rms {r['rms_px']:.4f} px  mean {r['mean_px']:+.4f}  "
                  f"max {r['max_abs_px']:.4f}  ({r['arcs']} arcs, polygon err {r['polygon_error_px']:.2e} px)",
                  flush=True)
    return rows


def photon_transfer(preset: str) -> dict:
    """EMVA 1288 photon transfer of one preset (see the module docstring)."""
    sensor = render.sensor_preset(preset)
    shape = (480, 640)
    n = shape[0] * shape[1]
    levels = np.linspace(0.0, 0.9, 10)  # radiance 1 = 75 % of saturation in every preset
    mean, var = [], []
    for i, L in enumerate(levels):
        a = render.apply_sensor(np.full(shape, L), sensor, seed=2 * i).astype(float)
        b = render.apply_sensor(np.full(shape, L), sensor, seed=2 * i + 1).astype(float)
        mean.append(0.5 * (a.mean() + b.mean()))
        var.append(0.5 * np.var(a - b))
    mean, var = np.array(mean), np.array(var)
    mu = mean - mean[0]
    (K, intercept), cov = np.polyfit(mu[1:], var[1:], 1, cov=True)  # eq. (6): var = K^2 sd^2 + 1/12 + K mu
    se_K = math.sqrt(cov[0, 0])
    v0 = var[0]
    sigma_d = math.sqrt(v0 - 1.0 / 12.0) / K
    se_v0 = v0 * math.sqrt(2.0 / (n - 1))
    se_d = sigma_d * math.hypot(0.5 * se_v0 / (v0 - 1.0 / 12.0), se_K / K)
    true_d = sensor.temporal_dark_noise_e
    out = {"preset": preset, "bits": sensor.bits,
           "K_true": sensor.system_gain_dn_per_e, "K_measured": float(K), "K_se": se_K,
           "K_rel_err": float(K / sensor.system_gain_dn_per_e - 1), "K_err_over_se": float(
               (K - sensor.system_gain_dn_per_e) / se_K),
           "sigma_d_true_e": true_d, "sigma_d_measured_e": sigma_d, "sigma_d_se_e": se_d,
           "sigma_d_rel_err": sigma_d / true_d - 1, "sigma_d_err_over_se": (sigma_d - true_d) / se_d,
           "sigma_d_true_dn": true_d * sensor.system_gain_dn_per_e,
           "black_level_true_dn": sensor.black_level_dn, "dark_mean_dn": float(mean[0]),
           "dark_mean_err_dn": float(mean[0] - sensor.black_level_dn), "pixels_per_frame": n, "levels": len(levels)}
    print(f"{preset:16s} {sensor.bits:3d}  K {K:.5f} (set {sensor.system_gain_dn_per_e:.5f}, "
          f"{100 * out['K_rel_err']:+.2f} % = {out['K_err_over_se']:+.1f} se)  sigma_d {sigma_d:6.2f} e- "
          f"(set {true_d:6.2f}, {100 * out['sigma_d_rel_err']:+.2f} % = {out['sigma_d_err_over_se']:+.1f} se)  "
          f"dark mean {mean[0]:8.3f} DN (black level {sensor.black_level_dn:8.3f})", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--timing-only", action="store_true",
                    help="re-measure the timing table only, keeping the stored edge and PTC results")
    ap.add_argument("--ptc-only", action="store_true",
                    help="re-measure the photon-transfer table only, keeping the stored timing and edge results")
    args = ap.parse_args()
    path = Path(__file__).parent / "results" / "bench_render.json"
    timing_spp = (16, 64) if args.quick else (16, 64, 256)
    edge_spp = (16, 64, 256)
    out = json.loads(path.read_text()) if (args.timing_only or args.ptc_only) and path.exists() else {}
    measured = []
    if not args.ptc_only:
        print("== seconds per 640x480 frame (default scene, llvm_ad_mono) ==")
        out.update({"timing": timing(timing_spp), "quick": args.quick})
        measured.append("timing")
    if not args.ptc_only and not args.timing_only:
        print("== edge accuracy of the truth (320x240, fx 950 px, noise-free radiance) ==")
        out["edge_accuracy"] = edge_accuracy(edge_spp)
        measured.append("edge_accuracy")
    if not args.timing_only:
        print("== photon transfer (640x480 flat-field pairs, 10 levels; se: standard error on this sample) ==")
        out["photon_transfer"] = [photon_transfer(n) for n in render.SENSOR_PRESETS]
        measured.append("photon_transfer")
    out.update({"measured": measured, "run": run_record(), "peak_rss_gib": peak_rss_gib()})
    _write(path, out)


def _write(path: Path, out: dict) -> None:
    atomic_write_text(path, json.dumps(out, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
