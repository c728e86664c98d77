"""The posterior with a second view along the optical axis (Section III-B-2 of
Safaee-Rad et al. 1992): the branch is resolved and an unknown radius is
sampled; against the truth and against ``estimate.circle_pose_two_views``."""

import warnings

import numpy as np
import pytest

import estimate
import uncertainty as U
from tests.support.arcs import K_SYNTH, arc_points, random_circle

SIGMA = 0.2
H_MM = 80.0  # the camera moves 80 mm towards a circle 250-400 mm away: the image grows 25-45 %


def two_view_case(seed: int, tilt_deg: float, n_points: int = 80):
    """(truth Circle in view 1, noisy points of view 1, of view 2): view 2's
    camera is view 1's moved by H_MM along its own +z, so it sees the centre
    at c - H_MM e_z (``estimate.solve_two_views``' convention)."""
    rng = np.random.default_rng(seed)
    circle = random_circle(rng, tilt_deg)
    moved = estimate.Circle(circle.center - np.array([0.0, 0.0, H_MM]), circle.normal, circle.radius)
    pts = [arc_points(estimate.project_circle(c, K_SYNTH), n_points, rng) for c in (circle, moved)]
    return circle, *(p + rng.normal(0.0, SIGMA, p.shape) for p in pts)


@pytest.fixture(scope="module")
def case():
    return two_view_case(8, 40.0)


@pytest.fixture(scope="module")
def post(case):
    _, p1, p2 = case
    with warnings.catch_warnings():
        warnings.simplefilter("error", U.ConvergenceWarning)
        return U.posterior(p1, K_SYNTH, None, SIGMA, second_view=(p2, H_MM), seed=5)


def test_one_mode_with_the_radius_sampled(post):
    assert len(post.modes) == 1 and post.weights.tolist() == [1.0] and not post.merged
    mode = post.modes[0]
    assert mode.summary.names[-1] == "radius_mm" and "radius" in mode.param_names
    assert mode.convergence.converged and np.all(mode.convergence.ess > 500)


def test_posterior_within_3_sd_of_the_truth(case, post):
    circle, _, _ = case
    truth = np.append(U.pose_vector(circle.center, circle.normal), circle.radius)
    s = post.modes[0].summary
    z = (s.estimate - truth) / s.std
    assert np.all(np.abs(z) < 3), dict(zip(s.names, np.round(z, 2)))
    # the second view picks the true branch: the other closed-form normal is tens of sd away
    assert s.estimate[3:6] @ circle.normal > np.cos(np.deg2rad(1.0))


def test_agrees_with_the_closed_form_two_view_solution(case, post):
    _, p1, p2 = case
    conics = [estimate.fit_ellipse(p, method="geometric").conic for p in (p1, p2)]
    closed = estimate.circle_pose_two_views(*conics, K_SYNTH, H_MM)
    s = post.modes[0].summary
    cf = np.append(U.pose_vector(closed.center, closed.normal), closed.radius)
    # both estimate the same circle from the same points; at this tilt the closed form's error is of the
    # order of the posterior sd, so 3 sd bounds their difference unless one of them is wrong
    z = (s.estimate - cf) / s.std
    assert np.all(np.abs(z) < 3), dict(zip(s.names, np.round(z, 2)))


def test_second_view_input_errors(case):
    _, p1, p2 = case
    with pytest.raises(U.UncertaintyInputError, match="h must be finite and non-zero"):
        U.posterior(p1, K_SYNTH, None, SIGMA, second_view=(p2, 0.0))
    # a second view of another circle: no radius explains both views
    other = two_view_case(9, 20.0)[2]
    with pytest.raises(U.SolverError, match="two-view"):
        U.posterior(p1, K_SYNTH, None, SIGMA, second_view=(other, H_MM))
