"""The image path on Mitsuba renders against the renderer's exact truth.

Three views of the paper's thin plate (``render.default_scene``: 6 x 5 holes
of 25 mm at 37 mm pitch, 640 x 480, fx = fy = 1900 px, k1 = -0.12, the
ccd_1990 sensor) at 16 spp, from 800-860 mm at 20-50 degrees with the tilt
axis turned about the plate normal (``bench/_calib_renders.py`` draws the
benchmark's sets the same way). The grid ids come from
``estimate.identify_grid`` in the plate frame, so each view's pose is checked
against ``scene.plate_to_camera`` as it is: a 180-degree mislabelling would be
a 180-degree rotation error.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import calib
import render
from calib import rodrigues, rotation_angle_deg

pytestmark = pytest.mark.rendered

#: (tilt deg, distance mm, turn of the tilt axis about the plate normal deg, camera roll deg)
POSES = ((20.0, 860.0, 10.0, 5.0), (35.0, 800.0, 160.0, -10.0), (50.0, 800.0, 250.0, 8.0))


def _scene(tilt, dist, phi, roll) -> render.Scene:
    base = render.default_scene(thickness_mm=0.0, distortion=(-0.12,)).with_light(back_margin_mm=150.0)
    return render.turned_view(base, tilt, dist, phi, roll)


@functools.lru_cache(maxsize=None)
def _rendered():
    scenes = [_scene(*p) for p in POSES]
    frames = [render.render(s, spp=16, seed=i) for i, s in enumerate(scenes)]
    plate = calib.Plate(thickness_mm=0.0)
    views = calib.views_from_images(
        [f.image for f in frames], plate, x_axis_px=[render.plate_x_axis_px(s) for s in scenes], edge_options={"blur_px": 0.0}
    )
    return scenes, frames, views, calib.calibrate(views, plate)


def test_image_ids_are_the_renderers_hole_ids():
    _, frames, views, _ = _rendered()
    for f, v in zip(frames, views):
        assert sorted(v.holes) == sorted(h.id for h in f.truth.holes)
        for lab, pts in v.holes.items():  # the edges of hole `lab` surround the renderer's hole `lab`
            assert np.linalg.norm(pts.mean(0) - f.truth.hole(*lab).aperture_boundary_px.mean(0)) < 2.0  # holes are 60-80 px apart; edge points are not evenly spread


def test_rendered_poses_match_the_truth_without_a_180_degree_allowance():
    scenes, _, _, cal = _rendered()
    R = np.array([s.plate_to_camera.R for s in scenes])
    t = np.array([s.plate_to_camera.t for s in scenes])
    rot = rotation_angle_deg(rodrigues(cal.rvecs), R)
    # sigmas here are ~0.01 deg and ~0.2 mm; the bound leaves room for the
    # 16 spp render noise's bias, and a flipped grid would be 180 degrees off
    assert np.all(rot < 0.1), rot
    assert np.all(np.linalg.norm(cal.tvecs - t, axis=1) < 1.5)


def test_rendered_intrinsics_within_their_sigmas():
    scenes, _, _, cal = _rendered()
    K, d = scenes[0].camera.K, scenes[0].camera.distortion
    truth = {"fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2], "k1": d[0], "k2": d[1]}
    for p, v in truth.items():
        err = cal.camera_values[p] - v
        assert abs(err) < 4 * cal.std[p], (p, err, cal.std[p])
    assert cal.std["fx"] < 1.0 and cal.rms_px < 0.05


def test_hint_a_quarter_turn_off_is_a_typed_error():
    scenes, frames, _, _ = _rendered()
    du, dv = render.plate_x_axis_px(scenes[0])
    with pytest.raises(calib.CalibError):
        calib.views_from_images([frames[0].image], calib.Plate(thickness_mm=0.0), x_axis_px=(-dv + du, du + dv), edge_options={"blur_px": 0.0})
