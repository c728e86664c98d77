"""The forward model of the conic bundle: distortion, residuals at the truth."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

import calib
from calib import DistortionModel, default_camera, rodrigues, synthetic_views
from calib.bundle import BundleProblem
from calib.views import flatten_views
from estimate import distort_normalized, distort_pixels, distortion_jacobian, undistort_pixels

from tests.support.calib_sets import small_set


def test_distortion_matches_opencv_and_inverts():
    rng = np.random.default_rng(0)
    K = default_camera().K
    dist = np.array([-0.12, 0.05, 1e-3, -5e-4, 0.01])
    xy = rng.uniform(-0.35, 0.35, (500, 2))
    P = np.column_stack([xy, np.ones(len(xy))])
    ref = cv2.projectPoints(P, np.zeros(3), np.zeros(3), K, dist)[0].reshape(-1, 2)
    h = P @ K.T
    ours = distort_pixels(h[:, :2] / h[:, 2:], K, dist)
    assert np.max(np.abs(ours - ref)) < 1e-9
    assert np.max(np.abs(undistort_pixels(ours, K, dist) - h[:, :2] / h[:, 2:])) < 1e-9


def test_distortion_jacobian_matches_central_differences():
    # the bundle's distortion metric uses it; a wrong term would bias every edge's weight
    rng = np.random.default_rng(1)
    dist = np.array([-0.12, 0.05, 1e-3, -5e-4, 0.01])
    xy = rng.uniform(-0.35, 0.35, (200, 2))
    J = distortion_jacobian(xy, dist)
    h = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        fd = (distort_normalized(xy + e, dist) - distort_normalized(xy - e, dist)) / (2 * h)
        assert np.max(np.abs(J[:, :, k] - fd)) < 1e-8


def test_rodrigues_matches_opencv():
    r = np.array([[0.3, -1.2, 2.0], [0.0, 0.0, 0.0], [1e-13, 0, 0]])
    for ri, R in zip(r, rodrigues(r)):
        assert np.allclose(R, cv2.Rodrigues(ri)[0], atol=1e-14)


@pytest.mark.parametrize("thickness", [0.0, 6.0])
def test_residuals_vanish_at_the_truth_on_noise_free_edges(thickness):
    """Exact, distorted aperture boundaries sit on the model's aperture: the
    residuals at the true parameters are below 1e-6 px (the thick plate's
    back-rim arcs included)."""
    s = small_set(thickness)
    plate = s.plate
    views = synthetic_views(np.random.default_rng(1), plate, s.camera, s.rvecs, s.tvecs, sigma_px=0.0, points_per_rim=90)
    p = BundleProblem(flatten_views(views, plate), DistortionModel.parse("full"), thickness)
    x = p.pack(s.camera.K, s.camera.dist_coeffs, s.rvecs, s.tvecs)
    assert np.max(np.abs(p.signed_distances_px(x))) < 1e-6
    if thickness > 0:  # and ignoring the thickness misfits by far more than the noise
        thin = BundleProblem(flatten_views(views, plate), DistortionModel.parse("full"), 0.0)
        assert np.sqrt(np.mean(thin.signed_distances_px(x) ** 2)) > 0.3


def test_residual_is_the_distance_in_the_distorted_image():
    """A point moved by delta along the distorted edge's normal has residual
    delta (to 1 %): the distortion metric converts undistorted distances."""
    s = small_set(0.0)
    views = synthetic_views(np.random.default_rng(1), s.plate, s.camera, s.rvecs[:1], s.tvecs[:1], 0.0, 360)
    pts = views[0].holes[(0, 0)]
    tangent = np.roll(pts, -1, axis=0) - np.roll(pts, 1, axis=0)
    normal = np.column_stack([tangent[:, 1], -tangent[:, 0]]) / np.linalg.norm(tangent, axis=1)[:, None]
    centre = pts.mean(axis=0)
    normal *= np.sign(np.sum(normal * (pts - centre), axis=1))[:, None]  # outwards
    delta = 0.2
    moved = calib.View({(0, 0): pts + delta * normal, (0, 1): pts, (1, 0): pts, (1, 1): pts}, s.camera.image_size)
    p = BundleProblem(flatten_views([moved], s.plate), DistortionModel.parse("k1k2"), 0.0)
    x = p.pack(s.camera.K, s.camera.dist_coeffs, s.rvecs[:1], s.tvecs[:1])
    d = p.signed_distances_px(x)[: len(pts)]
    assert np.allclose(d, delta, rtol=0.01)
