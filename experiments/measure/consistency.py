"""A Type A check of the edge-noise term on the plate itself, and the scale it
asks for.

The edge term of each hole (:mod:`.budget`) is the Cramer-Rao value of the
detector's noise model: white noise of the sigma it measures in the image's
flat regions, its points' overlap and its grey levels' common-mode noise.
What that model leaves out (noise that is not white near an edge, each
rim's sub-pixel phase in the detector's error; on renders, the path
tracer's noise, which is largest exactly at the edges) shows as holes that
disagree with each other by more than it allows. The holes of one plate
share its normal, and their centres are the target's known layout under one
rigid motion, so their disagreement is measured on the image alone:

* normals: each unrejected hole's normal against their generalised least
  squares mean, in the tangent plane, ``chi2 = sum e_i^T W_i e_i`` with the
  holes' own edge covariances, ``nu = 2 (H - 1)``;
* centres: the target frame's hole centres under the rigid motion that
  fits the measured ones (generalised least squares over rotation and
  translation, ``scipy.optimize.least_squares`` on the whitened residuals),
  ``nu = 3 H - 6``.

The terms shared by all holes (calibration, edge offset) move all of them
nearly alike and cancel in these differences. The edge term of every hole
is then scaled by ``chi2 / nu`` (the a-posteriori variance factor of a
least-squares fit, the Birge ratio squared), centre and normal separately:
up where the holes disagree by more than the model allows, down where by
less (on the rendered 6 mm plate the two-rim fit's covariance is ~1.8 times
the holes' scatter: ``bench/bench_measure_coverage.py``). With the model
right ``chi2 / nu`` scatters about 1 by ``sqrt(2 / nu)``, so below
:data:`MIN_NU_TWO_SIDED` degrees of freedom the scale only goes up, and with
fewer than :data:`MIN_HOLES` usable holes there is nothing to compare and
no scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from estimate import plane_basis

#: Fewest unrejected holes for the check.
MIN_HOLES = 3
#: Fewest degrees of freedom for the scale to go below 1 (its relative sd is
#: then sqrt(2 / nu) < 0.32).
MIN_NU_TWO_SIDED = 20


def _factor(chi2: float, nu: int) -> float:
    if nu <= 0:
        return 1.0
    f = chi2 / nu
    return f if nu >= MIN_NU_TWO_SIDED else max(1.0, f)


@dataclass(frozen=True)
class EdgeScale:
    """The check's ``chi2`` and degrees of freedom ``nu`` for the centres and
    the normals, and the variance scale each asks for (module docstring)."""

    center_chi2: float
    center_nu: int
    normal_chi2: float
    normal_nu: int

    @property
    def center(self) -> float:
        return _factor(self.center_chi2, self.center_nu)

    @property
    def normal(self) -> float:
        return _factor(self.normal_chi2, self.normal_nu)

    def to_dict(self) -> dict:
        return {"center_chi2": self.center_chi2, "center_nu": self.center_nu, "center_scale": self.center,
                "normal_chi2": self.normal_chi2, "normal_nu": self.normal_nu, "normal_scale": self.normal}

    def apply(self, cov6: np.ndarray) -> np.ndarray:
        """A (6, 6) edge covariance of (centre, normal) scaled: each block by
        its variance scale, the cross block by their geometric mean."""
        s = np.sqrt(np.r_[np.full(3, self.center), np.full(3, self.normal)])
        return cov6 * np.outer(s, s)


#: No check: nothing scaled.
NO_SCALE = EdgeScale(0.0, 0, 0.0, 0)


def normal_chi2(normals: np.ndarray, covs: np.ndarray) -> tuple[float, int]:
    """``(chi2, nu)`` of unit normals (H, 3) with covariances (H, 3, 3)
    about their generalised least-squares mean (module docstring)."""
    mean = normals.sum(axis=0)
    mean /= np.linalg.norm(mean)
    u, v = plane_basis(mean)
    B = np.stack([u, v], axis=1)  # (3, 2)
    e = normals @ B  # (H, 2)
    W = np.linalg.pinv(np.einsum("ji,hjk,kl->hil", B, covs, B), hermitian=True)
    m = np.linalg.solve(W.sum(axis=0), np.einsum("hij,hj->i", W, e))
    r = e - m
    return float(np.einsum("hi,hij,hj->", r, W, r)), 2 * (len(normals) - 1)


def center_chi2(layout_mm: np.ndarray, centers: np.ndarray, covs: np.ndarray) -> tuple[float, int]:
    """``(chi2, nu)`` of the measured centres (H, 3) with covariances
    (H, 3, 3) against the target's layout (H, 3) under the best rigid motion
    (module docstring)."""
    L = np.linalg.cholesky(np.linalg.inv(covs))  # W = L L^T; whitened r = L^T r
    p0 = layout_mm - layout_mm.mean(0)
    c0 = centers - centers.mean(0)
    U, _, Vt = np.linalg.svd(p0.T @ c0)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R0 = Vt.T @ D @ U.T
    x0 = np.r_[Rotation.from_matrix(R0).as_rotvec(), centers.mean(0) - R0 @ layout_mm.mean(0)]

    def resid(x):
        r = layout_mm @ Rotation.from_rotvec(x[:3]).as_matrix().T + x[3:] - centers
        return np.einsum("hji,hj->hi", L, r).ravel()

    sol = least_squares(resid, x0, method="lm")
    return float(sol.fun @ sol.fun), 3 * len(centers) - 6


def edge_scale(layout_mm: np.ndarray, values: np.ndarray, edge_covs: np.ndarray) -> EdgeScale:
    """The check on H unrejected holes: their target-frame centres (H, 3),
    poses (H, 6) and edge covariances (H, 6, 6); :data:`NO_SCALE` with fewer
    than :data:`MIN_HOLES`."""
    if len(values) < MIN_HOLES:
        return NO_SCALE
    cc, cn = center_chi2(layout_mm, values[:, :3], edge_covs[:, :3, :3])
    nc, nn = normal_chi2(values[:, 3:], edge_covs[:, 3:, 3:])
    return EdgeScale(cc, cn, nc, nn)


__all__ = ["EdgeScale", "NO_SCALE", "MIN_HOLES", "MIN_NU_TWO_SIDED", "edge_scale", "normal_chi2", "center_chi2"]
