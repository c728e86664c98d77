"""``circlepose budget``: a GUM-style error budget of the circle pose.

Load and check the configuration (:mod:`experiments.budget.config`,
:mod:`experiments.budget.checks`), plan the seeded trials
(:mod:`experiments.budget.plan`), run them resumably on Dask
(:func:`experiments.runner.run_trials`: the analytic path,
:mod:`experiments.budget.trial`, and the render path,
:mod:`experiments.budget.render_trial`), then compute the table
(:mod:`experiments.budget.analysis`) and write it
(:mod:`experiments.budget.report`).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import tomli_w

from ..runner import check_scheduler, run_trials
from ..store import TrialStore, atomic_write_text
from ..versions import software_versions
from ..writers import write_json
from .analysis import budget_rows, sweep_curves
from .checks import check_visibility
from .config import load_config
from .plan import BudgetPlan, plan_budget
from .render_trial import run_combined_render_trial, run_render_trial
from .report import write_budget
from .trial import run_trial


def prepare_budget(config: Path | str | None = None, quick: bool = False) -> tuple[dict, BudgetPlan]:
    """Load and check the configuration and plan the trials; raises
    :class:`experiments.ConfigError` before any work when the set-up is bad."""
    cfg = load_config(config, quick=quick)
    plan = plan_budget(cfg)
    check_visibility(cfg, plan)
    return cfg, plan


def run_budget(config: Path | str | None = None, out: Path | str = "out/budget", quick: bool = False,
               scheduler: Any = "local", progress: bool = True, on_stored=None) -> list[dict[str, Any]]:
    """Plan, run (resuming from ``out``'s store), and write the budget.

    Writes into ``out``: ``budget.md``, ``budget.csv``, ``budget.json``,
    ``sweeps.csv``, one ``sweep_<factor>.png`` per sweep, ``config.toml``,
    ``versions.json`` and the trial store ``trials/``. Returns the table rows.
    """
    check_scheduler(scheduler)
    cfg, plan = prepare_budget(config, quick)
    out = Path(out)
    store = TrialStore(out)
    write_run_metadata(out, cfg)
    trials = plan.trials
    values = run_trials(budget_trial, trials, store, scheduler=scheduler, progress=progress, desc="budget trials",
                        on_stored=on_stored)
    results = {t.key: v for t, v in zip(trials, values)}
    rows = budget_rows(cfg, plan, results)
    write_budget(out, cfg, rows, sweep_curves(plan, results))
    return rows


def budget_trial(params: dict, seed: int) -> dict[str, float]:
    """One trial of the budget: the render path for ``kind == "render"``
    (:func:`experiments.budget.render_trial.run_render_trial`), the combined render
    run for ``"combined_render"``, else the analytic one
    (:func:`experiments.budget.trial.run_trial`)."""
    if params["kind"] == "render":
        return run_render_trial(params, seed)
    if params["kind"] == "combined_render":
        return run_combined_render_trial(params, seed)
    return run_trial(params, seed)


def write_run_metadata(out: Path, cfg: dict) -> None:
    """``config.toml`` (the resolved configuration) and ``versions.json``."""
    atomic_write_text(out / "config.toml", tomli_w.dumps(copy.deepcopy(cfg)))
    write_json(out / "versions.json", software_versions())
