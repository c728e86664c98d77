"""Both branch modes from one chain: the mirror image of every sample.

The pose -> conic map is two-to-one (Safaee-Rad et al. 1992, eq. 31): every
conic has two circle poses, swapped by the reflection of 3-D space across its
own cone's principal plane, and that reflection maps the cone, the radius,
the tilt from the line of sight and the volume element onto themselves. So
the likelihood (a function of the conic) and the priors of
:mod:`uncertainty.priors` (functions of the tilt, uniform in volume) take
the same value at a pose and at its mirror image, except where the mirror
leaves the prior's support (its depth range, off-axis cone and tilt cap are
not reflection-invariant). Hence one chain on the whole parameter space
gives both modes: for each sample, the closed form of its own conic
(``estimate.circle_poses``) returns the pair {sample, mirror}; the member
nearest the fitted conic's branch b (by normal) is a draw of mode b. Where
the mirror of a pair's member falls outside the support, the other member
is counted twice (weight 2), so that each mode is exactly the posterior
restricted to its branch (the pair is drawn at the rate ``p(s0) + p(s1)``,
the mode wants ``p(s_b)``).

Compared with two ensembles confined to the half-spaces of a fixed mirror
plane (the construction used before): half the sampling, no wall in the
sampled space (near face-on the fixed plane cut the single blob in two and
slowed every move that crossed it), and the branch of a sample is decided by
its own conic, so the halves of a face-on posterior are exact branch
conditionals, not cuts by the fitted conic's plane.
"""

from __future__ import annotations

import numpy as np

import estimate

from .pose_chain import match_branches
from ._errors import SolverError
from .angles import pose_vector
from .model import PoseModel


def _pairs(model: PoseModel, theta: np.ndarray, reference_normals: np.ndarray):
    """Both closed-form solutions (centres, normals (M, 2, 3), entry b nearest branch b)
    of the conic of each sample ``theta`` (M, D), and the sampled sigmas (M,)."""
    n, c, rad, sig = model.unpack(theta)
    view = model.views[0]
    Q = model.conics(n, c, rad, view)
    try:
        poses = estimate.circle_poses(Q / np.linalg.norm(Q, axis=(1, 2), keepdims=True), view.K, rad)
    except estimate.EstimateError as exc:
        raise SolverError(f"closed-form pose of a posterior sample failed: {exc}") from exc
    centers, normals = match_branches(poses.centers, poses.normals, reference_normals)
    return centers, normals, sig


def folded(model: PoseModel, theta: np.ndarray, reference_normals: np.ndarray) -> np.ndarray:
    """Parameters (M, D) of the branch-0 member of each sample's pair (a one-mode
    copy of a chain that visits both modes)."""
    centers, normals, sig = _pairs(model, theta, reference_normals)
    return model.pack(normals[:, 0], centers[:, 0], sigma=sig)


def branch_samples(model: PoseModel, theta: np.ndarray, reference_normals: np.ndarray):
    """Per branch b (0, 1): the pose-vector samples (M_b, 9 [+ sigma_px]) of
    mode b and their fixed-frame ``phi1`` (M_b,), from chain samples ``theta``
    (M, D) of ``model`` (one view, known radius); ``reference_normals`` (2, 3)
    are the fitted conic's branch normals."""
    centers, normals, sig = _pairs(model, theta, reference_normals)
    inside = np.stack([np.isfinite(model.log_prior(model.pack(normals[:, b], centers[:, b], sigma=sig)))
                       for b in (0, 1)])
    out = []
    for b in (0, 1):
        rows = np.flatnonzero(inside[b])
        rows = np.repeat(rows, np.where(inside[1 - b, rows], 1, 2))
        cols = [pose_vector(centers[rows, b], normals[rows, b])]
        if model.sigma is None:
            cols.append(sig[rows, None])
        out.append((np.concatenate(cols, axis=1), model.angles_of(normals[rows, b])[:, 0]))
    return out
