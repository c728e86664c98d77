"""The catalogue of bad input to :mod:`calib`: every case raises a typed
``calib.CalibError`` whose message names the file or field (never a bare
ValueError / KeyError / JSONDecodeError / UnicodeDecodeError /
FileNotFoundError, never a NaN camera loaded silently), or records its
fallback (``info["notes"]``)."""

from __future__ import annotations

import importlib
import json

import cv2
import numpy as np
import pytest

import calib
from tests.support.calib_files import small_calibration
from tests.support.catalogue import check_case

def _calibration() -> calib.Calibration:
    return small_calibration(full_covariance=False)


def _saved(tmp_path, edit=None, raw=None):
    p = tmp_path / "c.json"
    _calibration().save(p)
    if raw is not None:
        p.write_bytes(raw(p.read_bytes()))
    if edit is not None:
        d = json.loads(p.read_text())
        edit(d)
        p.write_text(json.dumps(d))
    return p


def _set(path, value):
    def edit(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return edit


def _edit_K(value):
    return _set(["camera_matrix"], value)


def _drop(key):
    def edit(d):
        d.pop(key)
    return edit


def _load(tmp_path, **kw):
    return calib.Calibration.load(_saved(tmp_path, **kw))


def _no_blob_notes(tmp_path):
    # the calibration records the blur fallback of its images and prints it
    cal = _calibration()
    cal.info["notes"] = ["v0: blur_px = 0 assumed: the edge blur could be measured on none of 5 holes"]
    return importlib.import_module("calib.cli").view_report(cal)


CASES = {
    "load a missing file": (lambda p: calib.Calibration.load(p / "none.json"), (calib.CalibError, "does not exist")),
    "load a truncated file": (lambda p: _load(p, raw=lambda b: b[: len(b) // 2]), (calib.CalibError, "JSON")),
    "load a binary file": (lambda p: _load(p, raw=lambda b: b"\xff\xfe\x00" + b), (calib.CalibError, "JSON")),
    "load an empty file": (lambda p: _load(p, raw=lambda b: b""), (calib.CalibError, "JSON")),
    "load a JSON list": (lambda p: _load(p, raw=lambda b: b"[1, 2]"), (calib.CalibError, "neither")),
    "load a missing key": (lambda p: _load(p, edit=_drop("rms_px")), (calib.CalibError, "missing")),
    "load a NaN K": (lambda p: _load(p, edit=_edit_K([[float("nan"), 0, 1], [0, 1, 1], [0, 0, 1]])),
                     (calib.CalibError, "camera")),
    "load a 2x2 K": (lambda p: _load(p, edit=_edit_K([[950.0, 0.0], [0.0, 950.0]])), (calib.CalibError, "camera")),
    "load a K of text": (lambda p: _load(p, edit=_edit_K("wide")), (calib.CalibError, "camera")),
    "load a folder": (lambda p: calib.Calibration.load(p), (calib.CalibError, "is a folder")),
    "Plate rows='two' read by calib": (lambda p: calib.as_plate({"rows": "two"}), (calib.CalibError, "rows")),
    "calibrate no views": (lambda p: calib.calibrate_from_edges([], calib.Plate()), (calib.TooFewViewsError, "no views")),
    "calibrate images of two sizes": (lambda p: calib.calibrate_images([np.zeros((48, 64)), np.zeros((49, 64))],
                                                                      calib.Plate()),
                                      (calib.ImageSizeMismatchError, "different sizes")),
    "calibrate bool images": (lambda p: calib.calibrate_images([np.zeros((48, 64), bool)] * 3, calib.Plate()),
                              (calib.CalibError, "boolean")),
    "blur fallback shown in the report": (lambda p: _no_blob_notes(p), lambda text: "note: v0: blur_px = 0" in text),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_calib_error_catalogue(tmp_path, case):
    call, expected = CASES[case]
    check_case(case, lambda: call(tmp_path), expected)


def test_a_calibration_without_its_statistics_writes_valid_json(tmp_path):
    """An OpenCV file gives no residual statistics: they are read as not
    given and written back as null, never as NaN (which is not JSON)."""
    fs = cv2.FileStorage(str(tmp_path / "c.yaml"), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", np.array([[900.0, 0, 320], [0, 900, 240], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.zeros((5, 1)))
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.release()
    calib.Calibration.load(tmp_path / "c.yaml").save(tmp_path / "c.json")
    doc = json.loads((tmp_path / "c.json").read_text(), parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert doc["rms_px"] is None and doc["residual_sigma_px"] is None
    assert calib.Calibration.load(tmp_path / "c.json").K[0, 0] == 900.0
