"""The image path: detection, identification and subpixel edges of the
measuring chain, then the conic bundle, on exactly rasterised thin-plate
images (3 views, 15-35 deg, 700-850 mm, k1 = -0.12; box-filtered, noise-free;
``_calib_raster.py``). OpenCV on ellipse centres is off by about -0.4 px in fx
on this set. The raster is box-filtered only, so the moment detector runs its
closed form (``blur_px = 0``); the CLI test runs the defaults (measured blur)."""

from __future__ import annotations

import functools

import numpy as np

import calib
from calib import rodrigues, rotation_angle_deg, synthetic_set

from tests.support.calib_sets import camera_errors
from tests.support.calib_raster import raster_plate


@functools.lru_cache(maxsize=None)
def _image_set():
    s = synthetic_set(11, 3, calib.Plate(thickness_mm=0.0), points_per_rim=8, tilt_deg=(15, 35), distance_mm=(700, 850))
    images = [raster_plate(s.plate, s.camera, r, t, sub=4) for r, t in zip(s.rvecs, s.tvecs)]
    return s, calib.views_from_images(images, s.plate, edge_options={"blur_px": 0.0}), images


def test_calibrate_images_recovers_the_camera_and_beats_ellipse_centres():
    s, views, _ = _image_set()
    assert [len(v.holes) for v in views] == [30, 30, 30]
    cal = calib.calibrate(views, s.plate)
    err, std = camera_errors(cal, s.camera), cal.std
    for p in ("fx", "fy", "cx", "cy", "k1"):
        assert abs(err[p]) < 4 * std[p] + 0.02 * (p in ("fx", "fy", "cx", "cy")), (p, err[p], std[p])
    assert max(abs(err["fx"]), abs(err["fy"])) < 0.2
    cv = camera_errors(calib.calibrate(views, s.plate, method="opencv"), s.camera)
    assert 3 * max(abs(err["fx"]), abs(err["fy"])) < min(abs(cv["fx"]), abs(cv["fy"]))
    assert cal.rms_px < 0.03


def test_image_path_poses_match_the_truth_in_the_plate_frame():
    # identify_grid labels holes in the plate frame: no row reversal, no 180-degree allowance
    s, views, _ = _image_set()
    cal = calib.calibrate(views, s.plate)
    assert np.all(rotation_angle_deg(rodrigues(cal.rvecs), rodrigues(s.rvecs)) < 0.02)
    assert np.all(np.linalg.norm(cal.tvecs - s.tvecs, axis=1) < 0.3)


def test_cli_calibrate_writes_json_and_yaml(tmp_path, capsys):
    import cv2

    s, _, images = _image_set()
    paths = []
    blank = np.full_like(images[0], 0.05)
    blank[99:141, 199:261] = 0.5  # a grey rim: a two-level image is refused as binary before any blob is looked at
    blank[100:140, 200:260] = 0.9  # one bright blob: no grid
    for i, img in enumerate([images[1], blank, images[2]]):  # two views suffice for k1k2 and keep the test short
        p = tmp_path / f"v{i}.png"
        cv2.imwrite(str(p), np.round(img * 65535).astype(np.uint16))
        paths.append(p)
    out = tmp_path / "calib.json"
    cal = calib.cli_calibrate(paths, s.plate, out, progress=False)
    assert out.is_file() and (tmp_path / "calib.yaml").is_file()
    loaded = calib.Calibration.load(out)
    assert loaded.fx == cal.fx
    # two views: the CLI's wiring is under test here, the accuracy above
    assert abs(loaded.fx - s.camera.K[0, 0]) < 4 * cal.std["fx"] + 0.02
    # the view without a grid is left out, with its reason, in the result, the file and the printout
    assert loaded.view_names == ["v0.png", "v2.png"] and [v.name for v in loaded.left_out] == ["v1.png"]
    assert "cannot be identified" in loaded.left_out[0].reason and "not a hole" in loaded.left_out[0].reason
    printed = capsys.readouterr().out
    assert "v2.png" in printed and "v1.png" in printed and "left out" in printed and "+x (" in printed


def test_too_few_identifiable_images_is_a_typed_error_naming_each_reason():
    s, _, images = _image_set()
    blank = np.full_like(images[0], 0.05)
    with np.errstate(all="ignore"):
        try:
            calib.calibrate_images([images[0], blank], s.plate, names=["good", "blank"], edge_options={"blur_px": 0.0})
        except calib.TooFewIdentifiedViewsError as exc:
            msg = str(exc)
        else:
            raise AssertionError("calibrated from one usable image")
    assert "1 of 2 images usable, at least 2 needed" in msg and "blank: " in msg and "constant" in msg
