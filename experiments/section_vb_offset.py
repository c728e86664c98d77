"""Section V-B: the edge detector's systematic offset (Type B) and its
propagation through the calibration.

The gradient detector puts the edge points of a rendered hole a few
hundredths of a pixel off the exact rim images, by an amount that differs
between the front-rim arc and the back-rim arc of the aperture
(:class:`EdgeOffset`, measured by :func:`edge_offset` on independent renders
with known truth). The same detector gives the edge points of the
calibration views and of the measured frame, so one common offset moves
both: the calibrated camera (principal point, focal length, plate pose:
on the 6 mm plate a +0.025 px back-arc offset moved cy by about 0.5 px,
several of the calibration's own standard deviations, which cover the edge
noise only) and each hole's fit. :func:`offset_covariance` carries it
through the calibration: the calibration views' points shifted
(:func:`shifted_views`), the camera re-calibrated (the shifted calibrations
are computed once in :func:`experiments.section_vb_setup.calibrate_stage_views`
and cached), and the outputs (reference angles, each circle's angles and
world centre) recomputed with the measured holes' points shifted alike,
less the measurement path alone (the chain's bias on independent renders,
:mod:`experiments.section_vb_bias`, holds that part already); ``J diag(u_B^2)
J^T`` is its covariance, fully correlated across the circles and with the
reference (GUM, JCGM 100:2008, F.2.4.5: a known systematic effect left
uncorrected enters the uncertainty with ``u_B = sqrt(b^2 + u(b)^2)``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._errors import ExperimentError
from .section_vb_setup import SectionVBConfig

#: Step (px) of the central differences in each arc's common offset: several
#: times the measured offsets (so the re-calibrations' changes stand well above
#: the solver's tolerance) and small enough for the chain to stay linear.
OFFSET_STEP_PX = 0.05
#: Arcs of a thick plate's aperture, in :func:`arc_labels`' numbering.
ARCS = ("front", "back")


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
    against its exact distorted rim images; cached under ``root``. The same pass
    measures the chain's bias (:func:`experiments.section_vb_bias.independent_bias`)."""
    from .section_vb_bias import independent_bias

    return independent_bias(cfg, root)[0]


def hole_arc_offsets(m, truth_hole) -> list[float]:
    """Mean signed offset (px, > 0 outward) of one measured hole's edge points
    from its exact front- and back-rim images (NaN for an arc of < 5 points)."""
    tr = truth_hole
    pts = np.asarray(m.edges.xy, float)
    lab = arc_labels(pts, tr.front_boundary_px, tr.back_boundary_px)
    centre = tr.aperture_boundary_px.mean(axis=0)
    means = []
    for arc, curve in ((0, tr.front_boundary_px), (1, tr.back_boundary_px)):
        sel = lab == arc
        means.append(float(np.mean(signed_offsets(pts[sel], curve, centre))) if sel.sum() >= 5 else np.nan)
    return means


def edge_offset_from(per_hole: np.ndarray, tilts_deg) -> EdgeOffset:
    """:class:`EdgeOffset` from the per-hole (front, back) mean offsets (H, 2)."""
    a = np.asarray(per_hole, float)
    off, u = [], []
    for k in range(2):
        col = a[:, k][np.isfinite(a[:, k])]
        if len(col) < 2:
            raise ExperimentError("edge offset: fewer than two holes with a measurable arc")
        off.append(float(col.mean()))
        u.append(float(col.std(ddof=1) / math.sqrt(len(col))))
    return EdgeOffset(tuple(off), tuple(u), int(len(a)), tuple(float(t) for t in tilts_deg))


def _distorted_rim(circle, K, dist, n: int = 360) -> np.ndarray:
    from estimate import distort_pixels
    from estimate import project_points

    return distort_pixels(project_points(circle.points(n), K), K, dist)


def _shift_outward(points: np.ndarray, labels: np.ndarray, delta) -> np.ndarray:
    """Move each point ``delta[label]`` px away from the points' centroid."""
    c = points.mean(axis=0)
    r = points - c
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    return points + np.asarray(delta, float)[labels][:, None] * r


def _arc_delta(arc: int, value: float) -> tuple[float, float]:
    d = [0.0, 0.0]
    d[arc] = float(value)
    return tuple(d)


