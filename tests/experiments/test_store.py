"""The trial store and the runner: keys, atomic writes, resume, Dask."""

from __future__ import annotations

import json
import os

import pytest

from experiments.runner import pending_trials, run_trials
from experiments.store import StoreError, Trial, TrialStore, atomic_write_text, trial_key


def square(params: dict, seed: int) -> dict:
    return {"y": params["x"] ** 2 + seed}


def test_key_is_a_content_hash_of_params_and_seed():
    assert trial_key({"a": 1, "b": [1.5, 2]}, 3) == trial_key({"b": [1.5, 2], "a": 1}, 3)
    assert trial_key({"a": 1}, 3) != trial_key({"a": 1}, 4)
    assert trial_key({"a": 1}, 3) != trial_key({"a": 1.0000001}, 3)
    assert len(Trial({"a": 1}, 0).key) == 24


def test_atomic_write_leaves_no_temporary_file(tmp_path):
    atomic_write_text(tmp_path / "x.json", "1")
    atomic_write_text(tmp_path / "x.json", "2")
    assert (tmp_path / "x.json").read_text() == "2"
    assert os.listdir(tmp_path) == ["x.json"]


def test_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    atomic_write_text(tmp_path / "x.json", "old")

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write_text(tmp_path / "x.json", "new")
    assert (tmp_path / "x.json").read_text() == "old" and os.listdir(tmp_path) == ["x.json"]


def test_store_round_trip_and_collision_check(tmp_path):
    store = TrialStore(tmp_path)
    t = Trial({"x": 2.0}, 1)
    store.save(t, {"y": 0.1 + 0.2})
    assert store.has(t) and store.load(t) == {"y": 0.30000000000000004}
    record = json.loads(store.path(t).read_text())
    record["params"] = {"x": 3.0}
    store.path(t).write_text(json.dumps(record))
    with pytest.raises(StoreError, match="other parameters"):
        store.load(t)


def test_sync_run_resumes_after_an_interruption(tmp_path):
    trials = [Trial({"x": float(i)}, i) for i in range(10)]
    store = TrialStore(tmp_path)

    def stop_after_4(trial, n):
        if n == 4:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_trials(square, trials, store, scheduler="sync", progress=False, on_stored=stop_after_4)
    assert len(store) == 4 and len(pending_trials(trials, store)) == 6
    calls = []
    results = run_trials(square, trials, store, scheduler="sync", progress=False,
                         on_stored=lambda t, n: calls.append(t.key))
    assert len(calls) == 6
    assert results == [{"y": i**2 + i} for i in range(10)]


def test_dask_cluster_gives_the_same_results(tmp_path):
    from distributed import Client, LocalCluster

    trials = [Trial({"x": float(i)}, i) for i in range(6)]
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        results = run_trials(square, trials, TrialStore(tmp_path / "dask"), scheduler=client, progress=False)
    assert results == run_trials(square, trials, TrialStore(tmp_path / "sync"), scheduler="sync", progress=False)
