"""The measuring chain on an analytic (supersampled) image of a tilted thin plate."""

import numpy as np
import pytest

from estimate import ImageError
from estimate import CameraModel, PlateModel, measure

from tests.support.analytic_plate import PITCH, RADIUS, K, plate_truth, render_analytic


def test_chain_recovers_each_hole_pose():
    truth = plate_truth()
    img = render_analytic(truth)
    ms = measure(img, CameraModel(K), PlateModel(2, 3, PITCH, PITCH, RADIUS, 0.0))
    assert [m.hole for m in ms] == sorted(truth)  # all six, identified
    for m in ms:
        c = truth[m.hole]
        ang = np.rad2deg(np.arccos(np.clip(m.selected.normal @ c.normal, -1, 1)))
        # Tolerances: ellipse semi-axis a ~ 11 px, 8x8 supersampled coverage
        # ~0.005 px edge error: depth ~ Z da/a = 0.2 mm, tilt ~ db/(a sin 15 deg)
        # = 0.1 deg; bounds at ~5x.
        assert ang < 0.5, (m.hole, ang)
        assert np.linalg.norm(m.selected.center - c.center) < 1.0, m.hole
        assert m.fit.rms_px < 0.02


def test_chain_refuses_a_blank_image():
    with pytest.raises(ImageError):
        measure(np.zeros((50, 50)), CameraModel(K), PlateModel(2, 3, PITCH, PITCH, RADIUS))
