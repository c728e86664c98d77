"""The forward model of a through-hole's visible aperture (estimate/aperture.py)."""

import numpy as np
import pytest

import estimate as E
from estimate import BACK_RIM, FRONT_RIM, ellipse_distance, rim_circles, visible_aperture
from estimate.thick.model import PoseChart, rim_conics, rim_signed_distance

from tests.support.two_rim import K, RADIUS_MM, THICKNESS_MM, hole

OBLIQUE = [hole(10, 0.3, 100, 400), hole(30, 2.0, 320, 240), hole(45, 4.0, 600, 60), hole(60, 5.5, 500, 300)]


def test_zero_thickness_is_the_front_ellipse():
    circle = OBLIQUE[1]
    ab = visible_aperture(circle, 0.0, K, n=300)
    e = ab.front_conic.to_ellipse()
    assert np.all(ab.labels == FRONT_RIM) and ab.corners.shape == (0, 2)
    assert np.max(np.abs(ellipse_distance(ab.points, ab.front_conic)[0])) < 1e-9
    assert ab.area_px2 == pytest.approx(np.pi * e.a * e.b, rel=1e-12)


@pytest.mark.parametrize("circle", OBLIQUE)
def test_corners_lie_on_both_rims(circle):
    ab = visible_aperture(circle, THICKNESS_MM, K)
    assert ab.corners.shape == (2, 2)
    for conic in (ab.front_conic, ab.back_conic):
        assert np.max(np.abs(ellipse_distance(ab.corners, conic)[0])) < 1e-9


@pytest.mark.parametrize("circle", OBLIQUE)
def test_points_lie_on_their_rim_and_inside_the_other(circle):
    ab = visible_aperture(circle, THICKNESS_MM, K, n=400)
    front = ab.labels == FRONT_RIM
    assert 0 < front.sum() < len(front)
    d_front = ellipse_distance(ab.points, ab.front_conic)[0]
    d_back = ellipse_distance(ab.points, ab.back_conic)[0]
    assert np.max(np.abs(d_front[front])) < 1e-9 and np.max(np.abs(d_back[~front])) < 1e-9
    assert np.all(d_back[front] < 1e-9) and np.all(d_front[~front] < 1e-9)
    # Evenly spaced in arc length: consecutive gaps agree except at the two corners.
    gaps = np.linalg.norm(np.diff(np.vstack([ab.points, ab.points[:1]]), axis=0), axis=1)
    assert np.sum(np.abs(gaps / np.median(gaps) - 1) > 0.02) <= 2


@pytest.mark.parametrize("circle", OBLIQUE[1:3])
def test_area_matches_supersampled_pixels(circle):
    ab = visible_aperture(circle, THICKNESS_MM, K, n=2000)
    h = 1 / 32  # sub-pixel grid step (px)
    lo, hi = ab.points.min(0) - 1, ab.points.max(0) + 1
    u, v = np.meshgrid(np.arange(lo[0], hi[0], h) + h / 2, np.arange(lo[1], hi[1], h) + h / 2)
    x = np.column_stack([u.ravel(), v.ravel()])
    inside = (ab.front_conic(x) <= 0) & (ab.back_conic(x) <= 0)
    perimeter = np.sum(np.linalg.norm(np.diff(np.vstack([ab.points, ab.points[:1]]), axis=0), axis=1))
    # Each grid cell the boundary crosses is mis-counted by at most h^2: |error| <= perimeter * h.
    assert abs(inside.sum() * h * h - ab.area_px2) <= perimeter * h
    # The polygon through 2000 boundary points is within its chord error (~L^3 / (12 R n^2)).
    x, y = ab.points.T
    shoelace = 0.5 * np.sum(x * np.roll(y, -1) - y * np.roll(x, -1))
    assert shoelace == pytest.approx(ab.area_px2, rel=1e-5)
    assert ab.area_px2 < np.pi * np.prod(ab.front_conic.to_ellipse()[2:4])


def test_face_on_on_axis_shows_the_back_rim_only():
    ab = visible_aperture(hole(0, 0.0, 320, 240), THICKNESS_MM, K)
    assert np.all(ab.labels == BACK_RIM) and ab.corners.shape == (0, 2)
    e = ab.back_conic.to_ellipse()  # a circle of radius r f / (Z + t)
    assert e.a == pytest.approx(RADIUS_MM * 1900 / (864 + THICKNESS_MM), rel=1e-12)


def test_no_overlap_raises():
    # tan(tilt) > 2 r / t = 4.17 on the axis: the back rim's image leaves the front's.
    with pytest.raises(E.DegenerateConicError):
        visible_aperture(hole(80, 0.0, 320, 240), THICKNESS_MM, K)


def test_bad_input_raises():
    with pytest.raises(E.InvalidInputError):
        visible_aperture(OBLIQUE[0], -1.0, K)
    with pytest.raises(E.InvalidInputError):
        visible_aperture(OBLIQUE[0], np.nan, K)
    with pytest.raises(E.InvalidInputError):
        visible_aperture(OBLIQUE[0], 6.0, K, n=4)


@pytest.mark.parametrize("circle", OBLIQUE)
def test_cone_model_matches_project_circle(circle):
    chart = PoseChart.at(circle.normal, THICKNESS_MM, True)
    Q, _ = rim_conics(chart.start(circle.center, THICKNESS_MM), chart, RADIUS_MM, np.linalg.inv(K))
    for Qi, rim in zip(Q, rim_circles(circle, THICKNESS_MM)):
        assert np.max(np.abs(E.Conic(Qi).matrix - E.project_circle(rim, K).matrix)) < 1e-12


@pytest.mark.parametrize("distance", ["sampson", "orthogonal"])
def test_analytic_jacobian_matches_finite_differences(distance):
    circle = OBLIQUE[2]
    chart = PoseChart.at(circle.normal, THICKNESS_MM, True)
    x0 = chart.start(circle.center, THICKNESS_MM)
    Kinv = np.linalg.inv(K)
    ab = visible_aperture(circle, THICKNESS_MM, K, n=60)
    pts = ab.points + np.random.default_rng(0).normal(0, 0.3, ab.points.shape)
    for rim in (0, 1):
        Q, dQ = rim_conics(x0, chart, RADIUS_MM, Kinv)
        _, J = rim_signed_distance(pts, Q[rim], dQ[rim], distance)
        steps = np.array([1e-3, 1e-3, 1e-3, 1e-4, 1e-4, 1e-3])  # mm, mm, mm, rad, rad, mm
        for k, h in enumerate(steps):
            dx = np.zeros(6)
            dx[k] = h
            plus = rim_signed_distance(pts, rim_conics(x0 + dx, chart, RADIUS_MM, Kinv)[0][rim], None, distance)[0]
            minus = rim_signed_distance(pts, rim_conics(x0 - dx, chart, RADIUS_MM, Kinv)[0][rim], None, distance)[0]
            fd = (plus - minus) / (2 * h)
            # Central differences: truncation ~ h^2 d3/6 and the conic's round-off
            # (~1e-12 px) / h both stay below 1e-6 of the derivative at these steps.
            assert np.max(np.abs(J[:, k] - fd)) <= 1e-6 * np.max(np.abs(fd)) + 1e-9
