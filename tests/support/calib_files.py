"""A small calibration with one view and a covariance over the camera and the
view's pose, for the tests of calibration files."""

from __future__ import annotations

import numpy as np

import calib

#: The parameters of :func:`small_calibration`'s covariance.
NAMES = ["fx", "fy", "cx", "cy", "k1", "k2", "r0x", "r0y", "r0z", "t0x", "t0y", "t0z"]


def small_calibration(full_covariance: bool = True) -> calib.Calibration:
    """A calibration of a 320 x 240 camera from one view; its covariance
    over :data:`NAMES` is a random positive-definite one (``full_covariance``)
    or diagonal."""
    if full_covariance:
        A = np.random.default_rng(0).normal(size=(12, 12))
        cov = A @ A.T * 1e-4
    else:
        cov = np.diag(np.full(12, 1e-4))
    return calib.Calibration(
        K=np.array([[950.25, 0.0, 160.1], [0.0, 949.75, 119.3], [0.0, 0.0, 1.0]]),
        dist_coeffs=np.array([-0.121, 0.05, 0.0, 0.0, 0.0]), image_size=(320, 240),
        rvecs=np.array([[3.0, 0.1, -0.2]]), tvecs=np.array([[-90.0, 70.0, 800.0]]), model="k1k2",
        method="conics", parameter_names=list(NAMES), covariance=cov, per_view_rms_px=np.array([0.02]),
        rms_px=0.02, view_names=["v0"], view_groups=[0], residual_sigma_px=1.1)
