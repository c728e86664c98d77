"""``circlepose budget``: a GUM-style error budget of the circle pose.

One-factor sweeps (each input moved alone from the nominal set-up) and a
combined run (all inputs drawn at their standard uncertainties at once) of
seeded trials on the analytic path (:mod:`experiments.budget_trial`). For
each output quantity Y (normal error, centre error, depth error) and each
input X_i the table gives the standard uncertainty u(x_i), the sensitivity
coefficient c_i (least-squares slope of the sweep: of Y itself for a
systematic input, of the RMS of Y over the seeds for edge noise), the
contribution u_i(y) = |c_i| u(x_i) and its share u_i^2 / sum_j u_j^2 of the
combined variance (GUM, JCGM 100:2008, 5.1.2, uncorrelated inputs). Tilt and
feature size are operating conditions, not error sources: their sweeps (at
the nominal edge noise) show how the RMS error depends on them, and their
slopes are listed without a contribution.

Plate thickness, hole-wall reflectance and defocus need the renderer: their
trials (:mod:`experiments.budget_render`) render a one-hole plate through a
window of the camera and measure it with :func:`estimate.measure` against the
frame's exact truth. Their sweeps move the real plate (thickness 0..6 mm, the
walls' albedo, the thin lens's blur disc); their sensitivity coefficients are
the sweep slopes of the chain's (two-rim) errors, except for the thickness,
whose input quantity is the thickness the two-rim model is given: its
coefficient is the derivative of the errors in that assumed thickness at the
nominal plate (central difference on the same edge points). The thickness
sweep also records the single-ellipse pipeline's errors, which the hole
walls bias.

Two combined runs (Monte Carlo, all inputs drawn at their u(x_i) at once)
check the root-sum-of-squares combination: the analytic run (many cheap
trials, the analytic inputs only: a thin rim, no renderer) and the combined
render run (:func:`experiments.budget_render.run_combined_render_trial`:
``run.combined_render_trials`` renders of the one-hole 6 mm plate, each with
its own drawn wall reflectance, defocus and assumed-thickness error, and the
analytic inputs applied to its measured edge points). The render run holds
every input of the table, including the interactions the linear combination
leaves out, but few trials (each is a render): its RMS has a relative
standard uncertainty of about ``1 / sqrt(2 N)``. Defocus is drawn as
``|N(0, u)|`` (a blur diameter is never negative; its RMS is ``u``).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import numpy as np

from .budget_checks import check_visibility  # noqa: F401  (re-exported)
from .budget_trial import OUTPUTS, run_trial
from .store import Trial, TrialStore

#: Input quantities: (config name, role, unit, description).
FACTORS = (
    ("edge_noise_px", "random", "px", "edge noise (Gaussian, per axis)"),
    ("distortion_k1", "systematic", "1", "uncompensated radial distortion k1"),
    ("calib_fx_rel", "systematic", "1", "calibration error: relative error of fx"),
    ("calib_cx_px", "systematic", "px", "calibration error: error of cx"),
    ("thickness_mm", "systematic (render)", "mm", "plate thickness assumed by the two-rim model (hole walls)"),
    ("wall_reflectance", "systematic (render)", "1", "hole-wall reflectance (diffuse albedo)"),
    ("defocus_px", "systematic (render)", "px", "defocus: thin-lens blur-disc diameter at the hole"),
    ("tilt_deg", "condition", "deg", "tilt of the plate"),
    ("feature_size_px", "condition", "px", "feature size (hole diameter in the image)"),
)
RANDOM_SWEEPS = {"edge_noise_px", "tilt_deg", "feature_size_px"}
RENDER_SWEEPS = {"thickness_mm", "wall_reflectance", "defocus_px"}
#: Extra curves of a render sweep: the single-ellipse pipeline's errors and the centre shift.
RENDER_EXTRAS = tuple(f"single_{o}" for o in OUTPUTS) + ("center_shift_px",)
UNITS = {"normal_error_deg": "deg", "center_error_mm": "mm", "depth_error_mm": "mm"}


def nominal_setup(cfg: dict) -> dict[str, Any]:
    """The flat set-up of the nominal operating point (all errors zero)."""
    cam, plate = cfg["camera"], cfg["plate"]
    return {"fx_px": cam["fx_px"], "fy_px": cam["fy_px"], "cx_px": cam["cx_px"], "cy_px": cam["cy_px"],
            "hole_radius_mm": plate["hole_radius_mm"], "distance_mm": plate["distance_mm"],
            "offset_mm": list(plate["offset_mm"]), "tilt_deg": plate["tilt_deg"],
            "thickness_mm": 0.0, "edge_noise_px": 0.0, "distortion_k1": 0.0, "calib_fx_rel": 0.0,
            "calib_cx_px": 0.0, "defocus_px": 0.0, "wall_reflectance": plate["wall_reflectance"]}


def render_setup(cfg: dict, factor: str, value: float) -> dict[str, Any]:
    """The nominal set-up of a render trial (the real plate's thickness, the
    nominal wall albedo, no blur) with ``factor`` set to ``value``."""
    s = render_setup_nominal(cfg)
    s[factor] = float(value)
    return s


def setup_at(cfg: dict, factor: str, value: float) -> dict[str, Any]:
    """The nominal set-up with one factor set to ``value``; the condition sweeps
    run at the nominal edge noise. ``feature_size_px`` moves the hole along its
    line of sight to the distance where its diameter is ``value`` px."""
    s = nominal_setup(cfg)
    if factor in ("tilt_deg", "feature_size_px"):
        s["edge_noise_px"] = cfg["uncertainty"]["edge_noise_px"]
    if factor == "feature_size_px":
        d = 2.0 * s["hole_radius_mm"] * s["fx_px"] / value
        scale = d / s["distance_mm"]
        s["distance_mm"], s["offset_mm"] = d, [o * scale for o in s["offset_mm"]]
    else:
        s[factor] = float(value)
    return s


def _seed(base: int, *labels: Any) -> int:
    digest = hashlib.sha256(repr((base,) + labels).encode()).digest()
    return int.from_bytes(digest[:4], "little")


@dataclass(frozen=True)
class BudgetPlan:
    """The trials of a budget: ``sweeps[factor] = [(value, [trials])]`` and ``combined``."""

    sweeps: dict[str, list[tuple[float, list[Trial]]]]
    combined: list[Trial]
    combined_render: list[Trial] = dataclasses.field(default_factory=list)

    @property
    def trials(self) -> list[Trial]:
        """All trials in a fixed order."""
        out = [t for points in self.sweeps.values() for _, ts in points for t in ts]
        return out + list(self.combined) + list(self.combined_render)


def plan_budget(cfg: dict) -> BudgetPlan:
    """All trials of the budget, their seeds derived from ``run.seed``; the
    combined run's inputs are drawn here (so each trial's file records them)."""
    base, n = cfg["run"]["seed"], cfg["run"]["trials_per_point"]
    common = {"edge_points": cfg["measurement"]["edge_points"], "fit_method": cfg["measurement"]["fit_method"]}
    sweeps: dict[str, list[tuple[float, list[Trial]]]] = {}
    from .budget_render import render_options

    rcommon = {"render": render_options(cfg), "fit_method": cfg["measurement"]["fit_method"]}
    for factor, role, _, _ in FACTORS:
        if factor in RENDER_SWEEPS:
            # one seed for every render trial: equal scenes share one cached frame
            sweeps[factor] = [(float(v), [Trial({"kind": "render", "factor": factor, "value": float(v),
                                                 "setup": render_setup(cfg, factor, v), **rcommon},
                                                _seed(base, "render") % 2**31)])
                              for v in cfg["sweeps"][factor]]
            continue
        reps = n if factor in RANDOM_SWEEPS else 1
        sweeps[factor] = [
            (float(v), [Trial({"kind": "sweep", "factor": factor, "value": float(v),
                               "setup": setup_at(cfg, factor, v), **common}, _seed(base, factor, i, k))
                        for k in range(reps)])
            for i, v in enumerate(cfg["sweeps"][factor])]
    u = cfg["uncertainty"]
    combined = []
    for k in range(cfg["run"]["combined_trials"]):
        rng = np.random.default_rng(_seed(base, "combined-inputs", k))
        s = nominal_setup(cfg)
        s["edge_noise_px"] = u["edge_noise_px"]
        for name in ("distortion_k1", "calib_fx_rel", "calib_cx_px"):
            s[name] = float(rng.normal(0.0, u[name]))
        combined.append(Trial({"kind": "combined", "factor": "all", "value": float(k), "setup": s, **common},
                              _seed(base, "combined", k)))
    return BudgetPlan(sweeps, combined, plan_combined_render(cfg, rcommon))


def plan_combined_render(cfg: dict, rcommon: dict) -> list[Trial]:
    """The combined render run's trials (module docstring): every input drawn
    at its u(x_i) around the render trials' nominal set-up."""
    base, u = cfg["run"]["seed"], cfg["uncertainty"]
    out = []
    for k in range(int(cfg["run"]["combined_render_trials"])):
        rng = np.random.default_rng(_seed(base, "combined-render-inputs", k))
        s = render_setup_nominal(cfg)
        s["wall_reflectance"] = float(np.clip(rng.normal(s["wall_reflectance"], u["wall_reflectance"]), 0.0, 1.0))
        s["defocus_px"] = float(abs(rng.normal(0.0, u["defocus_px"])))
        s["thickness_error_mm"] = float(rng.normal(0.0, u["thickness_mm"]))
        s["edge_noise_px"] = u["edge_noise_px"]
        for name in ("distortion_k1", "calib_fx_rel", "calib_cx_px"):
            s[name] = float(rng.normal(0.0, u[name]))
        out.append(Trial({"kind": "combined_render", "factor": "all", "value": float(k), "setup": s, **rcommon},
                         _seed(base, "combined-render", k) % 2**31))
    return out


