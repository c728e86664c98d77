"""The pytest plugin's render fixtures (cached by content hash) against ground truth."""

from __future__ import annotations


import numpy as np
import pytest

import estimate
import render  # a core dependency: the fixtures call render.render
from experiments.frame_cache import cached_render, frame_key, plate_scene
from experiments.pytest_plugin import assert_pose_close


@pytest.fixture(autouse=True)
def _private_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("CIRCLEPOSE_CACHE", str(tmp_path_factory.getbasetemp() / "frames"))


def test_plugin_is_registered(pytestconfig):
    assert pytestconfig.pluginmanager.hasplugin("circlepose")


@pytest.mark.rendered
@pytest.mark.parametrize("rendered_plate", [{"tilt_deg": 20.0, "noise": False, "spp": 1}], indirect=True)
def test_rendered_plate_holes_are_bright_at_their_true_centres(rendered_plate):
    frame = rendered_plate
    truth = frame.truth
    K = np.asarray(truth.K)
    img = np.asarray(frame.image, dtype=float)
    inside, between = [], []
    for hole in truth.holes:
        u, v = estimate.projected_center(hole.front, K)
        inside.append(img[int(round(v)), int(round(u))])
    # midway between two horizontally adjacent holes is the plate's dark face
    c0, c1 = truth.holes[0].front, truth.holes[1].front
    mid = estimate.Circle(0.5 * (c0.center + c1.center), c0.normal, c0.radius)
    u, v = estimate.projected_center(mid, K)
    between.append(img[int(round(v)), int(round(u))])
    assert min(inside) > 4 * max(between) + 10


@pytest.mark.rendered
@pytest.mark.parametrize("rendered_plate", [{"tilt_deg": 20.0, "noise": False, "spp": 1}], indirect=True)
def test_truth_conic_gives_the_truth_pose(rendered_plate):
    hole = rendered_plate.truth.holes[0]
    K = np.asarray(rendered_plate.truth.K)
    assert_pose_close(estimate.circle_pose(hole.front_conic, K, hole.front.radius), hole.front,
                      normal_deg=1e-6, center_mm=1e-6)


@pytest.mark.rendered
def test_cache_renders_each_frame_once(tmp_path, monkeypatch):
    scene = plate_scene(tilt_deg=20.0, noise=False)
    first = cached_render(scene, spp=1, seed=0, root=tmp_path)

    def no_second_render(*args, **kwargs):
        raise AssertionError("the cached frame was rendered again")

    monkeypatch.setattr(render, "render", no_second_render)
    again = cached_render(scene, spp=1, seed=0, root=tmp_path)
    np.testing.assert_array_equal(first.image, again.image)
    assert frame_key(scene, 1, 0, render.DEFAULT_VARIANT) != frame_key(plate_scene(tilt_deg=21.0, noise=False), 1, 0,
                                                                       render.DEFAULT_VARIANT)


@pytest.mark.rendered
def test_render_frame_factory_varies_distortion(render_frame):
    a = render_frame(tilt_deg=20.0, noise=False, distortion=0.0, spp=1)
    b = render_frame(tilt_deg=20.0, noise=False, distortion=-0.15, spp=1)
    assert np.asarray(b.truth.distortion)[0] == pytest.approx(-0.15)
    assert not np.array_equal(np.asarray(a.image), np.asarray(b.image))


@pytest.mark.rendered
@pytest.mark.parametrize("rendered_sphere", [{"tilt_deg": 20.0, "noise": False, "spp": 1}], indirect=True)
def test_rendered_sphere_truth_is_consistent(rendered_sphere):
    sphere = rendered_sphere.truth.spheres[0]
    scene = rendered_sphere.scene
    expected = scene.camera.pose.apply(np.asarray([scene.spheres[0].center_mm]))[0]
    np.testing.assert_allclose(sphere.sphere.center, expected, atol=1e-9)
    K = np.asarray(rendered_sphere.truth.K)
    found = estimate.sphere_center(estimate.Conic(sphere.outline_conic), K, sphere.sphere.radius)
    np.testing.assert_allclose(found.center, sphere.sphere.center, atol=1e-6)
