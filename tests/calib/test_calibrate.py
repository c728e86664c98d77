"""Calibration on small synthetic sets against the truth, ours beside OpenCV's.

Sets: 6 views at 650-900 mm, tilts 10-60 deg, k1 = -0.12, 90 points per rim,
0.05 px edge noise. Tolerances: the reported standard deviations here are
about 0.1 px (fx, fy, cx, cy) and 5e-4 (k1), so errors are held to 4 sigma (a
chance failure of 6e-5 per parameter) and to absolute bounds that the
biased ellipse-centre calibration exceeds (OpenCV is off by about 0.6 px in fx
on the thin plate and 1.3 px on the 6 mm one, see bench/bench_calib.py).
"""

from __future__ import annotations

import numpy as np
import pytest

import calib
from calib import default_camera, rodrigues, rotation_angle_deg, synthetic_views

from tests.support.calib_sets import calibrated, camera_errors, small_set


@pytest.mark.parametrize("thickness", [0.0, 6.0])
def test_conic_bundle_recovers_the_camera(thickness):
    s = small_set(thickness)
    cal = calibrated(thickness)
    err = camera_errors(cal, s.camera)
    std = cal.std
    for p in ("fx", "fy", "cx", "cy", "k1", "k2"):
        assert abs(err[p]) < 4 * std[p], (p, err[p], std[p])
    assert abs(err["fx"]) < 0.35 and abs(err["fy"]) < 0.35
    assert abs(err["cx"]) < 0.35 and abs(err["cy"]) < 0.35
    # the residual scale is the edge noise: 0.05 px within 3 %
    assert cal.residual_sigma_px == pytest.approx(0.05, rel=0.03)
    # poses: every view within 0.02 deg and 0.2 mm
    assert rotation_angle_deg(rodrigues(cal.rvecs), rodrigues(s.rvecs)).max() < 0.02
    assert np.linalg.norm(cal.tvecs - s.tvecs, axis=1).max() < 0.2


@pytest.mark.parametrize("thickness", [0.0, 6.0])
def test_ellipse_centre_baseline_is_biased_and_ours_is_3x_better_in_focal_length(thickness):
    s = small_set(thickness)
    ours = camera_errors(calibrated(thickness), s.camera)
    cv = camera_errors(calibrated(thickness, "opencv"), s.camera)
    assert abs(cv["fx"]) > 0.4  # the bias of ellipse centres, > 4 sigma
    assert 3 * max(abs(ours["fx"]), abs(ours["fy"])) < min(abs(cv["fx"]), abs(cv["fy"]))


def test_thin_model_on_thick_plate_edges_is_rejected_by_its_residuals():
    """Calibrating 6 mm plate edges as if the plate were thin leaves residuals
    far above the 0.05 px noise: the two-rim model is needed."""
    s = small_set(6.0)
    cal = calib.calibrate(s.views, s.plate, thickness_mm=0.0)
    assert cal.rms_px > 0.1


def test_centre_correction_removes_most_of_the_thin_plate_bias():
    s = small_set(0.0)
    corr = camera_errors(calibrated(0.0, "centres"), s.camera)
    cv = camera_errors(calibrated(0.0, "opencv"), s.camera)
    assert abs(corr["fx"]) < abs(cv["fx"]) / 3


def test_stage_set_up_one_pose_two_known_positions():
    """The paper's non-coplanar set-up: one pose of the plate, translated 40 mm
    along its normal by a stage; Tsai's model (k1). The focal length comes out
    within 4 sigma and 1 px, k1 within 4 sigma."""
    cam = default_camera()
    plate = calib.Plate(thickness_mm=0.0)
    rv = np.array([[2.9, 0.4, 0.2]] * 2)  # about 26 deg from face-on
    R = rodrigues(rv[0])[0]
    centre = plate.hole_centers([(2, 2.5)])[0]
    t = np.array([5.0, -3.0, 830.0]) - R @ centre
    tv = np.array([t, t])
    offsets = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 40.0]])
    views = synthetic_views(np.random.default_rng(5), plate, cam, rv, tv, 0.05, 120, offsets=offsets, groups=["stage", "stage"])
    cal = calib.calibrate(views, plate, model="k1")
    err = camera_errors(cal, cam)
    std = cal.std
    for p in ("fx", "fy", "cx", "cy", "k1"):
        assert abs(err[p]) < 4 * std[p], (p, err[p], std[p])
    assert abs(err["fx"]) < 1.0
    assert cal.view_groups == [0, 0]
    # the second view's pose is the first moved by R @ offset
    assert np.allclose(cal.tvecs[1] - cal.tvecs[0], rodrigues(cal.rvecs[0])[0] @ offsets[1], atol=1e-9)


def test_extra_edge_noise_enters_the_noise_model_and_explains_the_residuals():
    # points with 0.05 px noise whose views claim 0.03 px: the residual scale
    # says 5/3; with the missing 0.04 px added in quadrature it is 1
    s = small_set(0.0)
    views = [calib.View(v.holes, v.image_size, sigmas={lab: 0.03 for lab in v.holes}) for v in s.views]
    low = calib.calibrate(views, s.plate)
    modelled = calib.calibrate(views, s.plate, extra_sigma_px=0.04)
    assert low.residual_sigma_px == pytest.approx(5 / 3, rel=0.05)
    assert modelled.residual_sigma_px == pytest.approx(1.0, rel=0.05)
    assert modelled.info["noise_model"]["extra_sigma_px"] == 0.04
    assert modelled.info["noise_model"]["point_sigma_rms_px"] == pytest.approx(0.05)
    # the covariance is scaled by the residuals either way: the same sigmas
    assert modelled.std["fx"] == pytest.approx(low.std["fx"], rel=0.02)
    with pytest.raises(calib.InvalidCalibInputError, match="sigmas"):
        calib.calibrate(s.views, s.plate, extra_sigma_px=0.04)
