"""The rendered mode of ``bench_calib.py``: noise draws over a rendered set
(``_calib_render_set.py``) digitised by a chosen sensor, our calibration
beside OpenCV's circle-grid pipeline, the renderer's own sampling noise,
summaries and floors. Every run is one entry of ``bench_calib.json``'s
``rendered`` section (its draws stored there once, so a stopped run resumes).
"""

from __future__ import annotations

import dataclasses
import time

import cv2
import numpy as np
from scipy.spatial import cKDTree

import calib
import render
from calib import calibrate_detected, detect_views, edge_view, predicted_rims, rodrigues, rotation_angle_deg, synthetic_views
from calib.bundle import BundleProblem
from calib.views import flatten_views
from estimate import Camera

from _calib_render_set import RenderedView, cached_radiance, rendered_set  # bench scripts run from bench/

PARAMS = ("fx", "fy", "cx", "cy", "k1", "k2")
METHODS = ("opencv_grid", "opencv_ellipses", "conics")
SEED = 5
#: Noise draws' sensor seeds start here (the renders used seeds 500-509).
DRAW_SEED0 = 10_000
#: The moment detector's options: its closed form (a rendered pinhole frame's
#: 0.1 px blur moves its edges by < 1e-4 px), else the measuring chain's.
EDGE_OPTIONS = {"blur_px": 0.0}
#: Arcs of a thick plate's apertures the re-detected edges keep (calib.rims.ARCS):
#: the front rim's; on the back-rim arc the moment detector is off by
#: -0.04 to +0.03 px depending on the tilt (see the report), which moved fx by 3 px.
ARCS = "front"
#: The views whose second render measures the renderer's sampling noise
#: (the flattest and the steepest of the set), and that render's seed offset.
NOISE_VIEWS = (0, -1)
NOISE_SEED_OFFSET = 400


def custom_8bit() -> render.SensorModel:
    """An 8-bit camera with 0.6 DN of dark noise and a black level of 8.255 DN
    (off whole DN): the imx264_alvium preset's pixel at 8 bits, its gain set
    so that the full well fills the range above the black level."""
    gain = (255.0 - 8.255) / 10400.0
    return render.sensor_preset("imx264_alvium", preset="custom_8bit", bits=8, system_gain_dn_per_e=gain,
                                dark_noise_e=0.6 / gain, black_level_dn=8.255)


def sensor_named(name: str) -> render.SensorModel:
    """A sensor preset of ``render.SENSOR_PRESETS`` or ``"custom_8bit"``."""
    return custom_8bit() if name == "custom_8bit" else render.sensor_preset(name)


SENSORS = (*render.SENSOR_PRESETS, "custom_8bit")


