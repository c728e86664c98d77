"""The two-rim model of a through-hole's visible aperture: the rims' image
conics as functions of the pose (:func:`rim_conics` over a
:class:`PoseChart`), signed distances of edge points to them and their
derivatives (:func:`rim_signed_distance`, :func:`rim_residuals`), and the
split of the points between the rims (:func:`split_rims`);
:mod:`estimate.thick.pose` fits the pose with them.

With front-rim centre ``c``, unit normal ``n`` (facing the camera) and radius
``r`` the back rim is centred at ``b = c - t n``; a circle's image conic is
``Q = K^-T C(p, n) K^-1`` with the cone of its rays::

    C(p, n) = (n.p)^2 I - (n.p) (p n^T + n p^T) + (|p|^2 - r^2) n n^T,

negative inside and homogeneous of degree 2 in ``n`` (the unnormalised
normal may be used). The distance of a point to its rim is the signed
orthogonal distance (:func:`estimate.ellipse_distance`) or Sampson's; the
Jacobian is analytic: ``dd/dq = (x_f^T dQ/dq x_f) / |grad F(x_f)|`` at the
foot ``x_f`` (exact by the envelope theorem).
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np

from ..errors import DegenerateConicError, InvalidInputError
from ..forward.conic import Conic
from ..forward.geometry import plane_basis
from ..validate import as_finite_array, nonnegative_scalar
from .aperture import BACK_RIM, DROPPED, FRONT_RIM, aperture_arcs
from .distance_kernel import conic_distances, rim_conics_kernel

Distance = Literal["orthogonal", "sampson"]

#: Points closer than this to a corner are not assigned to a rim: there both
#: rims pass within a few noise sigmas and the assignment is a guess.
CORNER_MARGIN_PX = 0.3


# -- forward model: rim conics and their derivatives -------------------------------
def circle_cone(p: np.ndarray, n: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cone ``C(p, n)`` (3, 3) of a circle and its derivatives
    ``dC/dp_k`` and ``dC/dn_k`` (3, 3, 3), index k first."""
    E = np.eye(3)
    s = n @ p
    S = np.outer(p, n) + np.outer(n, p)
    nn = np.outer(n, n)
    m = p @ p - r * r
    C = s * s * E - s * S + m * nn
    en = E[:, :, None] * n[None, None, :] + n[None, :, None] * E[:, None, :]  # e_k n^T + n e_k^T
    ep = E[:, :, None] * p[None, None, :] + p[None, :, None] * E[:, None, :]  # e_k p^T + p e_k^T
    dC_dp = 2 * s * n[:, None, None] * E - n[:, None, None] * S - s * en + 2 * p[:, None, None] * nn
    dC_dn = 2 * s * p[:, None, None] * E - p[:, None, None] * S - s * ep + m * en
    return C, dC_dp, dC_dn


class PoseChart(NamedTuple):
    """Parameters ``(cx, cy, cz, alpha, beta[, t])``: normal ``n0 + alpha u + beta v``."""

    n0: np.ndarray
    u: np.ndarray
    v: np.ndarray
    thickness: float  # used when t is not a parameter
    estimate_t: bool

    @classmethod
    def at(cls, normal: np.ndarray, thickness: float, estimate_t: bool) -> "PoseChart":
        u, v = plane_basis(normal)
        return cls(np.asarray(normal, float), u, v, thickness, estimate_t)

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        n_raw = self.n0 + x[3] * self.u + x[4] * self.v
        return x[:3], n_raw, (x[5] if self.estimate_t else self.thickness)

    def start(self, center: np.ndarray, thickness: float) -> np.ndarray:
        return np.concatenate([center, [0.0, 0.0], [thickness] if self.estimate_t else []])


