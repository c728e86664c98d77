"""Bad input raises a typed UncertaintyError, never NaN."""

import numpy as np
import pytest

import uncertainty as U
from test_uncertainty_synth import K_SYNTH, synthetic_case


@pytest.fixture(scope="module")
def pts():
    return synthetic_case(4, 25.0, n_points=40)[1]


@pytest.mark.parametrize("method", [U.posterior, U.linear, U.monte_carlo])
def test_fewer_than_5_points(method, pts):
    with pytest.raises(U.UncertaintyInputError, match="at least 5"):
        method(pts[:4], K_SYNTH, 10.0, 0.2)


@pytest.mark.parametrize("sigma", [0.0, -0.1, np.nan])
@pytest.mark.parametrize("method", [U.posterior, U.linear, U.monte_carlo])
def test_sigma_not_positive(method, pts, sigma):
    with pytest.raises(U.UncertaintyError, match="sigma"):
        method(pts, K_SYNTH, 10.0, sigma)


@pytest.mark.parametrize("method", [U.posterior, U.linear, U.monte_carlo])
def test_non_finite_points(method, pts):
    bad = pts.copy()
    bad[3, 1] = np.inf
    with pytest.raises(U.UncertaintyInputError, match="NaN or infinite"):
        method(bad, K_SYNTH, 10.0, 0.2)


def test_branch_outside_the_prior(pts):
    # the circle is 250-400 mm away; a prior on depth of 10-100 mm excludes both branches
    with pytest.raises(U.PriorSupportError, match="outside the prior"):
        U.posterior(pts, K_SYNTH, 10.0, 0.2, prior=U.PosePrior(depth_mm=(10.0, 100.0)))


def test_radius_unknown_without_second_view(pts):
    with pytest.raises(U.UncertaintyInputError, match="second_view"):
        U.posterior(pts, K_SYNTH, None, 0.2)


def test_measurement_like_object_is_accepted(pts):
    class Measurement:
        edge_points_undistorted = pts

    a = U.linear(Measurement(), K_SYNTH, 10.0, 0.2)
    b = U.linear(pts, K_SYNTH, 10.0, 0.2)
    assert np.array_equal(a.modes[0].covariance, b.modes[0].covariance)


def test_collinear_points_raise_solver_error():
    line = np.column_stack([np.linspace(0, 100, 20), np.linspace(0, 50, 20)])
    with pytest.raises(U.UncertaintyError):
        U.linear(line, K_SYNTH, 10.0, 0.2)
