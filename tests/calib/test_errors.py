"""Bad input raises a typed calib.CalibError with the reason."""

from __future__ import annotations

import numpy as np
import pytest

import calib
import estimate
from calib import default_camera, synthetic_views

from tests.support.calib_sets import small_set


def test_too_few_views():
    s = small_set(0.0)
    with pytest.raises(calib.TooFewViewsError, match="one pose of a plane"):
        calib.calibrate(s.views[:1], s.plate)
    with pytest.raises(calib.TooFewViewsError, match="no views"):
        calib.calibrate_from_edges([], s.plate)
    with pytest.raises(calib.TooFewViewsError, match="skew needs at least 3 views"):
        calib.calibrate(s.views[:2], s.plate, model="k1+skew")


def test_all_views_face_on_is_degenerate():
    cam = default_camera()
    plate = calib.Plate(thickness_mm=0.0)
    rv = np.array([[np.pi, 0, 0]] * 3)  # plate facing the camera
    tv = np.array([[-110.0, 95.0, 700.0], [-100.0, 80.0, 800.0], [-120.0, 90.0, 900.0]])
    views = synthetic_views(np.random.default_rng(0), plate, cam, rv, tv, 0.05, 60)
    with pytest.raises(calib.DegenerateViewsError, match="face-on"):
        calib.calibrate(views, plate)


def test_mismatched_image_sizes():
    s = small_set(0.0)
    v = s.views[1]
    other = calib.View(v.holes, (640, 480))
    with pytest.raises(calib.ImageSizeMismatchError, match="different image sizes"):
        calib.calibrate([s.views[0], other, s.views[2]], s.plate)
    with pytest.raises(calib.ImageSizeMismatchError, match="different sizes"):
        calib.calibrate_images([np.zeros((480, 640)), np.zeros((481, 640))], s.plate)


def test_unidentifiable_holes():
    s = small_set(0.0)
    v = s.views[0]
    pts = next(iter(v.holes.values()))
    off_plate = dict(v.holes)
    off_plate[(7, 0)] = pts
    with pytest.raises(calib.UnidentifiedHolesError, match=r"hole \(7, 0\) is not on the 5 x 6 plate"):
        calib.calibrate([calib.View(off_plate, v.image_size), *s.views[1:]], s.plate)
    few = dict(list(v.holes.items())[:3])
    with pytest.raises(calib.UnidentifiedHolesError, match="3 identified holes"):
        calib.calibrate([calib.View(few, v.image_size), *s.views[1:]], s.plate)
    with pytest.raises(calib.UnidentifiedHolesError, match="identified twice"):
        calib.calibrate([calib.View([((0, 0), pts), ((0, 0), pts)] + list(v.holes.items())[1:], v.image_size)], s.plate)
    # an image with no plate in it: the chain cannot identify any hole
    with pytest.raises(calib.UnidentifiedHolesError, match="cannot be identified"):
        calib.calibrate_images([np.zeros((480, 640))], s.plate)


def test_other_bad_input():
    s = small_set(0.0)
    with pytest.raises(calib.InvalidCalibInputError, match="unknown camera model"):
        calib.calibrate(s.views, s.plate, model="k7")
    with pytest.raises(calib.InvalidCalibInputError, match="unknown method"):
        calib.calibrate(s.views, s.plate, method="magic")
    bad = dict(s.views[0].holes)
    bad[(0, 0)] = np.full((10, 2), np.nan)
    with pytest.raises(calib.InvalidCalibInputError, match="NaN"):
        calib.calibrate([calib.View(bad, s.views[0].image_size), *s.views[1:]], s.plate)
    # calib.Plate is estimate.Target: built directly it raises estimate's error,
    # read by a calib entry calib's own
    with pytest.raises(estimate.InvalidInputError, match="holes overlap"):
        calib.Plate(pitch_x_mm=20.0)
    with pytest.raises(calib.InvalidCalibInputError, match="holes overlap"):
        calib.calibrate(s.views, {"pitch_x_mm": 20.0})
    assert issubclass(calib.TooFewViewsError, calib.CalibError)
