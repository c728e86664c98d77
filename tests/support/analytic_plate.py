"""An analytic (8 x 8 supersampled, noise-free) image of a tilted thin plate
of 2 x 3 holes, with each hole's exact circle (camera frame, mm)."""

from __future__ import annotations

import numpy as np

from estimate import Circle, project_circle

K = np.array([[1500.0, 0, 130.0], [0, 1500.0, 100.0], [0, 0, 1]])
RADIUS, PITCH, Z = 3.0, 10.0, 400.0


def plate_truth(tilt_deg=15.0):
    t = np.deg2rad(tilt_deg)
    R = np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])
    n = R @ np.array([0, 0, -1.0])  # faces the camera
    circles = {}
    for r in range(2):
        for c in range(3):
            p = R @ np.array([(c - 1) * PITCH, (0.5 - r) * PITCH, 0]) + (0, 0, Z)  # plate +y up: right-handed
            circles[(r, c)] = Circle(p, n, RADIUS)
    return circles


def render_analytic(circles, shape=(200, 260), ss=8, lo=0.05, hi=0.9):
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]]
    off = (np.arange(ss) + 0.5) / ss - 0.5
    cover = np.zeros(shape)
    for circ in circles.values():
        q = project_circle(circ, K)
        for dv in off:
            for du in off:
                pts = np.column_stack([(u + du).ravel(), (v + dv).ravel()])
                cover += (q(pts) < 0).reshape(shape)
    return lo + (hi - lo) * np.clip(cover / ss**2, 0, 1)
