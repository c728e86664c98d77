"""Synthetic circles with exact ground truth for the uncertainty tests and
bench (frames, units and conics: docs/conventions.md): an exactly projected
boundary (``estimate.project_circle``), points
drawn at random *arc length* along the image ellipse (even spacing in the
circle's own angle would leak the branch), isotropic Gaussian edge noise.
"""

from __future__ import annotations

import numpy as np

from estimate import Circle, Conic, plane_basis, project_circle

#: The synthetic camera (pixel-frame intrinsics, fx = fy = 1200 px).
K_SYNTH = np.array([[1200.0, 0.0, 640.0], [0.0, 1200.0, 480.0], [0.0, 0.0, 1.0]])


def random_circle(rng: np.random.Generator, tilt_deg: float, radius: float = 10.0, depth: tuple[float, float] = (250.0, 400.0),
                  off_axis_deg: float = 10.0) -> Circle:
    """A circle whose normal makes ``tilt_deg`` with the line of sight back to the
    camera, at a random azimuth, centre at random depth (mm) and off-axis angle
    (camera frame, mm)."""
    z = rng.uniform(*depth)
    off = np.deg2rad(rng.uniform(0, off_axis_deg))
    az = rng.uniform(0, 2 * np.pi)
    c = z * np.array([np.tan(off) * np.cos(az), np.tan(off) * np.sin(az), 1.0])
    los = -c / np.linalg.norm(c)
    u, v = plane_basis(los)
    t, phi = np.deg2rad(tilt_deg), rng.uniform(0, 2 * np.pi)
    n = np.cos(t) * los + np.sin(t) * (np.cos(phi) * u + np.sin(phi) * v)
    return Circle(c, n, radius)


def arc_points(conic: Conic, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` exact points (px) of the ellipse at uniformly random arc-length positions."""
    dense = conic.boundary_points(4096)
    seg = np.linalg.norm(np.diff(np.vstack([dense, dense[:1]]), axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    target = rng.uniform(0, s[-1], n)
    k = np.clip(np.searchsorted(s, target) - 1, 0, len(dense) - 1)
    frac = (target - s[k]) / seg[k]
    p0, p1 = dense[k], dense[(k + 1) % len(dense)]
    chord = p0 + frac[:, None] * (p1 - p0)
    # project the chord point back onto the ellipse along the conic's gradient (one Newton step is exact to ~1e-10 px)
    for _ in range(3):
        h = np.column_stack([chord, np.ones(n)])
        Qh = h @ conic.matrix
        val = np.einsum("ij,ij->i", h, Qh)
        g = 2 * Qh[:, :2]
        chord = chord - (val / np.einsum("ij,ij->i", g, g))[:, None] * g
    return chord


def synthetic_case(seed: int, tilt_deg: float, n_points: int = 80, sigma: float = 0.2,
                   radius: float = 10.0) -> tuple[Circle, np.ndarray, np.ndarray]:
    """(truth Circle, noisy points (n, 2), exact points (n, 2)) for one trial;
    ``sigma``: the edge noise (px) per coordinate."""
    rng = np.random.default_rng(seed)
    circle = random_circle(rng, tilt_deg, radius)
    exact = arc_points(project_circle(circle, K_SYNTH), n_points, rng)
    return circle, exact + rng.normal(0.0, sigma, exact.shape), exact
