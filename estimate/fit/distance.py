"""Exact orthogonal distance from points to an ellipse (Eberly's root finding).

In the ellipse's own frame (major axis along x), a point ``y = (y0, y1)``
with ``y0, y1 >= 0`` has its closest ellipse point ``x`` at

    x0 = a^2 y0 / (t + a^2),   x1 = b^2 y1 / (t + b^2),

where ``t > -b^2`` is the unique root of
``F(t) = (a y0 / (t + a^2))^2 + (b y1 / (t + b^2))^2 - 1`` (Eberly). We solve
for ``u = (t + b^2) / b^2`` (the distance to the pole, so that points near
the major axis keep full relative precision) with ``z0 = y0 / a``,
``z1 = y1 / b``, ``r0 = a^2 / b^2``:

    G(u) = (r0 z0 / (u + r0 - 1))^2 + (z1 / u)^2 - 1,   u in [z1, max(1, |(r0 z0, z1)|)].

``G`` is convex and decreasing there, so a Newton step from the left end of a
bracket never overshoots the root; each iteration combines it with a
geometric bisection (which halves ``log(hi / lo)``), so points anywhere
(near the axes, at the centre, far away) converge in a few tens of
iterations to machine precision. ``y1 = 0`` is solved in closed form.

References
----------
D. Eberly, "Distance from a point to an ellipse, an ellipsoid, or a
hyperellipsoid", Geometric Tools, 2013 (rev. 2020).
"""

from __future__ import annotations

import numpy as np

from ..errors import DegenerateConicError, InvalidInputError
from ..forward.conic import Conic, Ellipse
from ..validate import as_finite_array
from .foot_kernel import foot_points_compiled



def _as_ellipse(conic_or_ellipse) -> Ellipse:
    if isinstance(conic_or_ellipse, Conic):
        return conic_or_ellipse.to_ellipse()
    try:
        e = Ellipse(*(float(x) for x in conic_or_ellipse))
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"expected an estimate.Conic or (cu, cv, a, b, theta), got {type(conic_or_ellipse).__name__}"
        ) from exc
    if not np.all(np.isfinite(e)) or e.a <= 0 or e.b <= 0:
        raise DegenerateConicError(f"ellipse needs finite parameters and semi-axes > 0, got {e}")
    return e


def foot_points_local(y0: np.ndarray, y1: np.ndarray, a, b) -> tuple[np.ndarray, np.ndarray]:
    """Closest points (x0, x1) on the axis-aligned ellipse ``x0^2/a^2 + x1^2/b^2 = 1``
    to points (y0, y1), any signs and any order of ``a`` and ``b``; ``a`` and
    ``b`` are scalars or arrays broadcasting with the points (one ellipse per
    point, as for a stack of ellipses)."""
    shape = np.broadcast_shapes(np.shape(y0), np.shape(y1), np.shape(a), np.shape(b))
    # Compiled, point by point (:mod:`estimate.fit.foot_kernel`: the same
    # iteration; 0.4 ms of numpy overhead per call of the pose fits' ~15 000).
    x0, x1 = foot_points_compiled(y0, y1, a, b)
    return x0.reshape(shape), x1.reshape(shape)


def ellipse_distance(points, conic_or_ellipse) -> tuple[np.ndarray, np.ndarray]:
    """Exact signed orthogonal distance of points to an ellipse, and the foot points.

    Model: for the ellipse ``x(t) = c + R(theta) [a cos t, b sin t]``, the
    distance of a point ``p`` is ``d = min_t |p - x(t)|``, signed positive
    outside the ellipse and negative inside; the foot point is the minimising
    ``x(t*)``. Solved by Eberly's one-dimensional root finding (see the module
    docstring), accurate to a few ulps of the coordinates (1e-12 px for
    images up to 1e4 px), vectorised over the points.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Pixel points (u, v).
    conic_or_ellipse : Conic or Ellipse or sequence of 5 floats
        The ellipse: an :class:`estimate.Conic` that is a real ellipse, or
        ``(cu, cv, a, b, theta)`` (semi-axes in any order).

    Returns
    -------
    distances : ndarray, shape (N,)
        Signed orthogonal distances in pixels (> 0 outside).
    feet : ndarray, shape (N, 2)
        The closest ellipse point of each point.

    Raises
    ------
    InvalidInputError
        Points of the wrong shape or non-finite.
    DegenerateConicError
        The conic is not a real, non-degenerate ellipse.

    References
    ----------
    D. Eberly, "Distance from a point to an ellipse, an ellipsoid, or a
    hyperellipsoid", Geometric Tools, 2013.
    """
    p = as_finite_array(points, "points", (None, 2))
    e = _as_ellipse(conic_or_ellipse)
    c, s = np.cos(e.theta), np.sin(e.theta)
    du, dv = p[:, 0] - e.cu, p[:, 1] - e.cv
    y0, y1 = c * du + s * dv, -s * du + c * dv
    x0, x1 = foot_points_local(y0, y1, e.a, e.b)
    dist = np.hypot(y0 - x0, y1 - x1)
    outside = (y0 / e.a) ** 2 + (y1 / e.b) ** 2 > 1.0
    feet = np.column_stack([e.cu + c * x0 - s * x1, e.cv + s * x0 + c * x1])
    return np.where(outside, dist, -dist), feet
