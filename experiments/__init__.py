"""experiments: regenerate the paper, error budgets, sweeps on Dask, the CLI.

The last stage of the one-way data flow render -> estimate -> calib /
uncertainty -> experiments. Packages by the paper's sections and steps:
:mod:`.section_va` (Section V-A's numerical examples), :mod:`.section_vb`
(Section V-B re-created on renders), :mod:`.budget` (the error budget); and
the shared modules :mod:`.store`, :mod:`.runner`, :mod:`.frame_cache`,
:mod:`.writers`, :mod:`.versions`, :mod:`.assertions`, :mod:`.pytest_plugin`,
:mod:`.propagation`, :mod:`.paper` and :mod:`.cli`; :mod:`.measure` (a user's
own images measured, ``circlepose measure``).

Public face (loaded on first use, so that the CLI's ``--help`` stays fast):

- :func:`run_paper` (``circlepose paper``), :func:`recompute_section_va`
  (Section V-A; the package :mod:`.section_va`, called, still runs it);
- :func:`run_budget` (``circlepose budget``), :func:`load_config`;
- :class:`TrialStore`, :class:`Trial`, :func:`run_trials` (resumable sweeps),
  :func:`atomic_write_text`, :func:`software_versions`, :func:`run_record` (what a result records of its run);
- :func:`assert_pose_close`, :func:`pose_deviation`, :class:`PoseDeviation`
  and the pytest plugin;
- :func:`measure_image` (``circlepose measure``): a user's image, calibration
  and target in, each hole's pose with its whole uncertainty out
  (:mod:`.measure`);
- the errors :class:`ExperimentError`, :class:`ConfigError`, :class:`StoreError`,
  :class:`MissingComponentError`, :class:`MeasureInputError`, :class:`UnknownFeatureError`.
"""

from __future__ import annotations

import importlib

from .errors import ConfigError, ExperimentError, MeasureInputError, MissingComponentError, StoreError, UnknownFeatureError

#: Public name -> (module, attribute); attribute None: the module itself.
_LAZY = {
    "PoseDeviation": ("assertions", "PoseDeviation"), "assert_pose_close": ("assertions", "assert_pose_close"),
    "pose_deviation": ("assertions", "pose_deviation"), "run_budget": ("budget", "run_budget"),
    "load_config": ("budget", "load_config"), "run_paper": ("paper", "run_paper"),
    "run_trials": ("runner", "run_trials"), "recompute_section_va": ("section_va", "recompute_section_va"),
    "section_va": ("section_va", None), "Trial": ("store", "Trial"), "TrialStore": ("store", "TrialStore"),
    "atomic_write_text": ("store", "atomic_write_text"), "software_versions": ("versions", "software_versions"),
    "run_record": ("versions", "run_record"),
    "measure_image": ("measure", "measure_image"), "MeasureResult": ("measure", "MeasureResult"),
}

__all__ = ["ConfigError", "ExperimentError", "MeasureInputError", "MissingComponentError", "StoreError",
           "UnknownFeatureError", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        module, attribute = _LAZY[name]
        loaded = importlib.import_module(f".{module}", __name__)
        return loaded if attribute is None else getattr(loaded, attribute)
    raise AttributeError(f"module 'experiments' has no attribute {name!r}")
