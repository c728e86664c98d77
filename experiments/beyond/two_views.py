"""Two views along the optical axis on rendered images: the radius of every hole against the truth and its bound.

One trial digitises both views' noise-free radiance (rendered once per
geometry) with fresh draws of the sensor's noise and runs the two-view
chain (:func:`estimate.measure_two_views`). Per hole: the refined radius's
error (the two-frame maximum-likelihood fit; on a thick plate with both
rims of the aperture) and its bound (the fit's covariance, the Cramer-Rao
bound for the edge points' noise at the estimate, as the holes' bench
takes it), the paper's closed form's radius error (eq. 48 on each frame's
ellipse), the root rule's flag, and the typed failures.

With ``sigma_h_mm > 0`` the trial also gives the chain a stage reading
``h + e``, ``e`` drawn from N(0, sigma_h): the calibrated stage whose
displacement has its own uncertainty; its standard uncertainty then
includes the stage component.
"""

from __future__ import annotations

import numpy as np

import estimate
import render

#: Typed failures the trial counts by name.
FAILURE_TYPES = ("NoAcceptableSolutionError", "AmbiguousSolutionError")


def two_view_trial(scenes: tuple[render.Scene, render.Scene], radiances: tuple[np.ndarray, np.ndarray], h_mm: float,
                   seed: int, sigma_h_mm: float = 0.0, stage_error: bool = False) -> dict:
    """One draw of both views' sensor noise (and, with ``stage_error``, of
    the stage's error): per hole the radius errors (mm), the bounds and the
    flags, and the failures by type."""
    images = [render.apply_sensor(rad, s.sensor, seed * 2 + k) for k, (s, rad) in enumerate(zip(scenes, radiances))]
    truth = render.frame_truth(scenes[0])
    r_true = scenes[0].plate.hole_radius_mm
    h_read = h_mm + (np.random.default_rng([seed, 7]).normal(0.0, sigma_h_mm) if stage_error else 0.0)
    camera, plate = scenes[0].camera.intrinsics, estimate.Target.from_spec(scenes[0].plate)
    try:
        ms = estimate.measure_two_views(images[0], images[1], camera, plate, h_read, sigma_h_mm=sigma_h_mm,
                                        camera_jacobian=False)
    except estimate.EstimateError as exc:
        return {"seed": int(seed), "holes": [], "failures": [f"{type(exc).__name__}: {exc}"], "h_read_mm": h_read}
    holes = []
    for m in ms:
        hole = truth.hole(*m.hole)
        sd = m.radius_sd_mm()
        holes.append({
            "hole": list(m.hole), "error_mm": m.radius_mm - r_true, "closed_form_error_mm": m.root.circle.radius - r_true,
            "sd_edge_mm": sd["edge"], "sd_stage_mm": sd["stage"], "sd_total_mm": sd["total"],
            "closed_form_rel_sd": m.root.radius_rel_sd, "flag": m.flag,
            "normal_error_deg": float(np.rad2deg(np.arccos(min(1.0, abs(m.circle.normal @ hole.front.normal))))),
            "depth_error_mm": float(m.circle.center[2] - hole.front.center[2]),
            "chi2_per_dof": m.fit.chi2_per_dof if m.fit is not None else None,
        })
    return {"seed": int(seed), "holes": holes, "failures": [f.reason for f in ms.failures], "h_read_mm": h_read}


def two_view_cell(trials: list[dict], radius_mm: float) -> dict:
    """Statistics of one (plate, h) geometry's trials: the refined radius's
    RMS error and RMS bound and their ratio, the closed form's mean and RMS
    error, the radii's relative RMS error, the flags' and failures' counts."""
    holes = [h for t in trials for h in t["holes"]]
    n_fail = {k: sum(k in f for t in trials for f in t["failures"]) for k in FAILURE_TYPES}
    n_fail["other"] = sum(len(t["failures"]) for t in trials) - sum(n_fail.values())
    out = {"n_holes": len(holes), "failures": n_fail,
           "flags": {f: sum(h["flag"] == f for h in holes) for f in ("weak", "branches_agree")}}
    if not holes:
        return out
    e = np.array([h["error_mm"] for h in holes])
    c = np.array([h["closed_form_error_mm"] for h in holes])
    sd = np.array([h["sd_edge_mm"] for h in holes])
    tot = np.array([h["sd_total_mm"] for h in holes])
    rms, bound = float(np.sqrt(np.mean(e**2))), float(np.sqrt(np.mean(sd**2)))
    out.update({
        "rms_error_mm": rms, "median_abs_error_mm": float(np.median(np.abs(e))), "mean_error_mm": float(e.mean()),
        "rms_crb_mm": bound, "ratio": rms / bound, "rms_total_sd_mm": float(np.sqrt(np.mean(tot**2))),
        "ratio_total": rms / float(np.sqrt(np.mean(tot**2))),
        "rel_rms_error": rms / radius_mm,
        "closed_form_rms_error_mm": float(np.sqrt(np.mean(c**2))), "closed_form_mean_error_mm": float(c.mean()),
        "closed_form_mean_radius_mm": float(radius_mm + c.mean()),
        "normal_error_median_deg": float(np.median([h["normal_error_deg"] for h in holes])),
        "n_gross_normal": int(sum(h["normal_error_deg"] > 5.0 for h in holes)),
    })
    return out


__all__ = ["two_view_trial", "two_view_cell", "FAILURE_TYPES"]
