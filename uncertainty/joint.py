"""Near face-on: one unrestricted ensemble instead of two half-space ones.

When the two branch modes of :func:`uncertainty.posterior` will touch
(:mod:`uncertainty.merge`), the two half-space ensembles are wasted work:
both sample pieces of the same blob, each needs its own burn-in and its own
50 tau, and the wall at the mirror plane ``phi1 = 0`` slows their mixing
(every DE proposal across it is rejected). There one ensemble on both halves
(``PoseModel(half=0)``) samples the same posterior, and the quantities
reported are read off its samples:

* the merged mode is that ensemble (its samples mixed with the mode weights,
  exactly as :func:`uncertainty.merge.merge_modes` mixes two half-modes);
* the half-mode of branch b is its samples with ``sign(phi1)`` of that
  branch: by the reflection symmetry of likelihood and prior
  (:mod:`uncertainty.merge`) these are draws of the posterior conditional on
  the branch, the distribution the half-space ensemble samples.

Decision, before sampling (:func:`will_touch`): the closed-form branch's
``|phi1|`` against its Laplace (Gauss-Newton) sd ``s_L`` of phi1. The
a-posteriori criterion (:func:`uncertainty.merge.touching`, a half-mode's
``|mean phi1| < merge_sd sd(phi1)``) grows monotonically with
``|phi1| / s_L``; measured over the 323 bench trials at tilts below 12 deg
(bench/bench_uncertainty.py, seeds of the 1-5 and 5-70 deg ranges, two
half-space ensembles each): every trial with ``|phi1| / s_L < 5`` had
half-modes with ``|mean| / sd <= 2.04`` (touching, at merge_sd = 3), and 254
of the 278 touching trials were below 5. So one ensemble is run when
``|phi1| < JOINT_FACTOR merge_sd s_L`` (``JOINT_FACTOR = 5 / 3``: 5 Laplace
sd at the default merge_sd). The a-posteriori check is still made, on the
split halves: if they do not touch, the joint run is discarded and the two
half-space ensembles are run as before (never seen in the bench; its cost
is counted). Trials above the threshold that touch anyway are run as two
ensembles and merged by :func:`uncertainty.merge.merge_modes`, as before.
The convergence rule is the same for the one ensemble (50 tau, tau stable,
:mod:`uncertainty.convergence`), on all its parameters.
"""

from __future__ import annotations

import numpy as np

from .merge import MERGED_BRANCH, _mixture_indices, touching
from .summary import from_samples

#: One ensemble when ``|phi1| < JOINT_FACTOR * merge_sd * (Laplace sd of phi1)`` (module docstring).
JOINT_FACTOR = 5.0 / 3.0

#: Fewest samples a half must receive from the joint ensemble to be summarised (else: two ensembles).
MIN_HALF_SAMPLES = 200


def will_touch(phi1: float, laplace_sd_phi1: float, merge_sd: float) -> bool:
    """The a-priori rule of the module docstring: ``|phi1| < JOINT_FACTOR merge_sd s_L``
    (phi1 in rad, the closed-form branch's; ``s_L`` its Laplace sd, rad). Never with merge_sd = 0."""
    return merge_sd > 0 and abs(phi1) < JOINT_FACTOR * merge_sd * laplace_sd_phi1


def split(whole, phi1: np.ndarray, weights, starts, rng, *, merge_sd: float, interval: str = "symmetric"):
    """The two half-modes and the merged mode read off one unrestricted ensemble.

    ``whole`` is its :class:`uncertainty.posterior.Mode`, ``phi1`` (M,) the
    sampled phi1 (rad) of its samples, ``weights`` (2,) the mode weights,
    ``starts`` (2, 9) the closed-form pose vectors of the branches. Returns
    ``(halves, merged)``; ``merged`` is None when the halves do not touch
    (:func:`uncertainty.merge.touching`) or a half got fewer than
    :data:`MIN_HALF_SAMPLES` samples: the caller then runs two half-space
    ensembles instead. The halves share the ensemble's raw chain and
    convergence report and are charged half its seconds each; the merged mode
    is charged all of them.
    """
    from .posterior import Mode

    names = whole.summary.names
    sides = (phi1 >= 0, phi1 < 0)  # branch 0 lives at phi1 > 0 (posterior._cone_frame)
    if min(int(s.sum()) for s in sides) < MIN_HALF_SAMPLES:
        return None, None
    halves = []
    for b, side in enumerate(sides):
        p = phi1[side]
        summary = from_samples(whole.samples[side], names, kind=interval,
                               extra={"branch": b, "phi1_mean": float(p.mean()), "phi1_std": float(p.std()),
                                      "joint": True})
        halves.append(Mode(b, float(weights[b]), summary, whole.samples[side], whole.chain, whole.param_names,
                           np.asarray(starts[b]), whole.convergence, 0.5 * whole.seconds))
    if not touching(halves, merge_sd):
        return tuple(halves), None
    picks = _mixture_indices([int(s.sum()) for s in sides], weights, rng)
    samples = np.concatenate([whole.samples[s][i] for s, i in zip(sides, picks)])
    p = np.concatenate([phi1[s][i] for s, i in zip(sides, picks)])
    frac = np.array([len(i) for i in picks], dtype=np.float64)
    frac /= frac.sum()
    summary = from_samples(samples, names, kind=interval,
                           extra={"branch": MERGED_BRANCH, "merged": True, "joint": True,
                                  "branch_weights": frac.tolist(), "phi1_mean": float(p.mean()),
                                  "phi1_std": float(p.std())})
    merged = Mode(MERGED_BRANCH, 1.0, summary, samples, whole.chain, whole.param_names, whole.start,
                  whole.convergence, whole.seconds)
    return tuple(halves), merged
