"""``--posterior``: each pose's emcee posterior from its measured edge points
(:func:`uncertainty.posterior`), reported beside the first-order result.

The posterior's likelihood is the edge points' (the single ellipse's model:
a thin plate), so it is the Bayesian counterpart of the ``edge`` term; the
terms common to all holes (calibration, edge offset) are first order and
are added to its covariance in ``with_shared_terms``. Its modes are the two
branches; where a prior on the normal is given (``prior_normal``,
``prior_sd_deg``) their weights follow it, else they are 50/50 from one
image (:mod:`uncertainty.posterior`). A thick plate's back rim is not in
its model: there the posterior is not run and the entry says why.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

import estimate
import uncertainty

from .points import HolePoints
from .result import HolePose


def _mode_dict(mode, shared_cov: np.ndarray) -> dict:
    s = mode.summary
    cov6 = np.asarray(s.covariance)[:6, :6]
    total = cov6 + shared_cov
    return {
        "branch": mode.branch, "weight": float(mode.weight),
        "center_mm": s.estimate[:3].tolist(), "normal": s.estimate[3:6].tolist(),
        "u_center_mm": s.std[:3].tolist(),
        "u_normal_deg": float(np.rad2deg(np.sqrt(np.trace(cov6[3:, 3:])))),
        "interval95": {n: s.interval[k].tolist() for k, n in enumerate(s.names[:6])},
        "center_cov_mm2": cov6[:3, :3].tolist(), "normal_cov": cov6[3:, 3:].tolist(),
        "with_shared_terms": {"center_cov_mm2": total[:3, :3].tolist(), "normal_cov": total[3:, 3:].tolist(),
                              "u_normal_deg": float(np.rad2deg(np.sqrt(np.trace(total[3:, 3:]))))},
        "converged": bool(mode.convergence.converged), "n_samples": int(s.n_samples),
    }


def hole_posterior(hole: HolePose, points: HolePoints, K: np.ndarray, dist: np.ndarray, shared_cov: np.ndarray,
                   prior_normal=None, prior_sd_deg: float | None = None, seed: int | None = 0,
                   options: dict | None = None) -> HolePose:
    """``hole`` with its ``posterior`` entry: the mode nearest the reported
    normal (with both modes' weights), its summary and 95 % intervals, and
    its covariance with the first-order shared terms ``shared_cov`` (6, 6)
    added; or why it was not run. ``options`` go to :func:`uncertainty.posterior`."""
    if points.thickness_mm > 0:
        return replace(hole, posterior={"run": False, "why": "a thick plate's back rim is not in the "
                                                              "posterior's single-ellipse model"})
    und = estimate.undistort_pixels(points.points_px, K, dist) if np.any(dist != 0) else points.points_px
    try:
        post = uncertainty.posterior(und, K, radius=points.radius_mm, sigma=points.sigma_px,
                                     reference_normal=None if prior_normal is None else np.asarray(prior_normal,
                                                                                                   float),
                                     reference_sd_deg=prior_sd_deg, seed=seed, **(options or {}))
    except uncertainty.UncertaintyError as exc:
        return replace(hole, posterior={"run": False, "why": f"{type(exc).__name__}: {exc}"})
    mode = post.nearest(hole.normal)
    d = _mode_dict(mode, shared_cov)
    d.update(run=True, merged=bool(post.merged), weights=[float(w) for w in post.weights],
             seconds=float(post.seconds),
             scalars={"u_normal_deg": d["u_normal_deg"], "weight": d["weight"],
                      "u_cz_mm": d["u_center_mm"][2]})
    return replace(hole, posterior=d)


__all__ = ["hole_posterior"]
