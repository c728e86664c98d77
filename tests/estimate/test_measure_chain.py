"""The measuring chain on an analytic (supersampled) image of a tilted thin plate."""

import numpy as np
import pytest

from estimate import Circle, ImageError, project_circle
from estimate import CameraModel, PlateModel, measure

K = np.array([[1500.0, 0, 130.0], [0, 1500.0, 100.0], [0, 0, 1]])
RADIUS, PITCH, Z = 3.0, 10.0, 400.0


def plate_truth(tilt_deg=15.0):
    t = np.deg2rad(tilt_deg)
    R = np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])
    n = R @ np.array([0, 0, -1.0])  # faces the camera
    circles = {}
    for r in range(2):
        for c in range(3):
            p = R @ np.array([(c - 1) * PITCH, (0.5 - r) * PITCH, 0]) + (0, 0, Z)  # plate +y up: right-handed
            circles[(r, c)] = Circle(p, n, RADIUS)
    return circles


def render_analytic(circles, shape=(200, 260), ss=8, lo=0.05, hi=0.9):
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]]
    off = (np.arange(ss) + 0.5) / ss - 0.5
    cover = np.zeros(shape)
    for circ in circles.values():
        q = project_circle(circ, K)
        for dv in off:
            for du in off:
                pts = np.column_stack([(u + du).ravel(), (v + dv).ravel()])
                cover += (q(pts) < 0).reshape(shape)
    return lo + (hi - lo) * np.clip(cover / ss**2, 0, 1)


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
