"""``circlepose measure`` end to end on Mitsuba renders: a calibration from
``circlepose calibrate`` on rendered views, then ``circlepose measure`` on a
new frame of the plate, its JSON checked against the frame's truth sidecar;
and every user error as one line and exit status 2.

Set-up: a 3 x 4 plate of 25 mm holes at 37 mm pitch, thin, back-lit, seen by
a 320 x 240 camera (fx = fy = 950 px, k1 = -0.12, the ccd_1990 sensor) from
520-600 mm; five calibration views at 10-40 degrees (the plate's +x within
10 degrees of the image's +u, which ``circlepose calibrate`` assumes), 16 spp.
The measured frame is a sixth view at 25 degrees, read back from the 16-bit
PNG that ``render.Frame.save`` writes (the views are calibrated from the
8-bit one).
"""

from __future__ import annotations

import csv
import json
import math

import cv2
import numpy as np
import pytest
from scipy.stats import chi2
from typer.testing import CliRunner

import render
from experiments.cli import app, main
from experiments.frame_cache import cached_render

pytestmark = pytest.mark.rendered

PLATE_TOML = """[target]
kind = "grid"
rows = 3
cols = 4
pitch_x_mm = 37.0
pitch_y_mm = 37.0
hole_radius_mm = 12.5
thickness_mm = 0.0
polarity = "bright"
"""
#: (tilt deg, distance mm, turn of the plate about its normal deg, camera roll deg)
VIEWS = ((10, 600, 4, -3), (18, 560, -6, 5), (25, 540, 8, -8), (32, 580, -3, 6), (40, 520, 5, 2))
MEASURED = (25, 560, -2, 3)


def _scene(tilt, dist, turn, roll):
    base = render.default_scene(thickness_mm=0.0, distortion=(-0.12,)).with_plate(rows=3, cols=4)
    base = base.with_light(back_margin_mm=150.0).with_camera(width=320, height=240, cx=159.5, cy=119.5, fx=950.0,
                                                             fy=950.0)
    return render.turned_view(base, tilt, dist, turn, roll)


@pytest.fixture(scope="module")
def run(tmp_path_factory, frame_cache_root):
    """The two commands, run once: (folder, calibrate result, measure result, measured frame folder)."""
    d = tmp_path_factory.mktemp("cli")
    (d / "plate.toml").write_text(PLATE_TOML)
    views = []
    for i, v in enumerate(VIEWS):
        views.append(cached_render(_scene(*v), spp=16, seed=40 + i, root=frame_cache_root).save(d / f"view{i}") / "sensor_8bit.png")
    frame_dir = cached_render(_scene(*MEASURED), spp=16, seed=50, root=frame_cache_root).save(d / "frame")
    runner = CliRunner()
    cal = runner.invoke(app, ["calibrate", *map(str, views), "--plate", str(d / "plate.toml"),
                              "--out", str(d / "calib.json")])
    meas = runner.invoke(app, ["measure", str(frame_dir / "sensor_16bit.png"), "--calib", str(d / "calib.json"),
                               "--target", str(d / "plate.toml"), "--out", str(d / "out")])
    return d, cal, meas, frame_dir


def test_the_json_agrees_with_the_truth_within_its_uncertainty(run):
    d, cal, meas, frame_dir = run
    assert cal.exit_code == 0, cal.output
    assert meas.exit_code == 0, meas.output
    doc = json.loads((d / "out" / "sensor_16bit.json").read_text())
    truth = {tuple(h["id"]): h["front_rim"] for h in json.loads((frame_dir / "truth.json").read_text())["truth"]["holes"]}
    assert doc["format"] == "circlepose.measurement/1" and len(doc["holes"]) == 12 and not doc["rejected_blobs"]
    for h in doc["holes"]:
        t = truth[tuple(h["id"])]
        e = np.array(h["center_mm"]) - t["center_mm"]
        en = np.array(h["normal"]) - t["normal"]
        assert h["rejected"] is None and h["branch"] is None
        # every hole inside its 99.9 % region (12 holes: a miss has a 1 % chance if the uncertainty is right)
        assert e @ np.linalg.solve(h["center_cov_mm2"], e) < chi2.ppf(0.999, 3), (h["id"], e)
        assert en @ np.linalg.pinv(np.array(h["normal_cov"]), rcond=1e-9) @ en < chi2.ppf(0.999, 2), h["id"]
        u = h["u_center_mm"]
        total = np.sqrt(np.square(u["edge"]) + np.square(u["calibration"]) + np.square(u["edge_offset"]))
        assert np.all(np.array(u["calibration"]) > 0) and np.allclose(u["total"], total, rtol=0.05)
        assert 90 < h["angles_deg"]["gamma"] or h["angles_deg"]["gamma"] < 90  # present
    plate = doc["plate"]
    n_true = np.array(truth[(0, 0)]["normal"])
    assert plate is not None and len(plate["holes"]) == 12
    assert math.degrees(math.acos(min(1.0, abs(np.dot(plate["normal"], n_true))))) < 4 * plate["u_normal_deg"] + 0.05
    assert doc["image"]["sha256"] and doc["calibration"]["sha256"] and doc["software"]["numpy"]


