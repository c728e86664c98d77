"""Target kinds (a grid of holes, any layout of circles) read from one file
format, and a circles target identified and measured by its own layout."""

from __future__ import annotations

import json

import numpy as np
import pytest

import estimate as E
from estimate.chain.detect import Blob

from tests.support.analytic_plate import K, render_analytic
from tests.support.circle_target import CIRCLES_TOML, analytic_circles, target_pose

def test_a_circles_file_reads_as_a_circle_target(tmp_path):
    (tmp_path / "t.toml").write_text(CIRCLES_TOML)
    t = E.read_target(tmp_path / "t.toml")
    assert isinstance(t, E.CircleTarget) and t.kind == "circles" and t.labels == [1, 2, 3, 4]
    assert np.allclose(t.hole_centers([3, 2]), [[4, 11, 0], [14, 2, 0]]) and t.radius_of(3) == 4.0
    assert np.allclose(t.layout_center_mm, [9.5, 6.75, 0]) and t.n_holes == 4 and not t.contains((0, 1))
    assert E.read_target(t.to_dict()) == t and E.read_target(json.dumps(t.to_dict())) == t
    with pytest.raises(E.InvalidInputError, match="read_target"):
        E.Target.load(tmp_path / "t.toml")  # the grid type refuses another kind, and says where to go


def test_a_grid_file_and_the_old_specs_read_as_a_grid(tmp_path):
    (tmp_path / "g.toml").write_text('[target]\nkind = "grid"\nrows = 2\ncols = 3\nthickness_mm = 0\n')
    g = E.read_target(tmp_path / "g.toml")
    assert isinstance(g, E.Target) and (g.rows, g.cols, g.kind) == (2, 3, "grid")
    assert E.read_target("rows=2,cols=3,thickness_mm=0") == g and E.read_target(None) == E.Target()
    assert np.allclose(g.layout_center_mm, [37, 18.5, 0]) and g.radius_of((1, 2)) == 12.5
    assert E.Target.from_dict(g.to_dict()) == g


@pytest.mark.parametrize("text, match", [
    ('[target]\nkind = "spheres"\n', "needs its balls"),
    ('[target]\nkind = "cones"\n', "unknown target kind"),
    ('[target]\nkind = "circles"\n', "needs its circles"),
    ('[target]\nkind = "circles"\n[[target.circle]]\nid = 1\nx_mm = 0\ny_mm = 0\n', "radius_mm"),
    ('[target]\nkind = "circles"\n[[target.circle]]\nid = 1\nx_mm = 0\ny_mm = 0\nradius_mm = 1\nz_mm = 2\n', "z_mm"),
    ('[target]\nkind = "circles"\ncolour = 1\n[[target.circle]]\nid = 1\nx_mm = 0\ny_mm = 0\nradius_mm = 1\n',
     "colour"),
    ('[target]\nkind = "circles"\n[[target.circle]]\nid = 1\nx_mm = 0\ny_mm = 0\nradius_mm = 2\n'
     '[[target.circle]]\nid = 2\nx_mm = 3\ny_mm = 0\nradius_mm = 2\n', "overlap"),
    ('[target]\nkind = "circles"\n[[target.circle]]\nid = 1\nx_mm = 0\ny_mm = 0\nradius_mm = 2\n'
     '[[target.circle]]\nid = 1\nx_mm = 9\ny_mm = 0\nradius_mm = 2\n', "unique"),
    ('[target]\nkind = "circles"\n[[target.circle]]\nid = 1\nx_mm = "a"\ny_mm = 0\nradius_mm = 2\n', "x_mm"),
    ('[target]\nrows = 5\nholes = 3\n', "holes"),
    ('[target\nrows = 5\n', "cannot read"),
])
def test_bad_target_files_name_the_problem(tmp_path, text, match):
    (tmp_path / "t.toml").write_text(text)
    with pytest.raises(E.InvalidInputError, match=match):
        E.read_target(tmp_path / "t.toml")


