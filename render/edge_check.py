"""Edge accuracy of the ground truth: where is the rendered edge, relative to
the truth boundary?

For a box pixel filter, a pixel's value is the area of the pixel covered by
the bright side. Locally the boundary is a straight line with unit outward
normal ``n = (cos phi, sin phi)``; the covered fraction of a pixel whose
centre lies at signed distance ``d`` outside the line is ``F(-d)``, with
``F`` the CDF of ``cos(phi) U + sin(phi) V`` for ``U, V ~ Uniform(-1/2, 1/2)``
(the trapezoidal law of the sum of two uniforms). ``F(0) = 1/2``: the 50 %
crossing of this model is exactly the boundary. The rendered boundary, offset
by ``delta`` along ``n``, gives ``c_i = F(delta - d_i)``; for each short
arc of the truth boundary the offset ``delta`` that makes the model's total
coverage equal the measured one is found by bisection (the sum is monotonic
in ``delta``). The offsets are the edge errors in pixels. Signed distances
are taken to the nearest vertex of the dense truth polyline along its
normal; the remaining second-order bias of the straight-edge model on a
boundary of curvature ``kappa`` (1/px) is the pixel average of the sagitta,
``-kappa E[t^2] / 2 = -kappa / 24`` px (``t`` the tangential coordinate in
the pixel, ``E[t^2] = 1/12`` at any angle), which is added back (measured on
an analytic disc of R = 12 px: -0.0035 px before, as predicted).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def _coverage(d: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """``F(d)``: fraction of a unit pixel with ``cos(phi) x + sin(phi) y <= d``."""
    w1 = np.maximum(np.abs(np.cos(phi)), np.abs(np.sin(phi)))
    w2 = np.minimum(np.abs(np.cos(phi)), np.abs(np.sin(phi)))
    s = d + 0.5 * (w1 + w2)
    w2s = np.maximum(w2, 1e-12)
    rise = s**2 / (2 * w1 * w2s)
    flat = (s - 0.5 * w2) / w1
    fall = 1 - (w1 + w2 - s) ** 2 / (2 * w1 * w2s)
    out = np.where(s <= w2, rise, np.where(s <= w1, flat, fall))
    out = np.where(w2 < 1e-9, np.clip(s / w1, 0, 1), out)
    return np.clip(np.where(s <= 0, 0.0, np.where(s >= w1 + w2, 1.0, out)), 0.0, 1.0)


def _curvature(boundary: np.ndarray) -> np.ndarray:
    """Unsigned curvature (1/px) at each vertex of a closed convex polyline,
    from the circle through it and its neighbours 8 vertices away."""
    a, b, c = np.roll(boundary, 8, axis=0), boundary, np.roll(boundary, -8, axis=0)
    ab, bc, ca = (np.linalg.norm(x, axis=1) for x in (b - a, c - b, a - c))
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    return 2.0 * cross / (ab * bc * ca)


def _outward_normals(boundary: np.ndarray) -> np.ndarray:
    t = np.roll(boundary, -1, axis=0) - np.roll(boundary, 1, axis=0)
    n = np.column_stack([t[:, 1], -t[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    outward = np.einsum("ij,ij->i", n, boundary - boundary.mean(axis=0)) > 0
    return np.where(outward[:, None], n, -n)


def edge_offsets_px(image: np.ndarray, boundary_px: np.ndarray, arc_px: float = 4.0,
                    band_px: float = 1.5) -> np.ndarray:
    """Offsets (px, positive outwards) of the rendered edge from the truth.

    Parameters
    ----------
    image : ndarray (H, W)
        Linear image normalised so the bright side is 1 and the dark side 0.
    boundary_px : ndarray (N, 2)
        Dense, ordered truth boundary (u, v) of a convex bright region.
    arc_px : float
        Length (px) of the arcs the boundary is split into (one offset each;
        an arc must hold several partly covered pixels for a unique offset).
    band_px : float
        Pixels whose centres lie within this distance of the boundary are used.

    Returns
    -------
    ndarray (n_arcs,)
        Edge offsets; NaN for arcs whose offset is not determined (no pixels,
        e.g. outside the image, or no partly covered pixel).
    """
    b = np.asarray(boundary_px, dtype=np.float64)
    perimeter = float(np.sum(np.linalg.norm(np.roll(b, -1, axis=0) - b, axis=1)))
    n_arcs = max(4, int(round(perimeter / arc_px)))
    normals = _outward_normals(b)
    H, W = image.shape
    lo = np.maximum(np.floor(b.min(axis=0) - 3).astype(int), 0)
    hi = np.minimum(np.ceil(b.max(axis=0) + 3).astype(int), [W - 1, H - 1])
    uu, vv = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
    p = np.column_stack([uu.ravel(), vv.ravel()]).astype(np.float64)
    _, k = cKDTree(b).query(p)
    d = np.einsum("ij,ij->i", normals[k], p - b[k])
    keep = np.abs(d) <= band_px
    p, k, d = p[keep], k[keep], d[keep]
    c = image[p[:, 1].astype(int), p[:, 0].astype(int)].astype(np.float64)
    phi = np.arctan2(normals[k, 1], normals[k, 0])
    arc = (k * n_arcs) // len(b)
    lo_d, hi_d = np.full(n_arcs, -1.0), np.full(n_arcs, 1.0)
    measured = np.bincount(arc, c, n_arcs)
    counts = np.bincount(arc, minlength=n_arcs)
    for _ in range(50):
        mid = 0.5 * (lo_d + hi_d)
        model = np.bincount(arc, _coverage(mid[arc] - d, phi), n_arcs)
        too_big = model > measured
        hi_d = np.where(too_big, mid, hi_d)
        lo_d = np.where(too_big, lo_d, mid)
    kappa_arc = np.bincount(arc, _curvature(b)[k], n_arcs) / np.maximum(counts, 1)
    out = 0.5 * (lo_d + hi_d) + kappa_arc / 24.0
    determined = (counts > 0) & (np.abs(out) < 0.99)
    return np.where(determined, out, np.nan)
