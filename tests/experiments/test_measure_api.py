"""``experiments.measure_image``: the Python entry of ``circlepose measure``.
Its input types (8-bit, 16-bit and float images alike), one circle (both
branches reported, a prior decides), a circles target, and the calibration
term: fully shared between holes, and its first-order value against a
Monte Carlo over calibration draws."""

from __future__ import annotations

import numpy as np
import pytest

import calib
import estimate as E
from experiments import MeasureInputError, measure_image
from experiments.frame_cache import cached_render
from experiments.measure import BRANCH_NOTE, CameraParameters
from experiments.measure.budget import stacked_poses
from experiments.measure.points import HolePoints

from tests.support.measure import small_plate_scene
from tests.support.analytic_plate import K, render_analytic
from tests.support.circle_target import CIRCLES_TOML, analytic_circles


@pytest.fixture(scope="module")
def small(frame_cache_root):
    """A 2 x 3 thin plate, 160 x 120 px (fx 1000 px), 20 degrees, 16 spp, an 8-bit sensor."""
    s = small_plate_scene(0.0, 20.0)
    return s, cached_render(s, spp=16, seed=7, root=frame_cache_root)


def _cal(s, scale=1.0) -> calib.Calibration:
    """A calibration of the scene's own camera with a covariance over fx, fy, cx, cy, k1, k2."""
    sd = scale * np.array([2.0, 2.0, 1.5, 1.5, 0.01, 0.05])
    C = np.outer(sd, sd) * (0.3 + 0.7 * np.eye(6))
    return calib.Calibration(K=s.camera.K, dist_coeffs=np.array(s.camera.distortion), image_size=(160, 120),
                             rvecs=np.zeros((0, 3)), tvecs=np.zeros((0, 3)), model="k1k2", method="conics",
                             parameter_names=["fx", "fy", "cx", "cy", "k1", "k2"], covariance=C,
                             per_view_rms_px=np.zeros(0), rms_px=0.02)


def _poses(res):
    return np.array([np.r_[h.center_mm, h.normal] for h in res.holes])


@pytest.mark.rendered
def test_8_bit_16_bit_and_float_images_measure_alike(small):
    # the chain is linear in the grey levels (Otsu's threshold, the moment
    # detector, the noise it measures), so a 16-bit image of the same digital
    # numbers times 2^8 (render.Frame.save's PNG) and a float one give the same poses
    s, f = small
    ref = measure_image(f.image, s.camera.intrinsics, s.plate)
    assert f.image.dtype == np.uint8 and len(ref.holes) == 6
    for img in (f.image.astype(np.uint16) * 256, f.image.astype(np.float32) / 255.0, f.image * 3.7):
        res = measure_image(img, s.camera.intrinsics, s.plate)
        assert np.allclose(_poses(res), _poses(ref), rtol=0, atol=1e-5)
        assert np.allclose([h.u_normal_deg() for h in res.holes], [h.u_normal_deg() for h in ref.holes], rtol=1e-4)


@pytest.mark.rendered
def test_the_calibration_term_is_shared_and_matches_a_monte_carlo(small):
    s, f = small
    cal = _cal(s)
    res = measure_image(f.image, cal, s.plate, edge_offset=None)
    C = res.budget.calibration
    z = [6 * i + 2 for i in range(6)]
    corr = C[np.ix_(z, z)] / np.sqrt(np.outer(np.diag(C)[z], np.diag(C)[z]))
    assert corr.min() > 0.9  # one camera for all holes: their depths move together
    # so the plate's centre keeps the calibration's share of a hole's depth sd (it does not average down)
    assert np.sqrt(res.plate.center_cov_mm2[2, 2]) > 0.8 * np.sqrt(C[2, 2])
    # first order against 80 camera draws through the same chain (an sd's relative standard error ~8 %)
    params = CameraParameters.of_calibration(cal)
    ms = {m.hole: m for m in res.measurements}
    pts = [HolePoints.of_measurement(ms[h.id], 0.0, ms[h.id].selected, params.camera.K, params.camera.dist_coeffs)[0]
           for h in res.holes]
    draws = np.random.default_rng(3).multivariate_normal(params.values, params.covariance, size=80)
    Y = np.array([stacked_poses(pts, *params.unpack(th)) for th in draws])
    ratio = Y.std(axis=0, ddof=1) / np.sqrt(np.diag(C))
    centre = ratio.reshape(6, 6)[:, :3]
    assert np.all((centre > 0.75) & (centre < 1.25)), centre


def test_one_circle_reports_both_branches_and_a_prior_decides():
    t = E.CircleTarget([{"id": "A", "x_mm": 0.0, "y_mm": 0.0, "radius_mm": 5.0}])
    truth, _ = analytic_circles(t, 30.0, 20.0, z=300.0)
    rng = np.random.default_rng(0)
    img = np.clip(np.round(render_analytic(truth) * 255 + rng.normal(0, 2, (200, 260))), 0, 255).astype(np.uint8)
    res = measure_image(img, E.Camera(K), t)
    assert [(h.id, h.branch) for h in res.holes] == [("A", 0), ("A", 1)] and res.plate is None
    assert BRANCH_NOTE in res.notes and all(h.branch_note == BRANCH_NOTE for h in res.holes)
    off = [np.rad2deg(np.arccos(np.clip(h.normal @ truth["A"].normal, -1, 1))) for h in res.holes]
    assert min(off) < 5 * res.holes[int(np.argmin(off))].u_normal_deg() and max(off) > 40
    post = measure_image(img, E.Camera(K), t, posterior=True, prior_normal=truth["A"].normal, prior_sd_deg=5.0,
                         posterior_options={"max_steps": 1500, "n_walkers": 16})
    right = post.holes[int(np.argmin(off))].posterior
    assert right["run"] and right["weight"] > 0.99 and abs(right["u_normal_deg"] / post.holes[0].u_normal_deg("edge")
                                                          - 1) < 0.5


def test_a_circles_target_measures_with_its_own_ids(tmp_path):
    (tmp_path / "t.toml").write_text(CIRCLES_TOML)
    target = E.read_target(tmp_path / "t.toml")
    truth, R = analytic_circles(target, 20.0, 30.0)
    res = measure_image(render_analytic(truth), E.Camera(K), tmp_path / "t.toml", x_axis_px=(R @ [1, 0, 0])[:2])
    assert [h.id for h in res.holes] == [1, 2, 3, 4] and res.plate is not None
    assert np.allclose(res.plate.center_mm, np.mean([c.center for c in truth.values()], axis=0), atol=1.0)


@pytest.mark.rendered
def test_bad_inputs_are_measure_input_errors(small):
    s, f = small
    with pytest.raises(MeasureInputError, match="160 x 120"):
        measure_image(f.image[:100], _cal(s), s.plate)
    with pytest.raises(MeasureInputError, match="target"):
        measure_image(f.image, s.camera.intrinsics, {"rows": 2, "colour": 1})
    with pytest.raises(MeasureInputError, match="2-D"):
        measure_image(np.zeros((3, 4, 5)), s.camera.intrinsics, s.plate)
