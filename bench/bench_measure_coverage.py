"""Coverage of ``circlepose measure``'s 95 % regions against the renderer's truth.

Set-up. The default plate (5 x 6 holes of 25 mm at 37 mm pitch, thin and
6 mm thick) seen by the default camera scaled to 320 x 240 (fx = fy = 950
px, k1 = -0.12, the ccd_1990 sensor), every frame a Mitsuba render at
``--spp`` samples per pixel with its own sampler seed. Per plate,
``--calibrations`` independent calibrations, each from its own set of
``--views`` views (tilts spread over 10-45 degrees, 650-850 mm, the plate
turned at random about its normal, the camera rolled at random), calibrated
by ``calib.calibrate_images`` (never the true camera); with each,
``--frames`` new frames of the plate (tilts 15-40 degrees, 700-850 mm)
measured by :func:`experiments.measure_image`.

Per hole the error of the reported centre and normal against the truth
sidecar is tested against each term of the reported covariance: the 95 %
region of the centre (3-D, ``chi2_3``) and of the normal (2-D in its tangent
plane, ``chi2_2``) with the total covariance (edge noise after the plate's
own consistency check, calibration, edge offset), without the calibration
term, with the edge term alone, and with the edge term as the detector's
model gives it (no consistency scale). Holes of one image share their
calibration, so the table also gives the number of calibrations behind each
number and a bootstrap interval over calibrations.

``--mc``: the first-order calibration term against Monte Carlo: on one
calibration and frame per plate, ``--mc-draws`` camera parameter vectors
drawn from the calibration's covariance, every hole's pose refitted through
each (the same chain the first-order term differentiates), and, on
``--mc-full`` of them, the whole chain (:func:`estimate.measure`) run again
with the drawn camera; the ratio of the Monte Carlo to the first-order
standard deviations per component.

``--offset``: the moment detector's edge offset per arc on renders that are
never the measured frames (the true camera; the values of
``experiments.measure.offset_prior``).

Every calibration and every measured frame is one record of a trial store
(``.cache/bench_measure_coverage/``, atomic; a stopped run resumes).
Results: ``bench/results/bench_measure_coverage.json``. Run with
``nice -n 10 python bench/bench_measure_coverage.py [--calibrations 8]
[--frames 2] [--views 6] [--spp 64] [--plates 0 6] [--mc] [--offset]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from scipy.stats import chi2

import calib
import estimate
import render
from experiments import Trial, TrialStore
from experiments.frame_cache import cached_render
from experiments.measure import CameraParameters, measure_image
from experiments.measure.budget import stacked_poses
from experiments.measure.points import HolePoints
from experiments.section_vb.offset import edge_offset_from, hole_arc_offsets
from experiments.store import atomic_write_text

from _calib_render_set import view_pose
from bench_render import run_record

ROOT = Path(__file__).resolve().parents[1]

STORE = ROOT / ".cache" / "bench_measure_coverage"
OUT = ROOT / "bench" / "results" / "bench_measure_coverage.json"
#: The camera: the default one scaled to 320 x 240.
WIDTH, HEIGHT, FX = 320, 240, 950.0
K1 = -0.12
#: Every hole's rim stays this far inside the image (px).
MARGIN_PX = 6.0
P95_3, P95_2 = chi2.ppf(0.95, 3), chi2.ppf(0.95, 2)
#: The coverage variants: which covariance terms each region uses.
VARIANTS = {
    "total": ("edge", "calibration", "edge_offset"),
    "no calibration term": ("edge", "edge_offset"),
    "edge only": ("edge",),
    "total, edge unscaled": ("edge_raw", "calibration", "edge_offset"),
    "edge only, unscaled": ("edge_raw",),
}


def base_scene(thickness_mm: float) -> render.Scene:
    s = render.default_scene(thickness_mm=thickness_mm, distortion=(K1,)).with_light(back_margin_mm=150.0)
    return s.with_camera(width=WIDTH, height=HEIGHT, cx=(WIDTH - 1) / 2, cy=(HEIGHT - 1) / 2, fx=FX, fy=FX)


def _inside(scene: render.Scene) -> bool:
    truth = render.frame_truth(scene, n_points=64)
    pts = np.concatenate([h.front_boundary_px for h in truth.holes] + [h.back_boundary_px for h in truth.holes])
    return bool(np.all((pts > MARGIN_PX) & (pts < np.array([WIDTH - 1, HEIGHT - 1]) - MARGIN_PX)))


def x_axis_px(scene: render.Scene) -> tuple[float, float]:
    """Image direction of the plate's +x at the grid's centre (the set-up's hint)."""
    T, p = scene.plate_to_camera, scene.plate
    c = p.layout_center_mm
    h = T.apply(np.stack([c, c + [p.pitch_x_mm, 0.0, 0.0]])) @ scene.camera.K.T
    d = h[1, :2] / h[1, 2] - h[0, :2] / h[0, 2]
    return float(d[0]), float(d[1])


def draw_scenes(thickness_mm: float, tilts, distances, seed: int) -> list[render.Scene]:
    """One scene per tilt whose holes all fit the image (poses from ``seed``)."""
    rng = np.random.default_rng(seed)
    base = base_scene(thickness_mm)
    out = []
    for tilt in tilts:
        while True:
            pose = view_pose(base.plate, float(tilt), rng.uniform(*distances), rng.uniform(0.0, 360.0),
                             rng.uniform(-180.0, 180.0))
            scene = base.with_camera(pose=pose)
            if _inside(scene):
                out.append(scene)
                break
    return out


def _render(scene, spp, seed):
    return cached_render(scene, spp=spp, seed=seed, root=STORE / "frames")


# --------------------------------------------------------------------------- calibrations
def calibration_trial(thickness_mm: float, k: int, args, extra_sigma_px: float = 0.0) -> Trial:
    det = getattr(args, "calib_detector", "moment")
    return Trial({"kind": "calibration", "thickness_mm": thickness_mm, "views": args.views, "spp": args.spp,
                  "v": 1, **({"extra_sigma_px": round(extra_sigma_px, 6)} if extra_sigma_px else {}),
                  **({"calib_detector": det} if det != "moment" else {})},
                 seed=1000 * int(thickness_mm) + k)


def calibration_views(thickness_mm: float, n_views: int, spp: int, seed: int, detector: str = "moment"):
    """``n_views`` rendered views (tilts spread over 10-45 degrees) with their
    detections and first edges; a view whose holes the calibration's chain
    cannot all edge (close neighbours at the steepest views of this small
    image) is drawn again."""
    plate = calib.Plate(thickness_mm=thickness_mm)
    scenes, dets, views = [], [], []
    for i, tilt in enumerate(np.linspace(10.0, 45.0, n_views)):
        for attempt in range(20):
            s = draw_scenes(thickness_mm, [tilt], (650.0, 850.0), 1000 * seed + 50 * i + attempt)[0]
            frame = _render(s, spp, 10 * seed + 50 * i + attempt)
            try:
                d = calib.detect_view(frame.image, plate, f"view{i}", detector, x_axis_px=x_axis_px(s))
                v = calib.edge_view(d, detector)
            except calib.CalibError:
                continue
            scenes.append(s)
            dets.append(d)
            views.append(v)
            break
    return scenes, dets, views


#: Sampler-seed offset of the second render that measures the renderer's own noise.
NOISE_SEED_OFFSET = 7777


def render_noise_px(thickness_mm: float, spp: int) -> float:
    """The renderer's sampling noise in the calibration's edge points (px):
    the same view rendered with two sampler seeds, edged on each noise-free
    radiance by the calibration's chain; the points of the same window
    differ by the two renders' noise, so their RMS distance over sqrt(2) is
    one render's. Monte Carlo pixel noise sits on the edge pixels only, where
    the detector's noise estimate (from the grey levels' spread) cannot see
    it; a real camera has none, so the calibration is told of it
    (``extra_sigma_px``, as ``bench_calib.py`` does)."""
    plate = calib.Plate(thickness_mm=thickness_mm)
    scene = draw_scenes(thickness_mm, [25.0], (650.0, 850.0), 4242)[0]
    pts = []
    for seed in (4242, 4242 + NOISE_SEED_OFFSET):
        frame = _render(scene, spp, seed)
        view = calib.edge_view(calib.detect_view(np.asarray(frame.radiance, float), plate, "noise",
                                                 x_axis_px=x_axis_px(scene)))
        pts.append(np.concatenate([view.holes[k] for k in sorted(view.holes)]))
    gap, _ = cKDTree(pts[1]).query(pts[0])
    same = gap < 0.1  # the same window in both renders (the points move along its normal only)
    return float(np.sqrt(np.mean(gap[same] ** 2) / 2))


def run_calibration(trial: Trial, store: TrialStore, extra_sigma_px: float = 0.0) -> calib.Calibration:
    path = STORE / "calibrations" / f"{trial.key}.json"
    if store.has(trial) and path.is_file():
        return calib.Calibration.load(path)
    p = trial.params
    t0 = time.perf_counter()
    detector = p.get("calib_detector", "moment")
    scenes, dets, views = calibration_views(p["thickness_mm"], p["views"], p["spp"], trial.seed, detector)
    cal = calib.calibrate_detected(dets, calib.Plate(thickness_mm=p["thickness_mm"]), edge_method=detector,
                                   first_views=views, extra_sigma_px=p.get("extra_sigma_px", 0.0))
    seconds = time.perf_counter() - t0
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.json")
    cal.save(tmp)
    tmp.replace(path)
    truth = scenes[0].camera
    store.save(trial, {"seconds": seconds, "rms_px": cal.rms_px, "n_views": len(views),
                       "errors": {n: cal.camera_values[n] - v for n, v in
                                  (("fx", truth.fx), ("fy", truth.fy), ("cx", truth.cx), ("cy", truth.cy),
                                   ("k1", truth.distortion[0]), ("k2", truth.distortion[1]))},
                       "std": {n: cal.std[n] for n in ("fx", "fy", "cx", "cy", "k1", "k2")}})
    return cal


# --------------------------------------------------------------------------- measured frames
def frame_trial(cal_trial: Trial, j: int) -> Trial:
    return Trial({"kind": "frame", "calibration": cal_trial.key, "thickness_mm": cal_trial.params["thickness_mm"],
                  "spp": cal_trial.params["spp"], "v": 2}, seed=100 * cal_trial.seed + j)


def frame_scene(trial: Trial) -> render.Scene:
    rng = np.random.default_rng(trial.seed)
    return draw_scenes(trial.params["thickness_mm"], [rng.uniform(15.0, 40.0)], (700.0, 850.0), trial.seed)[0]


def hole_record(h, truth_hole) -> dict:
    e = np.r_[h.center_mm - truth_hole.front.center, h.normal - truth_hole.front.normal]
    return {"id": list(h.id), "error": e.tolist(), "rejected": h.rejected,
            "normal_truth": truth_hole.front.normal.tolist(),
            "cov": {t: h.cov[t].tolist() for t in ("edge", "calibration", "edge_offset")}}


def run_frame(trial: Trial, cal: calib.Calibration, store: TrialStore) -> dict:
    if store.has(trial):
        return store.load(trial)
    scene = frame_scene(trial)
    frame = _render(scene, trial.params["spp"], trial.seed)
    t0 = time.perf_counter()
    res = measure_image(frame.image, cal, scene.plate, x_axis_px=x_axis_px(scene))
    seconds = time.perf_counter() - t0
    scale = res.settings["edge_consistency"]
    holes = [hole_record(h, frame.truth.hole(*h.id)) for h in res.holes if h.branch is None]
    result = {"seconds": seconds, "edge_consistency": scale, "holes": holes,
              "rejected_blobs": [b.reason for b in res.rejected_blobs],
              "plate": None if res.plate is None else {
                  "error_normal": (res.plate.normal - scene.plate_to_camera.R[:, 2]).tolist(),
                  "normal_truth": scene.plate_to_camera.R[:, 2].tolist(),
                  "normal_cov": res.plate.normal_cov.tolist(),
                  "error_center": (res.plate.center_mm - scene.plate_to_camera.apply(
                      scene.plate.layout_center_mm[None])[0]).tolist(),
                  "center_cov_mm2": res.plate.center_cov_mm2.tolist()}}
    store.save(trial, result)
    return result


# --------------------------------------------------------------------------- coverage
def _d2(e: np.ndarray, cov: np.ndarray, normal: np.ndarray | None = None) -> float:
    """Squared Mahalanobis distance; a normal's in its tangent plane (rank 2)."""
    if normal is None:
        return float(e @ np.linalg.solve(cov, e))
    u, v = estimate.plane_basis(normal)
    B = np.stack([u, v], axis=1)
    r = B.T @ e
    return float(r @ np.linalg.solve(B.T @ cov @ B, r))


def _unscale(cov_edge: np.ndarray, scale: dict) -> np.ndarray:
    s = np.sqrt(np.r_[np.full(3, scale["center_scale"]), np.full(3, scale["normal_scale"])])
    return cov_edge / np.outer(s, s)


def hole_d2(rec: dict, scale: dict, normal_truth: np.ndarray) -> dict:
    """Per variant: (centre d2, normal d2)."""
    covs = {t: np.array(c) for t, c in rec["cov"].items()}
    covs["edge_raw"] = _unscale(covs["edge"], scale)
    e = np.array(rec["error"])
    out = {}
    for name, terms in VARIANTS.items():
        C = sum(covs[t] for t in terms)
        out[name] = (_d2(e[:3], C[:3, :3]), _d2(e[3:], C[3:, 3:], normal_truth))
    return out


def coverage_table(records: list[tuple[int, dict]], rng: np.random.Generator) -> dict:
    """Coverage per variant over the holes of (calibration index, frame record)
    pairs, with a 95 % bootstrap interval over calibrations."""
    rows = []  # (calibration, variant, centre hit, normal hit)
    for k, rec in records:
        for h in rec["holes"]:
            if h["rejected"]:
                continue
            n = np.array(h["normal_truth"])
            for name, (dc, dn) in hole_d2(h, rec["edge_consistency"], n).items():
                rows.append((k, name, dc <= P95_3, dn <= P95_2))
    out = {}
    cals = sorted({r[0] for r in rows})
    rejected = sum(1 for _, rec in records for h in rec["holes"] if h["rejected"])
    for name in VARIANTS:
        sel = [r for r in rows if r[1] == name]
        c = np.array([r[2] for r in sel], float)
        nn = np.array([r[3] for r in sel], float)
        kk = np.array([r[0] for r in sel])
        boots_c, boots_n = [], []
        for _ in range(2000):
            pick = rng.choice(cals, len(cals))
            idx = np.concatenate([np.flatnonzero(kk == p) for p in pick])
            boots_c.append(c[idx].mean())
            boots_n.append(nn[idx].mean())
        out[name] = {"n_holes": int(len(c)), "n_calibrations": len(cals),
                     "centre": float(c.mean()), "centre_ci95": np.percentile(boots_c, [2.5, 97.5]).tolist(),
                     "normal": float(nn.mean()), "normal_ci95": np.percentile(boots_n, [2.5, 97.5]).tolist(),
                     "n_rejected_left_out": rejected}
    plates = [rec["plate"] for _, rec in records if rec["plate"] is not None]
    if plates:
        pc = [_d2(np.array(p["error_center"]), np.array(p["center_cov_mm2"])) <= P95_3 for p in plates]
        pn = [_d2(np.array(p["error_normal"]), np.array(p["normal_cov"]),
                  _unit(p)) <= P95_2 for p in plates]
        out["plate pose (total)"] = {"n_frames": len(plates), "centre": float(np.mean(pc)),
                                     "normal": float(np.mean(pn))}
    return out


def _unit(p: dict) -> np.ndarray:
    """The true plate normal of a frame's plate record (error + measured = truth)."""
    n = np.array(p["normal_truth"])
    return n / np.linalg.norm(n)


# --------------------------------------------------------------------------- Monte Carlo check
def mc_check(cal: calib.Calibration, trial: Trial, draws: int, full: int, seed: int) -> dict:
    """The first-order calibration term against Monte Carlo (module docstring)."""
    scene = frame_scene(trial)
    frame = _render(scene, trial.params["spp"], trial.seed)
    params = CameraParameters.of_calibration(cal)
    res = measure_image(frame.image, params, scene.plate, x_axis_px=x_axis_px(scene), edge_offset=None)
    ms = {m.hole: m for m in res.measurements}
    K, dist = params.camera.K, params.camera.dist_coeffs
    holes = [h for h in res.holes if h.branch is None]
    points = [HolePoints.of_measurement(ms[h.id], scene.plate.thickness_mm, ms[h.id].selected, K, dist)[0]
              for h in holes]
    rng = np.random.default_rng(seed)
    theta = rng.multivariate_normal(params.values, params.covariance, size=draws)
    t0 = time.perf_counter()
    Y = np.array([stacked_poses(points, *params.unpack(th)) for th in theta])
    mc_seconds = time.perf_counter() - t0
    first = np.array([np.sqrt(np.diag(h.cov["calibration"])) for h in holes])  # (H, 6)
    mc = Y.std(axis=0, ddof=1).reshape(len(holes), 6)
    ratio = mc / first
    out = {"draws": draws, "holes": len(holes), "seconds": mc_seconds,
           "sd_ratio_mc_over_first_order": {
               "centre_xyz_median": np.median(ratio[:, :3], axis=0).tolist(),
               "centre_xyz_min": ratio[:, :3].min(axis=0).tolist(), "centre_xyz_max": ratio[:, :3].max(axis=0).tolist(),
               "normal_xyz_median": np.median(ratio[:, 3:], axis=0).tolist()},
           "first_order_sd_median": {"centre_mm": np.median(first[:, :3], axis=0).tolist(),
                                     "normal_deg": float(np.rad2deg(np.median(np.linalg.norm(first[:, 3:], axis=1))))}}
    # the first-order 95 % region of each hole's centre holds this share of the draws
    inside = []
    for i, h in enumerate(holes):
        C = h.cov["calibration"][:3, :3]
        d = Y[:, 6 * i:6 * i + 3] - Y[:, 6 * i:6 * i + 3].mean(axis=0)
        inside.append(np.mean(np.einsum("di,ij,dj->d", d, np.linalg.inv(C), d) <= P95_3))
    out["first_order_centre_region_holds"] = float(np.mean(inside))
    if full > 0:
        t0 = time.perf_counter()
        F = []
        for th in theta[:full]:
            Kd, dd = params.unpack(th)
            cam = estimate.Camera(Kd, dd, params.camera.image_size)
            got = {m.hole: m for m in estimate.measure(frame.image, cam, scene.plate, x_axis_px=x_axis_px(scene))}
            F.append(np.concatenate([np.r_[got[h.id].selected.center, got[h.id].selected.normal]
                                     if h.id in got and got[h.id].selected is not None else np.full(6, np.nan)
                                     for h in holes]))
        F = np.array(F)
        sd_full = np.nanstd(F, axis=0, ddof=1).reshape(len(holes), 6)
        sd_refit = Y[:full].std(axis=0, ddof=1).reshape(len(holes), 6)
        r = sd_full / first
        out["full_chain"] = {"draws": full, "seconds": time.perf_counter() - t0,
                             "sd_ratio_full_over_first_order_centre_xyz_median": np.nanmedian(r[:, :3], axis=0).tolist(),
                             "sd_ratio_full_over_first_order_normal_xyz_median": np.nanmedian(r[:, 3:], axis=0).tolist(),
                             "sd_ratio_refit_same_draws_centre_xyz_median":
                                 np.median((sd_refit / first)[:, :3], axis=0).tolist()}
    return out


# --------------------------------------------------------------------------- edge offset
def offset_characterisation(thickness_mm: float, spp: int, n_frames: int) -> dict:
    """The moment detector's mean offset per arc (true camera) on frames
    that the coverage never measures (seeds 900 +)."""
    per_hole, tilts = [], []
    for k in range(n_frames):
        trial = Trial({"kind": "offset", "thickness_mm": thickness_mm, "spp": spp}, seed=900 + k)
        scene = frame_scene(trial)
        frame = _render(scene, spp, trial.seed)
        for m in estimate.measure(frame.image, scene.camera.intrinsics, scene.plate, x_axis_px=x_axis_px(scene)):
            per_hole.append(hole_arc_offsets(m, frame.truth.hole(*m.hole)))
        tilts.append(float(np.rad2deg(np.arccos(abs(scene.plate_to_camera.R[2, 2])))))
    if thickness_mm == 0:
        per_hole = [[f, f] for f, _ in per_hole]  # one arc: the front's offset stands for both
    return edge_offset_from(np.array(per_hole), tilts).to_dict()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calibrations", type=int, default=8)
    ap.add_argument("--frames", type=int, default=2)
    ap.add_argument("--views", type=int, default=6)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--plates", type=float, nargs="+", default=[0.0, 6.0])
    ap.add_argument("--mc", action="store_true", help="Monte Carlo check of the calibration term")
    ap.add_argument("--mc-draws", type=int, default=200)
    ap.add_argument("--mc-full", type=int, default=20)
    ap.add_argument("--offset", action="store_true", help="characterise the edge offset")
    ap.add_argument("--offset-frames", type=int, default=3)
    ap.add_argument("--summary-only", action="store_true", help="tables from the stored records only")
    ap.add_argument("--calib-detector", choices=("moment", "gradient"), default="moment",
                    help="the calibrations' edge detector (the measured frames keep measure's default)")
    ap.add_argument("--out", default=str(OUT), help="results file")
    ap.add_argument("--no-render-noise", action="store_true",
                    help="calibrate without the renderer's measured sampling noise in the noise model")
    args = ap.parse_args()
    store = TrialStore(STORE)
    out = Path(args.out)
    old = json.loads(out.read_text()) if out.is_file() else {}
    result = {"run": run_record(), "setup": {"width": WIDTH, "height": HEIGHT, "fx": FX, "k1": K1, "spp": args.spp,
                                            "views": args.views, "calibrations": args.calibrations,
                                            "frames": args.frames, "sensor": "ccd_1990",
                                            "calib_detector": args.calib_detector},
              "plates": {}, "mc": old.get("mc", {}), "edge_offset": old.get("edge_offset", {})}
    rng = np.random.default_rng(7)
    all_records = []
    for t in args.plates:
        records = []
        extra = 0.0 if args.no_render_noise else render_noise_px(t, args.spp)
        print(f"plate {t:g} mm: the renderer's sampling noise {extra:.4f} px", flush=True)
        for k in range(args.calibrations):
            ct = calibration_trial(t, k, args, extra)
            if args.summary_only and not store.has(ct):
                continue
            cal = run_calibration(ct, store)
            for j in range(args.frames):
                ft = frame_trial(ct, j)
                if args.summary_only and not store.has(ft):
                    continue
                t0 = time.perf_counter()
                rec = run_frame(ft, cal, store)
                records.append((k, rec))
                print(f"plate {t:g} mm calibration {k} frame {j}: {len(rec['holes'])} holes "
                      f"({time.perf_counter() - t0:.0f} s)", flush=True)
        cal_stats = [store.load(calibration_trial(t, k, args, extra)) for k in range(args.calibrations)
                     if store.has(calibration_trial(t, k, args, extra))]
        z = {n: [c["errors"][n] / c["std"][n] for c in cal_stats] for n in ("fx", "fy", "cx", "cy", "k1", "k2")}
        result["plates"][f"{t:g}"] = {"render_noise_px": extra,
                                      "coverage": coverage_table(records, rng) if records else {},
                                      "calibration_z_rms": {n: float(np.sqrt(np.mean(np.square(v)))) if v else None
                                                            for n, v in z.items()},
                                      "edge_consistency_scales": {
                                          "center_median": float(np.median([r["edge_consistency"]["center_scale"]
                                                                             for _, r in records])) if records else None,
                                          "normal_median": float(np.median([r["edge_consistency"]["normal_scale"]
                                                                             for _, r in records])) if records else None},
                                      "seconds_per_frame": float(np.median([r["seconds"] for _, r in records]))
                                      if records else None}
        all_records += [(f"{t:g}-{k}", r) for k, r in records]
        if args.mc:
            ct = calibration_trial(t, 0, args, extra)
            result["mc"][f"{t:g}"] = mc_check(run_calibration(ct, store), frame_trial(ct, 0), args.mc_draws,
                                             args.mc_full, 11)
        if args.offset:
            result["edge_offset"][f"{t:g}"] = offset_characterisation(t, args.spp, args.offset_frames)
    if all_records:
        result["all"] = coverage_table(all_records, rng)
    atomic_write_text(out, json.dumps(result, indent=1) + "\n")
    print_tables(result)


def print_tables(result: dict) -> None:
    blocks = [(f"{k} mm plate", v["coverage"]) for k, v in result["plates"].items()]
    if "all" in result:
        blocks.append(("both plates", result["all"]))
    print(f"{'':28} {'holes':>6} {'cal.':>5} {'centre 95 %':>22} {'normal 95 %':>22}")
    for title, table in blocks:
        print(title)
        for name, r in table.items():
            if "n_frames" in r:
                print(f"  {name:26} {r['n_frames']:>6} frames: centre {100 * r['centre']:.1f} %, "
                      f"normal {100 * r['normal']:.1f} %")
                continue
            c, n = r["centre_ci95"], r["normal_ci95"]
            print(f"  {name:26} {r['n_holes']:>6} {r['n_calibrations']:>5} "
                  f"{100 * r['centre']:6.1f} [{100 * c[0]:5.1f}, {100 * c[1]:5.1f}] "
                  f"{100 * r['normal']:6.1f} [{100 * n[0]:5.1f}, {100 * n[1]:5.1f}]")
    for k, v in result.get("mc", {}).items():
        print(f"MC {k} mm: {json.dumps(v)}")
    for k, v in result.get("edge_offset", {}).items():
        print(f"edge offset {k} mm: {json.dumps(v)}")


if __name__ == "__main__":
    main()
