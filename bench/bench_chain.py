"""The whole measuring chain on rendered frames of the paper's plate.

Frames: ``render.default_scene`` (6 x 5 holes of 25 mm at 37 mm pitch, 864 mm,
640 x 480, fx = 1900 px, k1 = -0.15, the ccd_1990 sensor), plates of 0 and
6 mm, tilts of 10-60 degrees. Per frame and configuration, per hole against
the truth sidecar: the normal error (deg), the centre error (mm) and the
depth error (z, mm); the Cramer-Rao bounds of the normal and depth for the
frame's measured edge noise (``Measurement.sigma_normal_deg``,
``sigma_depth_mm``: the pose fit's s^2 (J^T J)^-1 with s the detectors'
per-point noise inflated by their correlation) and the ratios of the RMS
errors to the RMS bounds; the plate's common normal from all its holes.

Configurations: ``moment`` and ``gradient`` detectors on the sensor image;
``moment`` without distortion compensation; both detectors on the
noise-free radiance; and the baseline a user would write with OpenCV: Otsu
threshold, ``cv2.findContours``, ``cv2.fitEllipse`` on the undistorted
contour, our closed form and the coplanar selection (for a thick plate the
same single ellipse: what the naive chain does).

Floors (issue 4), with the sensor noise: RMS/CRB <= 1.5 for normal and
depth; at 10-30 deg median normal error <= 0.1 deg and median depth error
<= 0.3 mm per hole, and the plate normal better than the per-hole median.

Frames are cached under ``.cache/circlepose`` (``experiments.frame_cache``),
so a rerun measures the same frames.

Prints the table and writes bench/results/bench_chain.json (atomically; with
``--merge`` keeping the rows of an earlier run that this one does not redo,
so the two thicknesses may run separately).
Run: .venv/bin/python bench/bench_chain.py [--quick] [--thickness 0] [--merge]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np

import render
from estimate import EstimateError, circle_pose, select_coplanar
from estimate import Camera, Conic, Target, measure, plate_normal, undistort_pixels
from experiments.frame_cache import cached_render
from experiments.store import atomic_write_text
from experiments.versions import run_record

ROOT = Path(__file__).resolve().parents[1]

#: Frames are rendered once and read back (``experiments.frame_cache``): the
#: same frames before and after a change of the chain.
FRAME_CACHE = ROOT / ".cache" / "circlepose"


def _angle_deg(a, b):
    return float(np.rad2deg(np.arccos(np.clip(np.dot(a, b), -1.0, 1.0))))


def opencv_baseline(image, K, dist, radius):
    """Otsu + findContours + fitEllipse (+ undistortion of the contour) + closed form."""
    img = np.asarray(image)
    img8 = img if img.dtype == np.uint8 else np.clip(255 * img / img.max(), 0, 255).astype(np.uint8)
    _, mask = cv2.threshold(img8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    contours, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    cands, centres = [], []
    for c in contours:
        if not 20 <= len(c) <= 1500 or c[:, 0, :].min() <= 1 or c[:, 0, 0].max() >= img.shape[1] - 2 or c[:, 0, 1].max() >= img.shape[0] - 2:
            continue
        pts = undistort_pixels(c[:, 0, :].astype(np.float64), K, np.asarray(dist))
        (cu, cv), (w, h), ang = cv2.fitEllipse(pts.astype(np.float32))
        conic = Conic.from_ellipse(cu, cv, w / 2, h / 2, np.deg2rad(ang))
        cands.append(circle_pose(conic, K, radius))
        centres.append(c[:, 0, :].mean(0))
    sel = select_coplanar(cands).circles
    return list(zip(centres, sel))


def _match_truth(truth, centre_px):
    return min(truth.holes, key=lambda h: np.linalg.norm(h.front_boundary_px.mean(0) - centre_px))


def evaluate(frame, scene, config):
    """Per-hole errors and bounds for one configuration."""
    truth = frame.truth
    K, dist = scene.camera.K, scene.camera.distortion
    p = scene.plate
    cam = Camera(K, dist, (scene.camera.width, scene.camera.height))
    plate = Target(p.rows, p.cols, p.pitch_x_mm, p.pitch_y_mm, p.hole_radius_mm, p.thickness_mm)
    image = frame.radiance if config["noise_free"] else frame.image
    t0 = time.perf_counter()
    rows = []
    n_reassigned = n_rejected = 0
    if config["detector"] == "opencv":
        for centre, circ in opencv_baseline(image, K, dist, p.hole_radius_mm):
            h = _match_truth(truth, centre)
            rows.append((h, circ, np.nan, np.nan))
        pn = None
    else:
        ms = measure(image, cam, plate, detector=config["detector"], compensate_distortion=config["compensate"])
        n_reassigned = sum(m.branch_note is not None for m in ms)
        n_rejected = sum(m.rejected is not None for m in ms)
        for m in ms:
            # A rejected hole (its normal disagrees with the plate's even on the
            # plate's branch) is counted, not scored: the chain says not to use it.
            if m.selected is None or m.rejected is not None:
                continue
            rows.append((truth.hole(*m.hole), m.selected, m.sigma_normal_deg, m.sigma_depth_mm))
        pn = plate_normal(ms)
    elapsed = time.perf_counter() - t0
    ang = np.array([_angle_deg(c.normal, h.front.normal) for h, c, _, _ in rows])
    cen = np.array([np.linalg.norm(c.center - h.front.center) for h, c, _, _ in rows])
    dz = np.array([c.center[2] - h.front.center[2] for h, c, _, _ in rows])
    crb_n = np.array([r[2] for r in rows])
    crb_z = np.array([r[3] for r in rows])
    out = {
        "n_holes": len(rows), "n_reassigned": n_reassigned, "n_rejected": n_rejected, "seconds": elapsed,
        "normal_deg_median": float(np.median(ang)), "normal_deg_rms": float(np.sqrt(np.mean(ang**2))),
        "center_mm_median": float(np.median(cen)), "depth_mm_median": float(np.median(np.abs(dz))),
        "depth_mm_rms": float(np.sqrt(np.mean(dz**2))), "depth_mm_mean": float(np.mean(dz)),
        "crb_normal_deg_rms": float(np.sqrt(np.mean(crb_n**2))), "crb_depth_mm_rms": float(np.sqrt(np.mean(crb_z**2))),
    }
    out["ratio_normal"] = out["normal_deg_rms"] / out["crb_normal_deg_rms"]
    out["ratio_depth"] = out["depth_mm_rms"] / out["crb_depth_mm_rms"]
    if pn is not None:
        out["plate_normal_deg"] = _angle_deg(pn.normal, truth.holes[0].front.normal)
        out["plate_normal_crb_deg"] = pn.sigma_deg
    return out


CONFIGS = [
    {"name": "moment", "detector": "moment", "noise_free": False, "compensate": True},
    {"name": "gradient", "detector": "gradient", "noise_free": False, "compensate": True},
    {"name": "moment/no-undistort", "detector": "moment", "noise_free": False, "compensate": False},
    {"name": "moment/noise-free", "detector": "moment", "noise_free": True, "compensate": True},
    {"name": "gradient/noise-free", "detector": "gradient", "noise_free": True, "compensate": True},
    {"name": "opencv", "detector": "opencv", "noise_free": False, "compensate": True},
]


def _floors_of(rs):
    ok_crb = all(r["ratio_normal"] <= 1.5 and r["ratio_depth"] <= 1.5 for r in rs)
    paper = [r for r in rs if r["tilt_deg"] <= 30]
    ok_paper = all(r["normal_deg_median"] <= 0.1 and r["depth_mm_median"] <= 0.3 for r in paper)
    ok_plate = all(r.get("plate_normal_deg", np.inf) < r["normal_deg_median"] for r in paper)
    failing = [f"{r['thickness_mm']:g} mm {r['tilt_deg']:g} deg" for r in rs
               if r["ratio_normal"] > 1.5 or r["ratio_depth"] > 1.5
               or (r["tilt_deg"] <= 30 and (r["normal_deg_median"] > 0.1 or r["depth_mm_median"] > 0.3))]
    return {"rms_within_1.5_crb": ok_crb, "paper_medians": ok_paper, "plate_normal_better": ok_plate,
            "failing": failing}


def floors(results):
    """The issue's floors over the noisy configurations of our chain: for each
    detector over all frames, and for each detector and plate thickness
    (the issue asks for both thicknesses); ``failing`` names the frames
    that miss a floor."""
    out = {}
    for det in ("moment", "gradient"):
        rs = [r for r in results if r["config"] == det and "error" not in r]
        out[det] = _floors_of(rs)
        for t in sorted({r["thickness_mm"] for r in rs}):
            out[f"{det}/{t:g}mm"] = _floors_of([r for r in rs if r["thickness_mm"] == t])
    return out


def _merged(path, results):
    """The rows of an earlier run at ``path`` (if any) that this run did not
    redo (same thickness, tilt and configuration), then this run's."""
    try:
        old = json.loads(Path(path).read_text())["results"]
    except (OSError, ValueError, KeyError):
        return results
    done = {(r["thickness_mm"], r["tilt_deg"], r["config"]) for r in results}
    keep = [r for r in old if (r["thickness_mm"], r["tilt_deg"], r["config"]) not in done]
    return sorted(keep + results, key=lambda r: (r["thickness_mm"], r["tilt_deg"],
                                                 [c["name"] for c in CONFIGS].index(r["config"])))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="tilts 10/30/60, 16 spp, one seed")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "bench_chain.json"))
    ap.add_argument("--spp", type=int, default=None, help="samples per pixel (default 16 quick, 64 full)")
    ap.add_argument("--tilts", type=float, nargs="+", default=None, help="tilts (deg)")
    ap.add_argument("--thickness", type=float, nargs="+", default=[0.0, 6.0], help="plate thicknesses (mm)")
    ap.add_argument("--merge", action="store_true",
                    help="keep the rows of --out that this run does not redo (e.g. one thickness per run)")
    args = ap.parse_args(argv)
    tilts = args.tilts or ((10.0, 30.0, 60.0) if args.quick else (10.0, 20.0, 30.0, 45.0, 60.0))
    spp = args.spp or (16 if args.quick else 64)
    results = []
    print(f"{'t mm':>4} {'tilt':>4} {'config':<20} {'n':>2} {'nrm med':>8} {'nrm rms':>8} {'crb':>7} {'ratio':>5} "
          f"{'dz med':>7} {'dz mean':>7} {'dz rms':>7} {'crb':>6} {'ratio':>5} {'plate':>6} {'s':>5} {'ra':>2} {'rj':>2}")
    for thickness in args.thickness:
        for tilt in tilts:
            scene = render.default_scene(tilt_deg=tilt, thickness_mm=thickness)
            frame = cached_render(scene, spp=spp, seed=1, root=FRAME_CACHE)
            for cfg in CONFIGS:
                try:
                    r = evaluate(frame, scene, cfg)
                except EstimateError as exc:
                    print(f"{thickness:4.0f} {tilt:4.0f} {cfg['name']:<20} failed: {type(exc).__name__}: {exc}")
                    results.append({"thickness_mm": thickness, "tilt_deg": tilt, "config": cfg["name"],
                                    "error": f"{type(exc).__name__}: {exc}"})
                    continue
                r.update(thickness_mm=thickness, tilt_deg=tilt, config=cfg["name"], spp=spp)
                results.append(r)
                print(f"{thickness:4.0f} {tilt:4.0f} {cfg['name']:<20} {r['n_holes']:2d} {r['normal_deg_median']:8.3f} "
                      f"{r['normal_deg_rms']:8.3f} {r['crb_normal_deg_rms']:7.3f} {r['ratio_normal']:5.2f} "
                      f"{r['depth_mm_median']:7.3f} {r['depth_mm_mean']:7.3f} {r['depth_mm_rms']:7.3f} "
                      f"{r['crb_depth_mm_rms']:6.3f} {r['ratio_depth']:5.2f} {r.get('plate_normal_deg', np.nan):6.3f} "
                      f"{r['seconds']:5.1f} {r['n_reassigned']:2d} {r['n_rejected']:2d}", flush=True)
    if args.merge:
        results = _merged(args.out, results)
    ok = floors([r for r in results if "error" not in r])
    print("floors:", json.dumps(ok))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps({"quick": args.quick, "spp": spp, "results": results, "floors": ok,
                                            "run": run_record(argv)},
                                           indent=1))
    print("wrote", args.out)


if __name__ == "__main__":
    main()
