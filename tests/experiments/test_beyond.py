"""The section beyond the paper's numerical examples: a tiny grid end to end
(one ball each way, two plates at one h), its files and its numbers against
the truth; the set-up's geometry."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import render
from experiments import ExperimentError, paper
from experiments.beyond import BeyondConfig, ball_scene, scaled_camera, two_view_scenes, usable_limit

TINY = BeyondConfig(image_size=(240, 180), sphere_radii_mm=(10.0,), sphere_distances_mm=(500.0,), sphere_trials=1,
                    h_fractions=(0.1,), plate_rows=2, plate_cols=2)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_beyond")
    mp = pytest.MonkeyPatch()
    mp.setattr(paper, "JOBS", [("rendered_beyond", lambda o: paper.rendered_beyond_job(o, TINY))])
    try:
        (result,) = paper.run_paper(out, ["rendered_beyond"])
    finally:
        mp.undo()
    return out, result


@pytest.mark.rendered
def test_job_writes_its_tables_and_figure(tiny_run):
    out, result = tiny_run
    assert result.ok
    for name in ("beyond.md", "beyond_spheres.csv", "beyond_two_views.csv", "beyond.json", "beyond_radius_vs_h.png"):
        assert (out / name).is_file(), name
    assert "rendered_beyond" in json.loads((out / "config.json").read_text())["jobs"]
    assert "beyond" in (out / "report.md").read_text()


@pytest.mark.rendered
def test_job_numbers_against_the_truth(tiny_run):
    out, _ = tiny_run
    data = json.loads((out / "beyond.json").read_text())
    balls = data["spheres"]
    assert [b["lighting"] for b in balls] == ["silhouette", "lit"]
    for b in balls:
        # a 10 mm ball at 500 mm is a 38 px outline: its centre within 4 of its bounds
        assert b["rms_error_mm"] < 4 * b["rms_crb_mm"] + 0.01, b
        # the OpenCV peer's contour runs along the boundary pixels' centres, half a pixel inside
        assert b["opencv_median_error_mm"] > 10 * b["median_error_mm"], b
    for row in data["two_views"]:
        assert row["n_holes"] == 4 and not any(row["failures"].values())
        assert row["rms_error_mm"] < 4 * row["rms_crb_mm"], row
    thick = [r for r in data["two_views"] if r["thickness_mm"] > 0][0]
    assert thick["closed_form_mean_radius_mm"] < 12.5 - 0.05  # the aperture, not a rim


def test_scenes_of_the_set_up():
    cfg = BeyondConfig()
    cam = scaled_camera(cfg)
    assert (cam.width, cam.height, cam.fx) == (400, 300, 1900.0)
    s = ball_scene(cfg, 20.0, 500.0, "lit")
    c = np.asarray(s.spheres[0].center_mm)
    assert abs(np.linalg.norm(c) - 500.0) < 1e-9 and render.lighting_of(s) == "lit"
    far, near, h = two_view_scenes(cfg, 6.0, 0.05)
    assert h == pytest.approx(43.2)
    t_far, t_near = render.frame_truth(far), render.frame_truth(near)
    np.testing.assert_allclose(t_far.holes[0].front.center - [0, 0, h], t_near.holes[0].front.center, atol=1e-9)
    with pytest.raises(ExperimentError, match="does not fit"):
        ball_scene(cfg, 60.0, 300.0, "lit")
    with pytest.raises(ExperimentError, match="h / distance"):
        two_view_scenes(cfg, 0.0, 1.5)


def test_usable_limit_reads_the_rows():
    rows = [{"thickness_mm": 0.0, "h_fraction": f, "rel_rms_error": e, "failures": {"x": n}}
            for f, e, n in ((0.005, 0.05, 2), (0.01, 0.02, 0), (0.02, 0.008, 0), (0.1, 0.002, 0))]
    assert usable_limit(rows, 0.0) == 0.02
    assert usable_limit([dict(rows[-1], rel_rms_error=0.5)], 0.0) is None
    assert dataclasses.asdict(TINY)["h_fractions"] == (0.1,)


@pytest.mark.rendered
def test_the_renderers_limb_noise_falls_as_one_over_root_spp():
    """Two renders of one ball differ by the renderer's sampling noise only,
    which falls with the samples: 4x the samples divide it by 2 for plain
    Monte Carlo, by up to 2.8 for a stratified sampler (spp^-3/4); at 4 spp,
    where a pixel's coverage takes few values, by less (measured 1.56 from 4
    to 16 spp, 2.86 from 16 to 64)."""
    from experiments.beyond.spheres import render_noise_px

    scene = ball_scene(TINY, 10.0, 500.0, "silhouette")
    sd = {spp: render_noise_px(scene, [render.render_radiance(scene, spp=spp, seed=k)[0] for k in (0, 1)])
          for spp in (4, 16)}
    assert 0 < sd[16] < sd[4] and 1.4 < sd[4] / sd[16] < 2.9, sd