def render_setup_nominal(cfg: dict) -> dict[str, Any]:
    """The render trials' nominal set-up: the real plate's thickness, the nominal wall albedo, no blur."""
    s = nominal_setup(cfg)
    s["thickness_mm"] = cfg["plate"]["thickness_mm"]
    return s


# --- analysis ---------------------------------------------------------------------------

def slope(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares slope of ``y = a + c x`` (0 for a single point)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 2 or np.ptp(x) == 0:
        return 0.0
    A = np.column_stack([np.ones_like(x), x])
    return float(np.linalg.lstsq(A, y, rcond=None)[0][1])


def rms(values) -> float:
    """Root mean square."""
    v = np.asarray(values, float)
    return float(np.sqrt(np.mean(v**2)))


def sweep_curves(plan: BudgetPlan, results: dict[str, dict]) -> dict[str, dict[str, list[float]]]:
    """Per factor: ``x`` and, per output, the value at each point (the mean of
    Y for a systematic input, the RMS of Y over the seeds for a random one)."""
    curves = {}
    for factor, points in plan.sweeps.items():
        names = OUTPUTS + (RENDER_EXTRAS if factor in RENDER_SWEEPS else ())
        xs, ys = [], {o: [] for o in names}
        for value, trials in points:
            xs.append(value)
            for o in names:
                vals = [results[t.key][o] for t in trials]
                ys[o].append(rms(vals) if factor in RANDOM_SWEEPS else float(np.mean(vals)))
        curves[factor] = {"x": xs, **ys}
    return curves


def budget_rows(cfg: dict, plan: BudgetPlan, results: dict[str, dict]) -> list[dict[str, Any]]:
    """The budget table: one row per (output, input), then the combined rows."""
    curves = sweep_curves(plan, results)
    u = cfg["uncertainty"]
    rows = []
    for out in OUTPUTS:
        contrib = {}
        for factor, role, unit, desc in FACTORS:
            row = {"output": out, "input": factor, "description": desc, "role": role, "unit": unit,
                   "u_x": u.get(factor), "c": None, "c_unit": f"{UNITS[out]}/{unit}", "u_i": None, "share": None}
            if factor == "thickness_mm":
                row["c"], row["note"] = _thickness_coefficient(cfg, plan, results, out)
            else:
                row["c"] = slope(curves[factor]["x"], curves[factor][out])
                row["note"] = {"condition": "operating condition: slope of the RMS error, no contribution",
                               "systematic (render)": "slope of the rendered sweep (one-hole plate, "
                                                      "estimate.measure, two-rim fit)"}.get(role, "")
            if role != "condition":
                row["u_i"] = abs(row["c"]) * u[factor]
                contrib[factor] = row["u_i"]
            rows.append(row)
        total = sum(v**2 for v in contrib.values())
        for row in rows[-len(FACTORS):]:
            if row["input"] in contrib:
                row["share"] = contrib[row["input"]] ** 2 / total if total > 0 else 0.0
        mc = [results[t.key][out] for t in plan.combined]
        rows.append({"output": out, "input": "combined (GUM, root sum of squares)", "description": "", "role": "",
                     "unit": UNITS[out], "u_x": None, "c": None, "c_unit": "", "u_i": float(np.sqrt(total)),
                     "share": 1.0 if total > 0 else 0.0, "note": ""})
        rows.append({"output": out, "input": f"combined run (Monte Carlo RMS, {len(mc)} trials)", "description": "",
                     "role": "", "unit": UNITS[out], "u_x": None, "c": None, "c_unit": "", "u_i": rms(mc),
                     "share": None, "note": "the analytic inputs drawn at their u(x_i) at once (thin rim, no renderer)"})
        mr = [results[t.key][out] for t in plan.combined_render]
        n_wrong = int(sum(results[t.key].get("chain_branch_wrong", 0.0) for t in plan.combined_render))
        if mr:
            rows.append({"output": out, "input": f"combined render run (Monte Carlo RMS, {len(mr)} trials)",
                         "description": "", "role": "", "unit": UNITS[out], "u_x": None, "c": None, "c_unit": "",
                         "u_i": rms(mr), "share": None,
                         "note": f"every input, the render ones included, drawn at once on the rendered "
                                 f"{cfg['plate']['thickness_mm']:g} mm plate, the branch nearest the truth (the "
                                 f"chain's own single-hole choice was the other branch in {n_wrong}); relative u "
                                 f"of this RMS about {1.0 / math.sqrt(2 * len(mr)):.0%}"})
    return rows


def _thickness_coefficient(cfg: dict, plan: BudgetPlan, results: dict[str, dict], out: str) -> tuple[float, str]:
    """d(out)/d(assumed thickness) at the sweep point nearest the nominal plate
    (the render trial's central difference), and the row's note."""
    t0 = cfg["plate"]["thickness_mm"]
    points = [(v, ts) for v, ts in plan.sweeps["thickness_mm"] if v > 0]
    if not points:
        return 0.0, "no thick plate in the sweep: no derivative"
    v, ts = min(points, key=lambda p: abs(p[0] - t0))
    c = float(np.mean([results[t.key][f"dthickness_{out}"] for t in ts]))
    single = float(np.mean([results[t.key][f"single_{out}"] for t in ts]))
    return c, (f"derivative in the thickness the two-rim model assumes, at a {v:g} mm plate; the single-ellipse "
               f"pipeline's error there: {single:.4g} {UNITS[out]}")


# --- running ------------------------------------------------------------------------------

def prepare_budget(config: Path | str | None = None, quick: bool = False) -> tuple[dict, BudgetPlan]:
    """Load and check the configuration and plan the trials; raises
    :class:`ConfigError` before any work when the set-up is bad."""
    from .config import load_config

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
    from .budget_report import write_budget
    from .runner import run_trials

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
    (:func:`experiments.budget_render.run_render_trial`), the combined render
    run for ``"combined_render"``, else the analytic one
    (:func:`experiments.budget_trial.run_trial`)."""
    if params["kind"] == "render":
        from .budget_render import run_render_trial

        return run_render_trial(params, seed)
    if params["kind"] == "combined_render":
        from .budget_render import run_combined_render_trial

        return run_combined_render_trial(params, seed)
    return run_trial(params, seed)


def write_run_metadata(out: Path, cfg: dict) -> None:
    """``config.toml`` (the resolved configuration) and ``versions.json``."""
    import tomli_w

    from .report import write_json
    from .store import atomic_write_text
    from .versions import software_versions

    atomic_write_text(out / "config.toml", tomli_w.dumps(copy.deepcopy(cfg)))
    write_json(out / "versions.json", software_versions())
