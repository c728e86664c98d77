"""estimate.forward.distortion against OpenCV (cv2.projectPoints; cv2.undistortPoints with
convergence criteria, which is what OpenCV 5 exposes of undistortPointsIter)."""

import cv2
import numpy as np
import pytest

from estimate import (
    InvalidInputError,
    distort_normalized,
    distort_pixels,
    radial_monotonic_limit,
    undistort_normalized,
    undistort_pixels,
)

K = np.array([[1900.0, 0.0, 321.3], [0.0, 1890.0, 238.7], [0.0, 0.0, 1.0]])
COEFFS = (-0.15, 0.08, 1e-3, -5e-4, 0.02)


def _grid(n=15, r=0.22):
    x, y = np.meshgrid(np.linspace(-r, r, n), np.linspace(-0.75 * r, 0.75 * r, n))
    return np.column_stack([x.ravel(), y.ravel()])


def test_distort_matches_cv2_project_points():
    xy = _grid()
    obj = np.column_stack([xy, np.ones(len(xy))]) * 864.0
    cv_uv, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), K, np.array(COEFFS))
    uv = distort_pixels(np.column_stack([xy, np.ones(len(xy))]) @ K.T[:, :2] / 1.0, K, COEFFS)
    # both are float64 evaluations of the same polynomial: agreement to 1e-9 px
    assert np.max(np.abs(uv - cv_uv[:, 0])) < 1e-9


def test_undistort_inverts_to_1e12_and_matches_cv2_iter():
    xy = _grid()
    xd = distort_normalized(xy, COEFFS)
    back = undistort_normalized(xd, COEFFS)
    assert np.max(np.abs(back - xy)) < 1e-12  # the documented tolerance
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)
    cv = cv2.undistortPoints(xd[:, None], np.eye(3), np.array(COEFFS), criteria=crit)[:, 0]
    # OpenCV's fixed-point iteration stops at its own criterion: agree to 1e-9
    assert np.max(np.abs(back - cv)) < 1e-9


def test_undistort_pixels_roundtrip():
    uv = np.array([[0.0, 0.0], [639.0, 479.0], [320.0, 240.0], [10.0, 470.0]])
    assert np.max(np.abs(distort_pixels(undistort_pixels(uv, K, COEFFS), K, COEFFS) - uv)) < 1e-8


def test_radial_monotonic_limit_closed_form():
    # r (1 + k1 r^2) has derivative 1 + 3 k1 r^2 = 0 at r = sqrt(-1 / (3 k1))
    assert radial_monotonic_limit((-0.5,)) == pytest.approx(np.sqrt(2 / 3), rel=1e-12)
    assert radial_monotonic_limit((0.1, 0.01)) == np.inf


def test_non_invertible_raises_typed_error():
    # k1 = -0.5 folds at r = 0.816 (distorted radius 0.544): a point beyond has no pre-image
    with pytest.raises(InvalidInputError):
        undistort_normalized([[0.6, 0.0]], (-0.5,))
    with pytest.raises(InvalidInputError, match="shape"):
        distort_normalized([1.0, 2.0, 3.0], COEFFS)
