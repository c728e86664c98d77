"""The brown_conrady Mitsuba sensor: projection against cv2.projectPoints, thin
lens, and the OpenCV <-> Mitsuba camera-frame conversion."""

import cv2
import numpy as np
import pytest

import render
from render._backend import use_variant
from render._mitsuba_scene import sensor_dict


def _scene(**camera):
    base = dict(width=160, height=120, fx=475.0, fy=471.0, cx=81.2, cy=58.9, skew=0.3,
                distortion=(-0.15, 0.05, 8e-4, -6e-4, 0.01))
    base.update(camera)
    return render.default_scene(thickness_mm=0.0).with_camera(**base)


def _rays(scene, uv, aperture=(0.5, 0.5)):
    mi = use_variant("llvm_ad_mono")
    sensor = mi.load_dict(sensor_dict(mi, scene, 1))
    W, H = scene.camera.width, scene.camera.height
    s2 = mi.Point2f((uv[:, 0] + 0.5) / W, (uv[:, 1] + 0.5) / H)
    s3 = mi.Point2f(np.full(len(uv), aperture[0]), np.full(len(uv), aperture[1]))
    ray, _ = sensor.sample_ray(mi.Float(0.0), mi.Float(0.5), s2, s3)
    return np.array(ray.o).T, np.array(ray.d).T


def test_pinhole_rays_reproject_onto_their_pixels_with_cv2():
    s = _scene(skew=0.0)  # cv2.projectPoints ignores K[0, 1]; skew is checked below
    u, v = np.meshgrid(np.linspace(-0.5, 159.5, 17), np.linspace(-0.5, 119.5, 13))
    uv = np.column_stack([u.ravel(), v.ravel()])
    o, d = _rays(s, uv)
    assert np.max(np.abs(o)) < 1e-6  # pinhole at the origin of the camera frame
    cam = s.camera
    back, _ = cv2.projectPoints(d * 864.0, np.zeros(3), np.zeros(3), cam.K, np.array(cam.distortion))
    # the bound; float32 rays give ~1e-4 px
    assert np.max(np.abs(back[:, 0] - uv)) < 1e-3


def test_skewed_pinhole_rays_reproject_with_estimate_distortion():
    from estimate import distort_pixels

    s = _scene()
    uv = np.array([[-0.5, -0.5], [159.5, 119.5], [3.0, 110.0], [150.0, 4.0]])
    _, d = _rays(s, uv)
    pin = d[:, :2] / d[:, 2:] @ s.camera.K[:2, :2].T + s.camera.K[:2, 2]
    assert np.max(np.abs(distort_pixels(pin, s.camera.K, s.camera.distortion) - uv)) < 1e-3


def test_thin_lens_rays_meet_the_pinhole_ray_in_the_focus_plane():
    s = _scene(f_number=1.4, focal_length_mm=25.0, focus_distance_mm=700.0)
    uv = np.array([[10.0, 20.0], [150.0, 100.0], [80.0, 60.0]])
    _, d0 = _rays(_scene(), uv)
    for a in [(0.1, 0.2), (0.9, 0.7), (0.5, 0.95)]:
        o, d = _rays(s, uv, a)
        assert np.all(np.linalg.norm(o[:, :2], axis=1) <= 25.0 / 2.8 + 1e-4)  # inside the aperture disc
        assert np.max(np.abs(o[:, 2])) < 1e-6
        hit = o + d * ((700.0 - o[:, 2]) / d[:, 2])[:, None]
        pin = d0 * (700.0 / d0[:, 2])[:, None]
        assert np.max(np.abs(hit - pin)) < 1e-3  # mm at 700 mm: float32 round-off


@pytest.mark.rendered
def test_custom_sensor_matches_mitsuba_perspective_without_distortion():
    # The same pinhole K through our plugin and through Mitsuba's perspective
    # sensor (with the one frame conversion of render._frames): same image.
    s = _scene(distortion=(0.0,) * 5, skew=0.0, fy=475.0, cx=79.5, cy=59.5)
    ours, _ = render.render_radiance(s, spp=16, seed=5)
    peer, _ = render.render_radiance(s, spp=16, seed=5, peer=True)
    # a mirrored or flipped image would differ in ~all hole pixels (mean ~0.3);
    # identical geometry leaves only edge-sampling noise: stratified 16 spp
    assert np.mean(np.abs(ours - peer)) < 0.01
    assert abs(float(ours.sum() - peer.sum())) / float(ours.sum()) < 2e-3
