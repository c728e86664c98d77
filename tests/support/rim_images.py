"""Exactly area-sampled images of a thick plate's hole whose lit wall shows
between the rims (the moment detector's wall-model tests)."""

from __future__ import annotations

import numpy as np

from estimate import Circle, RimPair, project_circle

#: The camera (px): fx = fy = 1900 px, a 120 x 120 image.
K = np.array([[1900.0, 0, 60.0], [0, 1900.0, 60.0], [0, 0, 1]])

# A lit wall: the crescent between the back-rim arc and the front rim at a
# level of its own that grows towards the back rim (by 15 % across it, as
# rendered: the wall there sees more of the back light) and along v (by
# ~30 % across the hole), on a face that is not black. Levels in units of
# the light through the hole.
FACE, WALL, WALL_SLOPE_V = 0.03, 0.08, 0.0005


def rims_at(tilt_deg: float) -> tuple[Circle, RimPair]:
    """A 6 mm plate's hole (r = 12.5 mm, 864 mm away) at ``tilt_deg``: its front rim and the rims' images."""
    tilt = np.deg2rad(tilt_deg)
    front = Circle(np.array([0.0, 0.0, 864.0]), np.array([0.0, np.sin(tilt), -np.cos(tilt)]), 12.5)
    back = Circle(front.center - 6.0 * front.normal, front.normal, 12.5)
    return front, RimPair(project_circle(front, K), project_circle(back, K))


def lit_wall_image(rims: RimPair, n: int = 120, sub: int = 20) -> np.ndarray:
    """Supersampled over the front rim's bounding box (the face elsewhere)."""
    e = rims.front.to_ellipse()
    u0, u1 = int(e.cu - e.a - 2), int(e.cu + e.a + 3)
    v0, v1 = int(e.cv - e.a - 2), int(e.cv + e.a + 3)
    s = (np.arange(sub) + 0.5) / sub - 0.5
    v, u = np.mgrid[v0:v1, u0:u1]
    shape = v.shape + (sub, sub)
    uu = np.broadcast_to(u[..., None, None] + s[None, None, None, :], shape).ravel()
    vv = np.broadcast_to(v[..., None, None] + s[None, None, :, None], shape).ravel()
    h = np.column_stack([uu, vv, np.ones_like(uu)])
    f_front, f_back = (np.einsum("ij,jk,ik->i", h, c.matrix, h) for c in rims)
    # Across the crescent: from the front rim (0) to the back rim (1), by the
    # rims' normalised conic values (monotone across it).
    across = -f_front / np.maximum(-f_front + f_back, 1e-300)
    wall = WALL * (0.92 + 0.15 * across) + WALL_SLOPE_V * (vv - 60)
    val = np.where((f_front <= 0) & (f_back <= 0), 1.0, np.where(f_front <= 0, wall, FACE))
    img = np.full((n, n), FACE)
    img[v0:v1, u0:u1] = val.reshape(v.shape + (sub * sub,)).mean(axis=2)
    return img
