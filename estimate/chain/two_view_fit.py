"""A circle of unknown radius fitted to its edge points in two views along the optical axis.

The paper's Section III-B-2 solves the two views' conics in closed form
(:func:`estimate.solve_two_views`); this is the maximum-likelihood
refinement of that solution on the edge points of both views at once, with
the model the closed form assumes: one circle (centre ``c``, normal ``n``,
radius ``r``, view 1's camera frame) whose centre is ``c - h e_z`` in view 2
(eq. 43), so six parameters ``(c, alpha, beta, r)`` with
``n ~ n0 + alpha u + beta v`` (the chart of
:class:`estimate.thick.model.PoseChart`). On a plate of thickness ``t`` each
view sees the hole's visible aperture, bounded by arcs of its front rim
``(c, n, r)`` and its back rim ``(c - t n, n, r)`` (the two-rim model of
:mod:`estimate.thick.model`, here with the radius free): the fit then
returns the rims' radius, whereas an ellipse through the aperture returns
neither rim's.

The residuals are the points' signed orthogonal distances to their rim's
conic (:func:`estimate.thick.model.rim_signed_distance`), whitened by each
view's edge noise (:func:`estimate.chain.edge_noise.noise_whitening`); the
radius enters the rims' cones through ``|p|^2 - r^2`` only, so
``dC/dr = -2 r n n^T``. The points' rims are re-assigned between solves
until they settle (points within ``margin_px`` of an aperture corner are
dropped). Covariance ``(J^T J)^-1`` of the whitened problem: the Cramer-Rao
bound at the estimate for the points' noise; the stage's uncertainty enters
through ``d theta / d h`` (implicit function theorem:
:meth:`TwoViewFit.stage_jacobian`). Frames and units: ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..errors import DegenerateConicError, FitDidNotConvergeError, InsufficientDataError
from ..forward.conic import ellipse_mask
from ..forward.geometry import Circle
from ..thick.aperture import BACK_RIM, DROPPED, FRONT_RIM
from ..thick.model import CORNER_MARGIN_PX, PoseChart, rim_conics, rim_labels_at, rim_signed_distance
from ..validate import as_finite_array, as_intrinsics, nonnegative_scalar
from .edge_noise import noise_whitening

#: Fewest points per view.
MIN_VIEW_POINTS = 6
#: Rim re-assignments before giving up on their settling.
MAX_ASSIGNMENTS = 8
#: Names of the fit's parameters, in order.
TWO_VIEW_PARAMETERS = ("cx", "cy", "cz", "alpha", "beta", "r")


@dataclass(frozen=True, eq=False)
class TwoViewFit:
    """Result of :func:`fit_two_views`.

    Attributes
    ----------
    circle : Circle
        The front rim, radius included (view 1's camera frame, mm).
    back : Circle or None
        The back rim ``center - t normal`` on a thick plate.
    params, covariance : (6,), (6, 6)
        ``(cx, cy, cz [mm], alpha, beta [rad], r [mm])`` and their covariance
        from the edge noise.
    normal_basis : (2, 3)
        The directions of alpha and beta.
    whitened_jacobian : (M, 6)
        The whitened residuals' Jacobian at the solution (for the camera's
        and the stage's sensitivities).
    chi2 : float
        Whitened residual sum of squares (``M - 6`` expected).
    n_points : (int, int)
        Points used in each view.
    labels : (ndarray, ndarray)
        Each view's points' rims (:data:`estimate.FRONT_RIM`, ``BACK_RIM``, ``DROPPED``).
    h_mm, thickness_mm : float
    """

    circle: Circle
    back: Circle | None
    params: np.ndarray
    covariance: np.ndarray
    normal_basis: np.ndarray
    whitened_jacobian: np.ndarray
    chi2: float
    n_points: tuple[int, int]
    labels: tuple[np.ndarray, np.ndarray]
    h_mm: float
    thickness_mm: float
    stage_derivative: np.ndarray  # d(whitened residuals)/dh
    normal_basis_origin: np.ndarray  # the chart's n0
    whitening: tuple[np.ndarray, np.ndarray]  # each view's W over its kept points
    kept: tuple[np.ndarray, np.ndarray]  # each view's points used (not dropped at a corner)

    @property
    def radius_sd_mm(self) -> float:
        return float(np.sqrt(self.covariance[5, 5]))

    @property
    def chi2_per_dof(self) -> float:
        return self.chi2 / max(sum(self.n_points) - 6, 1)

    def stage_jacobian(self) -> np.ndarray:
        """``d params / d h`` (6,): how the solution moves per mm of stage error."""
        J = self.whitened_jacobian
        return -np.linalg.solve(J.T @ J, J.T @ self.stage_derivative)

    def residuals_at(self, points1, points2, K) -> np.ndarray:
        """The whitened residuals at this solution's parameters for other
        points (the same edges undistorted by another camera) and ``K``,
        with this fit's rims and noise: for :func:`estimate.implicit_camera_jacobian`."""
        Kinv = np.linalg.inv(as_intrinsics(K))
        chart = PoseChart.at(self.normal_basis_origin, self.thickness_mm, False)
        pts = [np.asarray(p, dtype=np.float64)[kp] for p, kp in zip((points1, points2), self.kept)]
        labels = [lab[kp] for lab, kp in zip(self.labels, self.kept)]
        return _Model(pts, labels, self.whitening, chart, (0.0, self.h_mm), Kinv)(self.params)[0]

    def center_normal_covariance(self, cov: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The centre's (3, 3, mm^2) and the unit normal's (3, 3, rad^2) blocks of ``cov``
        (default: the edge noise's)."""
        C = self.covariance if cov is None else cov
        B = self.normal_basis.T
        return C[:3, :3], B @ C[3:5, 3:5] @ B.T


class _Model:
    """Both views' whitened residuals and Jacobian at parameters x."""

    def __init__(self, pts, labels, Ws, chart, h, Kinv):
        self.pts, self.labels, self.Ws, self.chart, self.h, self.Kinv = pts, labels, Ws, chart, h, Kinv

    def view_distances(self, x, k):
        """Distances (N,) and their Jacobian (N, 6) of view k's points."""
        c = x[:3] - np.array([0.0, 0.0, self.h[k]])
        r = x[5]
        x5 = np.concatenate([c, x[3:5]])
        Q, dQ = rim_conics(x5, self.chart, r, self.Kinv)
        n_raw = self.chart.unpack(x5)[1]
        dQ_dr = -2.0 * r * self.Kinv.T @ np.outer(n_raw, n_raw) @ self.Kinv
        pts, lab = self.pts[k], self.labels[k]
        d = np.zeros(len(pts))
        J = np.zeros((len(pts), 6))
        for rim in (FRONT_RIM, BACK_RIM):
            sel = lab == rim
            if not np.any(sel):
                continue
            if not ellipse_mask(Q[rim] / np.linalg.norm(Q[rim])):
                raise DegenerateConicError("a rim's image is not an ellipse at this pose")
            dQ_all = np.concatenate([dQ[rim], dQ_dr[None]])
            d[sel], J[sel] = rim_signed_distance(pts[sel], Q[rim], dQ_all, "orthogonal")
        return d, J

    def __call__(self, x):
        es, Js = [], []
        for k in (0, 1):
            d, J = self.view_distances(x, k)
            es.append(self.Ws[k] @ d)
            Js.append(self.Ws[k] @ J)
        return np.concatenate(es), np.concatenate(Js)


def _kept_noise(sigma, gains, keep):
    return noise_whitening(sigma[keep], None if gains is None else gains[keep])


def fit_two_views(points1, points2, K, h_mm: float, start: Circle, thickness_mm: float = 0.0,
                  sigma1=1.0, sigma2=1.0, gains1=None, gains2=None,
                  margin_px: float = CORNER_MARGIN_PX) -> TwoViewFit:
    """The circle (radius free) that best explains both views' points.

    Parameters
    ----------
    points1, points2 : (N1, 2), (N2, 2) arrays
        Undistorted (pinhole) edge points of the same hole in view 1 and in
        view 2, taken after the camera moved by ``h_mm`` along its own +z axis.
    K : (3, 3) array
    h_mm : float
        The camera's displacement (mm).
    start : Circle
        Starting circle in view 1's frame, radius included (the closed form).
    thickness_mm : float
        The plate's thickness; 0 for a thin plate (one rim).
    sigma1, sigma2 : float or arrays
        Each view's points' sds (px); ``gains1``, ``gains2`` their common-mode gains.
    margin_px : float
        Points this close to an aperture corner are dropped.

    Raises
    ------
    InsufficientDataError, FitDidNotConvergeError
    """
    pts = [as_finite_array(points1, "points1", (None, 2)), as_finite_array(points2, "points2", (None, 2))]
    for k, p in enumerate(pts):
        if len(p) < MIN_VIEW_POINTS:
            raise InsufficientDataError(f"view {k + 1} has {len(p)} points; the two-view fit needs {MIN_VIEW_POINTS}")
    K = as_intrinsics(K)
    Kinv = np.linalg.inv(K)
    t = nonnegative_scalar(thickness_mm, "thickness_mm")
    h = (0.0, float(h_mm))
    sig = [np.broadcast_to(np.asarray(s, dtype=np.float64), (len(p),)) for s, p in zip((sigma1, sigma2), pts)]
    gains = [gains1, gains2]
    chart = PoseChart.at(start.normal, t, False)
    x = np.concatenate([start.center, [0.0, 0.0, start.radius]])
    labels = [np.full(len(p), FRONT_RIM, np.int8) for p in pts]
    settled = t == 0
    for attempt in range(MAX_ASSIGNMENTS):
        if t > 0:
            new = [rim_labels_at(np.concatenate([x[:3] - [0.0, 0.0, h[k]], x[3:5]]), chart, x[5], Kinv, pts[k],
                                 margin_px, "orthogonal") for k in (0, 1)]
            if attempt > 0 and all(np.array_equal(a, b) for a, b in zip(new, labels)):
                settled = True
                break
            labels = new
        keep = [lab != DROPPED for lab in labels]
        if any(int(np.sum(kp)) < MIN_VIEW_POINTS for kp in keep):
            raise InsufficientDataError("too few points left beside the aperture's corners")
        model = _Model([p[kp] for p, kp in zip(pts, keep)], [lab[kp] for lab, kp in zip(labels, keep)],
                       [_kept_noise(s, g, kp) for s, g, kp in zip(sig, gains, keep)], chart, h, Kinv)
        try:
            sol = least_squares(lambda v: model(v)[0], x, jac=lambda v: model(v)[1], method="lm", x_scale="jac",
                                xtol=1e-12, ftol=1e-12)
        except DegenerateConicError as exc:
            raise FitDidNotConvergeError(f"two-view fit left the ellipses: {exc}") from exc
        if not sol.success:
            raise FitDidNotConvergeError(f"two-view fit did not converge: {sol.message}")
        x = sol.x
        if settled:
            break
    if not settled:
        raise FitDidNotConvergeError(f"the points' rims did not settle in {MAX_ASSIGNMENTS} assignments")
    if x[5] <= 0 or x[2] <= 0:
        raise FitDidNotConvergeError(f"two-view fit ended at a radius {x[5]:.4g} mm, depth {x[2]:.4g} mm")
    e, J = model(x)
    cov = np.linalg.inv(J.T @ J)
    # d(residuals)/dh: view 2's centre is c - h e_z, so d/dh = -d/dc_z there
    de_dh = np.concatenate([np.zeros(model.Ws[0].shape[0]), -model.Ws[1] @ model.view_distances(x, 1)[1][:, 2]])
    c, n_raw, _ = chart.unpack(x[:5])
    n = n_raw / np.linalg.norm(n_raw)
    front = Circle(c, n, x[5])
    back = Circle(c - t * n, n, x[5]) if t > 0 else None
    return TwoViewFit(front, back, x.copy(), 0.5 * (cov + cov.T), np.stack([chart.u, chart.v]), J, float(e @ e),
                      (int(np.sum(keep[0])), int(np.sum(keep[1]))), tuple(labels), float(h_mm), t, de_dh,
                      chart.n0.copy(), tuple(model.Ws), tuple(keep))


__all__ = ["TwoViewFit", "fit_two_views", "TWO_VIEW_PARAMETERS", "MIN_VIEW_POINTS"]
