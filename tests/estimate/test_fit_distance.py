"""Exact orthogonal distance to an ellipse (estimate.ellipse_distance)."""

import numpy as np
import pytest

from estimate import Conic, DegenerateConicError, InvalidInputError
from estimate import ellipse_distance
from tests.support.ellipses import ECCENTRIC, GENERIC


def _offset_points(e, t, d):
    """Points x(t) + d n(t): their exact signed distance is d when d > -b^2/a
    (the inward normal segment then stays short of the medial axis)."""
    cu, cv, a, b, th = e
    x, y = a * np.cos(t), b * np.sin(t)
    nx, ny = np.cos(t) / a, np.sin(t) / b
    nn = np.hypot(nx, ny)
    lx, ly = x + d * nx / nn, y + d * ny / nn
    c, s = np.cos(th), np.sin(th)
    return np.column_stack([cu + c * lx - s * ly, cv + s * lx + c * ly]), np.column_stack(
        [cu + c * x - s * y, cv + s * x + c * y]
    )


@pytest.mark.parametrize("e", [GENERIC, ECCENTRIC, (0.0, 0.0, 20.0, 20.0, 0.0)])
def test_distance_equals_constructed_offset(e):
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 2 * np.pi, 20000)
    t[:8] = np.arange(8) * np.pi / 4  # on the axes and diagonals
    rho_min = e[3] ** 2 / e[2]
    d = rng.uniform(-0.9 * rho_min, 50.0, t.size)
    d[:4] = 0.0
    pts, feet_true = _offset_points(e, t, d)
    dist, feet = ellipse_distance(pts, e)
    # 1e-12 px: coordinates up to ~600 px carry rounding of 600 * 2.2e-16 = 1.3e-13 px.
    np.testing.assert_allclose(dist, d, rtol=0, atol=1e-12)
    np.testing.assert_allclose(feet, feet_true, rtol=0, atol=1e-11)


def test_points_near_axes_and_centre():
    cu, cv, a, b, th = 0.0, 0.0, 30.0, 20.0, 0.0
    eps = np.array([0.0, 1e-300, 1e-100, 1e-14])  # |d distance / d y1| <= 1: the y1 = 0 value holds to 1e-14
    # Inside, near the major axis, beyond the evolute's cusp at x = (a^2 - b^2)/a = 16.67:
    # the foot is the vertex (a, 0); before it the foot leaves the axis.
    pts = np.column_stack([np.full(4, 20.0), eps])
    dist, _ = ellipse_distance(pts, (cu, cv, a, b, th))
    np.testing.assert_allclose(dist, -(a - 20.0), rtol=0, atol=1e-12)
    x0 = 5.0  # foot at x = a^2 x0 / (a^2 - b^2) = 9, y = b sqrt(1 - (9/30)^2)
    dist, feet = ellipse_distance(np.column_stack([np.full(4, x0), eps]), (cu, cv, a, b, th))
    want = -np.hypot(9.0 - x0, b * np.sqrt(1 - 0.09))
    np.testing.assert_allclose(dist, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(feet[:, 0], 9.0, rtol=0, atol=1e-11)
    # The centre: the nearest points are the co-vertices, at distance b.
    dist, feet = ellipse_distance([[0.0, 0.0]], (cu, cv, a, b, th))
    assert dist[0] == pytest.approx(-b, abs=1e-14)


def test_far_points_are_on_curve_and_normal():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1e4, 1e4, (5000, 2))
    dist, feet = ellipse_distance(pts, GENERIC)
    cu, cv, a, b, th = GENERIC
    c, s = np.cos(th), np.sin(th)
    du, dv = feet[:, 0] - cu, feet[:, 1] - cv
    x, y = c * du + s * dv, -s * du + c * dv
    np.testing.assert_allclose((x / a) ** 2 + (y / b) ** 2, 1.0, rtol=0, atol=1e-14)
    # p - foot is along the normal: its tangential component vanishes (relative 1e-13 of |d|).
    tx, ty = -a * y / b, b * x / a
    r = pts - feet
    tang = (r[:, 0] * (c * tx - s * ty) + r[:, 1] * (s * tx + c * ty)) / np.hypot(tx, ty)
    assert np.max(np.abs(tang) / np.abs(dist)) < 1e-12
    assert np.allclose(np.abs(dist), np.linalg.norm(r, axis=1), rtol=1e-14)


def test_conic_and_ellipse_inputs_agree():
    pts = np.random.default_rng(2).uniform(350, 450, (100, 2))
    d1, _ = ellipse_distance(pts, GENERIC)
    d2, _ = ellipse_distance(pts, Conic.from_ellipse(*GENERIC))
    np.testing.assert_allclose(d1, d2, rtol=0, atol=1e-11)


def test_distance_bad_input():
    with pytest.raises(InvalidInputError):
        ellipse_distance([[0.0, np.nan]], GENERIC)
    with pytest.raises(InvalidInputError):
        ellipse_distance(np.zeros((3, 3)), GENERIC)
    with pytest.raises(DegenerateConicError):
        ellipse_distance([[0.0, 0.0]], Conic.from_coefficients(1, 0, -1, 0, 0, -1))  # hyperbola
    with pytest.raises(DegenerateConicError):
        ellipse_distance([[0.0, 0.0]], (0, 0, 1.0, 0.0, 0))
