"""Section V-B of the paper re-created in simulation: calibrate, then Tables I and II.

The paper (Safaee-Rad et al. 1992, Section V-B) calibrates a camera with Tsai's
mono-view non-coplanar method (one plate, moved by a translation stage to two
known positions), then measures six holes of its 6 x 5 calibration plate (the
first and last columns) through the seven-step chain of V-B-1 and reports

* Table I: the angles alpha, beta, gamma of each circle's normal to the camera's
  x, y, z axes, the reference angles (the plate normal from the calibration),
  their average and the average deviation ``|reference - average|``;
* Table II: each centre in the world frame (the circle centres at z = 10 mm),
  reference and estimated (the camera-frame centre mapped through the
  calibrated camera pose), and the mean ``|reference - estimate|`` per axis.

Here the "real image" is a Mitsuba 3 render of :func:`render.default_scene`
(back-lit 6 mm plate of 25 mm holes at 37 mm pitch, 864 mm away, fx = fy =
1900 px, k1 = -0.15, 640 x 480, the ``ccd_1990`` EMVA 1288 sensor) with the
plate inclined to the paper's reference angles (89.72, 76.73, 13.27 deg), so
every number also has an exact truth.

Pipeline (:func:`run_section_vb`):

1. render the plate at two stage positions along its normal (``stage_offsets_mm``);
2. measure every hole (:func:`estimate.measure`, gradient edges, the two-rim
   thick-plate fit) with the nominal camera, and give the edge points to
   :func:`calib.calibrate` as one pose group with two known stage offsets
   (Tsai's non-coplanar set-up): K, distortion and the plate pose;
3. re-measure the stage-0 image with the calibrated camera and take the six
   holes of Table II: camera-frame circle (two-rim fit), angles of its normal,
   centre mapped to the world frame;
4. standard uncertainties (:func:`circle_uncertainties`): edge noise through the
   two-rim fit (first order, its own covariance) and the calibration covariance
   propagated by central differences through the whole chain (undistortion,
   fit, world mapping), jointly for every circle and the reference, so the
   correlations the calibration induces between them are kept;
5. the tilt sweep (:func:`tilt_sweep`): the plate rendered at several tilts and
   measured with the calibrated camera; normal and depth error against the truth.

Angles: the paper's normal points into the plate (gamma = 13.27 deg, near the
optical axis); ours faces the camera (``shared/CONVENTIONS.md``), so the
tables use ``-normal``. World frame: the plate frame at stage position 0
shifted by ``WORLD_Z_MM`` along its normal, so the front face lies at
``z_w = 10 mm`` as in Table II.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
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
    #: Tilts (deg) of the independent frames that estimate the edge detector's offset (Type B).
    bias_tilts_deg: tuple[float, ...] = (8.0, 22.0)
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
def _hash(obj) -> str:
    from .store import canonical_json

    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()[:20]


def frames_for(scenes, spp: int, seed: int, root: Path, progress: bool, desc: str):
    """Render (or read from the content-hash cache under ``root``) each scene."""
    from .frame_cache import cached_render

    from tqdm import tqdm

    return [cached_render(s, spp=spp, seed=seed + i, root=root)
            for i, s in enumerate(tqdm(scenes, desc=desc, disable=not progress, leave=False))]


def calibrate_stage_views(frames, offsets, cfg: SectionVBConfig, cache: Path):
    """Tsai's mono-view non-coplanar calibration: the plate at ``offsets`` (mm,
    along its normal) seen from one camera pose, one pose group with known
    stage offsets in :func:`calib.calibrate`; cached in ``cache`` by a hash of
    the frames' settings. Nominal camera for the first measurement: the
    design values (fx = fy = 1900 px scaled, centred principal point, k1 = -0.15)."""
    import calib
    from .frame_cache import frame_key

    scene = frames[0].scene
    key = _hash({"frames": [frame_key(f.scene, f.spp, f.seed, f.variant) for f in frames],
                 "offsets": list(offsets), "model": cfg.calib_model, "detector": cfg.detector})
    path = cache / f"calibration_{key}.json"
    if path.is_file():
        return calib.Calibration.load(path), {"cached": True, "path": path.name}
    views, flipped = [], []
    for i, (fr, off) in enumerate(zip(frames, offsets)):
        by_hole, _, fl = measure_frame(fr.image, scene.camera.K, scene.camera.distortion, scene, cfg.detector)
        flipped.append(fl)
        views.append(calib.View({k: m.edges.xy for k, m in by_hole.items()}, (scene.camera.width, scene.camera.height),
                                sigmas={k: np.maximum(m.edges.sigma_px, 1e-3) for k, m in by_hole.items()
                                        if np.all(np.isfinite(m.edges.sigma_px))},
                                pose_group="stage", stage_offset_mm=(0.0, 0.0, float(off)), name=f"stage{off:+g}mm"))
    try:
        cal = calib.calibrate(views, calib_plate(scene), model=cfg.calib_model)
    except calib.CalibError as exc:
        raise ExperimentError(f"calibration failed: {type(exc).__name__}: {exc}") from exc
    cache.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.json")
    cal.save(tmp)
    tmp.replace(path)
    return cal, {"cached": False, "path": path.name, "grid_ids_mirrored": flipped}


# --------------------------------------------------------------------------- one circle
def _calib_parts(cal):
    """Named calibration parameters -> (K, dist, R, t) of stage position 0."""
    from scipy.spatial.transform import Rotation

    names = list(cal.parameter_names)
    theta = np.array([_param_value(cal, n) for n in names])

    def unpack(th):
        v = dict(zip(names, th))
        K = np.array(cal.K, float).copy()
        K[0, 0], K[1, 1], K[0, 2], K[1, 2] = v["fx"], v["fy"], v["cx"], v["cy"]
        if "skew" in v:
            K[0, 1] = v["skew"]
        dist = np.array(cal.dist_coeffs, float).copy()
        for j, n in enumerate(("k1", "k2", "p1", "p2", "k3")):
            if n in v:
                dist[j] = v[n]
        rv = np.array([v["r0x"], v["r0y"], v["r0z"]])
        t = np.array([v["t0x"], v["t0y"], v["t0z"]])
        return K, dist, Rotation.from_rotvec(rv).as_matrix(), t

    return names, theta, unpack


def _param_value(cal, name: str) -> float:
    cam = cal.camera_values
    if name in cam:
        return cam[name]
    if name[0] in "rt" and name[1] == "0" and name[2] in "xyz":
        vec = cal.rvecs[0] if name[0] == "r" else cal.tvecs[0]
        return float(vec["xyz".index(name[2])])
    raise ExperimentError(f"calibration parameter {name!r} is not handled (only one pose group is)")


def paper_angles_deg(normal_facing_camera) -> np.ndarray:
    """Table I's (alpha, beta, gamma), degrees, of the normal pointing into the plate."""
    from uncertainty import paper_angles

    return np.rad2deg(paper_angles(-np.asarray(normal_facing_camera, float)))


