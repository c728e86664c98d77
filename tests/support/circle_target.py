"""A mixed-radius circles target (its TOML file) and its exact circles at a pose."""

from __future__ import annotations

import numpy as np

import estimate as E

CIRCLES_TOML = """
[target]
kind = "circles"
thickness_mm = 0.0
polarity = "bright"

[[target.circle]]
id = 1
x_mm = 0.0
y_mm = 0.0
radius_mm = 3.0

[[target.circle]]
id = 2
x_mm = 14.0
y_mm = 2.0
radius_mm = 2.0

[[target.circle]]
id = 3
x_mm = 4.0
y_mm = 11.0
radius_mm = 4.0

[[target.circle]]
id = 4
x_mm = 20.0
y_mm = 14.0
radius_mm = 2.5
"""


def target_pose(tilt_deg: float, turn_deg: float) -> np.ndarray:
    """The target-to-camera rotation: the target turned by ``turn_deg`` about its
    normal, seen from its front, tilted by ``tilt_deg`` about the camera's x axis."""
    a, b = np.deg2rad(tilt_deg), np.deg2rad(turn_deg)
    flip = np.diag([1.0, -1.0, -1.0])  # target +z towards the camera, seen from its front
    Rz = np.array([[np.cos(b), -np.sin(b), 0], [np.sin(b), np.cos(b), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    return Rx @ flip @ Rz


def analytic_circles(target: E.CircleTarget, tilt_deg: float, turn_deg: float, z: float = 400.0) -> tuple[dict, np.ndarray]:
    """Each circle of ``target`` in the camera frame (mm), its layout centre at
    depth ``z`` on the axis, and the rotation."""
    R = target_pose(tilt_deg, turn_deg)
    t = np.array([0.0, 0.0, z]) - R @ target.hole_centers().mean(0)
    return {k: E.Circle(R @ p + t, R[:, 2], r) for k, p, r in
            zip(target.labels, target.hole_centers(), target.hole_radii())}, R
