"""Propagation of the calibration covariance of K (fx, fy, cx, cy) through
the closed-form chain, GUM first order against Monte Carlo over K draws."""

import numpy as np
import pytest

import estimate
import uncertainty as U
from tests.support.arcs import K_SYNTH, synthetic_case

#: Calibration standard deviations (px) of fx, fy, cx, cy: a few times what a
#: good checkerboard calibration gives, still small enough for first order
#: (d fx / fx = 0.25 %).
SD_K = np.array([3.0, 3.0, 2.0, 2.0])
#: Edge noise so small (px) that the calibration is the only source.
SIGMA_TINY = 1e-6
IDX = [U.POSE_NAMES.index(n) for n in ("cx", "cy", "cz", "alpha", "beta", "gamma")]


@pytest.fixture(scope="module")
def case():
    circle, _, exact = synthetic_case(21, 35.0, n_points=80)
    S = np.diag(SD_K**2)
    S[0, 1] = S[1, 0] = 0.8 * SD_K[0] * SD_K[1]  # fx and fy are strongly correlated in real calibrations
    return circle, exact, S, U.linear(exact, K_SYNTH, 10.0, SIGMA_TINY, K_covariance=S)


def _draw_poses(conic, S, ref, M, seed):
    """Pose vectors (M, 2, 9) of the fixed conic under M draws of K, one
    ``estimate.circle_poses`` call per draw (independent of uncertainty._chain)."""
    rng = np.random.default_rng(seed)
    draws = rng.multivariate_normal(np.zeros(4), S, size=M)
    out = np.empty((M, 2, 9))
    for i, (dfx, dfy, dcx, dcy) in enumerate(draws):
        K = K_SYNTH + np.array([[dfx, 0, dcx], [0, dfy, dcy], [0, 0, 0]])
        poses = estimate.circle_poses(conic[None], K, 10.0)
        c, n = poses.centers[0], poses.normals[0]
        order = [0, 1] if n[0] @ ref[0] + n[1] @ ref[1] >= n[1] @ ref[0] + n[0] @ ref[1] else [1, 0]
        out[i] = U.pose_vector(c[order], n[order])
    return out


def test_linear_K_covariance_matches_monte_carlo_over_K(case):
    _, _, S, lin = case
    conic = U.shape_to_conic(lin.shape)
    ref = np.stack([m.estimate[3:6] for m in lin.modes])
    M = 3000
    y = _draw_poses(conic, S, ref, M, seed=11)
    for b in range(2):
        u_mc = y[:, b].std(axis=0, ddof=1)[IDX]
        u_lin = lin.modes[b].std[IDX]
        # relative standard error of a Gaussian sd from M draws: 1 / sqrt(2 (M - 1)) = 1.3 %; 4 of them
        assert np.all(np.abs(u_mc / u_lin - 1) < 4 / np.sqrt(2 * (M - 1))), u_mc / u_lin
        # correlations: standard error (1 - rho^2) / sqrt(M) <= 0.018; 4 of them
        r_mc = np.corrcoef(y[:, b][:, IDX].T)
        c = lin.modes[b].covariance[np.ix_(IDX, IDX)]
        r_lin = c / np.sqrt(np.outer(np.diag(c), np.diag(c)))
        assert np.max(np.abs(r_mc - r_lin)) < 4 / np.sqrt(M)


def test_monte_carlo_with_K_covariance_matches_linear(case):
    _, exact, S, lin = case
    mc = U.monte_carlo(exact, K_SYNTH, 10.0, SIGMA_TINY, K_covariance=S, ndig=1, batch_size=1000, seed=4)
    tol = 4 / np.sqrt(2 * (mc.n_trials - 1))  # 4 relative standard errors of an sd from n_trials draws
    for b in range(2):
        ratio = mc.modes[b].std[IDX] / lin.modes[b].std[IDX]
        assert np.all(np.abs(ratio - 1) < tol), ratio
        assert np.all(mc.validation[b].validated[IDX])


def test_edge_noise_and_calibration_add(case):
    _, _, S, _ = case
    _, pts, _ = synthetic_case(21, 35.0, n_points=80, sigma=0.2)
    both = U.linear(pts, K_SYNTH, 10.0, 0.2, K_covariance=S)
    edge = U.linear(pts, K_SYNTH, 10.0, 0.2)
    assert both.jacobian_K.shape == (2, 9, 5)
    JK = both.jacobian_K[:, :, :4]
    for b in range(2):
        expect = edge.modes[b].covariance + JK[b] @ S @ JK[b].T
        assert np.allclose(both.modes[b].covariance, expect, rtol=1e-12, atol=1e-18)
        # the calibration is not negligible here: it adds at least 10 % to the depth's variance
        k = U.POSE_NAMES.index("cz")
        assert both.modes[b].covariance[k, k] > 1.1 * edge.modes[b].covariance[k, k]


def test_calibration_object_carries_its_covariance(case):
    _, exact, S, lin = case

    class Calibration:
        K = K_SYNTH
        K_covariance = S

    via_object = U.linear(exact, Calibration(), 10.0, SIGMA_TINY)
    assert np.array_equal(via_object.modes[0].covariance, lin.modes[0].covariance)