def to_world(center_cam, R, t) -> np.ndarray:
    """Camera-frame point -> the paper's world frame (plate frame + WORLD_Z_MM along z)."""
    return R.T @ (np.asarray(center_cam, float) - t) + np.array([0.0, 0.0, WORLD_Z_MM])


def _circle_outputs(points_distorted, K, dist, R, t, radius, thickness, start):
    """(alpha, beta, gamma [deg], x_w, y_w, z_w [mm]) of one hole, and its fit."""
    import estimate
    from estimate.distortion import undistort_pixels

    und = undistort_pixels(points_distorted, K, dist)
    fit = estimate.fit_two_rim_pose(und, K, radius, thickness, initial=start)
    return np.concatenate([paper_angles_deg(fit.front.normal), to_world(fit.front.center, R, t)]), fit


def _fit_output_jacobian(fit, R) -> np.ndarray:
    """d(angles [deg], world xyz) / d(two-rim params c (3), a, b) (6, 5)."""
    c, n = fit.front.center, fit.front.normal
    a, b = fit.params[3], fit.params[4]
    scale = math.sqrt(1.0 + a * a + b * b)
    P = (np.eye(3) - np.outer(n, n)) / scale
    dn = P @ fit.normal_basis.T  # (3, 2)
    m = -n  # into the plate
    dang_dm = np.diag(-1.0 / np.sqrt(np.maximum(1.0 - m**2, 1e-300))) * (180.0 / math.pi)
    G = np.zeros((6, 5))
    G[:3, 3:5] = dang_dm @ (-dn)
    G[3:, :3] = R.T
    del c
    return G


