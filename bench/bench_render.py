"""Benchmark of render/: speed against Mitsuba's own sensor, edge accuracy of
the ground truth, and photon transfer of the sensor presets.

Prints tables and writes bench/results/bench_render.json.
``--quick`` uses fewer spp levels for the timing (the edge and PTC parts are
the same), for development.
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from pathlib import Path

import numpy as np

import render
from experiments.store import atomic_write_text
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
    """EMVA 1288 photon transfer: temporal variance of flat-field pairs vs mean."""
    sensor = render.sensor_preset(preset)
    shape = (480, 640)
    levels = np.linspace(0.0, 0.9, 10)  # radiance 1 = 75 % of saturation in both presets
    mean, var = [], []
    for i, L in enumerate(levels):
        a = render.apply_sensor(np.full(shape, L), sensor, seed=2 * i).astype(float)
        b = render.apply_sensor(np.full(shape, L), sensor, seed=2 * i + 1).astype(float)
        mean.append(0.5 * (a.mean() + b.mean()))
        var.append(0.5 * np.var(a - b))
    mean, var = np.array(mean), np.array(var)
    mu = mean - mean[0]
    K, intercept = np.polyfit(mu[1:], var[1:], 1)  # eq. (6): var = K^2 sd^2 + 1/12 + K mu
    sigma_d = np.sqrt(var[0] - 1.0 / 12.0) / K
    out = {"preset": preset, "K_true": sensor.system_gain_dn_per_e, "K_measured": float(K),
           "K_rel_err": float(K / sensor.system_gain_dn_per_e - 1), "sigma_d_true_e": sensor.dark_noise_e,
           "sigma_d_measured_e": float(sigma_d), "sigma_d_rel_err": float(sigma_d / sensor.dark_noise_e - 1)}
    print(f"{preset:12s} K {K:.5f} (true {sensor.system_gain_dn_per_e:.5f}, {100 * out['K_rel_err']:+.2f} %)  "
          f"sigma_d {sigma_d:.2f} e- (true {sensor.dark_noise_e}, {100 * out['sigma_d_rel_err']:+.2f} %)")
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--timing-only", action="store_true",
                    help="re-measure the timing table only, keeping the stored edge and PTC results")
    args = ap.parse_args()
    path = Path(__file__).parent / "results" / "bench_render.json"
    timing_spp = (16, 64) if args.quick else (16, 64, 256)
    edge_spp = (16, 64, 256)
    print("== seconds per 640x480 frame (default scene, llvm_ad_mono) ==")
    t = timing(timing_spp)
    if args.timing_only:
        out = json.loads(path.read_text())
        out.update({"timing": t, "quick": args.quick, "peak_rss_gib": peak_rss_gib()})
        _write(path, out)
        return
    print("== edge accuracy of the truth (320x240, fx 950 px, noise-free radiance) ==")
    e = edge_accuracy(edge_spp)
    print("== photon transfer (640x480 flat fields, 10 levels) ==")
    p = [photon_transfer(n) for n in render.SENSOR_PRESETS]
    out = {"quick": args.quick, "timing": t, "edge_accuracy": e, "photon_transfer": p,
           "peak_rss_gib": peak_rss_gib()}
    _write(path, out)


def _write(path: Path, out: dict) -> None:
    atomic_write_text(path, json.dumps(out, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
