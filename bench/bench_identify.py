"""Benchmark of hole identification: ours against OpenCV's circle-grid finder.

Views: the paper's 6 x 5 plate (0 and 6 mm thick) in ``render.default_scene``
(640 x 480, fx = 1900 px) with k1 = -0.12 or -0.2 (alternate views), aimed
at the grid's centre from 650-900 mm at tilts of 10-65 degrees, the tilt
axis turned every way about the plate normal and the camera rolled every
way about its axis (``_calib_render_set.view_pose``); every hole inside the
image (poses redrawn otherwise, the only filter). Each view is rendered
once (16 spp: identification does not need less render noise) and digitised
by every sensor preset (``render.SENSOR_PRESETS``).

Per image:

* ours: ``estimate.detect_holes`` then ``estimate.identify_grid`` with the
  set-up's hint (``x_axis_px``: the plate's +x at the grid's centre, as a
  user knows it from the set-up); identified when all 30 holes carry their
  true (row, col);
* OpenCV: ``cv2.findCirclesGrid`` (``CALIB_CB_SYMMETRIC_GRID``, with and
  without ``CALIB_CB_CLUSTERING``; the union counts) with a
  ``SimpleBlobDetector`` set for bright blobs (area 50-30000 px, inertia
  ratio >= 0.05 so that 65-degree ellipses pass, convexity >= 0.8), on the
  image scaled to 8 bits; identified when it returns the 30 holes in an order
  that is the grid's own up to one of its symmetries (it has no hint: a half
  turn or a mirror of the labels counts as right).

Prints the table (views identified by each, per tilt band and plate) and
writes bench/results/bench_identify.json with every view's record (pose,
sensor, each method's result and our rejections), the machine and the
command line; stored views are reused when the script is run again (resume).
Run: ``python bench/bench_identify.py [--per-tilt 5] [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np

import estimate
import render
from experiments.store import atomic_write_text

from _calib_render_set import RenderedView, base_scene, cached_radiance, holes_inside, view_pose
from _calib_renders import blob_detector
from bench_render import run_record

ROOT = Path(__file__).resolve().parents[1]

OUT = ROOT / "bench" / "results" / "bench_identify.json"
TILTS = tuple(range(10, 66, 5))
BANDS = ((10, 20), (20, 30), (30, 40), (40, 50), (50, 60), (60, 66))
K1S = (-0.12, -0.2)
SPP = 16
SEED = 11


def to_8bit(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img)
    if img.dtype == np.uint8:
        return img
    return np.clip(np.round(255.0 * img / max(float(img.max()), 1.0)), 0, 255).astype(np.uint8)


def grid_symmetries(rows: int, cols: int) -> list[np.ndarray]:
    """The (row, col) label maps of a rows x cols grid's symmetries that keep
    its shape: identity, half turn, and the two mirrors."""
    rc = np.array([(r, c) for r in range(rows) for c in range(cols)])
    return [rc, (rows - 1, cols - 1) - rc, np.column_stack([rows - 1 - rc[:, 0], rc[:, 1]]),
            np.column_stack([rc[:, 0], cols - 1 - rc[:, 1]])]


def truth_ids_of(points: np.ndarray, truth_centres: np.ndarray, truth_ids: np.ndarray, max_px: float) -> np.ndarray | None:
    """The true (row, col) of each point (nearest true hole), None where a
    point is farther than ``max_px`` from every hole or two share one."""
    d = np.linalg.norm(points[:, None] - truth_centres[None], axis=2)
    j = np.argmin(d, axis=1)
    if np.any(d[np.arange(len(points)), j] > max_px) or len(set(j.tolist())) < len(j):
        return None
    return truth_ids[j]


def ours(img, plate, hint, truth_centres, truth_ids, max_px) -> dict:
    out = {"identified": False}
    try:
        det = estimate.detect_holes(img, expected_count=plate.n_holes, polarity="bright")
        out["blobs"] = len(det.blobs)
        out["rejected"] = [r.reason for r in det.rejected if "border" not in r.reason]
        gid = estimate.identify_grid(det, plate.rows, plate.cols, x_axis_px=hint)
    except estimate.EstimateError as exc:
        out["error"] = f"{type(exc).__name__}: {exc}"
        return out
    ok = gid.ids[:, 0] >= 0
    centres = np.array([b.centroid for b in det.blobs])
    true = truth_ids_of(centres[ok], truth_centres, truth_ids, max_px)
    out["assigned"] = int(ok.sum())
    out["orientation"] = gid.orientation.to_dict() if gid.orientation is not None else None
    out["identified"] = bool(ok.sum() == plate.n_holes and true is not None and np.array_equal(true, gid.ids[ok]))
    if not out["identified"]:
        out["error"] = "wrong or missing ids"
    return out


def opencv(img, plate, truth_centres, truth_ids, max_px, detector) -> dict:
    img8 = to_8bit(img)
    out = {}
    for name, flags in (("plain", cv2.CALIB_CB_SYMMETRIC_GRID), ("clustering", cv2.CALIB_CB_SYMMETRIC_GRID | cv2.CALIB_CB_CLUSTERING)):
        found, centres = cv2.findCirclesGrid(img8, (plate.cols, plate.rows), flags=flags, blobDetector=detector)
        ok = False
        if found:
            c = centres.reshape(-1, 2).astype(np.float64)
            true = truth_ids_of(c, truth_centres, truth_ids, max_px)
            ok = true is not None and any(np.array_equal(true, s) for s in grid_symmetries(plate.rows, plate.cols))
        out[name] = bool(ok)
    out["identified"] = out["plain"] or out["clustering"]
    return out


def draw_views(thickness_mm: float, per_tilt: int, seed: int) -> list[dict]:
    """Per tilt, ``per_tilt`` poses with every hole inside the image (each
    drawn from its own seed: a view is the same whatever ``per_tilt`` is)."""
    out = []
    for tilt in TILTS:
        for i in range(per_tilt):
            rng = np.random.default_rng([seed, int(thickness_mm * 10), tilt, i])
            k1 = K1S[i % len(K1S)]
            base = base_scene(thickness_mm, k1)
            while True:
                d, phi, roll = rng.uniform(650.0, 900.0), rng.uniform(0.0, 360.0), rng.uniform(-180.0, 180.0)
                scene = base.with_camera(pose=view_pose(base.plate, float(tilt), d, phi, roll))
                if holes_inside(scene):
                    break
            out.append({"thickness_mm": thickness_mm, "tilt_deg": float(tilt), "index": i, "k1": k1,
                        "distance_mm": float(d), "plate_turn_deg": float(phi), "roll_deg": float(roll), "scene": scene})
    return out


def run_view(v: dict, detector) -> list[dict]:
    scene = v["scene"]
    T = scene.plate_to_camera
    rv = RenderedView(scene, np.empty(0), T.R, T.t, v["tilt_deg"], v["distance_mm"])
    radiance = cached_radiance(scene, SPP, 7000 + v["index"] + int(10 * v["tilt_deg"]))
    truth = render.frame_truth(scene, n_points=256)
    tc = np.array([h.aperture_boundary_px.mean(0) for h in truth.holes])
    tid = np.array([h.id for h in truth.holes])
    pitch_px = np.median(np.sort(np.linalg.norm(tc[:, None] - tc[None], axis=2), axis=1)[:, 1])
    max_px = 0.4 * pitch_px
    plate = scene.plate
    rows = []
    for name, sensor in render.SENSOR_PRESETS.items():
        img = render.apply_sensor(radiance, sensor, 100 + v["index"])
        t0 = time.process_time()
        o = ours(img, plate, rv.x_axis_px, tc, tid, max_px)
        o["seconds"] = time.process_time() - t0
        t0 = time.process_time()
        c = opencv(img, plate, tc, tid, max_px, detector)
        c["seconds"] = time.process_time() - t0
        rows.append({**{k: v[k] for k in v if k != "scene"}, "sensor": name, "ours": o, "opencv": c})
    return rows


def key(r: dict) -> tuple:
    return (r["thickness_mm"], r["tilt_deg"], r["index"])


def band_of(tilt: float) -> str:
    for lo, hi in BANDS:
        if lo <= tilt < hi:
            return f"{lo}-{min(hi, 65)}"
    raise ValueError(tilt)


def table(records: list[dict]) -> dict:
    """Views identified by each method, per plate and tilt band (all sensors)."""
    out = {}
    for r in records:
        cell = out.setdefault(f"{r['thickness_mm']:g} mm", {}).setdefault(band_of(r["tilt_deg"]),
                                                                         {"images": 0, "ours": 0, "opencv": 0,
                                                                          "opencv_not_ours": 0})
        cell["images"] += 1
        cell["ours"] += int(r["ours"]["identified"])
        cell["opencv"] += int(r["opencv"]["identified"])
        cell["opencv_not_ours"] += int(r["opencv"]["identified"] and not r["ours"]["identified"])
    return out


def print_table(t: dict) -> None:
    print(f"\n{'plate':<8}{'tilt deg':<10}{'images':>8}{'ours':>8}{'OpenCV':>8}{'OpenCV only':>13}")
    for plate, bands in t.items():
        for band, c in sorted(bands.items(), key=lambda kv: int(kv[0].split('-')[0])):
            print(f"{plate:<8}{band:<10}{c['images']:>8}{c['ours']:>8}{c['opencv']:>8}{c['opencv_not_ours']:>13}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-tilt", type=int, default=5, help="views per tilt and plate")
    ap.add_argument("--quick", action="store_true", help="one view per tilt, thin plate only")
    args = ap.parse_args()
    plates = (0.0,) if args.quick else (0.0, 6.0)
    per_tilt = 1 if args.quick else args.per_tilt
    stored = json.loads(OUT.read_text()) if OUT.is_file() else {}
    done = {}
    if stored.get("spp") == SPP and stored.get("seed") == SEED:
        for r in stored.get("records", []):
            done.setdefault(key(r), []).append(r)
    # permissive enough for steep views: 65-degree ellipses (inertia ratio ~0.18), small lenses
    detector = blob_detector(min_area=50.0, max_area=30000.0, min_inertia=0.05, min_convexity=0.8)
    records: list[dict] = []
    t0 = time.perf_counter()
    for T in plates:
        for v in draw_views(T, per_tilt, SEED):
            rows = done.get(key(v))
            if rows is None or len(rows) != len(render.SENSOR_PRESETS) or rows[0]["distance_mm"] != v["distance_mm"]:
                rows = run_view(v, detector)
            records.extend(rows)
            bad = [r["sensor"] for r in rows if not r["ours"]["identified"]]
            print(f"{T:g} mm, tilt {v['tilt_deg']:.0f}, view {v['index']}: ours {len(rows) - len(bad)}/{len(rows)}, "
                  f"OpenCV {sum(r['opencv']['identified'] for r in rows)}/{len(rows)}"
                  + (f"; ours failed on {bad}: {rows[0]['ours'].get('error', '')[:120]}" if bad else ""), flush=True)
            result = {"spp": SPP, "seed": SEED, "per_tilt": per_tilt, "tilts_deg": list(TILTS), "k1": list(K1S),
                      "sensors": list(render.SENSOR_PRESETS), "table": table(records), "records": records,
                      "seconds": time.perf_counter() - t0, "run": run_record()}
            atomic_write_text(OUT, json.dumps(result, indent=1))
    t = table(records)
    print_table(t)
    ours_all = sum(r["ours"]["identified"] for r in records)
    cv_all = sum(r["opencv"]["identified"] for r in records)
    missed = sum(r["opencv"]["identified"] and not r["ours"]["identified"] for r in records)
    print(f"\nall: ours {ours_all}/{len(records)}, OpenCV {cv_all}/{len(records)}, OpenCV but not ours {missed}")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