@dataclass
class CircleResults:
    """The six circles of Table II and the reference, with their joint covariance.

    ``values`` is the vector ``[ref alpha, beta, gamma, then per circle alpha,
    beta, gamma, x_w, y_w, z_w]`` (deg, mm); ``cov_edge`` its covariance from
    the edge noise (per-circle blocks), ``cov_calib`` from the calibration."""

    holes: list[tuple[int, int]]
    values: np.ndarray
    cov_edge: np.ndarray
    cov_calib: np.ndarray
    truth: np.ndarray
    fits: list = field(default_factory=list)
    measurements: dict = field(default_factory=dict)
    #: Covariance of the edge detector's systematic offset (Type B, common to all circles).
    cov_bias: np.ndarray | None = None

    @property
    def cov(self) -> np.ndarray:
        out = self.cov_edge + self.cov_calib
        return out if self.cov_bias is None else out + self.cov_bias

    def ref_slice(self) -> slice:
        return slice(0, 3)

    def circle_slice(self, i: int) -> slice:
        return slice(3 + 6 * i, 9 + 6 * i)


def circle_uncertainties(measurements: dict, holes, cal, scene, progress: bool = False) -> CircleResults:
    """Estimates and standard uncertainties of the six circles and the reference.

    Edge noise: each hole's two-rim fit covariance ``s^2 (J^T J)^-1`` (first
    order; ``s`` the edge detector's per-point sigma) mapped to angles and world
    coordinates. Calibration: central differences of the whole chain
    (undistortion of the edge points, two-rim fit, world mapping, reference
    normal) in each calibrated parameter, ``J Sigma_calib J^T`` with the
    calibration's full covariance (intrinsics and pose together)."""
    from tqdm import tqdm

    names, theta, unpack = _calib_parts(cal)
    Sigma = np.asarray(cal.covariance, float)
    K, dist, R, t = unpack(theta)
    plate = scene.plate
    radius, thick = plate.hole_radius_mm, plate.thickness_mm
    missing = [h for h in holes if h not in measurements]
    if missing:
        raise ExperimentError(f"holes {missing} of Table II were not measured")

    def outputs(th, starts=None):
        Kt, dt, Rt, tt = unpack(th)
        ref = paper_angles_deg(Rt[:, 2])
        vals, fits = [ref], []
        for i, h in enumerate(holes):
            start = None if starts is None else starts[i].front
            v, fit = _circle_outputs(measurements[h].edges.xy, Kt, dt, Rt, tt, radius, thick, start)
            vals.append(v)
            fits.append(fit)
        return np.concatenate(vals), fits

    y0, fits = outputs(theta)
    n_out = len(y0)
    cov_edge = np.zeros((n_out, n_out))
    for i, fit in enumerate(fits):
        G = _fit_output_jacobian(fit, R)
        s = slice(3 + 6 * i, 9 + 6 * i)
        cov_edge[s, s] = G @ fit.covariance[:5, :5] @ G.T
    sd = np.sqrt(np.maximum(np.diag(Sigma), 0.0))
    J = np.zeros((n_out, len(theta)))
    for j in tqdm(range(len(theta)), desc="calibration sensitivities", disable=not progress, leave=False):
        h = 0.5 * sd[j] if sd[j] > 0 else 1e-6 * max(abs(theta[j]), 1.0)
        tp, tm = theta.copy(), theta.copy()
        tp[j] += h
        tm[j] -= h
        J[:, j] = (outputs(tp, fits)[0] - outputs(tm, fits)[0]) / (2 * h)
    cov_calib = J @ Sigma @ J.T
    truth = _truth_vector(scene, holes)
    return CircleResults(list(holes), y0, cov_edge, 0.5 * (cov_calib + cov_calib.T), truth, fits,
                         {h: measurements[h] for h in holes})


