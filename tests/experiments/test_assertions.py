"""assert_pose_close and pose_deviation against exact poses."""

from __future__ import annotations

import numpy as np
import pytest

import estimate
from experiments.assertions import assert_pose_close, direction_angles_deg, pose_deviation

K = np.array([[1600.0, 0, 320], [0, 1600.0, 240], [0, 0, 1]])


def test_exact_conic_passes_with_both_branches_given():
    truth = estimate.Circle([30.0, -20.0, 800.0], [0.0, -np.sin(0.5), -np.cos(0.5)], 12.5)
    candidates = estimate.circle_pose(estimate.project_circle(truth, K), K, 12.5)
    dev = assert_pose_close(candidates, truth, normal_deg=1e-6, center_mm=1e-6)
    assert dev.normal_deg < 1e-6


def test_failure_message_gives_alpha_beta_gamma_and_xyz():
    truth = estimate.Circle([0.0, 0.0, 500.0], [0.0, 0.0, -1.0], 10.0)
    tilted = estimate.Circle([1.0, -2.0, 503.0], [np.sin(np.deg2rad(2.0)), 0.0, -np.cos(np.deg2rad(2.0))], 10.0)
    with pytest.raises(AssertionError) as info:
        assert_pose_close(tilted, truth, normal_deg=0.5, center_mm=1.0)
    msg = str(info.value)
    assert "normal off by 2 deg (alpha -2, beta +0, gamma -2 deg)" in msg  # gamma: 178 vs 180 deg
    assert "centre off by 3.742 mm (x +1, y -2, z +3 mm)" in msg
    dev = pose_deviation(tilted, truth)
    assert dev.center_mm == pytest.approx(np.sqrt(14)) and dev.angles_deg[1] == pytest.approx(0.0, abs=1e-12)


def test_tolerances_are_inclusive_and_sign_free():
    truth = {"center": [0, 0, 100.0], "normal": [0, 0, -1.0]}
    flipped = {"center": [0, 0, 100.0], "normal": [0, 0, 1.0]}
    assert assert_pose_close(flipped, truth, normal_deg=0.0, center_mm=0.0).normal_deg == 0.0
    with pytest.raises(AssertionError):
        assert_pose_close({"center": [0, 0, 100.2], "normal": [0, 0, -1.0]}, truth, normal_deg=1, center_mm=0.1)


def test_direction_angles():
    np.testing.assert_allclose(direction_angles_deg([0, 0, 1]), [90, 90, 0])
    np.testing.assert_allclose(direction_angles_deg([1, 1, 0]), [45, 45, 90])
