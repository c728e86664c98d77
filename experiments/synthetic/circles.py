"""Random circles and cameras for the solver's property tests."""

import numpy as np


def random_intrinsics(rng, skew=True):
    fx = rng.uniform(300, 3000)
    K = np.array([[fx, rng.uniform(-2, 2) if skew else 0.0, rng.uniform(200, 800)],
                  [0.0, fx * rng.uniform(0.9, 1.1), rng.uniform(150, 600)],
                  [0.0, 0.0, 1.0]])
    return K


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_circles(rng, n, tilt_max_deg=85.0, tilt_min_deg=0.0, fx=1000.0):
    """Circles in front of the camera: centre direction within ~35 degrees of the
    optical axis, distance 50-5000 mm, an image radius of 10-300 px for focal
    length ``fx``, and a normal tilted by tilt_min..tilt_max degrees from the
    line of sight (towards the camera). The depth's round-off grows as
    eps (fx / b)^2 with b the ellipse's minor semi-axis in px: a pixel-frame
    conic of a sub-pixel-thin ellipse carries only ~1e-9 relative information
    about its depth, whatever the solver (measured: 3e-9 at b = 0.26 px)."""
    d = unit(np.column_stack([rng.uniform(-0.7, 0.7, n), rng.uniform(-0.7, 0.7, n), np.ones(n)]))
    dist = rng.uniform(50, 5000, n)
    centers = d * dist[:, None]
    radii = np.exp(rng.uniform(np.log(10), np.log(300), n)) * dist / fx
    radii = np.minimum(radii, 0.3 * dist)
    tilt = np.deg2rad(rng.uniform(tilt_min_deg, tilt_max_deg, n))
    # a random direction perpendicular to the line of sight
    q = unit(np.cross(d, rng.normal(size=(n, 3))))
    normals = -np.cos(tilt)[:, None] * d + np.sin(tilt)[:, None] * q
    return centers, unit(normals), radii


def best_branch_errors(centers_est, normals_est, centers, normals):
    """Relative centre error and normal error (rad) of the better of the two branches."""
    dc = np.linalg.norm(centers_est - centers[:, None], axis=-1) / np.linalg.norm(centers, axis=-1)[:, None]
    dn = np.linalg.norm(normals_est - normals[:, None], axis=-1)
    b = np.argmin(dc + dn, axis=1)
    idx = np.arange(len(b))
    return dc[idx, b], dn[idx, b]
