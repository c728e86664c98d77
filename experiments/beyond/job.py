"""The section after V-B: balls from their outlines and holes of unknown radius from two views, on renders.

:func:`run_beyond` renders each geometry once (cached by content hash under
the output folder: :func:`experiments.frame_cache.cached_render`), then runs
its trials (fresh sensor noise on the same radiance), each stored as it
finishes (:class:`experiments.TrialStore`, keyed by the geometry, the seed
and a digest of :mod:`estimate`'s sources: a rerun reads what is done, a
changed chain recomputes), and reduces them to one row per geometry:

* balls: per radius, distance and lighting (:mod:`.spheres`);
* two views: per plate thickness and ``h / distance`` (:mod:`.two_views`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

import estimate

from ..frame_cache import cached_render
from ..store import Trial, TrialStore
from ..versions import source_digest
from .setup import BeyondConfig, ball_scene, two_view_scenes
from .spheres import render_noise_px, sphere_cell, sphere_trial
from .two_views import two_view_cell, two_view_trial


@dataclass
class BeyondResult:
    """One row per geometry of each half, the configuration and the timings (s)."""

    config: BeyondConfig
    spheres: list[dict] = field(default_factory=list)
    two_views: list[dict] = field(default_factory=list)
    timings_s: dict = field(default_factory=dict)


def _stored(store: TrialStore, params: dict, seed: int, run):
    trial = Trial(params, int(seed))
    if store.has(trial):
        return store.load(trial)
    result = run()
    store.save(trial, result)
    return result


def run_spheres(cfg: BeyondConfig, out: Path, baselines: bool = True) -> list[dict]:
    """The balls' rows (module docstring)."""
    store, code = TrialStore(out / "trials"), source_digest((estimate,))
    rows = []
    grid = [(r, d, light) for r in cfg.sphere_radii_mm for d in cfg.sphere_distances_mm for light in cfg.lightings]
    for radius, distance, lighting in tqdm(grid, desc="balls", disable=not cfg.progress):
        scene = ball_scene(cfg, radius, distance, lighting)
        n_renders = max(1, min(int(cfg.sphere_renders), int(cfg.sphere_trials)))
        frames = [cached_render(scene, spp=cfg.spp, seed=cfg.seed + j, root=out / "frames") for j in range(n_renders)]
        extra = render_noise_px(scene, [f.radiance for f in frames], cfg.limb_kernel) if n_renders > 1 else 0.0
        params = {"half": "spheres", "scene": scene.to_dict(), "spp": cfg.spp, "render_seed": cfg.seed,
                  "renders": n_renders, "render_sigma_px": round(extra, 7), "code": code, "baselines": baselines,
                  "kernel": cfg.limb_kernel}
        trials = [_stored(store, params, k, lambda k=k: sphere_trial(scene, frames[k % n_renders].radiance, 1000 + k,
                                                                     baselines, cfg.limb_kernel, extra))
                  for k in range(cfg.sphere_trials)]
        rows.append({"radius_mm": radius, "distance_mm": distance, "lighting": lighting,
                     "center_mm": list(scene.spheres[0].center_mm), **sphere_cell(trials)})
    return rows


def run_two_views(cfg: BeyondConfig, out: Path, stage_error: bool = False) -> list[dict]:
    """The two-view rows (module docstring)."""
    store, code = TrialStore(out / "trials"), source_digest((estimate,))
    rows = []
    grid = [(t, f) for t in cfg.thicknesses_mm for f in cfg.h_fractions]
    for thickness, frac in tqdm(grid, desc="two views", disable=not cfg.progress):
        far, near, h = two_view_scenes(cfg, thickness, frac)
        frames = [cached_render(s, spp=cfg.spp, seed=cfg.seed + k, root=out / "frames") for k, s in enumerate((far, near))]
        params = {"half": "two_views", "scenes": [far.to_dict(), near.to_dict()], "h_mm": h, "spp": cfg.spp,
                  "render_seed": cfg.seed, "code": code, "sigma_h_mm": cfg.sigma_h_mm, "stage_error": stage_error}
        trials = [_stored(store, params, k, lambda k=k: two_view_trial(
            (far, near), (frames[0].radiance, frames[1].radiance), h, 2000 + k, cfg.sigma_h_mm, stage_error))
            for k in range(cfg.two_view_trials)]
        rows.append({"thickness_mm": thickness, "h_fraction": frac, "h_mm": h,
                     **two_view_cell(trials, near.plate.hole_radius_mm)})
    return rows


def run_beyond(out: Path | str, cfg: BeyondConfig | None = None) -> BeyondResult:
    """Both halves of the section (module docstring)."""
    cfg = cfg or BeyondConfig()
    out = Path(out)
    result = BeyondResult(cfg)
    t0 = time.perf_counter()
    result.spheres = run_spheres(cfg, out)
    result.timings_s["spheres_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    result.two_views = run_two_views(cfg, out)
    result.timings_s["two_views_s"] = time.perf_counter() - t0
    return result


__all__ = ["BeyondResult", "run_beyond", "run_spheres", "run_two_views"]