def calibration_view_labels(cal, plate, holes_per_view) -> list[dict]:
    """Arc labels (0 front, 1 back) of each calibration view's edge points,
    from the rims' images through the calibrated camera and view poses (no truth).

    ``holes_per_view``: per view, hole (row, col) -> edge points (N, 2), distorted px;
    ``plate``: :class:`render.PlateSpec`-like (pitch, hole radius, thickness, mm)."""
    from scipy.spatial.transform import Rotation

    import estimate

    K, dist = np.asarray(cal.K, float), np.asarray(cal.dist_coeffs, float)
    out = []
    for v, holes in enumerate(holes_per_view):
        R = Rotation.from_rotvec(np.asarray(cal.rvecs[v], float)).as_matrix()
        t = np.asarray(cal.tvecs[v], float)
        labels = {}
        for (row, col), pts in holes.items():
            rims = []
            for z in (0.0, -plate.thickness_mm):
                c = R @ np.array([col * plate.pitch_x_mm, row * plate.pitch_y_mm, z]) + t
                rims.append(_distorted_rim(estimate.Circle(c, R[:, 2], plate.hole_radius_mm), K, dist))
            labels[(row, col)] = arc_labels(np.asarray(pts, float), rims[0], rims[1])
        out.append(labels)
    return out


def shifted_views(holes_per_view, labels_per_view, delta) -> list[dict]:
    """The calibration views' edge points with arc ``k`` moved ``delta[k]`` px outward."""
    return [{h: _shift_outward(np.asarray(p, float), lab[h], delta) for h, p in holes.items()}
            for holes, lab in zip(holes_per_view, labels_per_view)]


def offset_covariance(measurements: dict, holes, fits, offset: EdgeOffset, cal, shifts: dict) -> tuple[np.ndarray, np.ndarray]:
    """``(cov, J)``: the outputs' covariance from the uncorrected edge offset
    through the calibration, and ``J`` (n_out, 2), the outputs' derivative in
    the front- and back-arc offsets (per px) by that path: the chain's
    derivative with the views re-calibrated and the measured points shifted,
    less the derivative with the points shifted alone (the measurement path,
    which :mod:`experiments.section_vb_bias`'s chain bias already holds).

    ``shifts`` is what :func:`experiments.section_vb_setup.calibrate_stage_views`
    caches: ``h_px`` and, per ``"front+"``, ``"front-"``, ``"back+"``, ``"back-"``,
    the calibrated parameters (``cal.parameter_names``' order) from the views
    shifted by ``+-h_px`` on that arc."""
    from .section_vb_circles import _calib_parts, _circle_outputs, hole_points, paper_angles_deg

    names, theta, unpack = _calib_parts(cal)
    if list(shifts.get("names", [])) != names:
        raise ExperimentError("the cached offset-shifted calibrations do not match the calibration's parameters")
    K, dist, R, t = unpack(theta)
    labels = {}
    for h, fit in zip(holes, fits):
        pts = hole_points(measurements[h])
        labels[h] = arc_labels(pts, _distorted_rim(fit.front, K, dist), _distorted_rim(fit.back, K, dist))
    h_px = float(shifts["h_px"])

    def outputs(th, arc: int, shift: float) -> np.ndarray:
        Ks, ds, Rs, ts = unpack(th)
        out = [paper_angles_deg(Rs[:, 2])]
        for h, fit in zip(holes, fits):
            pts = _shift_outward(hole_points(measurements[h]), labels[h], _arc_delta(arc, shift))
            out.append(_circle_outputs(pts, Ks, ds, Rs, ts, fit.front.radius, fit.thickness_mm, fit.front)[0])
        return np.concatenate(out)

    cols = []
    for arc, name in enumerate(ARCS):
        total = (outputs(np.asarray(shifts[name + "+"], float), arc, h_px)
                 - outputs(np.asarray(shifts[name + "-"], float), arc, -h_px)) / (2 * h_px)
        measurement = (outputs(theta, arc, h_px) - outputs(theta, arc, -h_px)) / (2 * h_px)
        cols.append(total - measurement)
    J = np.column_stack(cols)
    cov = J @ np.diag(np.square(offset.u_type_b_px)) @ J.T
    return 0.5 * (cov + cov.T), J