def truth_values(scene: render.Scene) -> dict:
    K, d = scene.camera.K, scene.camera.distortion
    return {"fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2], "k1": d[0], "k2": d[1]}


def _errors(K, dist, rvecs, tvecs, views: list[RenderedView], std: dict | None, rms_px: float) -> dict:
    truth = truth_values(views[0].scene)
    vals = {"fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2], "k1": dist[0], "k2": dist[1]}
    out = {p: float(vals[p] - truth[p]) for p in PARAMS}
    R = np.array([v.R for v in views])
    t = np.array([v.t for v in views])
    out["rot_deg"] = rotation_angle_deg(rodrigues(np.asarray(rvecs)), R).tolist()
    out["t_mm"] = np.linalg.norm(np.asarray(tvecs) - t, axis=1).tolist()
    out["rms_px"] = float(rms_px)
    out["std"] = {p: float((std or {}).get(p, float("nan"))) for p in PARAMS}
    return out


def blob_detector(min_area: float = 100.0, max_area: float = 20000.0, min_inertia: float = 0.2, min_convexity: float = 0.9):
    """OpenCV's blob detector set for bright blobs; by default holes of 20-80 px,
    elliptic up to 60 deg."""
    p = cv2.SimpleBlobDetector_Params()
    p.blobColor = 255
    p.filterByArea, p.minArea, p.maxArea = True, float(min_area), float(max_area)
    p.filterByCircularity = False
    p.filterByInertia, p.minInertiaRatio = True, float(min_inertia)
    p.filterByConvexity, p.minConvexity = True, float(min_convexity)
    return cv2.SimpleBlobDetector_create(p)


def opencv_grid_calibration(images, views: list[RenderedView], our_views: list, plate) -> dict:
    """``cv2.findCirclesGrid`` + ``cv2.calibrateCamera`` (k1, k2; no tangential,
    no k3): OpenCV's own pipeline, on the images scaled to 8 bits. Each found
    centre takes the label of the nearest of our identified holes
    (findCirclesGrid's ordering depends on how it sees the grid). Views where
    the grid is not found are left out."""
    det = blob_detector()
    obj, img, used = [], [], []
    for i, (im, ov) in enumerate(zip(images, our_views)):
        im8 = im if im.dtype == np.uint8 else np.clip(np.round(255.0 * im / im.max()), 0, 255).astype(np.uint8)
        ok, centres = cv2.findCirclesGrid(im8, (plate.cols, plate.rows), flags=cv2.CALIB_CB_SYMMETRIC_GRID, blobDetector=det)
        if not ok:
            continue
        c = centres.reshape(-1, 2).astype(np.float64)
        labels = list(ov.holes)
        ours = np.array([np.asarray(ov.holes[lab]).mean(0) for lab in labels])
        near = np.argmin(np.linalg.norm(c[:, None] - ours[None], axis=2), axis=1)
        if len(set(near.tolist())) != len(c):
            continue
        obj.append(plate.hole_centers([labels[j] for j in near]).astype(np.float32).reshape(-1, 1, 3))
        img.append(c.astype(np.float32).reshape(-1, 1, 2))
        used.append(i)
    w, h = images[0].shape[::-1]
    flags = cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-14)
    rms, K, dist, rv, tv, std_i, _, _ = cv2.calibrateCameraExtended(obj, img, (w, h), None, None, flags=flags, criteria=crit)
    std = dict(zip(("fx", "fy", "cx", "cy", "k1", "k2"), std_i.ravel()[:6]))
    e = _errors(K, dist.ravel(), [r.ravel() for r in rv], [t.ravel() for t in tv], [views[i] for i in used], std, rms)
    e["views_used"] = used
    return e


def draw_sensor(sensor, draw: int):
    """The sensor with its fixed pattern (PRNU, DSNU) drawn afresh for noise
    draw ``draw``: the per-point sigmas the edge detector reports come from
    the grey levels' spatial spread, fixed pattern included, so the
    covariance they feed is only tested where the fixed pattern's errors
    vary between draws too (same model, same parameters; another seed)."""
    return dataclasses.replace(sensor, fixed_pattern_seed=int(sensor.fixed_pattern_seed) + 7919 * (draw + 1))


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """What a rendered run measures: the plate, the sensor (a name of
    :data:`SENSORS`), the view set (``_calib_render_set.VIEW_SETS``), the edge
    window of our detector (``"square"``, ``"band"`` or ``"matched"``), our
    bundle's weighting (``calib.calibrate_from_edges``), views, spp, and
    whether our calibration adds the measured render noise to its edge
    noise model (``model_render_noise``)."""

    thickness_mm: float = 0.0
    sensor: str = "ccd_1990"
    view_set: str = "azimuth"
    #: The moment detector's window: "matched" weighs each pixel by how much
    #: its coverage moves with the edge (estimate/edges/moment/band.py): 3.1x
    #: less noise per point than the square window on these frames.
    window: str = "matched"
    weighting: str = "gls"
    n_views: int = 10
    #: 256, not 64: the renderer's sampling noise is frozen into the cached
    #: radiance (the same in every noise draw), so it acts as a bias of every
    #: method. Measured on a thin-plate view: 0.0019 px per hole centre at
    #: 64 spp, about the sensor noise's effect on an efficient detector.
    spp: int = 256
    #: The renders' sampler seed (None: ``_calib_render_set``'s default): the
    #: sampling noise is frozen into a set, so another seed tests whether a
    #: bias is the renderer's noise or the method's.
    render_seed: int | None = None
    model_render_noise: bool = True

    @property
    def edge_options(self) -> dict:
        return dict(EDGE_OPTIONS, **({} if self.window == "square" else {"window": self.window}))

    @property
    def name(self) -> str:
        """The run's key in ``bench_calib.json``."""
        tag = f"T{self.thickness_mm:g}_{self.sensor}_{self.view_set}_{self.window}_{self.weighting}_{self.spp}spp"
        tag += "" if self.render_seed is None else f"_render{self.render_seed}"
        return tag + ("" if self.model_render_noise else "_detector_noise_only")

    def key(self) -> dict:
        """The configuration plus a hash of the estimate/ and calib/ sources: a
        stored draw is reused (resume) only under the same key."""
        from experiments.section_vb import code_version

        return dict(dataclasses.asdict(self), code=code_version())

    def views(self) -> list[RenderedView]:
        return rendered_set(self.thickness_mm, self.n_views, self.spp, SEED, self.view_set, self.render_seed)


def _true_rims(v: RenderedView, plate, labels):
    cam = v.scene.camera
    return predicted_rims(cam.K, np.asarray(cam.distortion), cv2.Rodrigues(v.R)[0].ravel(), v.t, plate, labels, plate.thickness_mm)


def _truth_distances(view: calib.View, v: RenderedView, plate) -> tuple[np.ndarray, np.ndarray]:
    """Edge points (M, 2) of one view and their signed distances (px) to the
    true apertures (the bundle's model at the true camera and pose)."""
    data = flatten_views([view], plate)
    p = BundleProblem(data, calib.DistortionModel.parse("k1k2"), plate.thickness_mm)
    cam = v.scene.camera
    x = p.pack(cam.K, np.asarray(cam.distortion), cv2.Rodrigues(v.R)[0].ravel()[None], v.t[None])
    return data.points, p.signed_distances_px(x)


def render_noise_px(cfg: RunConfig) -> dict:
    """The renderer's sampling noise in our edge points (px along the normal):
    edges on the noise-free radiance of two renders of the same view with
    different sampler seeds (:data:`NOISE_VIEWS`), on a thick plate on the
    true rims' front arcs as the rim passes detect them; each point's two
    distances to the true aperture differ by the two renders' noise, so
    their RMS difference over sqrt(2) is one render's."""
    views = cfg.views()
    plate = calib.Plate(thickness_mm=cfg.thickness_mm)
    base = 100 * SEED if cfg.render_seed is None else int(cfg.render_seed)
    out = {}
    for i in NOISE_VIEWS:
        i = i % len(views)
        v = views[i]
        other = cached_radiance(v.scene, cfg.spp, base + NOISE_SEED_OFFSET + i)
        pts, dist = [], []
        for rad in (v.radiance, other):
            det = detect_views([rad], plate, ["v"], x_axis_px=[v.x_axis_px], edge_options=cfg.edge_options)[0]
            rims = dict(zip(list(det.blobs), _true_rims(v, plate, list(det.blobs)))) if cfg.thickness_mm > 0 else None
            p, d = _truth_distances(edge_view(det, rims=rims, arcs=ARCS), v, plate)
            pts.append(p)
            dist.append(d)
        gap, j = cKDTree(pts[1]).query(pts[0])
        same = gap < 0.1  # the same window in both renders
        diff = dist[0][same] - dist[1][j[same]]
        out[f"view{i}"] = {"tilt_deg": v.tilt_deg, "points": int(same.sum()), "sigma_px": float(np.sqrt(np.mean(diff**2) / 2)),
                           "mean_offset_px": float(0.5 * (dist[0].mean() + dist[1].mean()))}
    out["sigma_px"] = float(np.sqrt(np.mean([o["sigma_px"] ** 2 for k, o in out.items() if k.startswith("view")])))
    return out


def one_draw(args) -> dict:
    """All three calibrations of one noise draw of one plate: OpenCV's own
    circle-grid pipeline, OpenCV on our first edges' ellipse centres, and
    ours (``calib.calibrate_images``' chain: edges, conic bundle and, on the
    thick plate, edges again on the calibrated rims), the last with the
    render noise ``extra_px`` in its noise model."""
    cfg, draw, extra_px = args
    views = cfg.views()
    plate = calib.Plate(thickness_mm=cfg.thickness_mm)
    sensor = draw_sensor(sensor_named(cfg.sensor), draw)
    images = [render.apply_sensor(v.radiance, sensor, DRAW_SEED0 + 100 * draw + i) for i, v in enumerate(views)]
    t0 = time.process_time()
    dets = detect_views(images, plate, x_axis_px=[v.x_axis_px for v in views], edge_options=cfg.edge_options)
    first = [edge_view(d) for d in dets]
    out = {"draw": draw, "edges_s": time.process_time() - t0}
    out["edge_sigma_px"] = float(np.sqrt(np.mean(np.concatenate([np.asarray(s) ** 2 for v in first for s in (v.sigmas or {}).values()]))))
    t0 = time.process_time()
    cal = calib.calibrate(first, plate, model="k1k2", method="opencv")
    out["opencv_ellipses"] = _errors(cal.K, cal.dist_coeffs, cal.rvecs, cal.tvecs, views, cal.std, cal.rms_px)
    out["opencv_ellipses"]["seconds"] = time.process_time() - t0
    cal = calibrate_detected(dets, plate, model="k1k2", arcs=ARCS, first_views=first, weighting=cfg.weighting,
                             extra_sigma_px=extra_px)
    out["conics"] = _errors(cal.K, cal.dist_coeffs, cal.rvecs, cal.tvecs, views, cal.std, cal.rms_px)
    out["conics"]["seconds"] = cal.info["seconds"]
    out["conics"]["rim_passes"] = cal.info["rim_passes"]
    out["conics"]["per_view_rms_px"] = cal.per_view_rms_px.tolist()
    out["conics"]["residual_sigma_px"] = cal.residual_sigma_px
    out["conics"]["noise_model"] = cal.info["noise_model"]
    out["opencv_grid"] = opencv_grid_calibration(images, views, first, plate)
    return out


def synthetic_same_poses(cfg: RunConfig, sigma_px: float, n_draws: int) -> dict:
    """The synthetic-edge mode on the rendered set's camera and poses: exact
    apertures, Gaussian noise of the rendered edges' sigma, ~as many points."""
    views = cfg.views()
    cam = Camera.from_spec(views[0].scene.camera)
    plate = calib.Plate(thickness_mm=cfg.thickness_mm)
    rv = np.array([cv2.Rodrigues(np.asarray(v.R, dtype=np.float64))[0].ravel() for v in views])
    tv = np.array([v.t for v in views])
    draws = []
    for d in range(n_draws):
        sv = synthetic_views(np.random.default_rng(77 + d), plate, cam, rv, tv, sigma_px, 180)
        cal = calib.calibrate(sv, plate, model="k1k2")
        draws.append(_errors(cal.K, cal.dist_coeffs, cal.rvecs, cal.tvecs, views, cal.std, cal.rms_px))
    return summarise(draws)


def summarise(draws: list[dict]) -> dict:
    """Bias (and its standard error), RMS error, mean reported sigma and their
    ratio per parameter; pose errors' RMS over views and draws."""
    s = {}
    for p in PARAMS:
        err = np.array([e[p] for e in draws])
        sd = np.array([e["std"][p] for e in draws])
        rms = float(np.sqrt(np.mean(err**2)))
        s[p] = {
            "bias": float(err.mean()),
            "bias_se": float(err.std(ddof=1) / np.sqrt(len(err))) if len(err) > 1 else float("nan"),
            "rms_error": rms,
            "mean_reported_sigma": float(np.mean(sd)),
            "ratio_rms_to_sigma": rms / float(np.mean(sd)),
        }
    s["rot_deg_rms"] = float(np.sqrt(np.mean(np.concatenate([np.square(e["rot_deg"]) for e in draws]))))
    s["t_mm_rms"] = float(np.sqrt(np.mean(np.concatenate([np.square(e["t_mm"]) for e in draws]))))
    s["rot_deg_max"] = float(max(max(e["rot_deg"]) for e in draws))
    s["t_mm_max"] = float(max(max(e["t_mm"]) for e in draws))
    s["rms_px_mean"] = float(np.mean([e["rms_px"] for e in draws]))
    if all("residual_sigma_px" in e for e in draws):
        r = np.array([e["residual_sigma_px"] for e in draws])
        s["residual_sigma_px"] = {"mean": float(r.mean()), "min": float(r.min()), "max": float(r.max())}
    s["n_draws"] = len(draws)
    return s


def floors(summ: dict) -> dict:
    """The issue's floors on one plate: ours' fx, fy, cx, cy RMS errors 3x below
    both OpenCV pipelines', and RMS / sigma in 0.7-1.4 for the six parameters."""
    out = {}
    for base in ("opencv_grid", "opencv_ellipses"):
        out[f"3x_better_than_{base}"] = {p: summ[base][p]["rms_error"] / summ["conics"][p]["rms_error"] for p in PARAMS[:4]}
    out["ratio_rms_to_sigma"] = {p: summ["conics"][p]["ratio_rms_to_sigma"] for p in PARAMS}
    return out


def print_run(cfg: RunConfig, run: dict) -> None:
    summ, first = run["repeated"], run["draws"][0]
    print(f"\n== rendered, plate {cfg.thickness_mm:g} mm, {cfg.n_views} views ({cfg.view_set} set), {cfg.spp} spp, "
          f"{cfg.sensor}, k1 = -0.12; ours: {cfg.window} windows, {cfg.weighting}; render noise "
          f"{run['render_noise']['sigma_px']:.4f} px {'modelled' if cfg.model_render_noise else 'not modelled'} ==")
    print("draw 0: error (estimate - truth); px, k dimensionless; poses: RMS over views")
    print(f"{'method':<16}" + "".join(f"{p:>9}" for p in PARAMS) + f"{'rot deg':>9}{'t mm':>8}{'RMS px':>8}")
    for m in METHODS:
        e = first[m]
        print(f"{m:<16}" + "".join(f"{e[p]:>9.4f}" for p in PARAMS)
              + f"{np.sqrt(np.mean(np.square(e['rot_deg']))):>9.4f}{np.sqrt(np.mean(np.square(e['t_mm']))):>8.3f}{e['rms_px']:>8.4f}")
    print(f"over {summ['conics']['n_draws']} noise draws: bias (se) | RMS error | RMS / mean reported sigma")
    for m, s in list(summ.items()) + ([("synthetic-edges", run["synthetic_same_poses"])] if run.get("synthetic_same_poses") else []):
        cells = "  ".join(f"{p} {s[p]['bias']:+.4f}({s[p]['bias_se']:.4f})|{s[p]['rms_error']:.4f}|{s[p]['ratio_rms_to_sigma']:.2f}" for p in PARAMS)
        print(f"{m:<16} {cells}  pose rms {s['rot_deg_rms']:.4f} deg {s['t_mm_rms']:.3f} mm")
    r = summ["conics"].get("residual_sigma_px")
    if r:
        print(f"ours: residual_sigma_px {r['mean']:.3f} ({r['min']:.3f}-{r['max']:.3f})")


def run_rendered(cfg: RunConfig, n_draws: int, jobs: int, stored: dict | None, save, max_seconds: float = float("inf")) -> dict:
    """The noise draws of one run (resuming from ``stored``, the run's entry
    of an earlier ``bench_calib.json`` under the same configuration and code;
    stopping early, with the draws done, past ``max_seconds``), each saved by
    ``save(run)`` as it comes; then the synthetic-edge comparison on the same
    poses."""
    from multiprocessing import get_context

    views = cfg.views()  # renders (once) before the workers start
    key = cfg.key()
    old = stored if stored and stored.get("config") == key else {}
    noise = old.get("render_noise") or render_noise_px(cfg)
    extra = noise["sigma_px"] if cfg.model_render_noise else 0.0
    draws: list[dict] = list(old.get("draws", []))[:n_draws]
    if draws:
        print(f"{cfg.name}: resuming after {len(draws)} stored draws", flush=True)
    t0 = time.perf_counter()

    def result(synth=None) -> dict:
        summ = {m: summarise([d[m] for d in draws]) for m in METHODS}
        return {"config": key, "views": [{"tilt_deg": v.tilt_deg, "distance_mm": v.distance_mm} for v in views],
                "render_noise": noise, "edge_sigma_px": float(np.mean([d["edge_sigma_px"] for d in draws])),
                "seconds": float(old.get("seconds", 0.0) + time.perf_counter() - t0), "n_draws": len(draws),
                "repeated": summ, "synthetic_same_poses": synth, "floors": floors(summ), "draws": draws}

    args = [(cfg, d, extra) for d in range(len(draws), n_draws)]
    with get_context("fork").Pool(jobs) as pool:
        for d in pool.imap(one_draw, args):
            draws.append(d)
            save(result())
            print(f"{cfg.name}: draw {len(draws)}/{n_draws} ({time.perf_counter() - t0:.0f} s)", flush=True)
            if time.perf_counter() - t0 > max_seconds:
                print(f"{cfg.name}: stopping after {len(draws)} draws (--max-seconds {max_seconds:g})", flush=True)
                pool.terminate()
                break
    sigma = float(np.mean([d["edge_sigma_px"] for d in draws]))
    run = result(old.get("synthetic_same_poses") if old.get("n_draws") == len(draws) else
                 synthetic_same_poses(cfg, sigma, min(len(draws), 10)))
    save(run)
    print_run(cfg, run)
    print("floors:", {k: {p: round(x, 2) for p, x in v.items()} for k, v in run["floors"].items()})
    return run