def _blobs(target, R, t, order):
    """The blobs a pinhole camera (K) sees of the target at pose (R, t)."""
    xyz = target.hole_centers() @ R.T + t
    uv = xyz[:, :2] / xyz[:, 2:] * K[0, 0] + K[:2, 2]
    area = np.pi * (target.hole_radii() * K[0, 0] / xyz[:, 2]) ** 2 * abs(R[2, 2])
    return [Blob(i, tuple(uv[k]), float(area[k]), (0, 0, 1, 1), None) for i, k in enumerate(order)]


@pytest.mark.parametrize("tilt, turn, drop", [(0, 0, 0), (35, 70, 0), (50, -120, 1), (20, 160, 2)])
def test_layout_identification_of_an_asymmetric_mixed_radius_target(tilt, turn, drop):
    t = E.read_target({"target": {"kind": "circles", "circle": [
        {"id": k, "x_mm": x, "y_mm": y, "radius_mm": r}
        for k, (x, y, r) in enumerate([(0, 0, 3), (14, 2, 2), (4, 11, 4), (20, 14, 2.5), (-8, 9, 2), (9, -9, 3)])]}})
    R = target_pose(tilt, turn)
    order = np.random.default_rng(tilt).permutation(6)
    blobs = _blobs(t, R, np.array([0, 0, 400.0]) - R @ t.layout_center_mm, order)[drop:]
    lay = E.identify_layout(blobs, t, x_axis_px=(R @ [1, 0, 0])[:2])
    assert list(lay.labels) == list(order[drop:]) and not lay.unassigned


def test_a_symmetric_layout_takes_the_hint_and_says_so():
    t = E.CircleTarget([{"id": k, "x_mm": 10.0 * (k % 3), "y_mm": 10.0 * (k // 3), "radius_mm": 2.0}
                        for k in range(6)])
    R = target_pose(20, 0)
    blobs = _blobs(t, R, np.array([0, 0, 300.0]) - R @ t.layout_center_mm, np.arange(6))
    right = E.identify_layout(blobs, t, x_axis_px=(1, 0))
    turned = E.identify_layout(blobs, t, x_axis_px=(-1, 0))
    assert list(right.labels) == list(range(6)) and right.ambiguous
    assert list(turned.labels) == [5, 4, 3, 2, 1, 0]  # the 180-degree turn the hint asked for


def test_more_blobs_than_circles_is_a_wrong_target():
    t = E.CircleTarget([{"id": 0, "x_mm": 0.0, "y_mm": 0.0, "radius_mm": 2.0},
                        {"id": 1, "x_mm": 9.0, "y_mm": 0.0, "radius_mm": 3.0}])
    blobs = [Blob(i, (10.0 * i, 5.0), 30.0, (0, 0, 1, 1), None) for i in range(3)]
    with pytest.raises(E.FeatureNotFoundError, match="3 blobs"):
        E.identify_layout(blobs, t)


def test_measure_finds_each_circle_of_a_mixed_radius_layout(tmp_path):
    (tmp_path / "t.toml").write_text(CIRCLES_TOML)
    target = E.read_target(tmp_path / "t.toml")
    truth, R = analytic_circles(target, 20.0, 30.0)
    ms = E.measure(render_analytic(truth), E.Camera(K), target, x_axis_px=(R @ [1, 0, 0])[:2])
    assert [m.hole for m in ms] == [1, 2, 3, 4] and not ms.failures
    for m in ms:
        c = truth[m.hole]
        # semi-axes 11-22 px, 8x8 supersampled edges (~0.005 px): the bounds of test_measure_chain
        assert m.rejected is None and m.selected.radius == c.radius
        assert np.rad2deg(np.arccos(np.clip(m.selected.normal @ c.normal, -1, 1))) < 0.5, m.hole
        assert np.linalg.norm(m.selected.center - c.center) < 1.0, m.hole
