"""Bad input to the solver raises a typed EstimateError, never NaN or a wrong answer."""

import numpy as np
import pytest

import estimate as E

K = np.array([[1000.0, 0.0, 320.0], [0.0, 1000.0, 240.0], [0.0, 0.0, 1.0]])
GOOD = E.Conic.from_ellipse(330.0, 250.0, 40.0, 30.0, 0.3)


@pytest.mark.parametrize(
    "coeffs, kind",
    [
        ((1.0, 0.0, -1.0, 0.0, 0.0, -100.0), "hyperbola"),
        ((1.0, 0.0, 0.0, 0.0, -1.0, 0.0), "parabola"),
        ((1.0, 0.0, 1.0, 0.0, 0.0, 100.0), "imaginary"),
        ((1.0, 0.0, -1.0, 0.0, 0.0, 0.0), "hyperbola"),  # line pair u = +-v
        ((1.0, 0.0, 1.0, -640.0, -480.0, 320.0**2 + 240.0**2), "degenerate"),  # a single point
    ],
)
def test_not_a_real_ellipse(coeffs, kind):
    conic = E.Conic.from_coefficients(*coeffs)
    assert not conic.is_ellipse
    assert kind in conic.describe()
    with pytest.raises(E.DegenerateConicError):
        E.circle_pose(conic, K, 5.0)
    with pytest.raises(E.DegenerateConicError):
        conic.to_ellipse()
    with pytest.raises(E.DegenerateConicError):
        E.sphere_center(conic, K, 5.0)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_conic(bad):
    Q = GOOD.matrix.copy()
    Q[0, 2] = Q[2, 0] = bad
    with pytest.raises(E.InvalidInputError):
        E.Conic(Q)
    with pytest.raises(E.InvalidInputError):
        E.circle_poses(Q[None], K, 5.0)


def test_non_symmetric_and_wrong_shape():
    Q = GOOD.matrix.copy()
    Q[0, 1] += 1e-3
    with pytest.raises(E.InvalidInputError, match="symmetric"):
        E.Conic(Q)
    with pytest.raises(E.InvalidInputError, match="shape"):
        E.Conic(np.eye(2))
    with pytest.raises(E.InvalidInputError):
        E.Conic(np.zeros((3, 3)))


@pytest.mark.parametrize(
    "Kbad",
    [
        np.zeros((3, 3)),
        np.array([[0.0, 0, 320], [0, 1000, 240], [0, 0, 1]]),
        np.array([[1000.0, 0, 320], [0, -1000, 240], [0, 0, 1]]),
        np.array([[1000.0, 0, 320], [5, 1000, 240], [0, 0, 1]]),
        np.array([[1000.0, 0, 320], [0, 1000, 240], [0, 0, 1]])[:2],
        np.array([[1000.0, 0, np.nan], [0, 1000, 240], [0, 0, 1]]),
    ],
)
def test_singular_or_malformed_K(Kbad):
    with pytest.raises(E.InvalidInputError):
        E.circle_pose(GOOD, Kbad, 5.0)


@pytest.mark.parametrize("radius", [0.0, -1.0, np.nan, np.inf])
def test_bad_radius(radius):
    with pytest.raises(E.InvalidInputError):
        E.circle_pose(GOOD, K, radius)
    with pytest.raises(E.InvalidInputError):
        E.sphere_center(GOOD, K, radius)


def test_bad_radius_array_shape():
    with pytest.raises(E.InvalidInputError):
        E.circle_poses(np.stack([GOOD.matrix] * 3), K, [1.0, 2.0])


def test_plane_through_the_centre_of_projection():
    # The circle's plane contains the origin: its image is a line segment.
    with pytest.raises(E.DegenerateConicError, match="centre of projection"):
        E.project_circle(E.Circle([0.0, 0.0, 500.0], [1.0, 0.0, 0.0], 10.0), K)
    # A conic that is (numerically) that segment: an ellipse of zero minor axis.
    thin = E.Conic.from_ellipse(320.0, 240.0, 50.0, 1e-12, 0.0)
    assert not thin.is_ellipse
    with pytest.raises(E.DegenerateConicError):
        E.circle_pose(thin, K, 10.0)


def test_circle_behind_or_across_the_camera():
    with pytest.raises(E.DegenerateConicError):
        E.project_circle(E.Circle([0.0, 0.0, 5.0], [0.0, 0.6, -0.8], 10.0), K)  # straddles z = 0


def test_two_views_h_zero_and_inconsistent():
    c1 = E.Circle([20.0, -10.0, 600.0], [0.3, 0.1, -1.0], 12.5)
    q1 = E.project_circle(c1, K)
    q2 = E.project_circle(E.Circle(c1.center - [0, 0, 100.0], c1.normal, 12.5), K)
    assert E.circle_pose_two_views(q1, q2, K, 100.0).radius == pytest.approx(12.5, rel=1e-9)
    with pytest.raises(E.InvalidInputError, match="non-zero"):
        E.circle_pose_two_views(q1, q2, K, 0.0)
    # an unrelated second circle: no common normal
    q_other = E.project_circle(E.Circle([-50.0, 30.0, 500.0], [-0.5, 0.4, -1.0], 12.5), K)
    with pytest.raises(E.NoAcceptableSolutionError):
        E.circle_pose_two_views(q1, q_other, K, 100.0)
    # same normal, but a lateral shift that no motion along z explains
    q_shift = E.project_circle(E.Circle(c1.center + [30.0, 0, -100.0], c1.normal, 12.5), K)
    with pytest.raises(E.NoAcceptableSolutionError, match="no radius explains"):
        E.circle_pose_two_views(q1, q_shift, K, 100.0)
    # the wrong direction of motion: the roots with s1 = s2 are negative
    with pytest.raises(E.NoAcceptableSolutionError):
        E.circle_pose_two_views(q1, q2, K, -100.0)


def test_select_coplanar_needs_two():
    pair = E.circle_pose(GOOD, K, 5.0)
    with pytest.raises(E.InsufficientDataError):
        E.select_coplanar([pair])


def test_sphere_camera_inside():
    with pytest.raises(E.DegenerateConicError):
        E.project_sphere(E.Sphere([0.0, 0.0, 5.0], 10.0), K)
