"""Section V-B, one circle at a time: each Table II circle's outputs (angles
of its normal, world-frame centre) and their standard uncertainties (edge
noise through the two-rim fit, the calibration covariance by central
differences), and the Type B edge offset measured on independent renders.
The job is :mod:`experiments.section_vb`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._errors import ExperimentError
from .section_vb_setup import SectionVBConfig, TABLE2_XY_MM, WORLD_Z_MM, _hash, frames_for, measure_frame, scaled_scene, tilt_reference_deg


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
