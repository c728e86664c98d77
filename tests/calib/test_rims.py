"""Edges again on the calibrated rims (``calib/rims.py``) and the correlated
edge-noise covariance (``calib/covariance.py``)."""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np
import pytest

import calib
import render
from calib import calibrate_detected, detect_views, front_arc_mask, predicted_rims, synthetic_set
from calib.covariance import correlated_information, parameter_covariance, window_correlation
from estimate import aperture_arcs, corner_mask

from tests.support.calib_sets import camera_errors
from tests.support.calib_raster import raster_plate


def _scene(thickness_mm: float, tilt_deg: float = 40.0):
    s = render.default_scene(thickness_mm=thickness_mm, distortion=(-0.12, 0.0, 0.0, 0.0, 0.0))
    return s.with_camera(pose=render.look_at_plate(s.plate, render.Pose(), tilt_deg, 800.0))


def _rvec(R: np.ndarray) -> np.ndarray:
    import cv2

    return cv2.Rodrigues(np.asarray(R, float))[0].ravel()


def test_predicted_rims_match_the_rendered_truth_boundaries():
    # the truth's dense distorted rim boundaries lie on the predicted rims' ellipses
    s = _scene(6.0)
    truth = render.frame_truth(s, n_points=720)
    plate = calib.Plate(thickness_mm=6.0)
    labels = [tuple(h.id) for h in truth.holes]
    T = s.plate_to_camera
    rims = predicted_rims(s.camera.K, np.asarray(s.camera.distortion), _rvec(T.R), T.t, plate, labels, 6.0)
    worst = 0.0
    for h, rp in zip(truth.holes, rims):
        worst = max(worst, np.abs(rp.front.sampson_distance(h.front_boundary_px)).max(),
                    np.abs(rp.back.sampson_distance(h.back_boundary_px)).max())
    # the distortion across one 60 px hole is not quite affine: a few 1e-3 px
    assert worst < 0.01, worst


def test_corner_and_front_arc_masks_follow_the_aperture():
    s = _scene(6.0, 55.0)
    truth = render.frame_truth(s, n_points=720)
    h = truth.holes[0]
    T = s.plate_to_camera
    rp = predicted_rims(s.camera.K, np.asarray(s.camera.distortion), _rvec(T.R), T.t, calib.Plate(), [tuple(h.id)], 6.0)[0]
    pts = h.aperture_boundary_px
    corners = aperture_arcs(rp.front, rp.back)[2]
    assert len(corners) == 2
    d = np.min(np.linalg.norm(pts[:, None] - corners[None], axis=2), axis=1)
    keep = corner_mask(pts, rp, 6.0)
    assert np.all(keep == (d > 6.0))
    front = front_arc_mask(pts, rp)
    # each boundary point lies on the rim it is labelled with, off the other
    df, db = np.abs(rp.front.sampson_distance(pts)), np.abs(rp.back.sampson_distance(pts))
    far = d > 2.0
    assert np.all((df[front & far] < 0.01)) and np.all(db[~front & far] < 0.01)
    assert 0.2 < front.mean() < 0.8
    # a thin plate has no corners and one arc
    thin = type(rp)(rp.front, rp.front)
    assert corner_mask(pts, thin, 6.0).all() and front_arc_mask(pts, thin).all()


def test_window_correlation_is_the_shared_pixel_fraction():
    p = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [9.0, 0.0]])
    R = window_correlation(p, 9.0)
    assert R[0, 1] == pytest.approx(8 / 9) and R[0, 2] == pytest.approx(64 / 81) and R[0, 3] == 0.0
    assert np.allclose(np.diag(R), 1.0) and np.allclose(R, R.T)


