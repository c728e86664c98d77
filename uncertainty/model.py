"""The vectorised log-posterior density sampled by :func:`uncertainty.posterior`.

Parameters ``theta = (phi1, phi2, cx, cy, cz[, log_sigma][, radius])``:

* ``phi1, phi2`` (rad): the normal ``n = unit(tan(phi1) m + tan(phi2) w + d0)``
  in the closed-form cone's frame (``d0`` its axis towards the camera, ``m``
  the direction separating the two branches, ``w = d0 x m``); the two
  closed-form solutions are at ``phi2 = 0, phi1 = +-atan(l / n)`` (eq. 31);
* ``cx, cy, cz`` (mm): the centre, camera frame;
* ``log_sigma``: the edge noise (px), when not given;
* ``radius`` (mm): when unknown (two views).

Prior: :mod:`uncertainty.priors` (default uniform in the tilt from the line
of sight). Likelihood: each undistorted edge point's signed orthogonal distance ``d_i``
to the projected circle (the exact image ellipse ``Q = H^-T diag(1,1,-1)
H^-1``, ``H = K [r u, r v, c]``) is ``N(0, sigma^2)``, independent:
``log L = -sum d_i^2 / (2 sigma^2) - N log sigma - N log(2 pi) / 2``, summed
over views (view k sees the centre at ``c + offset_k``, same normal). Priors:
:mod:`uncertainty.priors`. Vectorised over walkers (emcee's ``vectorize=True``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .shapes import FOOT_ITERATIONS, conic_to_shape, distances
from .priors import PosePrior

_LOG2PI = float(np.log(2 * np.pi))


@dataclass(frozen=True)
class View:
    """Edge points (N, 2) seen with intrinsics K; the circle's centre in this
    view's frame is ``center + offset`` (mm)."""

    points: np.ndarray
    K: np.ndarray
    offset: np.ndarray


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product (W, 3) (np.cross's axis handling, and np.column_stack, cost more than
    the product itself at a few dozen walkers)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out[:, 0] = a1 * b2 - a2 * b1
    out[:, 1] = a2 * b0 - a0 * b2
    out[:, 2] = a0 * b1 - a1 * b0
    return out


