"""The plate's own check of the edge term (experiments.measure.consistency):
holes scattered by a known multiple of their covariance give that multiple
back, both ways; too few degrees of freedom never scale down."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import estimate as E
from experiments.measure.consistency import MIN_NU_TWO_SIDED, NO_SCALE, edge_scale


def _plate(k: float, n_rows=5, n_cols=6, seed=0):
    """Poses (H, 6) of a plate's holes scattered by k times their (6, 6)
    covariances, the covariances, and the target-frame layout."""
    rng = np.random.default_rng(seed)
    t = E.Target(rows=n_rows, cols=n_cols, thickness_mm=0.0)
    R = Rotation.from_euler("xyz", [160, 20, 10], degrees=True).as_matrix()
    layout = t.hole_centers()
    centres = layout @ R.T + [-90.0, -70.0, 850.0]
    n = R[:, 2] if R[2, 2] < 0 else -R[:, 2]
    poses, covs = [], []
    for c in centres:
        A = rng.normal(size=(3, 3))
        Cc = A @ A.T * 0.01 + np.diag([0.001, 0.001, 0.3])
        u, v = E.plane_basis(n)
        B = np.stack([u, v], axis=1)
        Cn = B @ np.diag(rng.uniform(1, 4, 2) * 1e-6) @ B.T
        C = np.zeros((6, 6))
        C[:3, :3], C[3:, 3:] = Cc, Cn
        ec = rng.multivariate_normal(np.zeros(3), k * Cc)
        en = B @ rng.multivariate_normal(np.zeros(2), k * B.T @ Cn @ B)
        m = n + en
        poses.append(np.r_[c + ec, m / np.linalg.norm(m)])
        covs.append(C)
    return layout, np.array(poses), np.array(covs)


@pytest.mark.parametrize("k", [0.5, 1.0, 2.0])
def test_the_scale_is_the_scatter_over_the_model(k):
    got = [edge_scale(*_plate(k, seed=s)) for s in range(20)]
    assert got[0].center_nu == 84 and got[0].normal_nu == 58
    assert abs(np.mean([g.center for g in got]) / k - 1) < 0.1  # 20 plates: the mean's sd ~ 3.5 %
    assert abs(np.mean([g.normal for g in got]) / k - 1) < 0.12


def test_few_holes_scale_only_up_and_fewer_not_at_all():
    small = edge_scale(*_plate(0.3, 2, 3))  # nu = 12 and 10, below MIN_NU_TWO_SIDED
    assert small.center_nu < MIN_NU_TWO_SIDED and small.center == 1.0 and small.normal == 1.0
    layout, poses, covs = _plate(1.0, 1, 2)
    assert edge_scale(layout, poses, covs) is NO_SCALE and NO_SCALE.apply(covs[0]) is not None
    big = edge_scale(*_plate(4.0, 2, 3))
    assert big.center > 1.5 and big.normal > 1.5
    s = np.sqrt([big.center] * 3 + [big.normal] * 3)
    assert np.allclose(big.apply(covs[0]), covs[0] * np.outer(s, s))
