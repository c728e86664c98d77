"""The uncertainty tests' synthetic cases (experiments.synthetic) with their
truth as a pose vector."""

from __future__ import annotations

import numpy as np

import uncertainty as U
from estimate import Circle
from experiments.synthetic import K_SYNTH, arc_points, random_circle, synthetic_case

__all__ = ["K_SYNTH", "arc_points", "pose_case", "random_circle", "synthetic_case"]


def pose_case(seed: int, tilt_deg: float, sigma: float = 0.2, n_points: int = 80) -> tuple[Circle, np.ndarray, np.ndarray]:
    """(truth Circle, noisy points, truth pose vector) of :func:`synthetic_case`."""
    circle, pts, _ = synthetic_case(seed, tilt_deg, n_points=n_points, sigma=sigma)
    return circle, pts, U.pose_vector(circle.center, circle.normal)