def test_the_csv_and_the_overlay(run):
    d, _, meas, _ = run
    rows = list(csv.DictReader((d / "out" / "sensor_16bit.csv").open()))
    assert len(rows) == 12 and rows[0]["id"] == "r0c0" and float(rows[0]["u_normal_deg_total"]) > 0
    assert {"cx_mm", "u_cz_mm_calibration", "u_normal_deg_edge_offset", "alpha_deg", "rejected"} <= set(rows[0])
    png = cv2.imread(str(d / "out" / "sensor_16bit_overlay.png"))
    assert png is not None and png.shape[1] >= 960 and png.shape[0] == 240 * png.shape[1] // 320
    assert "1 pose" not in meas.output and "12 pose(s)" in meas.output


def _fails(capsys, args, *match):
    """The console script's entry point (its central error handling) on ``args``."""
    with pytest.raises(SystemExit) as stop:
        main(["measure", *map(str, args)])
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert stop.value.code == 2 and len(lines) == 1 and lines[0].startswith("circlepose: error: "), err
    for m in match:
        assert m in lines[0], lines[0]
    return lines[0]


def test_user_errors_are_one_line_and_exit_two(run, tmp_path, capsys):
    d, _, _, frame_dir = run
    img, cal, target = frame_dir / "sensor_16bit.png", d / "calib.json", d / "plate.toml"
    _fails(capsys, [tmp_path / "none.png", "--calib", cal, "--target", target], "does not exist")
    (tmp_path / "t.toml").write_text(PLATE_TOML + "holes = 12\n")
    _fails(capsys, [img, "--calib", cal, "--target", tmp_path / "t.toml"], "unknown target fields", "holes")
    (tmp_path / "c.json").write_text(cal.read_text()[:200])
    _fails(capsys, [img, "--calib", tmp_path / "c.json", "--target", target], "c.json")
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), cv2.imread(str(img), cv2.IMREAD_UNCHANGED)[:200, :300])
    _fails(capsys, [small, "--calib", cal, "--target", target], "300 x 200", "320 x 240")
    cv2.imwrite(str(tmp_path / "black.png"), np.zeros((240, 320), np.uint8))
    _fails(capsys, [tmp_path / "black.png", "--calib", cal, "--target", target], "nothing measured")
    _fails(capsys, [img, "--calib", cal, "--target", target, "--x-axis", "1"], "--x-axis")


def test_a_yaml_calibration_without_covariance_is_taken_as_exact(run, tmp_path):
    d, _, _, frame_dir = run
    doc = json.loads((d / "calib.json").read_text())
    fs = cv2.FileStorage(str(tmp_path / "cam.yaml"), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 320)
    fs.write("image_height", 240)
    fs.write("camera_matrix", np.array(doc["camera_matrix"]))
    fs.write("distortion_coefficients", np.array(doc["distortion_coefficients"]).reshape(5, 1))
    fs.release()
    res = CliRunner().invoke(app, ["measure", str(frame_dir / "sensor_16bit.png"), "--calib", str(tmp_path / "cam.yaml"),
                                   "--target", str(d / "plate.toml"), "--out", str(tmp_path / "o"), "--no-overlay"])
    assert res.exit_code == 0, res.output
    out = json.loads((tmp_path / "o" / "sensor_16bit.json").read_text())
    assert any("intrinsics taken as exact" in n for n in out["notes"])
    assert all(max(h["u_center_mm"]["calibration"]) == 0 for h in out["holes"])
    assert not (tmp_path / "o" / "sensor_16bit_overlay.png").exists()


def test_calibrate_takes_frame_folders_and_sidecars_with_model_and_x_axis(run, tmp_path):
    d = run[0]
    views = [d / "view0", d / "view1", d / "view2", d / "view3" / "truth.json", d / "view4" / "truth.json"]
    main_args = ["calibrate", *map(str, views), "--plate", str(d / "plate.toml"), "--out", str(tmp_path / "c.json"),
                 "--model", "k1", "--x-axis", "1,0"]
    res = CliRunner().invoke(app, main_args)
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "c.json").read_text())
    assert [v["name"] for v in doc["views"]] == [f"view{i}" for i in range(5)] and not doc["left_out_views"]
    assert doc["model"].startswith("k1") and "k2" not in doc["parameter_names"]
    sd_fx = doc["std"]["fx"]
    assert 0 < sd_fx < 5 and abs(doc["camera_matrix"][0][0] - 950.0) < 5 * sd_fx  # the rendered camera's fx
    assert (tmp_path / "c.yaml").is_file()
