"""The error budget: resume after an interruption, Dask, bad configurations, values."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experiments import ConfigError
from experiments.budget import load_config, plan_budget, prepare_budget, run_budget, run_trial

TABLES = ("budget.md", "budget.csv", "budget.json", "sweeps.csv")


def _tables(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in TABLES}


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("budget_full")
    run_budget(None, out, quick=True, scheduler="sync", progress=False)
    return out


@pytest.mark.rendered
def test_quick_budget_writes_tables_plots_config_and_versions(uninterrupted):
    out = uninterrupted
    for name in TABLES + ("config.toml", "versions.json", "sweep_edge_noise_px.png", "sweep_tilt_deg.png"):
        assert (out / name).is_file(), name
    assert (out / "sweep_tilt_deg.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    cfg, plan = prepare_budget(None, quick=True)
    assert len(list((out / "trials").glob("*.json"))) == len(plan.trials)
    md = (out / "budget.md").read_text()
    assert "requires render" not in md
    for factor in ("thickness_mm", "wall_reflectance", "defocus_px"):
        assert (out / f"sweep_{factor}.png").is_file(), factor
        assert f"| {factor} | systematic (render) |" in md, factor
    assert json.loads((out / "versions.json").read_text())["numpy"] == np.__version__


@pytest.mark.rendered
def test_interrupted_budget_resumes_to_the_same_tables(tmp_path, uninterrupted):
    out = tmp_path / "b"

    def interrupt(trial, n):
        if n == 7:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_budget(None, out, quick=True, scheduler="sync", progress=False, on_stored=interrupt)
    assert len(list((out / "trials").glob("*.json"))) == 7
    assert not (out / "budget.md").exists()
    ran = []
    run_budget(None, out, quick=True, scheduler="sync", progress=False, on_stored=lambda t, n: ran.append(n))
    _, plan = prepare_budget(None, quick=True)
    assert len(ran) == len(plan.trials) - 7
    assert _tables(out) == _tables(uninterrupted)


@pytest.mark.rendered
def test_budget_killed_in_a_subprocess_resumes_to_the_same_tables(tmp_path, uninterrupted):
    out = tmp_path / "killed"
    code = ("import sys, time; from experiments.budget import run_budget; "
            "run_budget(None, sys.argv[1], quick=True, scheduler='sync', progress=False, "
            "on_stored=lambda t, n: time.sleep(0.2))")
    proc = subprocess.Popen([sys.executable, "-c", code, str(out)], cwd=Path(__file__).parents[2])
    try:
        deadline = time.time() + 60
        while time.time() < deadline and len(list((out / "trials").glob("*.json"))) < 3:
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    stored = len(list((out / "trials").glob("*.json")))
    _, plan = prepare_budget(None, quick=True)
    assert 3 <= stored < len(plan.trials)
    assert not list((out / "trials").glob(".*.tmp"))  # no half-written record survives a kill
    run_budget(None, out, quick=True, scheduler="sync", progress=False)
    assert _tables(out) == _tables(uninterrupted)


@pytest.mark.rendered
def test_budget_through_a_local_dask_cluster_gives_the_same_tables(tmp_path, uninterrupted):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        run_budget(None, tmp_path, quick=True, scheduler=client, progress=False)
    assert _tables(tmp_path) == _tables(uninterrupted)


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "cfg.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, key", [
    ("[plate]\nhole_radius = 3.0\n", "plate.hole_radius"),
    ("[platee]\nx = 1\n", "platee"),
    ("[plate]\nhole_radius_mm = -12.5\n", "plate.hole_radius_mm"),
    ("[camera]\nwidth_px = -640\n", "camera.width_px"),
    ("[sweeps]\nfeature_size_px = [20.0, -5.0]\n", "sweeps.feature_size_px"),
    ("[measurement]\nedge_points = 3\n", "measurement.edge_points"),
    ("[plate]\noffset_mm = [900.0, 0.0]\n", "plate.offset_mm"),
    ("[plate]\ndistance_mm = 30.0\noffset_mm = [0.0, 0.0]\n", "plate.distance_mm"),
    ("[sweeps]\nfeature_size_px = [20.0, 900.0]\n", "sweeps.feature_size_px"),
    ("[render]\nwindow_px = [40, 30]\n", "render.window_px"),
    ("[render]\nwindow_px = [2000, 120]\n", "render.window_px"),
    ("[render]\nspp = 15\n", "render.spp"),
    ("[render]\nsensor = \"ccd_2090\"\n", "render.sensor"),
    ("[sweeps]\nwall_reflectance = [0.0, 1.5]\n", "sweeps.wall_reflectance"),
])
def test_bad_configuration_fails_before_any_work_naming_the_key(tmp_path, text, key):
    out = tmp_path / "out"
    with pytest.raises(ConfigError) as info:
        run_budget(_write(tmp_path, text), out, quick=True, scheduler="sync", progress=False)
    assert info.value.key == key and key in str(info.value)
    assert not out.exists()


def test_trial_errors_match_the_physics():
    cfg = load_config(None)
    plan = plan_budget(cfg)
    exact = plan.sweeps["edge_noise_px"][0][1][0]  # sigma = 0: only the fit's round-off remains
    r = run_trial(exact.params, exact.seed)
    assert r["normal_error_deg"] < 1e-6 and r["center_error_mm"] < 1e-6
    fx = plan.sweeps["calib_fx_rel"][-1][1][0]  # fx 1 % too large: the depth grows by about 1 %
    r = run_trial(fx.params, fx.seed)
    assert r["depth_error_mm"] == pytest.approx(0.01 * cfg["plate"]["distance_mm"], rel=0.3)


def test_budget_camera_is_the_renderers_default():
    import render

    cam, default = load_config(None)["camera"], render.CameraSpec()
    assert (cam["fx_px"], cam["fy_px"], cam["cx_px"], cam["cy_px"]) == (default.fx, default.fy, default.cx, default.cy)
    assert (cam["width_px"], cam["height_px"]) == (default.width, default.height)


@pytest.mark.rendered
def test_render_rows_have_contributions_and_the_walls_bias_the_single_ellipse(uninterrupted):
    rows = json.loads((uninterrupted / "budget.json").read_text())
    by = {(r["output"], r["input"]): r for r in rows["rows"]}
    for out in ("normal_error_deg", "center_error_mm", "depth_error_mm"):
        for factor in ("thickness_mm", "wall_reflectance", "defocus_px"):
            r = by[(out, factor)]
            assert r["c"] is not None and np.isfinite(r["c"]) and r["u_i"] == pytest.approx(abs(r["c"]) * r["u_x"])
            assert 0.0 <= r["share"] <= 1.0
    th = rows["sweeps"]["thickness_mm"]
    assert th["x"] == [0.0, 3.0, 6.0]
    # a thin plate: the two pipelines are one; small errors against the exact truth
    assert th["single_depth_error_mm"][0] == pytest.approx(th["depth_error_mm"][0])
    assert th["normal_error_deg"][0] < 0.2 and abs(th["depth_error_mm"][0]) < 1.5
    # 6 mm of hole wall: the single ellipse is the aperture, not the rim; its depth is off by
    # about t / tan(...) magnified (tens of mm), the two-rim fit stays within a few mm
    assert th["single_depth_error_mm"][2] > 10.0 and abs(th["depth_error_mm"][2]) < 3.0
    assert th["single_normal_error_deg"][2] > 10 * th["normal_error_deg"][2]
    # the apparent centre of the aperture moves away from the front rim's with the thickness
    assert th["center_shift_px"][0] < 0.1 < th["center_shift_px"][1] < th["center_shift_px"][2]


def test_thin_lens_blur_inverts_and_the_window_is_an_exact_crop():
    from experiments.budget import render_setup
    from experiments.budget.render_trial import blur_px, focus_for_blur, render_options, render_scene

    cfg = load_config(None)
    s = render_setup(cfg, "defocus_px", 0.7)
    opt = render_options(cfg)
    scene = render_scene(s, opt)
    depth = s["distance_mm"]
    assert blur_px(scene.camera.focus_distance_mm, depth, s["fx_px"], 25.0, 1.4) == pytest.approx(0.7, rel=1e-9)
    assert focus_for_blur(0.0, depth, 1900.0, 25.0, 1.4) == pytest.approx(depth)
    import estimate

    from experiments.budget.trial import intrinsics, true_circle
    full = estimate.projected_center(true_circle(s), intrinsics(s))
    crop = estimate.projected_center(true_circle(s), scene.camera.K)
    shift = np.subtract(full, crop)
    assert np.allclose(shift, np.round(shift), atol=1e-9)  # an integer shift: the window is a crop
    w, h = opt["window_px"]
    assert np.allclose(crop, [(w - 1) / 2, (h - 1) / 2], atol=0.5 + 1e-9)


@pytest.mark.rendered
def test_combined_render_run_is_in_the_table_and_agrees_with_the_render_path(uninterrupted):
    from experiments.budget import run_combined_render_trial, run_render_trial

    rows = json.loads((uninterrupted / "budget.json").read_text())["rows"]
    cfg = load_config(None, quick=True)
    n = cfg["run"]["combined_render_trials"]
    for out in ("normal_error_deg", "center_error_mm", "depth_error_mm"):
        (row,) = [r for r in rows if r["output"] == out and r["input"].startswith("combined render run")]
        assert f"{n} trials" in row["input"] and np.isfinite(row["u_i"]) and row["u_i"] > 0
    plan = plan_budget(cfg)
    assert len(plan.combined_render) == n and all(t.params["kind"] == "combined_render" for t in plan.combined_render)
    # drawn inputs: every one of the budget's, the blur never negative
    for t in plan.combined_render:
        s = t.params["setup"]
        assert s["defocus_px"] >= 0 and 0 <= s["wall_reflectance"] <= 1 and s["thickness_mm"] == 6.0
        assert s["edge_noise_px"] == cfg["uncertainty"]["edge_noise_px"] and s["calib_fx_rel"] != 0
    # with every drawn input at zero, the combined path is the render path's two-rim fit of the same frame
    (value, (trial,)) = plan.sweeps["wall_reflectance"][2]
    zero = dict(trial.params["setup"], thickness_error_mm=0.0, edge_noise_px=0.0)
    base = run_render_trial(trial.params, trial.seed)
    same = run_combined_render_trial(dict(trial.params, setup=zero), trial.seed)
    for out in ("normal_error_deg", "center_error_mm", "depth_error_mm"):
        assert same[out] == pytest.approx(base[out], abs=1e-4), out
    # an fx 0.2 % too long scales the measured depth by about 0.2 % (the hole is 864 mm away)
    longer = run_combined_render_trial(dict(trial.params, setup=dict(zero, calib_fx_rel=0.002)), trial.seed)
    assert 0.6 * 0.002 * 864 < longer["depth_error_mm"] - base["depth_error_mm"] < 1.2 * 0.002 * 864
