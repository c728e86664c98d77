"""Image conics: the 3x3 symmetric matrix of an ellipse in pixel coordinates.

Convention (``docs/conventions.md``): a conic ``Q`` is the real symmetric
matrix with ``[u v 1] Q [u v 1]^T = 0`` in pixels, stored with unit Frobenius
norm and with the sign that makes its value at the ellipse's centre negative
(so that ``Q[:2, :2]`` is positive definite for a real ellipse). Ellipse
parameters are the centre ``(cu, cv)``, semi-axes ``a >= b > 0`` and the
angle ``theta`` in ``[0, pi)`` of the major axis from +u towards +v.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import DegenerateConicError, InvalidInputError
from ..validate import as_finite_array, as_symmetric_3x3

#: An ellipse whose minor semi-axis is below this fraction of its distance
#: scale (1 px + |centre|) counts as degenerate: a line segment, the image of
#: a circle whose plane passes through the centre of projection.
DEGENERATE_RTOL = 1e-10


class Ellipse(NamedTuple):
    """Geometric ellipse parameters in pixels (centre, semi-axes a >= b, angle)."""

    cu: float
    cv: float
    a: float
    b: float
    theta: float


def normalize_conic_matrices(Q: np.ndarray) -> np.ndarray:
    """Scale a stack of conic matrices (..., 3, 3) to unit Frobenius norm and the
    sign convention: negative at the centre when the conic has one, otherwise
    ``trace(Q[:2, :2]) >= 0``."""
    Q = np.asarray(Q, dtype=np.float64)
    Q = Q / np.linalg.norm(Q, axis=(-2, -1), keepdims=True)
    _, f0, _, _ = conic_invariants(Q)
    trace2 = Q[..., 0, 0] + Q[..., 1, 1]
    with np.errstate(invalid="ignore"):
        sign = np.where(np.isfinite(f0) & (f0 != 0), -np.sign(f0), np.where(trace2 < 0, -1.0, 1.0))
    return Q * sign[..., None, None]


def conic_invariants(Q: np.ndarray):
    """Centre (..., 2), value at the centre f0, and the eigenvalues (mu_small,
    mu_large) of ``Q[:2, :2]`` of a stack of conics. Where ``Q[:2, :2]`` is
    singular the centre and f0 are NaN. A value ``|f0|`` below 64 eps times
    the magnitude of its terms is round-off (a point or line segment, not an
    ellipse): it is returned as exactly 0."""
    A2 = Q[..., :2, :2]
    det2 = A2[..., 0, 0] * A2[..., 1, 1] - A2[..., 0, 1] ** 2
    safe = np.where(det2 != 0, det2, np.nan)
    b2 = Q[..., :2, 2]
    cu = -(A2[..., 1, 1] * b2[..., 0] - A2[..., 0, 1] * b2[..., 1]) / safe
    cv = -(A2[..., 0, 0] * b2[..., 1] - A2[..., 0, 1] * b2[..., 0]) / safe
    f0 = Q[..., 2, 2] + b2[..., 0] * cu + b2[..., 1] * cv
    with np.errstate(invalid="ignore"):
        noise = 64 * np.finfo(float).eps * (np.abs(Q[..., 2, 2]) + np.abs(b2[..., 0] * cu) + np.abs(b2[..., 1] * cv))
        f0 = np.where(np.abs(f0) <= noise, 0.0, f0)
    half_tr = 0.5 * (A2[..., 0, 0] + A2[..., 1, 1])
    disc = np.sqrt(np.maximum(half_tr**2 - det2, 0.0))
    mu_large = half_tr + np.where(half_tr >= 0, disc, -disc)
    mu_small = det2 / np.where(mu_large != 0, mu_large, np.nan)
    return np.stack([cu, cv], -1), f0, mu_small, mu_large


def ellipse_mask(Q: np.ndarray) -> np.ndarray:
    """Boolean mask over a stack of normalised conics: True where ``Q`` is a real,
    non-degenerate ellipse (``Q[:2, :2]`` definite, value at the centre of the
    opposite sign, minor semi-axis not negligible; see :data:`DEGENERATE_RTOL`)."""
    centre, f0, mu_small, mu_large = conic_invariants(Q)
    with np.errstate(invalid="ignore", divide="ignore"):
        definite = (mu_small * mu_large > 0) & np.isfinite(f0)
        real = definite & (f0 * mu_large < 0)  # f0 == 0 (a point or segment) fails here
        b = np.sqrt(np.abs(f0 / mu_large))
        scale = 1.0 + np.linalg.norm(np.nan_to_num(centre), axis=-1)
        return real & (b > DEGENERATE_RTOL * scale)


def conic_matrix_from_ellipse(cu, cv, a, b, theta) -> np.ndarray:
    """Unnormalised conic matrix (..., 3, 3) of ellipses given by their parameters."""
    cu, cv, a, b, theta = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (cu, cv, a, b, theta)))
    c, s = np.cos(theta), np.sin(theta)
    # Q = T^-T diag(1/a^2, 1/b^2, -1) T^-1 with T the ellipse's frame (R | centre).
    ia2, ib2 = 1.0 / a**2, 1.0 / b**2
    A = c * c * ia2 + s * s * ib2
    B = c * s * (ia2 - ib2)
    C = s * s * ia2 + c * c * ib2
    D = -(A * cu + B * cv)
    E = -(B * cu + C * cv)
    F = A * cu * cu + 2 * B * cu * cv + C * cv * cv - 1.0
    return np.stack(
        [np.stack([A, B, D], -1), np.stack([B, C, E], -1), np.stack([D, E, F], -1)], -2
    )


def conic_values(Q: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Algebraic values ``[x 1] Q [x 1]^T`` (N,) of the conic matrix ``Q``
    (3, 3, as given: not normalised) at points (N, 2); no checks (inner loops)."""
    h = np.column_stack([points, np.ones(len(points))])
    return np.einsum("ij,jk,ik->i", h, Q, h)


