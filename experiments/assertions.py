"""Assertion helpers that report a pose error in the paper's terms.

Table I of the paper gives a circle's orientation as the direction angles
alpha, beta, gamma of its normal with the x, y, z axes (degrees); Table II
its position x, y, z (mm). :func:`assert_pose_close` fails with those
deviations spelt out, so a failing CI test reads like the paper's tables.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np


@dataclass(frozen=True)
class PoseDeviation:
    """Estimated minus true pose: ``normal_deg`` (angle between the normals,
    sign-free), ``angles_deg`` (alpha, beta, gamma deviations),
    ``center_mm`` (distance) and ``xyz_mm`` (x, y, z deviations)."""

    normal_deg: float
    angles_deg: tuple[float, float, float]
    center_mm: float
    xyz_mm: tuple[float, float, float]

    def describe(self) -> str:
        """The deviation in the paper's terms (Tables I and II)."""
        a, b, g = self.angles_deg
        x, y, z = self.xyz_mm
        return (f"normal off by {self.normal_deg:.4g} deg (alpha {a:+.4g}, beta {b:+.4g}, gamma {g:+.4g} deg); "
                f"centre off by {self.center_mm:.4g} mm (x {x:+.4g}, y {y:+.4g}, z {z:+.4g} mm)")


def _parts(pose: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(pose, dict):
        return np.asarray(pose["center"], float), np.asarray(pose["normal"], float)
    return np.asarray(pose.center, float), np.asarray(pose.normal, float)


def direction_angles_deg(normal) -> np.ndarray:
    """alpha, beta, gamma (deg): the angles of a unit normal with x, y, z."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    return np.rad2deg(np.arccos(np.clip(n, -1.0, 1.0)))


def pose_deviation(estimated: Any, truth: Any) -> PoseDeviation:
    """Deviation of ``estimated`` from ``truth`` (anything with ``center`` and
    ``normal``, e.g. :class:`estimate.Circle`, or a dict with those keys). The
    estimated normal is first given the sign of the true one."""
    c_e, n_e = _parts(estimated)
    c_t, n_t = _parts(truth)
    n_e, n_t = n_e / np.linalg.norm(n_e), n_t / np.linalg.norm(n_t)
    if n_e @ n_t < 0:
        n_e = -n_e
    angle = float(np.rad2deg(np.arccos(np.clip(n_e @ n_t, -1.0, 1.0))))
    d_ang = direction_angles_deg(n_e) - direction_angles_deg(n_t)
    d = c_e - c_t
    return PoseDeviation(angle, tuple(float(v) for v in d_ang), float(np.linalg.norm(d)), tuple(float(v) for v in d))


def nearest_candidate(candidates: Sequence[Any], truth: Any) -> Any:
    """Of the candidate poses (e.g. both branches of ``circle_pose``), the one
    nearest ``truth`` (smallest normal angle, then centre distance)."""
    return min(candidates, key=lambda c: (round(pose_deviation(c, truth).normal_deg, 12),
                                          pose_deviation(c, truth).center_mm))


def assert_pose_close(estimated: Any, truth: Any, normal_deg: float = 0.1, center_mm: float = 0.1) -> PoseDeviation:
    """Assert that a pose is within ``normal_deg`` (angle between normals) and
    ``center_mm`` (centre distance) of the truth.

    ``estimated`` may be one pose or a tuple/list of candidate poses (the two
    branches of :func:`estimate.circle_pose`), of which the nearest is judged.
    Raises ``AssertionError`` whose message gives the deviations in the
    paper's terms: alpha/beta/gamma (deg) and x/y/z (mm). Returns the
    deviation when the assertion holds.
    """
    if normal_deg < 0 or center_mm < 0:
        raise ValueError(f"tolerances must be >= 0, got normal_deg={normal_deg}, center_mm={center_mm}")
    if isinstance(estimated, (tuple, list)):
        estimated = nearest_candidate(estimated, truth)
    dev = pose_deviation(estimated, truth)
    if not (dev.normal_deg <= normal_deg and dev.center_mm <= center_mm):
        raise AssertionError(f"pose not close (tolerance {normal_deg:g} deg, {center_mm:g} mm): {dev.describe()}")
    return dev
