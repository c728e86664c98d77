"""experiments: regenerate the paper, error budgets, sweeps on Dask, the CLI.

The last stage of the one-way data flow render -> estimate -> calib /
uncertainty -> experiments. Public face (loaded on first use, so that the
CLI's ``--help`` stays fast):

- :func:`run_paper` (``circlepose paper``), :func:`section_va` (Section V-A);
- :func:`run_budget` (``circlepose budget``), :func:`load_config`;
- :class:`TrialStore`, :class:`Trial`, :func:`run_trials` (resumable sweeps);
- :func:`assert_pose_close`, :func:`pose_deviation` and the pytest plugin;
- the errors :class:`ExperimentError`, :class:`ConfigError`, :class:`StoreError`,
  :class:`MissingComponentError`.
"""

from __future__ import annotations

import importlib

from ._errors import ConfigError, ExperimentError, MissingComponentError, StoreError

_LAZY = {
    "PoseDeviation": "assertions", "assert_pose_close": "assertions", "pose_deviation": "assertions",
    "run_budget": "budget", "load_config": "config", "run_paper": "paper", "run_trials": "runner",
    "section_va": "section_va", "Trial": "store", "TrialStore": "store", "atomic_write_text": "store",
    "software_versions": "versions",
}

__all__ = ["ConfigError", "ExperimentError", "MissingComponentError", "StoreError", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'experiments' has no attribute {name!r}")
