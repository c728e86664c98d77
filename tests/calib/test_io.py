"""Calibration files: JSON round-trip, OpenCV FileStorage YAML, plate specs."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

import calib
import estimate

from tests.support.calib_sets import calibrated


def test_json_round_trip_is_exact(tmp_path):
    cal = calibrated(6.0)
    path = tmp_path / "calib.json"
    cal.save(path)
    back = calib.Calibration.load(path)
    assert np.array_equal(back.K, cal.K) and np.array_equal(back.dist_coeffs, cal.dist_coeffs)
    assert np.array_equal(back.rvecs, cal.rvecs) and np.array_equal(back.tvecs, cal.tvecs)
    assert np.array_equal(back.covariance, cal.covariance)
    assert back.std == cal.std and back.model == cal.model and tuple(back.image_size) == tuple(cal.image_size)
    assert np.array_equal(back.per_view_rms_px, cal.per_view_rms_px)
    assert json.loads(path.read_text())["distortion_order"] == ["k1", "k2", "p1", "p2", "k3"]


def test_opencv_yaml_reads_back_in_filestorage(tmp_path):
    cal = calibrated(0.0)
    path = tmp_path / "calib.yaml"
    cal.save_opencv_yaml(path)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    K = fs.getNode("camera_matrix").mat()
    d = fs.getNode("distortion_coefficients").mat()
    assert np.array_equal(K, cal.K)  # FileStorage writes doubles exactly (%.16e)
    assert np.array_equal(d.ravel(), cal.dist_coeffs)
    assert int(fs.getNode("image_width").real()) == cal.image_size[0]
    ext = fs.getNode("extrinsic_parameters").mat()
    assert ext.shape == (len(cal.rvecs), 6) and np.allclose(ext[:, :3], cal.rvecs, rtol=0, atol=1e-15)
    fs.release()


def test_load_rejects_other_files(tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"format": "something else"}')
    with pytest.raises(calib.InvalidCalibInputError, match="not a circlepose.calibration"):
        calib.Calibration.load(p)


def test_plate_specs(tmp_path):
    p = tmp_path / "plate.json"
    p.write_text(json.dumps({"rows": 5, "cols": 6, "pitch_x_mm": 40, "pitch_y_mm": 42, "hole_radius_mm": 12.5, "thickness_mm": 6}))
    a = calib.Plate.from_spec(p)
    assert (a.rows, a.cols, a.pitch_y_mm, a.thickness_mm) == (5, 6, 42.0, 6.0)
    assert calib.Plate.from_spec("rows=4,cols=3,pitch_x_mm=40,pitch_y_mm=40,hole_radius_mm=10,thickness_mm=0").rows == 4
    assert np.allclose(a.hole_centers([(1, 2)]), [[80.0, 42.0, 0.0]])
    with pytest.raises(estimate.InvalidInputError, match="unknown target fields"):
        calib.Plate.from_spec({"rows": 5, "diameter": 3})
    with pytest.raises(calib.InvalidCalibInputError, match="unknown target fields"):
        calib.as_plate({"rows": 5, "diameter": 3})


def test_residual_table_lists_every_view():
    cal = calibrated(0.0)
    table = cal.residual_table()
    assert all(n in table for n in cal.view_names) and table.count("\n") == len(cal.view_names) + 1