def test_sandwich_covariance_matches_monte_carlo_of_correlated_edge_noise():
    # n points one pixel apart along a line, each the mean of a w x w window of
    # iid pixel noise (so neighbours share pixels), plus one common level error
    # per "hole" shifting all points by g * dL; the parameter is the offset of
    # the line (J = 1 / sigma): its variance by the sandwich vs 4000 draws.
    rng = np.random.default_rng(4)
    n, w, s_level, g = 120, 5, 0.5, 0.3
    pts = np.column_stack([np.arange(n, dtype=float), np.zeros(n)])
    draws = 4000
    field = rng.standard_normal((draws, w, n + w - 1))
    csum = np.cumsum(np.pad(field.sum(axis=1), ((0, 0), (1, 0))), axis=1)
    e = (csum[:, w:] - csum[:, :-w]) / w  # var 1 per point, window overlap correlation
    e += g * s_level * rng.standard_normal((draws, 1))
    est = e.mean(axis=1)
    data = SimpleNamespace(
        hole_window_px=np.array([float(w)]), point_hole=np.zeros(n, int), point_per_independent=np.ones(n),
        hole_slices=[slice(0, n)], points=pts, point_sigma=np.ones(n),
        point_common_gain=np.full((n, 1), g), hole_common_sigma=np.array([[s_level]]),
    )
    J = np.ones((n, 1))
    cov, s2 = parameter_covariance(J, np.ones(n), ["offset"], data)  # unit residuals: s2 ~ 1
    predicted = cov[0, 0] / s2
    assert np.var(est) == pytest.approx(predicted, rel=0.07)
    # without the correlation model the variance is 1/n, far too small
    assert predicted > 4 / n
    assert correlated_information(J, data)[0, 0] == pytest.approx(J[:, 0] @ window_correlation(pts, w) @ J[:, 0] + (n * g * s_level) ** 2)


@functools.lru_cache(maxsize=None)
def _thick_raster():
    plate = calib.Plate(rows=2, cols=3, thickness_mm=6.0)  # 6 holes keep it ~10 s
    s = synthetic_set(5, 3, plate, points_per_rim=8, tilt_deg=(30, 50), distance_mm=(600, 700))
    images = [raster_plate(plate, s.camera, r, t, sub=4) for r, t in zip(s.rvecs, s.tvecs)]
    return s, plate, detect_views(images, plate, edge_options={"blur_px": 0.0})


def test_rim_passes_remove_the_thick_plate_bias():
    # first edges on one ellipse per (non-elliptic) aperture bias the camera
    # (measured: fx -13.3, fy -15.0, cx +3.0, cy -9.5 px); edges again on the
    # calibrated rims, corners dropped, recover it (after one pass: fx +0.06,
    # cx +0.65, cy +0.40 px: 6 holes in 3 views, 4x4-sampled raster)
    s, plate, dets = _thick_raster()
    cal = calibrate_detected(dets, plate, rim_passes=1, arcs="both")  # the raster's wall is unlit
    assert len(cal.info["rim_passes"]) == 2 and cal.info["arcs"] == "both"
    first = cal.info["rim_passes"][0]
    truth = {"fx": s.camera.K[0, 0], "fy": s.camera.K[1, 1], "cx": s.camera.K[0, 2], "cy": s.camera.K[1, 2]}
    worst0 = max(abs(first[p] - truth[p]) for p in truth)
    e = camera_errors(cal, s.camera)
    worst = max(abs(e[p]) for p in truth)
    assert worst0 > 5.0 and worst < 0.1 * worst0 and worst < 1.0, (first, e)
    assert cal.rms_px < 0.2 * first["rms_px"]


def test_bad_rim_options_raise_typed_errors():
    det = calib.DetectedView(np.zeros((8, 8)), {}, {})
    with pytest.raises(calib.InvalidCalibInputError, match="arcs"):
        calib.edge_view(det, arcs="back")
    with pytest.raises(calib.InvalidCalibInputError, match="rim_passes"):
        calibrate_detected([det], calib.Plate(), rim_passes=-1)
    with pytest.raises(calib.InvalidCalibInputError, match="first views"):
        calibrate_detected([det, det], calib.Plate(), first_views=[])