@dataclass(frozen=True, eq=False)
class Conic:
    """A conic ``[u v 1] Q [u v 1]^T = 0`` in pixel coordinates.

    Build it with :meth:`from_matrix`, :meth:`from_ellipse` or
    :meth:`from_coefficients`; the stored :attr:`matrix` is normalised
    (unit Frobenius norm, negative at the centre). A ``Conic`` may be any
    conic; :attr:`is_ellipse` says whether it is a real, non-degenerate ellipse.
    """

    matrix: np.ndarray

    def __post_init__(self) -> None:
        Q = as_symmetric_3x3(self.matrix, "conic matrix")
        if Q.shape != (3, 3):
            raise InvalidInputError(f"conic matrix must have shape (3, 3), got {Q.shape}")
        Q = normalize_conic_matrices(Q)
        Q.setflags(write=False)
        object.__setattr__(self, "matrix", Q)

    # -- construction -------------------------------------------------------
    @classmethod
    def from_matrix(cls, Q) -> "Conic":
        """A conic from any non-zero multiple of its symmetric 3x3 matrix."""
        return cls(np.asarray(Q, dtype=np.float64))

    @classmethod
    def from_coefficients(cls, A, B, C, D, E, F) -> "Conic":
        """The conic ``A u^2 + B uv + C v^2 + D u + E v + F = 0`` (pixels)."""
        A, B, C, D, E, F = (float(x) for x in as_finite_array([A, B, C, D, E, F], "coefficients", (6,)))
        return cls(np.array([[A, B / 2, D / 2], [B / 2, C, E / 2], [D / 2, E / 2, F]]))

    @classmethod
    def from_ellipse(cls, cu: float, cv: float, a: float, b: float, theta: float) -> "Conic":
        """The ellipse with centre (cu, cv), semi-axes a, b (pixels), major-axis
        angle theta (radians from +u towards +v). ``a < b`` is accepted: the
        axes are then swapped by :meth:`to_ellipse`."""
        cu, cv, a, b, theta = (float(x) for x in as_finite_array([cu, cv, a, b, theta], "ellipse", (5,)))
        if a <= 0 or b <= 0:
            raise InvalidInputError(f"semi-axes must be > 0, got a = {a}, b = {b}")
        return cls(conic_matrix_from_ellipse(cu, cv, a, b, theta))

    # -- views ---------------------------------------------------------------
    @property
    def coefficients(self) -> tuple[float, float, float, float, float, float]:
        """(A, B, C, D, E, F) of ``A u^2 + B uv + C v^2 + D u + E v + F = 0``."""
        Q = self.matrix
        return (Q[0, 0], 2 * Q[0, 1], Q[1, 1], 2 * Q[0, 2], 2 * Q[1, 2], Q[2, 2])

    @property
    def is_ellipse(self) -> bool:
        """True for a real, non-degenerate ellipse."""
        cached = self.__dict__.get("_is_ellipse")
        if cached is None:
            # The matrix is read-only: computed once (the edge detectors ask
            # a coarse boundary for it a few thousand times per image).
            cached = bool(ellipse_mask(self.matrix))
            object.__setattr__(self, "_is_ellipse", cached)
        return cached

    def to_ellipse(self) -> Ellipse:
        """Centre, semi-axes (a >= b) and major-axis angle in [0, pi) (computed
        once: the matrix is read-only).

        Raises :class:`DegenerateConicError` unless :attr:`is_ellipse`.
        """
        cached = self.__dict__.get("_ellipse")
        if cached is not None:
            return cached
        if not self.is_ellipse:
            raise DegenerateConicError(f"conic is not a real ellipse: {self.describe()}")
        Q = self.matrix
        A2, b2 = Q[:2, :2], Q[:2, 2]
        centre = -np.linalg.solve(A2, b2)
        f0 = Q[2, 2] + b2 @ centre  # value at the centre, < 0
        mu, vec = np.linalg.eigh(A2)  # mu[0] <= mu[1]: the smaller one is the major axis
        a, b = np.sqrt(-f0 / mu[0]), np.sqrt(-f0 / mu[1])
        theta = float(np.arctan2(vec[1, 0], vec[0, 0]) % np.pi)
        if np.isclose(theta, np.pi, rtol=0, atol=1e-15):
            theta = 0.0
        e = Ellipse(float(centre[0]), float(centre[1]), float(a), float(b), theta)
        object.__setattr__(self, "_ellipse", e)
        return e

    def describe(self) -> str:
        """A short human-readable name of the conic's type."""
        centre, f0, mu_small, mu_large = conic_invariants(self.matrix)
        det2 = float(mu_small * mu_large) if np.isfinite(mu_small) else 0.0
        if abs(det2) <= 1e-15 * float(mu_large) ** 2 if np.isfinite(mu_large) else True:
            return "parabola (or parallel line pair): Q[:2, :2] is singular"
        if det2 < 0:
            return "hyperbola (or intersecting line pair)"
        if f0 * mu_large > 0:
            return "imaginary ellipse (no real points)"
        if not ellipse_mask(self.matrix):
            return "degenerate ellipse (a point or line segment: zero minor axis)"
        return "ellipse"

    # -- algebra ---------------------------------------------------------------
    def __call__(self, points) -> np.ndarray:
        """Algebraic value ``x^T Q x`` at pixel points (N, 2)."""
        p = as_finite_array(points, "points")
        h = np.concatenate([p, np.ones(p.shape[:-1] + (1,))], axis=-1)
        return np.einsum("...i,ij,...j->...", h, self.matrix, h)

    def transformed(self, H) -> "Conic":
        """The image of this conic under the homography ``x' = H x``."""
        H = as_finite_array(H, "H", (3, 3))
        Hinv = np.linalg.inv(H)
        return Conic(Hinv.T @ self.matrix @ Hinv)

    def sampson_distance(self, points) -> np.ndarray:
        """First-order geometric distance (pixels) of points (N, 2) to the conic."""
        p = as_finite_array(points, "points", (None, 2))
        h = np.column_stack([p, np.ones(len(p))])
        Qh = h @ self.matrix
        val = np.einsum("ij,ij->i", h, Qh)
        grad = 2 * Qh[:, :2]
        return val / np.linalg.norm(grad, axis=1)

    def boundary_points(self, n: int = 360) -> np.ndarray:
        """``n`` points (n, 2) evenly spaced in the ellipse's parametric angle."""
        e = self.to_ellipse()
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        c, s = np.cos(e.theta), np.sin(e.theta)
        x, y = e.a * np.cos(t), e.b * np.sin(t)
        return np.column_stack([e.cu + c * x - s * y, e.cv + s * x + c * y])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Conic) and np.array_equal(self.matrix, other.matrix)

    def __hash__(self) -> int:
        return hash(self.matrix.tobytes())

    def __repr__(self) -> str:
        if self.is_ellipse:
            e = self.to_ellipse()
            return f"Conic(ellipse cu={e.cu:.4f}, cv={e.cv:.4f}, a={e.a:.4f}, b={e.b:.4f}, theta={e.theta:.4f})"
        return f"Conic({self.describe()}, matrix={self.matrix.tolist()})"
