"""Near face-on: the merged mode (uncertainty.merge), the uniform-tilt prior
(uncertainty.priors), and the cheaper pieces the posterior's time rests on."""

import importlib
import warnings

import numpy as np
import pytest

import estimate
import uncertainty as U
from tests.support.arcs import K_SYNTH, pose_case, synthetic_case
from uncertainty.shapes import distances, foot_iterations_for, geometric_fit, shape_axes, shape_to_conic
from uncertainty.convergence import autocorr_time
from uncertainty import MERGED_BRANCH, mixture_indices
from uncertainty.model import PoseModel, View

SIGMA = 0.2
IDX = [0, 1, 2, 6, 7, 8]  # cx, cy, cz, alpha, beta, gamma
_post = importlib.import_module("uncertainty.posterior")


@pytest.fixture(scope="module")
def case1():
    return pose_case(11, 1.0, SIGMA)


@pytest.fixture(scope="module")
def post1(case1):
    with warnings.catch_warnings():
        warnings.simplefilter("error", U.ConvergenceWarning)
        return U.posterior(case1[1], K_SYNTH, 10.0, SIGMA, seed=3)


def test_face_on_modes_merge_into_the_one_reported_mode(case1, post1):
    circle, _, truth = case1
    assert post1.merged and post1.merged_mode is not None
    m = post1.nearest(circle.normal)
    assert m is post1.merged_mode and m.branch == MERGED_BRANCH and post1.reported == (m,)
    assert m.convergence.converged
    # 50/50: the union holds as many samples of each half (all of the smaller one)
    assert m.summary.n_samples == 2 * min(len(h.samples) for h in post1.modes)
    # the halves mirror each other, so the union is centred on the mirror plane: |mean phi1| << sd phi1
    assert abs(m.summary.extra["phi1_mean"]) < 0.2 * m.summary.extra["phi1_std"]
    # one mode around the line of sight: its mean normal is within 2 of its angular sd of the truth
    n_mean = m.summary.estimate[3:6] / np.linalg.norm(m.summary.estimate[3:6])
    err = np.arccos(np.clip(n_mean @ circle.normal, -1, 1))
    assert err < 2 * np.hypot(*np.sort(m.summary.std[6:9])[-2:])
    # the centre and angle intervals of the union hold the truth (1 deg tilt, one seed)
    assert np.all(m.summary.contains(truth)[IDX])


def test_far_from_face_on_the_modes_stay_apart():
    circle, pts, _ = synthetic_case(1, 30.0, n_points=80, sigma=SIGMA)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", U.ConvergenceWarning)
        post = U.posterior(pts, K_SYNTH, 10.0, SIGMA, seed=1, n_walkers=16, max_steps=300)
    assert not post.merged and post.merged_mode is None and post.reported == post.modes
    assert post.nearest(circle.normal).branch in (0, 1)


def test_merge_sd_zero_never_merges_and_bad_values_raise(case1):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", U.ConvergenceWarning)
        post = U.posterior(case1[1], K_SYNTH, 10.0, SIGMA, seed=3, n_walkers=16, max_steps=300, merge_sd=0.0)
    assert not post.merged and len(post.reported) == 2
    for bad in (-1.0, float("nan"), "three"):
        with pytest.raises(U.UncertaintyInputError):
            U.posterior(case1[1], K_SYNTH, 10.0, SIGMA, merge_sd=bad)


def test_mixture_indices_follow_the_weights():
    rng = np.random.default_rng(0)
    a, b = mixture_indices([1000, 1200], [0.5, 0.5], rng)
    assert (len(a), len(b)) == (1000, 1000) and len(np.unique(b)) == 1000
    a, b = mixture_indices([1000, 1200], [0.8, 0.2], rng)
    assert len(a) == 1000 and len(b) == 250


def _branch_models(pts, prior):
    e = geometric_fit(pts)
    poses = estimate.circle_poses(shape_to_conic(e)[None], K_SYNTH, 10.0)
    frame = _post._cone_frame(e, K_SYNTH, poses.normals[0, 0])
    models = [PoseModel([View(pts, K_SYNTH, np.zeros(3))], frame, prior, radius=10.0, sigma=SIGMA, half=h)
              for h in (1, -1)]
    thetas = [m.pack(poses.normals[0, b], poses.centers[0, b])[0] for b, m in enumerate(models)]
    return models, thetas


@pytest.mark.parametrize("normal", ["uniform_tilt", "isotropic"])
@pytest.mark.parametrize("tilt", [2.0, 30.0])
def test_both_branches_have_the_same_posterior_density(normal, tilt):
    """The reflection that swaps the branches leaves likelihood and prior invariant,
    so the two halves hold equal mass (the 50/50 of the merged mode)."""
    _, pts, _ = synthetic_case(4, tilt, n_points=80, sigma=SIGMA)
    (m0, m1), (t0, t1) = _branch_models(pts, U.PosePrior(normal=normal))
    assert t0[0] > 0 > t1[0]
    assert m0(t0[None])[0] == pytest.approx(m1(t1[None])[0], abs=1e-8)


def test_uniform_tilt_prior_is_the_isotropic_one_over_sin_tilt():
    _, pts, _ = synthetic_case(4, 3.0, n_points=80, sigma=SIGMA)
    (iso, _), (t0, _) = _branch_models(pts, U.PosePrior(normal="isotropic"))
    (uni, _), _ = _branch_models(pts, U.PosePrior())
    theta = t0 + np.array([[0.0, 0.0, 0, 0, 0], [0.01, 0.02, 0, 0, 0], [0.03, -0.04, 0, 0, 0]])
    n, c, _, _ = iso.unpack(theta)
    t = U.tilt(n, c)
    assert np.allclose(uni.log_prior(theta) - iso.log_prior(theta), -np.log(np.sin(t)), atol=1e-12)
    with pytest.raises(U.UncertaintyInputError):
        U.PosePrior(normal="flat")


def test_autocorr_time_equals_emcee_and_the_ar1_value():
    import emcee

    rng = np.random.default_rng(5)
    rho, n = 0.8, 4000
    x = np.empty((n, 16, 2))
    x[0] = rng.standard_normal((16, 2))
    for k in range(1, n):
        x[k] = rho * x[k - 1] + np.sqrt(1 - rho**2) * rng.standard_normal((16, 2))
    tau = autocorr_time(x)
    assert np.allclose(tau, emcee.autocorr.integrated_time(x, tol=0, quiet=True), rtol=1e-12)
    # AR(1): tau = (1 + rho) / (1 - rho) = 9
    assert np.allclose(tau, 9.0, rtol=0.1)


@pytest.mark.parametrize("tilt", [5.0, 20.0, 40.0, 60.0])
def test_fewer_foot_iterations_for_rounder_ellipses_lose_nothing(tilt):
    _, pts, exact = synthetic_case(2, tilt, n_points=80, sigma=SIGMA)
    e = geometric_fit(pts)
    far = exact + 5 * (pts - exact)  # points up to ~3 px off the curve
    a, b, _, _ = shape_axes(e)
    k = foot_iterations_for(float(b / a))
    assert np.max(np.abs(distances(far, e, iterations=k) - distances(far, e, iterations=8))) < 1e-6