def rim_conics(x: np.ndarray, chart: PoseChart, radius: float, Kinv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unnormalised conics (2, 3, 3) of the front and back rim at parameters
    ``x`` and their derivatives (2, P, 3, 3): :func:`circle_cone` of the front
    rim ``c`` and the back rim ``c - t n / |n|``, the back's derivative in
    ``n`` through its centre too, mapped by ``Kinv^T . Kinv``; compiled
    (:func:`estimate.thick.distance_kernel.rim_conics_kernel`: 0.4 ms of small
    numpy arrays per evaluation of the pose fits otherwise)."""
    return rim_conics_kernel(np.asarray(x, dtype=np.float64), np.asarray(chart.n0, dtype=np.float64),
                             np.asarray(chart.u, dtype=np.float64), np.asarray(chart.v, dtype=np.float64),
                             float(chart.thickness), bool(chart.estimate_t), float(radius),
                             np.ascontiguousarray(Kinv, dtype=np.float64))


# -- distances ------------------------------------------------------------------------
def rim_signed_distance(points: np.ndarray, Q: np.ndarray, dQ: np.ndarray | None, distance: Distance):
    """Signed distances (M,) (> 0 outside) of points to the conic ``Q`` and their
    derivatives (M, P) for the conic derivatives ``dQ`` (P, 3, 3), compiled
    (:func:`estimate.thick.distance_kernel.conic_distances`). The orthogonal
    distance needs a real ellipse: :class:`DegenerateConicError` otherwise."""
    d, J, ok = conic_distances(points, Q, dQ, distance == "orthogonal")
    if not ok:
        raise DegenerateConicError("a rim's image is not an ellipse at this pose")
    return d, J


# -- splitting the boundary into its two rims ---------------------------------------
class RimSplit(NamedTuple):
    """Per-point rim labels (:data:`FRONT_RIM`, :data:`BACK_RIM`, or
    :data:`DROPPED` within the corner margin), the signed distances (N, 2)
    to the front and back rim (px, > 0 outside), the corners (k, 2), and
    how many points were dropped."""

    labels: np.ndarray
    distances: np.ndarray
    corners: np.ndarray
    n_dropped: int


def split_rims(
    points,
    front_conic: Conic,
    back_conic: Conic,
    corner_margin_px: float = CORNER_MARGIN_PX,
    distance: Distance = "orthogonal",
) -> RimSplit:
    """Assign edge points to the front-rim or the back-rim arc of an aperture.

    The aperture is ``{F_front <= 0} & {F_back <= 0}``, so its signed distance
    is ``max(d_front, d_back)`` (exactly inside; outside, except in the wedges
    beyond the corners): each point goes to the rim that attains the maximum.
    For a point inside both ellipses, as on a boundary with small noise, that
    is the nearer rim. Points within ``corner_margin_px`` of a corner are
    ambiguous and labelled :data:`DROPPED`.

    Parameters
    ----------
    points : (N, 2) array
        Undistorted pixel points.
    front_conic, back_conic : Conic
        Rim images at the current pose.
    corner_margin_px : float
        Radius around each corner in which points are dropped.
    distance : {"orthogonal", "sampson"}
        Exact orthogonal distance or Sampson's first-order approximation.
    """
    pts = as_finite_array(points, "points", (None, 2))
    margin = nonnegative_scalar(corner_margin_px, "corner_margin_px")
    check_distance(distance)
    d = np.column_stack(
        [rim_signed_distance(pts, conic.matrix, None, distance)[0] for conic in (front_conic, back_conic)]
    )
    if front_conic == back_conic:  # thickness 0: one ellipse, one rim
        return RimSplit(np.full(len(pts), FRONT_RIM, np.int8), d, np.empty((0, 2)), 0)
    corners = aperture_arcs(front_conic, back_conic)[2]
    labels = np.where(d[:, 0] >= d[:, 1], FRONT_RIM, BACK_RIM).astype(np.int8)
    if len(corners):
        near = np.min(np.linalg.norm(pts[:, None, :] - corners[None], axis=2), axis=1) < margin
        labels[near] = DROPPED
    return RimSplit(labels, d, corners, int(np.sum(labels == DROPPED)))


def check_distance(distance: str) -> None:
    if distance not in ("orthogonal", "sampson"):
        raise InvalidInputError(f"distance must be 'orthogonal' or 'sampson', got {distance!r}")


def rim_residuals(x, pts, labels, chart, radius, Kinv, distance):
    Q, dQ = rim_conics(x, chart, radius, Kinv)
    r = np.empty(len(pts))
    J = np.empty((len(pts), len(x)))
    for rim in (FRONT_RIM, BACK_RIM):
        sel = labels == rim
        if np.any(sel):
            # Sampson's distance is defined for any conic, so the LM may pass through poses
            # whose rim images are not ellipses; the exact distance needs an ellipse (else
            # rim_signed_distance raises).
            r[sel], J[sel] = rim_signed_distance(pts[sel], Q[rim], dQ[rim], distance)
    return r, J


def rim_labels_at(x, chart, radius, Kinv, pts, margin, distance) -> np.ndarray:
    Q, _ = rim_conics(x, chart, radius, Kinv)
    if chart.unpack(x)[2] == 0:
        return np.full(len(pts), FRONT_RIM, np.int8)
    return split_rims(pts, Conic(Q[0]), Conic(Q[1]), margin, distance).labels


__all__ = ["PoseChart", "RimSplit", "split_rims", "circle_cone", "rim_conics", "rim_signed_distance", "rim_residuals",
           "rim_labels_at", "check_distance", "CORNER_MARGIN_PX", "Distance"]
