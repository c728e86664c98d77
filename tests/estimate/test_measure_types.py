"""The chain's input types (estimate.Camera, estimate.Target, the detector
options) and its result (estimate.Measurements with its failures)."""

import json
import warnings

import numpy as np
import pytest

import calib
import estimate as E
import render
from estimate.chain import measuring

from tests.support.analytic_plate import PITCH, RADIUS, K, plate_truth, render_analytic


def test_target_defaults_are_the_papers_plate_and_keep_the_old_field_order():
    t = E.Target()
    assert (t.rows, t.cols, t.pitch_x_mm, t.pitch_y_mm, t.hole_radius_mm, t.thickness_mm) == (5, 6, 37, 37, 12.5, 6)
    assert t.polarity == "bright" and t.n_holes == 30 and t.labels[7] == (1, 1)
    old = E.PlateModel(2, 3, 40.0, 42.0, 10.0, 0.0)  # the measuring chain's positional form
    assert (old.pitch_y_mm, old.hole_radius_mm, old.thickness_mm) == (42.0, 10.0, 0.0)
    assert np.allclose(old.hole_centers([(1, 2)]), [[80.0, 42.0, 0.0]])
    assert calib.Plate is E.Target and E.PlateModel is E.Target and E.CameraModel is E.Camera


@pytest.mark.parametrize("field, value", [("rows", 0), ("cols", 2.5), ("pitch_x_mm", -1.0), ("hole_radius_mm", np.nan),
                                          ("thickness_mm", -0.1), ("polarity", "grey"), ("pitch_y_mm", 20.0)])
def test_target_names_the_bad_field(field, value):
    with pytest.raises(E.InvalidInputError, match=field):
        E.Target(**{field: value})


def test_target_reads_dicts_files_and_the_renderers_plate(tmp_path):
    t = E.Target(rows=3, cols=4, pitch_x_mm=40.0, thickness_mm=0.0, polarity="dark")
    (tmp_path / "t.json").write_text(json.dumps({"target": t.to_dict()}))
    (tmp_path / "t.toml").write_text("[plate]\nrows = 3\ncols = 4\npitch_x_mm = 40.0\nthickness_mm = 0\npolarity = 'dark'\n")
    for spec in (tmp_path / "t.json", str(tmp_path / "t.toml"), t.to_dict(), "rows=3,cols=4,pitch_x_mm=40,thickness_mm=0,polarity=dark"):
        assert E.Target.from_spec(spec) == t, spec
    with pytest.warns(DeprecationWarning, match="hole_diameter_mm"):
        assert E.Target.from_dict({"hole_diameter_mm": 20.0}).hole_radius_mm == 10.0
    with pytest.raises(E.InvalidInputError, match="diameter"):
        E.Target.from_dict({"rows": 5, "diameter": 3})
    p = render.default_scene().plate  # the renderer's plate is a Target with render-only fields
    assert isinstance(p, E.Target) and E.Target.from_spec(p) is p
    assert (p.hole_radius_mm, p.hole_diameter_mm, p.thickness_mm) == (12.5, 25.0, 6.0)


def test_camera_is_validated_and_reads_the_renderers_camera():
    c = render.default_scene().camera
    cam = E.Camera.from_spec(c)
    assert np.array_equal(cam.K, c.K) and np.array_equal(cam.dist_coeffs, c.distortion)
    assert cam.image_size == (c.width, c.height) and (cam.fx, cam.cy) == (c.fx, c.cy)
    with pytest.raises(ValueError):
        cam.K[0, 0] = 1.0  # read-only
    assert np.array_equal(E.Camera(np.eye(3), (0.1,)).dist_coeffs, [0.1, 0, 0, 0, 0])
    for bad, field in ((dict(K=np.diag([1.0, -1.0, 1.0])), "K"), (dict(K=np.eye(3), dist_coeffs=np.zeros(6)), "dist_coeffs"),
                       (dict(K=np.eye(3), image_size=(640.5, 480)), "image_size")):
        with pytest.raises(E.InvalidInputError, match=field):
            E.Camera(**bad)


def test_detector_options_from_dicts_and_their_support_radius():
    assert E.detector_options("moment", {"half_width": 3}) == E.MomentOptions(half_width=3)
    assert E.detector_options("gradient", None, sigma_px=2.0) == E.GradientOptions(sigma_px=2.0)
    with pytest.raises(E.InvalidInputError, match="'halfwidth'"):
        E.detector_options("moment", {"halfwidth": 3})
    with pytest.raises(E.InvalidInputError, match="GradientOptions"):
        E.detector_options("gradient", E.MomentOptions())
    # the moment window's half-diagonal, the gradient filter's 3 sigma plus its
    # stencil at the detector's own default sigma (1.5 px)
    assert E.support_radius_px("moment") == pytest.approx(4.5 * np.sqrt(2))
    assert E.support_radius_px("gradient") == pytest.approx(6.0)


def test_measure_returns_its_failures(monkeypatch):
    truth = plate_truth()
    img = render_analytic(truth)
    real = measuring.subpixel_edges

    def fail_on_the_rightmost(image, blob, *args, **kw):
        if blob.centroid[0] > 150:  # the column of holes at u ~ 168 px
            raise E.InsufficientDataError("no edge here")
        return real(image, blob, *args, **kw)

    monkeypatch.setattr(measuring, "subpixel_edges", fail_on_the_rightmost)
    camera, plate = E.Camera(K), E.Target(2, 3, PITCH, PITCH, RADIUS, 0.0)
    ms = E.measure(img, camera, plate)
    assert isinstance(ms, list) and len(ms) == 4 and [m.hole[1] for m in ms] == [0, 1, 0, 1]
    assert len(ms.failures) == 2 and all("no edge here" in f.reason for f in ms.failures)
    with pytest.raises(E.InsufficientDataError, match="no edge here"):
        E.measure(img, camera, plate, strict=True)
    old: list = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        E.measure(img, camera, plate, failures=old)
    assert len(old) == 2
