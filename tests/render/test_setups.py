"""render.setups: balls before a field that fills the image, the camera moved along its axis."""

import numpy as np
import pytest

import render
from estimate import Conic, detect_holes, image_polarity

SMALL = render.CameraSpec(width=96, height=72, fx=300.0, fy=300.0, cx=47.5, cy=35.5, distortion=(0.0,) * 5)


@pytest.mark.rendered
@pytest.mark.parametrize("lighting, polarity", [("silhouette", "dark"), ("lit", "bright")])
def test_ball_outline_is_where_the_truth_puts_it(lighting, polarity):
    scene = render.sphere_scene(render.SphereSpec((5.0, -3.0, 400.0), 20.0), lighting, camera=SMALL)
    assert render.lighting_of(scene) == lighting
    frame = render.render(scene, spp=4, seed=1)
    assert image_polarity(frame.image) == polarity
    # the field fills the image: its border is the back light (silhouette) or black (lit)
    border = np.concatenate([frame.radiance[0], frame.radiance[-1], frame.radiance[:, 0], frame.radiance[:, -1]])
    assert np.allclose(border, 1.0 if lighting == "silhouette" else 0.0, atol=1e-6)
    blob = detect_holes(frame.image, polarity=polarity).blobs[0]
    ell = Conic(frame.truth.spheres[0].outline_conic).to_ellipse()
    assert abs(blob.centroid[0] - ell.cu) < 0.2 and abs(blob.centroid[1] - ell.cv) < 0.2
    assert abs(blob.area_px / (np.pi * ell.a * ell.b) - 1.0) < 0.05


def test_camera_moved_along_its_axis():
    scene = render.default_scene(tilt_deg=20.0)
    views = render.axial_views(scene, [10.0, -25.0])
    truths = [render.frame_truth(v) for v in views]
    for h, t in zip((10.0, -25.0), truths[1:]):
        for a, b in zip(truths[0].holes, t.holes):
            np.testing.assert_allclose(b.front.center, a.front.center - [0.0, 0.0, h], atol=1e-9)
    with pytest.raises(render.SceneError, match="h_mm"):
        render.moved_along_axis(scene, float("nan"))


def test_bad_set_ups_raise_scene_errors():
    ball = render.SphereSpec((0.0, 0.0, 300.0), 10.0)
    with pytest.raises(render.SceneError, match="light"):
        render.sphere_scene(ball, "spot", camera=SMALL)
    with pytest.raises(render.SceneError, match="in front of the camera"):
        render.sphere_scene(render.SphereSpec((0.0, 0.0, 5.0), 10.0), camera=SMALL)
    with pytest.raises(render.SceneError, match="too wide"):
        render.sphere_scene(ball, camera=SMALL.__class__(**{**SMALL.__dict__, "fx": 30.0, "fy": 30.0}))
    with pytest.raises(render.SceneError, match="at least one"):
        render.sphere_scene((), camera=SMALL)


@pytest.mark.parametrize("roll", [-40.0, 15.0, 90.0])
def test_a_camera_roll_turns_the_plates_image_axis_by_as_much(roll):
    """A roll about the optical axis is a rotation of the image about the
    principal point (fx = fy, no skew): the plate's +x turns by the roll."""
    base = render.default_scene(thickness_mm=0.0)
    a0 = np.degrees(np.arctan2(*render.plate_x_axis_px(render.turned_view(base, 35.0, 800.0, 10.0))[::-1]))
    a1 = np.degrees(np.arctan2(*render.plate_x_axis_px(render.turned_view(base, 35.0, 800.0, 10.0, roll))[::-1]))
    assert abs((a1 - a0 - roll + 180) % 360 - 180) < 1e-6 or abs((a1 - a0 + roll + 180) % 360 - 180) < 1e-6


def test_a_face_on_view_turned_about_the_normal_turns_the_image_axis_alike():
    base = render.default_scene(thickness_mm=0.0)
    du, dv = render.plate_x_axis_px(render.turned_view(base, 0.0, 800.0, 30.0))
    assert abs(abs(np.degrees(np.arctan2(dv, du))) - 30.0) < 1e-6
    # one pitch at 800 mm with fx = 1900 px
    assert np.hypot(du, dv) == pytest.approx(37.0 * 1900.0 / 800.0, rel=1e-9)
