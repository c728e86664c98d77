"""Random circles and cameras with exact ground truth for the solver's
property tests and bench (camera frame, mm; intrinsics in px; see
docs/conventions.md)."""

from __future__ import annotations

import numpy as np


def random_intrinsics(rng: np.random.Generator, skew: bool = True) -> np.ndarray:
    """A random 3 x 3 intrinsic matrix: fx 300-3000 px, fy within 10 % of fx,
    principal point 200-800 / 150-600 px, a skew of up to 2 px when ``skew``."""
    fx = rng.uniform(300, 3000)
    K = np.array([[fx, rng.uniform(-2, 2) if skew else 0.0, rng.uniform(200, 800)],
                  [0.0, fx * rng.uniform(0.9, 1.1), rng.uniform(150, 600)],
                  [0.0, 0.0, 1.0]])
    return K


def unit_vectors(v: np.ndarray) -> np.ndarray:
    """``v`` scaled to unit length along its last axis."""
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_circles(rng: np.random.Generator, n: int, tilt_max_deg: float = 85.0, tilt_min_deg: float = 0.0,
                   fx: float = 1000.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circles in front of the camera: centre direction within ~35 degrees of the
    optical axis, distance 50-5000 mm, an image radius of 10-300 px for focal
    length ``fx``, and a normal tilted by tilt_min..tilt_max degrees from the
    line of sight (towards the camera). The depth's round-off grows as
    eps (fx / b)^2 with b the ellipse's minor semi-axis in px: a pixel-frame
    conic of a sub-pixel-thin ellipse carries only ~1e-9 relative information
    about its depth, whatever the solver (measured: 3e-9 at b = 0.26 px).
    Returns centres (n, 3) mm, unit normals (n, 3) and radii (n,) mm."""
    d = unit_vectors(np.column_stack([rng.uniform(-0.7, 0.7, n), rng.uniform(-0.7, 0.7, n), np.ones(n)]))
    dist = rng.uniform(50, 5000, n)
    centers = d * dist[:, None]
    radii = np.exp(rng.uniform(np.log(10), np.log(300), n)) * dist / fx
    radii = np.minimum(radii, 0.3 * dist)
    tilt = np.deg2rad(rng.uniform(tilt_min_deg, tilt_max_deg, n))
    # a random direction perpendicular to the line of sight
    q = unit_vectors(np.cross(d, rng.normal(size=(n, 3))))
    normals = -np.cos(tilt)[:, None] * d + np.sin(tilt)[:, None] * q
    return centers, unit_vectors(normals), radii


def best_branch_errors(centers_est: np.ndarray, normals_est: np.ndarray, centers: np.ndarray,
                       normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relative centre error and normal error (rad) of the better of the two branches
    (estimates (n, 2, 3) against truths (n, 3))."""
    dc = np.linalg.norm(centers_est - centers[:, None], axis=-1) / np.linalg.norm(centers, axis=-1)[:, None]
    dn = np.linalg.norm(normals_est - normals[:, None], axis=-1)
    b = np.argmin(dc + dn, axis=1)
    idx = np.arange(len(b))
    return dc[idx, b], dn[idx, b]
