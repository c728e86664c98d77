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
from experiments.budget import plan_budget, prepare_budget, run_budget
from experiments.budget_trial import run_trial
from experiments.config import load_config

TABLES = ("budget.md", "budget.csv", "budget.json", "sweeps.csv")


def _tables(out: Path) -> dict[str, bytes]:
    return {name: (out / name).read_bytes() for name in TABLES}


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("budget_full")
    run_budget(None, out, quick=True, scheduler="sync", progress=False)
    return out


def test_quick_budget_writes_tables_plots_config_and_versions(uninterrupted):
    out = uninterrupted
    for name in TABLES + ("config.toml", "versions.json", "sweep_edge_noise_px.png", "sweep_tilt_deg.png"):
        assert (out / name).is_file(), name
    assert (out / "sweep_tilt_deg.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    cfg, plan = prepare_budget(None, quick=True)
    assert len(list((out / "trials").glob("*.json"))) == len(plan.trials)
    md = (out / "budget.md").read_text()
    assert "requires render" in md and "thickness_mm" in md and "defocus_px" in md
    assert json.loads((out / "versions.json").read_text())["numpy"] == np.__version__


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


def test_budget_killed_in_a_subprocess_resumes_to_the_same_tables(tmp_path, uninterrupted):
    out = tmp_path / "killed"
    code = ("import sys, time; from experiments.budget import run_budget; "
            "run_budget(None, sys.argv[1], quick=True, scheduler='sync', progress=False, "
            "on_stored=lambda t, n: time.sleep(0.2))")
    proc = subprocess.Popen([sys.executable, "-c", code, str(out)], cwd=Path(__file__).parents[1])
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


def test_budget_through_a_local_dask_cluster_gives_the_same_tables(tmp_path, uninterrupted):
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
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
