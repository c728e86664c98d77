"""Scene validation, serialisation, and the plate mesh."""

import dataclasses

import numpy as np
import pytest

import render
from render._mesh import boundary_edges, build_plate_mesh, polygon_deviation


def test_default_scene_matches_paper_layout():
    s = render.default_scene()
    c = s.plate.hole_centers_mm()
    # Table II: first/last columns at x = 0 and 185 mm, rows y = 0..148 mm
    assert (s.plate.rows, s.plate.cols) == (5, 6)
    assert c[:, 0].max() == pytest.approx(185.0) and c[:, 1].max() == pytest.approx(148.0)
    # camera 864 mm from the grid centre
    centre = s.plate_to_camera.apply([[92.5, 74.0, 0.0]])[0]
    assert np.linalg.norm(centre) == pytest.approx(864.0, rel=1e-9)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_save_load_roundtrip(tmp_path, suffix):
    s = render.default_scene(tilt_deg=20.0).with_sensor("cmos_modern")
    s = dataclasses.replace(s, spheres=(render.SphereSpec((10.0, 20.0, 40.0), 8.0),))
    p = render.save_scene(s, tmp_path / f"scene{suffix}")
    assert render.load_scene(p) == s


def _expect(field, make):
    with pytest.raises(render.RenderError) as info:
        make()
    assert info.value.field == field and field in str(info.value)


def test_bad_scenes_name_the_field():
    s = render.default_scene()
    _expect("plate.pitch_x_mm", lambda: s.with_plate(pitch_x_mm=24.0))  # overlapping holes
    _expect("plate.border_mm", lambda: s.with_plate(border_mm=-2.0))  # holes off the plate
    _expect("camera.fx", lambda: s.with_camera(fx=0.0))
    _expect("camera.fx", lambda: s.with_camera(fx=-5.0))
    _expect("camera.distortion", lambda: s.with_distortion((-5.0,)))  # folds at r_d = 0.172 < corner radius 0.21
    _expect("sensor.preset", lambda: s.with_sensor("webcam_2031"))
    behind = render.Pose.from_matrix(np.diag([1.0, -1.0, -1.0]) @ s.camera.pose.R, s.camera.pose.t)
    inside = render.look_at_plate(s.plate, s.plate_pose, 0.0, 0.0)
    flipped = render.look_at_plate(s.plate, s.plate_pose, 180.0, 500.0)
    _expect("camera.pose", lambda: s.with_camera(pose=inside))
    _expect("camera.pose", lambda: s.with_camera(pose=flipped))
    _expect("camera.pose", lambda: s.with_camera(pose=behind))
    _expect("spp", lambda: render.render(s, spp=0))
    _expect("spp", lambda: render.render(s, spp=8))  # not a perfect square
    _expect("plate.bogus", lambda: render.scene_from_dict({"plate": {"bogus": 1}}))
    assert issubclass(render.UnknownPresetError, render.SceneError)


@pytest.mark.parametrize("thickness", [6.0, 0.0])
def test_plate_mesh_is_watertight_with_exact_area(thickness):
    plate = render.PlateSpec(rows=2, cols=3, thickness_mm=thickness)
    m = build_plate_mesh(plate, 64)
    T = m.triangles
    edges = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    assert len(np.unique(edges, axis=0)) == len(edges)  # each directed edge once: consistently oriented
    x0, x1, y0, y1 = plate.extent_mm()
    hole_area = 6 * np.pi * plate.hole_radius_mm**2  # area-matched polygons: exact up to float round-off
    v = m.vertices[T]
    area = 0.5 * np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    if thickness:
        assert len(boundary_edges(T)) == 0  # closed surface
        volume = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6
        assert volume == pytest.approx(thickness * ((x1 - x0) * (y1 - y0) - hole_area), rel=1e-9)
    else:
        assert area[:, 2].sum() == pytest.approx((x1 - x0) * (y1 - y0) - hole_area, rel=1e-9)


def test_polygon_error_below_tolerance_on_default_scene():
    s = render.default_scene()
    sides = render.renderer.hole_polygon_sides(s)
    R = render._mesh.area_matched_circumradius(s.plate.hole_radius_mm, sides)
    err = render.truth.polygon_error_px(s, sides, R)
    assert err < 1e-3  # the bound on the polygonal error in the image
    assert polygon_deviation(1.0, sides) > 0


def test_the_scene_plate_is_the_projects_target_and_old_files_load(tmp_path):
    import estimate as E

    s = render.default_scene(thickness_mm=3.0)
    assert isinstance(s.plate, E.Target) and s.plate.hole_radius_mm == 12.5
    cam = s.camera.intrinsics
    assert isinstance(cam, E.Camera) and np.array_equal(cam.K, s.camera.K)
    assert cam.image_size == (640, 480) and tuple(cam.dist_coeffs) == s.camera.distortion
    text = render.save_scene(s, tmp_path / "new.toml").read_text()
    assert "hole_radius_mm = 12.5" in text
    old = tmp_path / "old.toml"  # a scene file from before the plate became a Target
    old.write_text(text.replace("hole_radius_mm = 12.5", "hole_diameter_mm = 20.0"))
    with pytest.warns(DeprecationWarning, match="hole_diameter_mm"):
        assert render.load_scene(old).plate == dataclasses.replace(s.plate, hole_radius_mm=10.0)
    both = tmp_path / "both.toml"
    both.write_text(text.replace("hole_radius_mm = 12.5", "hole_radius_mm = 12.5\nhole_diameter_mm = 25.0"))
    with pytest.raises(render.SceneError, match="not both"):
        render.load_scene(both)