# --------------------------------------------------------------------------- edge offset (Type B)
def _nearest_on_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """The nearest point of the closed polyline ``poly`` to each of ``points``."""
    from scipy.spatial import cKDTree

    a, b = poly, np.roll(poly, -1, axis=0)
    _, idx = cKDTree(a).query(points, k=3)
    best, near = np.full(len(points), np.inf), np.zeros_like(points)
    for j in np.concatenate([idx, (idx - 1) % len(a)], axis=1).T:
        ab = b[j] - a[j]
        t = np.clip(np.einsum("ij,ij->i", points - a[j], ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
        q = a[j] + t[:, None] * ab
        d = np.linalg.norm(points - q, axis=1)
        better = d < best
        best[better], near[better] = d[better], q[better]
    return near


def arc_labels(points: np.ndarray, front_px: np.ndarray, back_px: np.ndarray) -> np.ndarray:
    """0 for the points nearer the front rim's image curve, 1 for the back rim's."""
    df = np.linalg.norm(points - _nearest_on_polyline(points, front_px), axis=1)
    db = np.linalg.norm(points - _nearest_on_polyline(points, back_px), axis=1)
    return (db < df).astype(int)


def signed_offsets(points: np.ndarray, curve_px: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Signed distance (px) of each point from ``curve_px``: > 0 outside (away from ``centre``)."""
    q = _nearest_on_polyline(points, curve_px)
    d = np.linalg.norm(points - q, axis=1)
    return np.where(np.linalg.norm(points - centre, axis=1) >= np.linalg.norm(q - centre, axis=1), d, -d)


@dataclass(frozen=True)
class EdgeOffset:
    """The edge detector's mean signed offset per arc (px, > 0 outward) from
    frames with known truth that are not the measured frame: ``offset_px``
    (front arc, back arc), ``u_offset_px`` their Type A standard uncertainties
    (scatter of the per-hole means / sqrt(holes)), ``n_holes`` and the frames'
    tilts. ``u_type_b_px = sqrt(offset^2 + u^2)`` is the standard uncertainty
    the uncorrected offset contributes (GUM F.2.4.5: a known bias left
    uncorrected, added to the uncertainty)."""

    offset_px: tuple[float, float]
    u_offset_px: tuple[float, float]
    n_holes: int
    tilts_deg: tuple[float, ...]

    @property
    def u_type_b_px(self) -> tuple[float, float]:
        return tuple(float(math.hypot(b, u)) for b, u in zip(self.offset_px, self.u_offset_px))

    def to_dict(self) -> dict:
        return dict(dataclasses.asdict(self), u_type_b_px=list(self.u_type_b_px))


def edge_offset(cfg: SectionVBConfig, root: Path) -> EdgeOffset:
    """Measure :class:`EdgeOffset` on renders of the plate at ``cfg.bias_tilts_deg``
    (seeds ``cfg.seed + 500 + k``, never the measured frame's), each hole's edge
    points (true camera: the offset is the detector's, not the calibration's)
    against its exact distorted rim images; cached under ``root``."""
    import render

    from .frame_cache import frame_key
    from .report import write_json

    scenes = [scaled_scene(cfg, tilt_reference_deg(t)) for t in cfg.bias_tilts_deg]
    seeds = [cfg.seed + 500 + k for k in range(len(scenes))]
    key = _hash({"frames": [frame_key(sc, cfg.spp, sd, render.DEFAULT_VARIANT) for sc, sd in zip(scenes, seeds)],
                 "detector": cfg.detector, "v": 1})
    path = root / f"edge_offset_{key}.json"
    if path.is_file():
        d = json.loads(path.read_text())
        return EdgeOffset(tuple(d["offset_px"]), tuple(d["u_offset_px"]), d["n_holes"], tuple(d["tilts_deg"]))
    per_hole = []  # (front mean, back mean) per hole
    for sc, sd in zip(scenes, seeds):
        (frame,) = frames_for([sc], cfg.spp, sd, root / "frames", False, "")
        by_hole, _, _ = measure_frame(frame.image, sc.camera.K, sc.camera.distortion, sc, cfg.detector)
        for h, m in by_hole.items():
            tr = frame.truth.hole(*h)
            pts = np.asarray(m.edges.xy, float)
            lab = arc_labels(pts, tr.front_boundary_px, tr.back_boundary_px)
            centre = tr.aperture_boundary_px.mean(axis=0)
            means = []
            for arc, curve in ((0, tr.front_boundary_px), (1, tr.back_boundary_px)):
                sel = lab == arc
                means.append(float(np.mean(signed_offsets(pts[sel], curve, centre))) if sel.sum() >= 5 else np.nan)
            per_hole.append(means)
    a = np.array(per_hole, float)
    off, u = [], []
    for k in range(2):
        col = a[:, k][np.isfinite(a[:, k])]
        if len(col) < 2:
            raise ExperimentError("edge offset: fewer than two holes with a measurable arc")
        off.append(float(col.mean()))
        u.append(float(col.std(ddof=1) / math.sqrt(len(col))))
    result = EdgeOffset(tuple(off), tuple(u), int(len(a)), tuple(float(t) for t in cfg.bias_tilts_deg))
    write_json(path, result.to_dict())
    return result


def _shift_outward(points: np.ndarray, labels: np.ndarray, delta: tuple[float, float]) -> np.ndarray:
    """Move each point ``delta[label]`` px away from the points' centroid."""
    c = points.mean(axis=0)
    r = points - c
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    return points + np.asarray(delta, float)[labels][:, None] * r


def bias_covariance(measurements: dict, holes, fits, offset: EdgeOffset, unpack, theta) -> np.ndarray:
    """Covariance of the outputs from the uncorrected edge offset: central
    differences of the chain in a common outward shift of each arc's points
    (labels from the fitted rims' images), ``J diag(u_B^2) J^T``; the shift is
    common to every hole, so the circles (and their average) are fully correlated."""
    K, dist, R, t = unpack(theta)
    labels = {}
    for h, fit in zip(holes, fits):
        pts = np.asarray(measurements[h].edges.xy, float)
        labels[h] = arc_labels(pts, _distorted_rim(fit.front, K, dist), _distorted_rim(fit.back, K, dist))
    radius = fits[0].front.radius
    cols = []
    for arc in range(2):
        h_px = 0.05
        vals = []
        for sgn in (1.0, -1.0):
            delta = [0.0, 0.0]
            delta[arc] = sgn * h_px
            out = [np.zeros(3)]  # the reference (calibration) does not see the test frame's edges
            for h, fit in zip(holes, fits):
                pts = _shift_outward(np.asarray(measurements[h].edges.xy, float), labels[h], tuple(delta))
                v, _ = _circle_outputs(pts, K, dist, R, t, radius, fit.thickness_mm, fit.front)
                out.append(v)
            vals.append(np.concatenate(out))
        J = (vals[0] - vals[1]) / (2 * h_px)
        J[:3] = 0.0
        cols.append(J)
    J = np.column_stack(cols)
    return J @ np.diag(np.square(offset.u_type_b_px)) @ J.T


def _distorted_rim(circle, K, dist, n: int = 360) -> np.ndarray:
    from estimate.distortion import distort_pixels
    from estimate.projection import project_points

    return distort_pixels(project_points(circle.points(n), K), K, dist)


def _truth_vector(scene, holes) -> np.ndarray:
    """The exact values of :attr:`CircleResults.values` (stage position 0)."""
    T = scene.plate_to_camera
    vals = [paper_angles_deg(T.R[:, 2])]
    for h in holes:
        xy = np.array([h[1] * scene.plate.pitch_x_mm, h[0] * scene.plate.pitch_y_mm])
        vals.append(np.concatenate([paper_angles_deg(T.R[:, 2]), xy, [WORLD_Z_MM]]))
    return np.concatenate(vals)


def table2_holes(scene) -> list[tuple[int, int]]:
    """(row, col) of Table II's circles 1..6 on the plate."""
    p = scene.plate
    out = []
    for x, y in TABLE2_XY_MM:
        c, r = x / p.pitch_x_mm, y / p.pitch_y_mm
        if abs(c - round(c)) > 1e-9 or abs(r - round(r)) > 1e-9:
            raise ExperimentError(f"Table II's centre ({x}, {y}) mm is not a hole of the plate")
        out.append((int(round(r)), int(round(c))))
    return out


# --------------------------------------------------------------------------- tilt sweep
@dataclass(frozen=True)
class TiltPoint:
    """The plate at one tilt: per hole, normal error (deg) and depth error
    (camera z, mm) against the truth, with their standard uncertainties from the
    edge noise (the two-rim fit's covariance)."""

    tilt_deg: float
    holes: list
    normal_error_deg: list
    depth_error_mm: list
    u_normal_deg: list
    u_depth_mm: list
    n_failed: int

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def tilt_point(frame, cal, scene, tilt: float, detector: str) -> TiltPoint:
    """Measure every hole of ``frame`` with the calibrated camera, compare with its truth."""
    by_hole, failures, _ = measure_frame(frame.image, cal.K, cal.dist_coeffs, scene, detector)
    rows = []
    for h, m in sorted(by_hole.items()):
        fit = m.two_rim
        if fit is None:
            continue
        tr = frame.truth.hole(*h).front
        err = math.degrees(math.acos(float(np.clip(fit.front.normal @ tr.normal, -1.0, 1.0))))
        rows.append((list(h), err, float(fit.front.center[2] - tr.center[2]), fit.sigma_normal_deg,
                     float(fit.sigma_center_mm[2])))
    if not rows:
        raise ExperimentError(f"no hole measured at tilt {tilt} deg")
    cols = list(zip(*rows))
    return TiltPoint(float(tilt), list(cols[0]), list(cols[1]), list(cols[2]), list(cols[3]), list(cols[4]),
                     len(failures))


def tilt_sweep(cfg: SectionVBConfig, cal, root: Path) -> list[TiltPoint]:
    """:func:`tilt_point` at each of ``cfg.tilts_deg``; each point written to
    ``root/tilt/<hash>.json`` when done, so a rerun resumes."""
    from tqdm import tqdm

    from .frame_cache import frame_key
    from .report import write_json
    import render

    out = []
    for k, tilt in enumerate(tqdm(cfg.tilts_deg, desc="tilt sweep", disable=not cfg.progress, leave=False)):
        scene = scaled_scene(cfg, tilt_reference_deg(tilt))
        seed = cfg.seed + 100 + k
        key = _hash({"frame": frame_key(scene, cfg.tilt_spp, seed, render.DEFAULT_VARIANT),
                     "K": np.asarray(cal.K).tolist(), "dist": np.asarray(cal.dist_coeffs).tolist(),
                     "detector": cfg.detector})
        path = root / "tilt" / f"{key}.json"
        if path.is_file():
            out.append(TiltPoint(**json.loads(path.read_text())))
            continue
        frame = frames_for([scene], cfg.tilt_spp, seed, root / "frames", False, "")[0]
        point = tilt_point(frame, cal, scene, tilt, cfg.detector)
        write_json(path, point.to_dict())
        out.append(point)
    return out


# --------------------------------------------------------------------------- the job
@dataclass
class SectionVBResult:
    """Everything the report needs."""

    config: SectionVBConfig
    scene: object
    frame: object
    calibration: object
    calib_info: dict
    circles: CircleResults
    tilts: list
    grid_ids_mirrored: bool
    timings_s: dict
    edge_offset: EdgeOffset | None = None


def run_section_vb(out: Path, cfg: SectionVBConfig | None = None) -> SectionVBResult:
    """Render, calibrate, measure the six holes, sweep the tilt (module docstring).
    Frames and the calibration are cached under ``out`` by content hash."""
    import time

    cfg = cfg or SectionVBConfig()
    if len(cfg.stage_offsets_mm) < 2 or cfg.stage_offsets_mm[0] != 0.0:
        raise ExperimentError(f"stage_offsets_mm must start at 0 and hold two or more positions, got {cfg.stage_offsets_mm}")
    out = Path(out)
    timings = {}
    t0 = time.perf_counter()
    scenes = [scaled_scene(cfg, stage_offset_mm=off) for off in cfg.stage_offsets_mm]
    frames = frames_for(scenes, cfg.spp, cfg.seed, out / "frames", cfg.progress, "render stage positions")
    timings["render_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cal, info = calibrate_stage_views(frames, cfg.stage_offsets_mm, cfg, out)
    timings["calibrate_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    offset = edge_offset(cfg, out)
    timings["edge_offset_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    scene, frame = scenes[0], frames[0]
    by_hole, failures, flipped = measure_frame(frame.image, cal.K, cal.dist_coeffs, scene, cfg.detector)
    circles = circle_uncertainties(by_hole, table2_holes(scene), cal, scene, cfg.progress)
    names, theta, unpack = _calib_parts(cal)
    circles.cov_bias = bias_covariance(circles.measurements, circles.holes, circles.fits, offset, unpack, theta)
    timings["measure_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    tilts = tilt_sweep(cfg, cal, out)
    timings["tilt_sweep_s"] = time.perf_counter() - t0
    info = dict(info, measure_failures=[f.reason for f in failures])
    return SectionVBResult(cfg, scene, frame, cal, info, circles, tilts, flipped, timings, offset)


__all__ = ["SectionVBConfig", "SectionVBResult", "CircleResults", "TiltPoint", "run_section_vb",
           "paper_plate_to_camera", "scaled_scene", "circle_uncertainties", "tilt_sweep", "table2_holes",
           "PAPER_TABLE1", "PAPER_TABLE2", "PAPER_REFERENCE_DEG", "TABLE2_XY_MM", "WORLD_Z_MM"]
