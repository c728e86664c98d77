"""Section V-B, one circle at a time: each Table II circle's outputs (angles
of its normal, world-frame centre) and their standard uncertainties from the
edge noise (the two-rim fit's covariance) and from the calibration's
covariance (central differences of the whole chain). The edge detector's
offset (Type B) is :mod:`experiments.section_vb_offset`; the job is
:mod:`experiments.section_vb`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._errors import ExperimentError
from .section_vb_setup import TABLE2_XY_MM, WORLD_Z_MM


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
    from estimate import undistort_pixels

    und = undistort_pixels(points_distorted, K, dist)
    fit = estimate.fit_two_rim_pose(und, K, radius, thickness, initial=start)
    return np.concatenate([paper_angles_deg(fit.front.normal), to_world(fit.front.center, R, t)]), fit


def hole_points(m) -> np.ndarray:
    """All edge points (distorted px) of one :class:`estimate.Measurement`, the
    ones near the aperture's corners included: the chain's own fit drops those
    (``m.used``), but on the quick 320 x 240 frames dropping them doubled the
    depth scatter of the Table II circles (up to 5 mm against 1-3 mm)."""
    return np.asarray(m.edges.xy, float)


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
    #: Covariance of the edge detector's systematic offset (Type B) through the
    #: calibration (:mod:`experiments.section_vb_offset`): common to all circles and the reference.
    cov_bias: np.ndarray | None = None
    #: d values / d (front-arc, back-arc offset) (n_out, 2), per px, through the calibration.
    offset_jacobian: np.ndarray | None = None
    #: Covariance of the measuring chain's bias on independent renders (Type B,
    #: :mod:`experiments.section_vb_bias`): common to the circles, not the reference.
    cov_method: np.ndarray | None = None

    @property
    def cov(self) -> np.ndarray:
        """The combined covariance: every component present."""
        out = self.cov_edge + self.cov_calib
        for extra in (self.cov_bias, self.cov_method):
            if extra is not None:
                out = out + extra
        return out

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

    def outputs(th, starts):
        Kt, dt, Rt, tt = unpack(th)
        ref = paper_angles_deg(Rt[:, 2])
        vals, fits = [ref], []
        for i, h in enumerate(holes):
            v, fit = _circle_outputs(hole_points(measurements[h]), Kt, dt, Rt, tt, radius, thick, starts[i])
            vals.append(v)
            fits.append(fit)
        return np.concatenate(vals), fits

    # start from the chain's own pose: its branch was chosen by the plate's coplanarity,
    # which a lone refit from both branches (smaller residual) does not reproduce
    y0, fits = outputs(theta, [None if measurements[h].two_rim is None else measurements[h].two_rim.front
                               for h in holes])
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
        starts = [f.front for f in fits]
        J[:, j] = (outputs(tp, starts)[0] - outputs(tm, starts)[0]) / (2 * h)
    cov_calib = J @ Sigma @ J.T
    truth = _truth_vector(scene, holes)
    return CircleResults(list(holes), y0, cov_edge, 0.5 * (cov_calib + cov_calib.T), truth, fits,
                         {h: measurements[h] for h in holes})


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
