"""Section V-B's set-up: the paper's constants and tables, the job's
configuration, the scenes (plate posed at the paper's reference angles, stage
positions, tilts), measuring a frame, the content-hash caches and the stage
calibration. The job itself is :mod:`experiments.section_vb`.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._errors import ExperimentError

#: The paper's reference angles (Table I, degrees): the plate normal from its calibration.
PAPER_REFERENCE_DEG = (89.72, 76.73, 13.27)
#: Table II's circle centres in the world frame (mm): (x, y) per circle 1..6, z = 10.
TABLE2_XY_MM = ((0.0, 0.0), (185.0, 0.0), (0.0, 37.0), (185.0, 37.0), (0.0, 74.0), (0.0, 148.0))
#: z of the circle centres (the plate's front face) in the paper's world frame (mm).
WORLD_Z_MM = 10.0
#: Focused distance of Section V-B-2 (mm).
DISTANCE_MM = 864.0

#: The paper's printed Table I (degrees): reference, circles 1..6, average, deviations.
PAPER_TABLE1 = {
    "reference": (89.72, 76.73, 13.27),
    "circles": ((88.73, 76.06, 13.99), (89.61, 74.99, 15.01), (88.75, 76.54, 13.52),
                (89.87, 76.39, 13.61), (89.11, 76.43, 13.60), (87.46, 77.93, 12.34)),
    "average": (88.92, 76.39, 13.68),
    "deviation": (0.80, 0.34, 0.41),
}
#: The paper's printed Table II (mm): estimated (x, y, z) per circle 1..6, and the deviations.
PAPER_TABLE2 = {
    "estimated": ((0.38, 0.63, 8.05), (184.78, -0.03, 11.01), (0.24, 37.27, 9.31),
                  (184.64, 37.43, 9.15), (0.26, 74.34, 8.92), (0.46, 148.60, 7.92)),
    "deviation": (0.32, 0.38, 1.28),
}


@dataclass(frozen=True)
class SectionVBConfig:
    """Settings of the job. ``scale`` shrinks the sensor (pixels and focal
    length together, the field of view unchanged): 1 is the paper's 640 x 480,
    0.5 the 320 x 240 variant of the tests. ``stage_offsets_mm[0]`` must be 0:
    that position defines the world frame and is the image measured."""

    scale: float = 1.0
    spp: int = 16
    seed: int = 0
    reference_deg: tuple[float, float, float] = PAPER_REFERENCE_DEG
    stage_offsets_mm: tuple[float, ...] = (0.0, -30.0)
    calib_model: str = "k1k2"
    detector: str = "gradient"
    tilts_deg: tuple[float, ...] = (5.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0)
    tilt_spp: int = 16
    #: Tilts (deg) of the independent frames that estimate the edge detector's offset and the
    #: chain's bias (Type B): the operating point's 13.3 deg bracketed by about +-3 deg, since
    #: the bias changes with the tilt (the back-rim arc is ~2 px wide at 8 deg, ~5 px at 22 deg).
    bias_tilts_deg: tuple[float, ...] = (10.0, 16.5)
    progress: bool = True

    @classmethod
    def quick(cls) -> "SectionVBConfig":
        """The tiny variant (320 x 240, 4 spp, two tilts) for the tests (at 160 x 120 the
        holes are 7 px in radius and the two-rim fits break down)."""
        return cls(scale=0.5, spp=4, tilts_deg=(25.0, 40.0), tilt_spp=4, bias_tilts_deg=(8.0,), progress=False)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# --------------------------------------------------------------------------- set-up
def paper_plate_to_camera(reference_deg, distance_mm: float = DISTANCE_MM, plate=None):
    """Plate-to-camera pose whose plate normal (into the plate) makes the angles
    ``reference_deg`` = (alpha, beta, gamma) with the camera's x, y, z axes, with
    the centre of the hole grid on the optical axis at ``distance_mm`` and the
    plate's x axis in the camera's x-z plane (a row of holes runs along +u)."""
    import render

    plate = plate or render.PlateSpec()
    n_in = np.cos(np.deg2rad(np.asarray(reference_deg, dtype=float)))
    if not np.isclose(np.linalg.norm(n_in), 1.0, atol=1e-3):
        raise ExperimentError(f"reference angles {tuple(reference_deg)} are not the direction angles of a unit "
                              f"vector (sum of cos^2 = {np.sum(n_in**2):.5f})")
    z_p = -n_in / np.linalg.norm(n_in)  # the plate's z axis faces the camera
    x_p = np.array([1.0, 0.0, 0.0]) - z_p[0] * z_p
    x_p /= np.linalg.norm(x_p)
    R = np.column_stack([x_p, np.cross(z_p, x_p), z_p])
    centre = np.array([0.5 * (plate.cols - 1) * plate.pitch_x_mm, 0.5 * (plate.rows - 1) * plate.pitch_y_mm, 0.0])
    return render.Pose.from_matrix(R, np.array([0.0, 0.0, distance_mm]) - R @ centre)


def tilt_reference_deg(tilt_deg: float) -> tuple[float, float, float]:
    """Direction angles of a normal tilted ``tilt_deg`` about the camera's x axis."""
    return (90.0, 90.0 - tilt_deg, tilt_deg)


