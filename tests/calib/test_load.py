"""Calibration files read back and validated: the JSON of ``circlepose
calibrate``, our OpenCV FileStorage YAML, and a YAML as OpenCV's own tools
write it (no covariance); every bad file is a calib.CalibError naming the
field."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

import calib
from tests.support.calib_files import NAMES, small_calibration

def test_json_and_yaml_round_trips_keep_the_covariance(tmp_path):
    cal = small_calibration()
    cal.save(tmp_path / "c.json")
    cal.save_opencv_yaml(tmp_path / "c.yaml")
    for name in ("c.json", "c.yaml"):
        back = calib.Calibration.load(tmp_path / name)
        assert np.array_equal(back.K, cal.K) and np.array_equal(back.dist_coeffs, cal.dist_coeffs), name
        assert np.array_equal(back.covariance, cal.covariance) and back.parameter_names == NAMES, name
        assert back.image_size == (320, 240) and back.has_covariance and back.model == "k1k2", name
        assert np.allclose(back.rvecs, cal.rvecs, rtol=0, atol=1e-15) and back.residual_sigma_px == 1.1, name


def _opencv_sample_yaml(path, with_cov=None, names=None, dist=(-0.12, 0.05, 0.0, 0.0, 0.0)):
    """A FileStorage file as OpenCV's calibration sample writes one."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("calibration_time", "Mon Jan  1 00:00:00 2024")
    fs.write("nr_of_frames", 12)
    fs.write("image_width", 320)
    fs.write("image_height", 240)
    fs.write("board_width", 6)
    fs.write("board_height", 5)
    fs.write("square_size", 37.0)
    fs.write("flags", 0)
    fs.write("camera_matrix", np.array([[950.0, 0, 159.5], [0, 950.0, 119.5], [0, 0, 1.0]]))
    fs.write("distortion_coefficients", np.array(dist, float).reshape(-1, 1))
    fs.write("avg_reprojection_error", 0.05)
    if with_cov is not None:
        fs.write("covariance", with_cov)
    if names is not None:
        fs.startWriteStruct("covariance_parameters", cv2.FILE_NODE_SEQ)
        for n in names:
            fs.write("", n)
        fs.endWriteStruct()
    fs.release()


def test_an_opencv_yaml_without_covariance_is_exact(tmp_path):
    _opencv_sample_yaml(tmp_path / "cam.yaml")
    cal = calib.Calibration.load(tmp_path / "cam.yaml")
    assert not cal.has_covariance and cal.std == {} and cal.image_size == (320, 240)
    assert cal.K[0, 0] == 950.0 and cal.dist_coeffs[0] == -0.12 and len(cal.rvecs) == 0


def test_a_yaml_covariance_without_names_is_opencvs_intrinsic_order(tmp_path):
    cov = np.diag([1.0, 1.0, 0.25, 0.25, 1e-4, 1e-3])
    _opencv_sample_yaml(tmp_path / "cam.yaml", cov)
    cal = calib.Calibration.load(tmp_path / "cam.yaml")
    assert cal.parameter_names == ["fx", "fy", "cx", "cy", "k1", "k2"] and cal.std["cx"] == 0.5


def test_eight_coefficients_with_zero_k4_to_k6_read_as_five(tmp_path):
    _opencv_sample_yaml(tmp_path / "a.yaml", dist=(-0.12, 0.05, 0, 0, 0.01, 0, 0, 0))
    assert np.array_equal(calib.Calibration.load(tmp_path / "a.yaml").dist_coeffs, [-0.12, 0.05, 0, 0, 0.01])
    _opencv_sample_yaml(tmp_path / "b.yaml", dist=(-0.12, 0.05, 0, 0, 0.01, 0.3, 0, 0))
    with pytest.raises(calib.InvalidCalibInputError, match="k4"):
        calib.Calibration.load(tmp_path / "b.yaml")


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(camera_matrix=[[950, 0, 160], [0, float("nan"), 120], [0, 0, 1]]), "NaN"),
    (lambda d: d.update(camera_matrix=[[950, 0, 160], [0, 950, 120]]), "camera_matrix"),
    (lambda d: d.update(camera_matrix=[[-950, 0, 160], [0, 950, 120], [0, 0, 1]]), "camera"),
    (lambda d: d.update(extra_key=1), "extra_key"),
    (lambda d: d.update(covariance=np.diag(np.r_[-1.0, np.ones(11)]).tolist()), "positive semi-definite"),
    (lambda d: d.update(covariance=np.eye(3).tolist()), "covariance"),
    (lambda d: d.update(parameter_names=["fx", "fy", "cx", "cy", "k1", "k2", "r0x", "r0y", "r0z", "t0x", "t0y",
                                         "focus"]), "focus"),
    (lambda d: d.update(image_size=[320.5, 240]), "image_width"),
    (lambda d: d["views"][0].update(when="now"), "when"),
    (lambda d: d.pop("covariance"), "missing"),
])
def test_bad_json_fields_are_named(tmp_path, edit, field):
    cal = small_calibration()
    cal.save(tmp_path / "c.json")
    d = json.loads((tmp_path / "c.json").read_text())
    edit(d)
    (tmp_path / "c.json").write_text(json.dumps(d))
    with pytest.raises(calib.CalibError, match=field):
        calib.Calibration.load(tmp_path / "c.json")


def test_missing_corrupt_and_foreign_files(tmp_path):
    with pytest.raises(calib.CalibError, match="does not exist"):
        calib.Calibration.load(tmp_path / "none.json")
    (tmp_path / "cut.json").write_text('{"format": "circlepose.calibration/1", "K": [')
    with pytest.raises(calib.CalibError, match="JSON"):
        calib.Calibration.load(tmp_path / "cut.json")
    (tmp_path / "bad.yaml").write_text("%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n   rows: 3\n  cols: [\n")
    with pytest.raises(calib.CalibError):
        calib.Calibration.load(tmp_path / "bad.yaml")
    (tmp_path / "photo.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    with pytest.raises(calib.CalibError, match="neither"):
        calib.Calibration.load(tmp_path / "photo.png")
    _opencv_sample_yaml(tmp_path / "u.yaml")
    with open(tmp_path / "u.yaml", "a") as fh:
        fh.write("lens_serial: 12\n")
    with pytest.raises(calib.CalibError, match="lens_serial"):
        calib.Calibration.load(tmp_path / "u.yaml")


def test_a_yaml_covariance_that_does_not_match_its_names(tmp_path):
    _opencv_sample_yaml(tmp_path / "c.yaml", np.eye(4), names=["fx", "fy", "cx"])
    with pytest.raises(calib.CalibError, match="covariance"):
        calib.Calibration.load(tmp_path / "c.yaml")
