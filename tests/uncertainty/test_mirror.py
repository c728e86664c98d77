"""Both branch modes from one chain (uncertainty.mirror) against an independent
chain confined to branch 1's half-space, and the symmetry the construction rests on."""

import importlib
import warnings

import emcee
import numpy as np
import pytest

import estimate
import uncertainty as U
from tests.support.arcs import K_SYNTH, synthetic_case
from uncertainty.model import PoseModel, View

SIGMA = 0.2
IDX = [0, 1, 2, 6, 7, 8]  # cx, cy, cz, alpha, beta, gamma
_post = importlib.import_module("uncertainty.posterior")


@pytest.fixture(scope="module")
def case30():
    circle, pts, _ = synthetic_case(12, 30.0, n_points=80, sigma=SIGMA)
    e = U.geometric_fit(pts)
    poses = estimate.circle_poses(U.shape_to_conic(e)[None], K_SYNTH, 10.0)
    frame = _post._cone_frame(e, K_SYNTH, poses.normals[0, 0])
    return circle, pts, poses, frame


@pytest.fixture(scope="module")
def post30(case30):
    with warnings.catch_warnings():
        warnings.simplefilter("error", U.ConvergenceWarning)
        return U.posterior(case30[1], K_SYNTH, 10.0, SIGMA, seed=4)


def _half_chain(pts, frame, start, half):
    """The construction the mirror replaces: DE moves confined to one half-space, 50 tau."""
    model = PoseModel([View(pts, K_SYNTH, np.zeros(3))], frame, U.PosePrior(), radius=10.0, sigma=SIGMA, half=half)
    rng = np.random.default_rng(0)
    theta0 = model.pack(start[1], start[0])[0]
    p0 = theta0 + 1e-4 * rng.standard_normal((32, 5)) * np.r_[1, 1, 1, 1, 10]
    p0[:, 0] = half * np.abs(p0[:, 0])
    sampler = emcee.EnsembleSampler(32, 5, model, vectorize=True, moves=[(emcee.moves.DEMove(), 1.0)])
    sampler.random_state = np.random.RandomState(1).get_state()
    rep = U.run_until_converged(sampler, p0, chunk=200, factor=50, tau_rtol=0.1)
    theta = sampler.get_chain()[rep.burn_in::rep.thin].reshape(-1, 5)
    n, c, _, _ = model.unpack(theta)
    return U.pose_vector(c, n), rep


def test_mirrored_mode_equals_a_chain_confined_to_its_branch(case30, post30):
    _, pts, poses, frame = case30
    samples, rep = _half_chain(pts, frame, (poses.centers[0, 1], poses.normals[0, 1]), -1)
    assert rep.converged
    mode = post30.modes[1]
    mean, sd = samples.mean(axis=0)[IDX], samples.std(axis=0)[IDX]
    # both runs have ESS > 1000: Monte Carlo error of a mean < 0.03 sd, of an sd < 3 %
    assert np.all(np.abs(mode.summary.estimate[IDX] - mean) < 0.2 * sd)
    assert np.all(np.abs(mode.summary.std[IDX] / sd - 1) < 0.15)
    lo, hi = np.quantile(samples[:, IDX], [0.025, 0.975], axis=0)
    width = hi - lo
    assert np.all(np.abs(mode.summary.interval[IDX, 0] - lo) < 0.1 * width)
    assert np.all(np.abs(mode.summary.interval[IDX, 1] - hi) < 0.1 * width)


def test_one_chain_gives_two_modes_of_equal_size(post30):
    m0, m1 = post30.modes
    assert m0.chain is m1.chain and m0.convergence is m1.convergence and m0.convergence.converged
    # no sample's mirror leaves the default prior here: every sample is in both modes once
    assert len(m0.samples) == len(m1.samples) == m0.summary.n_samples
    # each mode sits on its own closed-form branch: 10 sd and more from the other
    sep = np.abs(m0.summary.estimate[3:6] - m1.summary.estimate[3:6]) / m0.summary.std[3:6]
    assert np.max(sep) > 10


def test_a_pose_and_its_mirror_have_the_same_posterior_density(case30, post30):
    _, pts, poses, frame = case30
    model = PoseModel([View(pts, K_SYNTH, np.zeros(3))], frame, U.PosePrior(), radius=10.0, sigma=SIGMA)
    for prior in (U.PosePrior(), U.PosePrior(normal="isotropic")):
        model = PoseModel([View(pts, K_SYNTH, np.zeros(3))], frame, prior, radius=10.0, sigma=SIGMA)
        s0, s1 = post30.modes[0].samples[:200], post30.modes[1].samples[:200]
        t0 = model.pack(s0[:, 3:6], s0[:, 0:3])
        t1 = model.pack(s1[:, 3:6], s1[:, 0:3])
        # each pair shares its conic (likelihood) and its tilt and volume element (prior)
        assert np.allclose(model(t0), model(t1), atol=1e-6)


def test_a_branch_outside_the_prior_is_refused(case30):
    _, pts, poses, _ = case30
    z = poses.centers[0, :, 2]
    lo, hi = sorted(z)
    # a depth range that holds one closed-form branch's centre and not the other's
    prior = U.PosePrior(depth_mm=(lo - 50.0, 0.5 * (lo + hi)) if z[0] < z[1] else (0.5 * (lo + hi), hi + 50.0))
    with pytest.raises(U.PriorSupportError):
        U.posterior(pts, K_SYNTH, 10.0, SIGMA, prior=prior, seed=1, max_steps=400)


def test_posteriors_of_several_circles_in_workers_equal_the_serial_ones():
    cases = [synthetic_case(s, t, n_points=40, sigma=SIGMA)[1] for s, t in ((31, 25.0), (32, 50.0))]
    opts = dict(n_walkers=16, max_steps=100, seed=9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", U.ConvergenceWarning)
        parallel = U.posteriors(cases, K_SYNTH, 10.0, SIGMA, workers=2, **opts)
        serial = U.posteriors(cases, K_SYNTH, 10.0, SIGMA, workers=1, **opts)
    assert len(parallel) == 2
    for a, b in zip(parallel, serial):
        assert np.array_equal(a.modes[0].samples, b.modes[0].samples)
    # the circles got different seeds: their chains differ even in shape-free quantities
    assert not np.array_equal(parallel[0].modes[0].chain[0, :, 0], parallel[1].modes[0].chain[0, :, 0])
    with pytest.raises(U.UncertaintyInputError, match="workers"):
        U.posteriors(cases, K_SYNTH, 10.0, SIGMA, workers=0)
