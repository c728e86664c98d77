"""``circlepose measure`` on balls (``kind = "spheres"`` targets), on small
Mitsuba renders against their truth sidecar.

Frame: one ball of 20 mm radius at (8, -5, 500) mm, lit on a dark field
and silhouetted against the back light, a 160 x 120 camera (fx = fy = 500
px, k1 = -0.1), the ccd_1990 sensor, 16 spp: an outline of ~20 px radius.
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

import estimate
import render
from experiments import measure_image
from experiments.frame_cache import cached_render
from experiments.measure.camera import CameraParameters
from experiments.measure.command import run_measure

pytestmark = pytest.mark.rendered

CENTRE, RADIUS = (8.0, -5.0, 500.0), 20.0
CAMERA = render.CameraSpec(width=160, height=120, fx=500.0, fy=500.0, cx=79.5, cy=59.5,
                           distortion=(-0.1, 0.0, 0.0, 0.0, 0.0))
TARGET = {"target": {"kind": "spheres", "sphere": [{"id": "A", "radius_mm": RADIUS}]}}
TARGET_TOML = '[target]\nkind = "spheres"\n[[target.sphere]]\nid = "A"\nradius_mm = 20.0\n'


@pytest.fixture(scope="module", params=["lit", "silhouette"])
def ball(request, frame_cache_root):
    scene = render.sphere_scene(render.SphereSpec(CENTRE, RADIUS), request.param, camera=CAMERA)
    return scene, cached_render(scene, spp=16, seed=1, root=frame_cache_root)


def test_the_centre_agrees_with_the_truth_within_its_uncertainty(ball):
    scene, frame = ball
    res = measure_image(frame.image, scene.camera.intrinsics, TARGET)
    assert not res.holes and res.plate is None and [b.id for b in res.spheres] == ["A"]
    b = res.spheres[0]
    z = (b.center_mm - frame.truth.spheres[0].sphere.center) / b.u_center_mm()
    # 4 sigma per coordinate: the edge term is the fit's Cramer-Rao bound (bench_sphere: RMS/CRB <= 1.5)
    assert np.all(np.abs(z) < 4.0), z
    assert np.all(b.u_center_mm("calibration") == 0) and np.all(b.u_center_mm("edge_offset") == 0)
    assert any("intrinsics taken as exact" in n for n in res.notes)
    d = res.to_dict()["spheres"][0]
    assert d["normal"] is None and set(d["u_center_mm"]) == {"edge", "calibration", "edge_offset", "total"}


def test_the_calibration_term_is_the_focal_lengths_scale(ball):
    """A common 1 px error of fx and fy scales the whole scene's depth by
    1/500: u(cz) = z / f = 1.0 mm, and leaves x = (u - cx) z / f alone."""
    scene, frame = ball
    cam = scene.camera.intrinsics
    params = CameraParameters(cam, ("fx", "fy"), np.array([cam.fx, cam.fy]), np.ones((2, 2)), "a test's covariance")
    b = measure_image(frame.image, params, TARGET).spheres[0]
    u = b.u_center_mm("calibration")
    assert u[2] == pytest.approx(b.center_mm[2] / cam.fx, rel=0.02) and u[0] < 0.02 * u[2]
    np.testing.assert_allclose(b.u_center_mm() ** 2, b.u_center_mm("edge") ** 2 + u ** 2, rtol=1e-9)


def test_the_command_writes_the_balls_json_csv_and_overlay(ball, tmp_path):
    scene, frame = ball
    (tmp_path / "balls.toml").write_text(TARGET_TOML)
    fs = cv2.FileStorage(str(tmp_path / "cam.yaml"), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", np.asarray(scene.camera.K, float))
    fs.write("distortion_coefficients", np.asarray(scene.camera.distortion, float).reshape(5, 1))
    fs.write("image_width", 160)
    fs.write("image_height", 120)
    fs.release()
    img = tmp_path / "ball.png"
    cv2.imwrite(str(img), frame.image)
    lines = []
    paths = run_measure([img], tmp_path / "cam.yaml", tmp_path / "balls.toml", tmp_path / "out", echo=lines.append)
    assert sorted(p.name for p in paths) == ["ball.csv", "ball.json", "ball_overlay.png"]
    doc = json.loads((tmp_path / "out" / "ball.json").read_text())
    assert doc["target"]["kind"] == "spheres" and doc["holes"] == [] and len(doc["spheres"]) == 1
    err = np.linalg.norm(np.array(doc["spheres"][0]["center_mm"]) - frame.truth.spheres[0].sphere.center)
    assert err < 4 * np.linalg.norm(doc["spheres"][0]["u_center_mm"]["total"])
    assert "1 ball(s)" in lines[0]
    assert (tmp_path / "out" / "ball.csv").read_text().splitlines()[1].startswith("ball,A,sphere,20")


def test_a_spheres_target_file_is_validated():
    with pytest.raises(estimate.InvalidInputError, match="unique"):
        estimate.read_target({"kind": "spheres", "sphere": [{"id": "A", "radius_mm": 5}, {"id": "A", "radius_mm": 6}]})
    with pytest.raises(estimate.InvalidInputError, match="radius_mm"):
        estimate.read_target({"kind": "spheres", "sphere": [{"id": "A", "radius_mm": -5}]})
    with pytest.raises(estimate.InvalidInputError, match="unknown"):
        estimate.read_target({"kind": "spheres", "sphere": [{"id": "A", "radius_mm": 5}], "pitch_x_mm": 3})
    with pytest.raises(estimate.InvalidInputError, match="approx_center_mm"):
        estimate.read_target({"kind": "spheres", "sphere": [{"id": "A", "radius_mm": 5, "approx_center_mm": [0, 0]}]})
