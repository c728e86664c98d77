"""A tiny exact rasteriser of back-lit plate holes (for the image-path tests):
each pixel's value is the fraction of its 6 x 6 sub-samples whose undistorted
position falls inside a hole's front-rim ellipse and, on a thick plate, its
back-rim ellipse too (the visible aperture; an unlit wall; box-filtered,
noise-free)."""

from __future__ import annotations

import numpy as np

import estimate
from estimate import distort_pixels, undistort_pixels
from calib import rodrigues


def raster_plate(plate, cam, rvec, tvec, sub: int = 6, dark: float = 0.05, bright: float = 0.9) -> np.ndarray:
    w, h = cam.image_size
    img = np.full((h, w), dark)
    R = rodrigues(rvec)[0]
    C = plate.hole_centers(plate.labels) @ R.T + tvec
    N = np.tile(R[:, 2], (len(C), 1))
    Q = estimate.project_circles(C, N, plate.hole_radius_mm, cam.K)
    T = float(plate.thickness_mm)
    Qb = estimate.project_circles(C - T * N, N, plate.hole_radius_mm, cam.K) if T > 0 else Q
    off = (np.arange(sub) + 0.5) / sub - 0.5
    for q, qb, c in zip(Q, Qb, C):
        e = estimate.Conic(q).to_ellipse()
        r = e.a * 1.15 + 3
        # the hole's bbox in the distorted image: distort the undistorted centre's neighbourhood
        cu, cv = distort_pixels(np.array([[e.cu, e.cv]]), cam.K, cam.dist_coeffs)[0]
        u0, u1 = int(max(cu - r, 0)), int(min(cu + r, w - 1))
        v0, v1 = int(max(cv - r, 0)), int(min(cv + r, h - 1))
        uu, vv = np.meshgrid(np.arange(u0, u1 + 1), np.arange(v0, v1 + 1))
        su = (uu[..., None, None] + off[None, None, :, None] + 0 * off[None, None, None, :]).ravel()
        sv = (vv[..., None, None] + 0 * off[None, None, :, None] + off[None, None, None, :]).ravel()
        p = undistort_pixels(np.column_stack([su, sv]), cam.K, cam.dist_coeffs)
        hval = np.column_stack([p, np.ones(len(p))])
        inside = (np.einsum("ni,ij,nj->n", hval, q, hval) <= 0) & (np.einsum("ni,ij,nj->n", hval, qb, hval) <= 0)
        frac = inside.reshape(uu.shape + (sub * sub,)).mean(axis=-1)
        img[v0 : v1 + 1, u0 : u1 + 1] = np.maximum(img[v0 : v1 + 1, u0 : u1 + 1], dark + (bright - dark) * frac)
    return img