def scaled_scene(cfg: SectionVBConfig, reference_deg=None, stage_offset_mm: float = 0.0):
    """:func:`render.default_scene` with the sensor scaled by ``cfg.scale``, the
    plate inclined to ``reference_deg`` and moved ``stage_offset_mm`` along its
    normal (world frame = plate frame at stage 0; the camera stays put)."""
    import render

    base = render.default_scene()
    s = float(cfg.scale)
    cam = base.camera
    w, h = int(round(cam.width * s)), int(round(cam.height * s))
    if w < 32 or h < 24:
        raise ExperimentError(f"scale {s} gives a {w} x {h} sensor: too small to measure the holes")
    pose = paper_plate_to_camera(reference_deg or cfg.reference_deg, DISTANCE_MM, base.plate)
    scene = base.with_camera(width=w, height=h, fx=cam.fx * s, fy=cam.fy * s, cx=(cam.cx + 0.5) * s - 0.5,
                             cy=(cam.cy + 0.5) * s - 0.5, pose=pose)
    return dataclasses.replace(scene, plate_pose=render.Pose((0.0, 0.0, 0.0), (0.0, 0.0, float(stage_offset_mm))))


def estimate_plate(scene):
    """The plate as :func:`estimate.measure` wants it."""
    import estimate

    p = scene.plate
    return estimate.PlateModel(p.rows, p.cols, p.pitch_x_mm, p.pitch_y_mm, p.hole_radius_mm, p.thickness_mm)


def calib_plate(scene):
    """The plate as :mod:`calib` wants it."""
    import calib

    p = scene.plate
    return calib.Plate(p.rows, p.cols, p.pitch_x_mm, p.pitch_y_mm, p.hole_radius_mm, p.thickness_mm)


# --------------------------------------------------------------------------- measuring
def _orient_ids(ms, rows: int):
    """Hole ids with the plate frame right-handed.

    Seen from its front, the plate's (x, y) -> image (u, v) map reverses
    orientation (v points down, z towards the camera). ``estimate.identify_grid``
    orients cols along +u and rows along +v, which for a front view is the
    mirror image of the plate; where the measured ids are mirrored the rows
    are renumbered ``rows - 1 - row`` (a no-op once the grid follows the plate
    frame). Returns (measurements keyed by hole, whether they were flipped)."""
    pts = {m.hole: np.asarray(m.blob.centroid, float) for m in ms if m.hole[0] >= 0}
    if len(pts) < 3:
        raise ExperimentError(f"only {len(pts)} holes identified: cannot orient the grid")
    ids = np.array(list(pts), float)
    uv = np.array(list(pts.values()))
    A = np.column_stack([ids[:, 1], ids[:, 0], np.ones(len(ids))])  # (col, row, 1) -> (u, v), affine
    coef, *_ = np.linalg.lstsq(A, uv, rcond=None)
    flip = float(np.linalg.det(coef[:2].T)) > 0
    out = {}
    for m in ms:
        if m.hole[0] < 0:
            continue
        key = (rows - 1 - m.hole[0], m.hole[1]) if flip else m.hole
        out[key] = m
    return out, flip


def measure_frame(image, K, dist, scene, detector: str):
    """All holes of one image through :func:`estimate.measure`: (dict hole ->
    Measurement, list of failures, whether the grid ids were mirrored)."""
    import estimate

    w, h = scene.camera.width, scene.camera.height
    cam = estimate.CameraModel(np.asarray(K, float), tuple(float(x) for x in dist), (w, h))
    failures: list = []
    try:
        ms = estimate.measure(image, cam, estimate_plate(scene), detector=detector, failures=failures)
    except estimate.EstimateError as exc:
        raise ExperimentError(f"estimate.measure failed on the rendered frame: {type(exc).__name__}: {exc}") from exc
    by_hole, flipped = _orient_ids(ms, scene.plate.rows)
    return by_hole, failures, flipped