def _bases(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = _cross(helper, n)
    u /= np.sqrt(np.einsum("wi,wi->w", u, u))[:, None]
    return u, _cross(n, u)


class PoseModel:
    """Callable log-posterior (W, D) -> (W,) for one mode (see module docstring).

    ``frame`` (3, 3) has columns (m, w, d0); ``half`` is +1 or -1 (restrict
    ``phi1`` to that sign) or 0 (no restriction); ``foot_iterations``: Newton
    steps of the point-to-ellipse distance (``estimate.shape_foot_iterations``).
    """

    def __init__(self, views: list[View], frame: np.ndarray, prior: PosePrior, *, radius: float | None,
                 sigma: float | None, half: int = 0, foot_iterations: int = FOOT_ITERATIONS):
        self.views, self.frame, self.prior = views, frame, prior
        self.foot_iterations = foot_iterations
        self.radius, self.sigma, self.half = radius, sigma, half
        names = ["phi1", "phi2", "cx", "cy", "cz"]
        if sigma is None:
            names.append("log_sigma")
        if radius is None:
            names.append("radius")
        self.names = tuple(names)
        self.ndim = len(names)
        self.n_points = sum(len(v.points) for v in views)

    # -- parameter maps ------------------------------------------------------
    def normals(self, theta: np.ndarray) -> np.ndarray:
        t = np.tan(theta[:, :2])
        v = t[:, :1] * self.frame[:, 0] + t[:, 1:2] * self.frame[:, 1] + self.frame[:, 2]
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    def angles_of(self, normals: np.ndarray) -> np.ndarray:
        """(phi1, phi2) (M, 2) of unit normals (M, 3) (inverse of :meth:`normals`)."""
        local = normals @ self.frame
        return np.arctan2(local[:, :2], local[:, 2:3])

    def unpack(self, theta: np.ndarray):
        """normals (W, 3), centres (W, 3), radii (W,), sigmas (W,)."""
        k = 5
        sig = np.full(len(theta), self.sigma) if self.sigma is not None else np.exp(theta[:, k])
        k += self.sigma is None
        rad = np.full(len(theta), self.radius) if self.radius is not None else theta[:, k]
        return self.normals(theta), theta[:, 2:5], rad, sig

    def pack(self, normals, centers, radius=None, sigma=None) -> np.ndarray:
        """Parameters (M, D) of normals and centres (M, 3) (or (3,)); ``sigma``
        and ``radius`` (scalars or (M,)) where they are sampled."""
        cols = [self.angles_of(np.atleast_2d(normals)), np.atleast_2d(centers)]
        m = len(cols[0])
        if self.sigma is None:
            cols.append(np.broadcast_to(np.log(sigma), (m,))[:, None])
        if self.radius is None:
            cols.append(np.broadcast_to(radius, (m,))[:, None])
        return np.concatenate(cols, axis=1)

    # -- densities -----------------------------------------------------------
    def log_prior(self, theta: np.ndarray, unpacked=None) -> np.ndarray:
        theta = np.atleast_2d(theta)
        p = self.prior
        phi = theta[:, :2]
        t2 = np.tan(phi) ** 2
        c = theta[:, 2:5]
        n, _, rad, sig = unpacked if unpacked is not None else self.unpack(theta)
        ok = (np.all(np.abs(phi) < 0.5 * np.pi, axis=1) & (t2.sum(axis=1) <= p.tan2_tilt)
              & (c[:, 2] >= p.depth_mm[0]) & (c[:, 2] <= p.depth_mm[1])
              & (c[:, 0] ** 2 + c[:, 1] ** 2 <= p.tan2_off_axis * c[:, 2] ** 2)
              & (np.einsum("wi,wi->w", n, c) < 0))
        if self.half:
            ok &= self.half * phi[:, 0] >= 0
        if self.sigma is None:
            ok &= (sig >= p.sigma_px[0]) & (sig <= p.sigma_px[1])
        if self.radius is None:
            ok &= (rad >= p.radius_mm[0]) & (rad <= p.radius_mm[1])
        lp = -1.5 * np.log1p(t2.sum(axis=1)) + np.log1p(t2).sum(axis=1)
        if p.normal == "uniform_tilt":
            # density 1 / sin(tilt) per solid angle, tilt from the line of sight -c / |c|: sin = |n x c| / |c|
            # (integrable at face-on; the floor only keeps a walker exactly on the axis finite)
            nxc = _cross(n, c)
            sin_t = np.sqrt(np.einsum("wi,wi->w", nxc, nxc) / np.einsum("wi,wi->w", c, c))
            lp = lp - np.log(np.maximum(sin_t, 1e-12))
        return np.where(ok, lp, -np.inf)

    @staticmethod
    def conics(n: np.ndarray, c: np.ndarray, rad: np.ndarray, view: View) -> np.ndarray:
        """Image conics (W, 3, 3) of circles (normals, centres (W, 3), radii (W,)) in ``view``."""
        u, v = _bases(n)
        # H = K [r u, r v, c]; Q = H^-T diag(1, 1, -1) H^-1 up to a positive factor (1 / det^2, which
        # the shape parameters do not see): the rows of adj(H) = det(H) H^-1 are the cross products
        # of H's columns, three row-wise products instead of a batched inverse and two products
        h0 = rad[:, None] * (u @ view.K.T)
        h1 = rad[:, None] * (v @ view.K.T)
        h2 = (c + view.offset) @ view.K.T
        r0, r1, r2 = _cross(h1, h2), _cross(h2, h0), _cross(h0, h1)
        return (r0[:, :, None] * r0[:, None, :] + r1[:, :, None] * r1[:, None, :]
                - r2[:, :, None] * r2[:, None, :])

    def residuals(self, theta: np.ndarray, unpacked=None) -> np.ndarray:
        """Signed orthogonal distances (W, N_total) of every view's points; NaN where no ellipse."""
        n, c, rad, _ = unpacked if unpacked is not None else self.unpack(np.atleast_2d(theta))
        out = []
        for view in self.views:
            Q = self.conics(n, c, rad, view)
            with np.errstate(all="ignore"):
                e, valid = conic_to_shape(Q)
                e = np.where(valid[:, None], e, np.nan)
                out.append(distances(view.points, e, iterations=self.foot_iterations))
        return np.concatenate(out, axis=1)

    def log_likelihood(self, theta: np.ndarray, unpacked=None) -> np.ndarray:
        theta = np.atleast_2d(theta)
        unpacked = unpacked if unpacked is not None else self.unpack(theta)
        sig = unpacked[3]
        d = self.residuals(theta, unpacked)
        ll = -0.5 * np.sum(d * d, axis=1) / sig**2 - self.n_points * (np.log(sig) + 0.5 * _LOG2PI)
        return np.where(np.isfinite(ll), ll, -np.inf)

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        theta = np.atleast_2d(theta)
        unpacked = self.unpack(theta)
        lp = self.log_prior(theta, unpacked)
        ok = np.isfinite(lp)
        if np.all(ok):
            return lp + self.log_likelihood(theta, unpacked)
        out = np.full(len(theta), -np.inf)
        if np.any(ok):
            out[ok] = lp[ok] + self.log_likelihood(theta[ok])
        return out
