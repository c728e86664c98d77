"""The three methods against ground truth and against each other (fixed seeds)."""

import warnings

import numpy as np
import pytest

import uncertainty as U
from tests.support.arcs import K_SYNTH, pose_case

SIGMA = 0.2


@pytest.fixture(scope="module")
def case30():
    return pose_case(1, 30.0, SIGMA)


@pytest.fixture(scope="module")
def post30(case30):
    _, pts, _ = case30
    with warnings.catch_warnings():
        warnings.simplefilter("error", U.ConvergenceWarning)
        return U.posterior(pts, K_SYNTH, 10.0, SIGMA, seed=7)


@pytest.fixture(scope="module")
def lin30(case30):
    return U.linear(case30[1], K_SYNTH, 10.0, SIGMA)


@pytest.fixture(scope="module")
def mc30(case30):
    return U.monte_carlo(case30[1], K_SYNTH, 10.0, SIGMA, ndig=1, batch_size=1000, seed=3)


def test_posterior_mean_within_3_sd_of_truth(case30, post30):
    circle, _, truth = case30
    mode = post30.nearest(circle.normal)
    z = (mode.summary.estimate - truth) / mode.summary.std
    assert np.all(np.abs(z) < 3), z


def test_both_modes_found_each_near_its_branch(post30, lin30):
    assert len(post30.modes) == 2 and not post30.merged
    assert post30.evidence_ratio == 1.0 and np.allclose(post30.weights, [0.5, 0.5])
    for mode, gum in zip(post30.modes, lin30.modes):
        # the closed-form branch b is within 3 posterior sd of mode b, and more than 10 sd from the other mode
        z_own = np.abs(mode.summary.estimate[:6] - gum.estimate[:6]) / mode.summary.std[:6]
        assert np.all(z_own < 3), z_own
    n0, n1 = (m.summary.estimate[3:6] for m in post30.modes)
    sep = np.arccos(n0 @ n1)
    assert sep > 10 * max(post30.modes[0].summary.std[6:].max(), post30.modes[1].summary.std[6:].max())


def test_convergence_numbers_are_reported(post30):
    for mode in post30.modes:
        c = mode.convergence
        assert c.converged and c.n_steps > 50 * np.max(c.tau)
        assert 0.1 < c.acceptance_fraction < 0.9
        assert np.all(c.ess > 500)


def test_three_methods_agree_within_20_percent(post30, lin30, mc30):
    idx = [U.POSE_NAMES.index(n) for n in ("cx", "cy", "cz", "alpha", "beta", "gamma")]
    for b in range(2):
        u_lin = lin30.modes[b].std[idx]
        u_mc = mc30.modes[b].std[idx]
        u_post = post30.modes[b].summary.std[idx]
        assert np.all(np.abs(u_mc / u_lin - 1) < 0.2), u_mc / u_lin
        assert np.all(np.abs(u_post / u_lin - 1) < 0.2), u_post / u_lin


def test_monte_carlo_validates_gum_at_30_deg(mc30):
    assert mc30.stabilised and mc30.n_trials >= 2000 and mc30.n_trials % 1000 == 0
    assert np.all(mc30.validation[0].validated[:6])


def test_linear_truth_inside_its_intervals(case30, lin30):
    circle, _, truth = case30
    b = int(np.argmax([m.estimate[3:6] @ circle.normal for m in lin30.modes]))
    z = (lin30.modes[b].estimate - truth) / lin30.modes[b].std
    assert np.all(np.abs(z) < 3), z


def test_numerical_tolerance_jcgm101_example():
    # JCGM 101 7.9.2 example: u = 0.0342 at ndig = 2 is 34 x 10^-3, delta = 0.0005; ndig = 1 gives 0.005
    assert U.numerical_tolerance(0.0342, 2) == pytest.approx(0.0005)
    assert U.numerical_tolerance(0.0342, 1) == pytest.approx(0.005)


def test_gelman_rubin_detects_disagreeing_runs():
    rng = np.random.default_rng(0)
    same = rng.normal(size=(4, 2000, 2))
    assert np.all(np.abs(U.gelman_rubin(same) - 1) < 0.01)
    shifted = same + np.array([0.0, 0.0, 0.0, 1.0])[:, None, None]
    assert np.all(U.gelman_rubin(shifted) > 1.05)


def test_reference_normal_weights_the_true_branch(case30):
    circle, pts, _ = case30
    post = U.posterior(pts, K_SYNTH, 10.0, SIGMA, seed=2, reference_normal=circle.normal, reference_sd_deg=5.0)
    assert post.nearest(circle.normal).weight > 0.99


def test_summary_intervals_shortest_vs_symmetric():
    rng = np.random.default_rng(1)
    s = rng.exponential(size=(200_000, 1))
    sym = U.from_samples(s, ["x"]).interval[0]
    short = U.from_samples(s, ["x"], kind="shortest").interval[0]
    assert sym == pytest.approx([-np.log(0.975), -np.log(0.025)], rel=0.02)
    assert short[0] == pytest.approx(0.0, abs=1e-3) and short[1] == pytest.approx(-np.log(0.05), rel=0.02)


def test_figures_are_written(tmp_path, case30, post30):
    U.corner_plot(post30.modes[0], tmp_path / "corner.png", truth=case30[2])
    U.trace_plot(post30.modes[0], tmp_path / "trace.png")
    assert (tmp_path / "corner.png").stat().st_size > 10_000 and (tmp_path / "trace.png").stat().st_size > 10_000