# --------------------------------------------------------------------------- caching
def code_version() -> str:
    """A hash of the measuring and calibrating code (the ``estimate`` and ``calib``
    packages' sources): part of every cache key whose content they compute, so a
    changed detector or solver never reads a stale calibration or bias."""
    import calib
    import estimate

    h = hashlib.sha256()
    for pkg in (estimate, calib):
        for f in sorted(Path(pkg.__file__).parent.glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _hash(obj) -> str:
    from .store import canonical_json

    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()[:20]


def frames_for(scenes, spp: int, seed: int, root: Path, progress: bool, desc: str):
    """Render (or read from the content-hash cache under ``root``) each scene."""
    from .frame_cache import cached_render

    from tqdm import tqdm

    return [cached_render(s, spp=spp, seed=seed + i, root=root)
            for i, s in enumerate(tqdm(scenes, desc=desc, disable=not progress, leave=False))]


def _stage_views(holes_per_view, measured, offsets, scene) -> list:
    """:class:`calib.View` per stage position: the edge points ``holes_per_view``
    (hole -> (N, 2) distorted px), each hole's per-point sigmas and its
    ``points_per_independent`` from the measurement (neighbouring subpixel
    points share pixels: without it the calibration's covariance counts each
    point as independent and is about sqrt(2.2) too small for the gradient detector)."""
    import calib

    views = []
    for holes, by_hole, off in zip(holes_per_view, measured, offsets):
        views.append(calib.View(holes, (scene.camera.width, scene.camera.height),
                                sigmas={k: np.maximum(m.edges.sigma_px, 1e-3) for k, m in by_hole.items()
                                        if np.all(np.isfinite(m.edges.sigma_px))},
                                pose_group="stage", stage_offset_mm=(0.0, 0.0, float(off)), name=f"stage{off:+g}mm",
                                points_per_independent={k: float(max(m.edges.points_per_independent, 1.0))
                                                        for k, m in by_hole.items()}))
    return views


def _theta(cal) -> list[float]:
    from .section_vb_circles import _calib_parts

    return [float(x) for x in _calib_parts(cal)[1]]


def calibrate_stage_views(frames, offsets, cfg: SectionVBConfig, cache: Path):
    """Tsai's mono-view non-coplanar calibration: the plate at ``offsets`` (mm,
    along its normal) seen from one camera pose, one pose group with known
    stage offsets in :func:`calib.calibrate`. Nominal camera for the first
    measurement: the design values (fx = fy = 1900 px scaled, centred
    principal point, k1 = -0.15).

    Also re-calibrates with each aperture arc's edge points moved
    ``+-OFFSET_STEP_PX`` outward (:mod:`experiments.section_vb_offset`: the
    edge detector's offset through the calibration); their parameters are
    ``info["offset_shifts"]``. Both are cached in ``cache`` by a hash of the
    frames' settings."""
    import calib
    from .frame_cache import frame_key
    from .section_vb_offset import ARCS, OFFSET_STEP_PX, calibration_view_labels, shifted_views

    scene = frames[0].scene
    key = _hash({"frames": [frame_key(f.scene, f.spp, f.seed, f.variant) for f in frames],
                 "offsets": list(offsets), "model": cfg.calib_model, "detector": cfg.detector, "v": 2,
                 "code": code_version()})
    path = cache / f"calibration_{key}.json"
    shifts_path = cache / f"calibration_{key}_offset_shifts.json"
    if path.is_file() and shifts_path.is_file():
        import json

        return calib.Calibration.load(path), {"cached": True, "path": path.name,
                                              "offset_shifts": json.loads(shifts_path.read_text())}
    measured, flipped = [], []
    for fr in frames:
        by_hole, _, fl = measure_frame(fr.image, scene.camera.K, scene.camera.distortion, scene, cfg.detector)
        measured.append(by_hole)
        flipped.append(fl)
    holes = [{k: m.edges.xy for k, m in by_hole.items()} for by_hole in measured]
    try:
        cal = calib.calibrate(_stage_views(holes, measured, offsets, scene), calib_plate(scene), model=cfg.calib_model)
        labels = calibration_view_labels(cal, scene.plate, holes)
        shifts = {"h_px": OFFSET_STEP_PX, "names": list(cal.parameter_names)}
        for arc, name in enumerate(ARCS):
            for sgn, tag in ((1.0, "+"), (-1.0, "-")):
                delta = [0.0, 0.0]
                delta[arc] = sgn * OFFSET_STEP_PX
                moved = shifted_views(holes, labels, tuple(delta))
                shifts[name + tag] = _theta(calib.calibrate(_stage_views(moved, measured, offsets, scene),
                                                            calib_plate(scene), model=cfg.calib_model))
    except calib.CalibError as exc:
        raise ExperimentError(f"calibration failed: {type(exc).__name__}: {exc}") from exc
    from .report import write_json

    cache.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.json")
    cal.save(tmp)
    tmp.replace(path)
    write_json(shifts_path, shifts)
    return cal, {"cached": False, "path": path.name, "grid_ids_mirrored": flipped, "offset_shifts": shifts}
