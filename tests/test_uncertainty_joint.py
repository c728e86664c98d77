"""Near face-on, one unrestricted ensemble instead of two half-space ones
(uncertainty.joint): the same posterior, its halves the branch modes, the
a-priori rule and the fall-back to two ensembles."""

import warnings

import numpy as np
import pytest

import uncertainty as U
from test_uncertainty_synth import K_SYNTH, synthetic_case
from uncertainty.joint import JOINT_FACTOR, will_touch
from uncertainty.merge import MERGED_BRANCH

SIGMA = 0.2
IDX = [0, 1, 2, 6, 7, 8]  # cx, cy, cz, alpha, beta, gamma


@pytest.fixture(scope="module")
def case2():
    circle, pts, _ = synthetic_case(21, 2.0, n_points=80, sigma=SIGMA)
    return circle, pts


@pytest.fixture(scope="module")
def runs2(case2):
    """The default (joint, decided a priori) and the old two half-space ensembles, same data."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", U.ConvergenceWarning)
        joint = U.posterior(case2[1], K_SYNTH, 10.0, SIGMA, seed=5)
        halves = U.posterior(case2[1], K_SYNTH, 10.0, SIGMA, seed=6, joint=False)
    return joint, halves


def test_joint_run_is_the_same_posterior_as_the_two_half_union(runs2):
    joint, halves = runs2
    assert joint.joint and not halves.joint
    assert joint.merged and halves.merged
    a, b = joint.merged_mode.summary, halves.merged_mode.summary
    # Monte Carlo error of a mean at ESS > 1000 is < 0.03 sd per run: 0.2 sd is > 4 of its sd between two runs
    assert np.all(np.abs(a.estimate[IDX] - b.estimate[IDX]) < 0.2 * b.std[IDX])
    # sd's relative Monte Carlo error is ~ 1 / sqrt(2 ESS) < 3 % per run
    assert np.all(np.abs(a.std[IDX] / b.std[IDX] - 1) < 0.15)
    # same for each half-mode (the posterior conditional on its branch)
    for mj, mh in zip(joint.modes, halves.modes):
        assert mj.branch == mh.branch
        assert np.all(np.abs(mj.summary.estimate[IDX] - mh.summary.estimate[IDX]) < 0.25 * mh.summary.std[IDX])
        assert np.all(np.abs(mj.summary.std[IDX] / mh.summary.std[IDX] - 1) < 0.2)
    assert joint.merged_mode.convergence.converged
    # one ensemble of the same size and rule: about half the sampling of two
    assert joint.merged_mode.convergence.n_walkers == halves.modes[0].convergence.n_walkers


def test_joint_halves_are_the_branch_modes(case2, runs2):
    circle, pts = case2
    joint, _ = runs2
    m0, m1 = joint.modes
    assert (m0.branch, m1.branch) == (0, 1) and m0.weight == m1.weight == 0.5
    assert m0.summary.extra["phi1_mean"] > 0 > m1.summary.extra["phi1_mean"]
    # the merged mode is the 50/50 union of the halves (all of the smaller one)
    assert joint.merged_mode.summary.n_samples == 2 * min(len(m0.samples), len(m1.samples))
    # the image splits evenly between the halves (the reflection symmetry): binomial at ESS > 1000
    frac = len(m0.samples) / (len(m0.samples) + len(m1.samples))
    assert abs(frac - 0.5) < 0.1
    # each half-mode lies nearer its own closed-form branch than the other one
    for m, other in ((m0, m1), (m1, m0)):
        n = m.summary.estimate[3:6]
        assert n @ m.start[3:6] > n @ other.start[3:6]
    assert joint.nearest(circle.normal) is joint.merged_mode and joint.merged_mode.branch == MERGED_BRANCH


def test_a_priori_rule():
    assert will_touch(0.05, 0.02, 3.0) and not will_touch(0.11, 0.02, 3.0)
    assert will_touch(JOINT_FACTOR * 3.0 * 0.02 - 1e-9, 0.02, 3.0)
    assert not will_touch(1e-6, 0.02, 0.0)  # merge_sd = 0 never merges, so never joint
    _, pts, _ = synthetic_case(1, 2.0, n_points=20, sigma=SIGMA)
    with pytest.raises(U.UncertaintyInputError, match="joint"):
        U.posterior(pts, K_SYNTH, 10.0, SIGMA, joint="yes")


def test_far_from_face_on_runs_two_ensembles_even_when_joint_is_asked():
    circle, pts, _ = synthetic_case(1, 30.0, n_points=80, sigma=SIGMA)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", U.ConvergenceWarning)
        auto = U.posterior(pts, K_SYNTH, 10.0, SIGMA, seed=1, n_walkers=16, max_steps=300)
        forced = U.posterior(pts, K_SYNTH, 10.0, SIGMA, seed=1, n_walkers=16, max_steps=300, joint=True)
    for post in (auto, forced):
        # the modes are separated: the joint run's halves do not touch, two half-space ensembles are run
        assert not post.joint and not post.merged and len(post.modes) == 2
        assert post.modes[0].summary.extra["phi1_mean"] > 0 > post.modes[1].summary.extra["phi1_mean"]
    assert forced.seconds > auto.seconds  # the discarded joint run is counted


def test_joint_merged_mode_follows_the_weights(case2):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", U.ConvergenceWarning)
        post = U.posterior(case2[1], K_SYNTH, 10.0, SIGMA, seed=2, weights=(0.8, 0.2), n_walkers=16,
                           max_steps=600)
    assert post.joint and post.merged
    assert post.merged_mode.summary.extra["branch_weights"] == pytest.approx([0.8, 0.2], abs=0.01)
    assert post.weights.tolist() == [0.8, 0.2]
