"""Bundle adjustment over conics: the circle-aware refinement.

Model (Heikkila 2000, "Geometric camera calibration using circular control
points", IEEE PAMI 22(10), who fits the exact projected conic instead of a
point; here with Brown-Conrady distortion handled by undistorting the data).
For view v in pose group g (rotation R_g = Rodrigues(r_g), translation t_g,
known stage offset d_v) the front rim of hole h is the circle of radius r
centred at ``C = R_g (P_h + d_v) + t_g`` with normal ``N = R_g e_z``; its
image conic under the pinhole K is ``Q_h = estimate.project_circles(C, N, r, K)``
(exact). The back rim of a plate ``T`` mm thick is the coaxial circle at
``C - T N``; a ray passes through the (convex) hole iff it crosses both rims,
so the visible aperture is the intersection of the two ellipses' interiors and
each edge point lies on whichever rim bounds it there: its signed distance to
the aperture is ``max(d_front, d_back)`` (positive outside). This is the
two-rim model of the measuring chain (``estimate.thick``): the rim a point
belongs to is the one farther out.

Each edge point ``p`` (distorted pixels) is undistorted with the current
distortion estimate, ``q = K D^-1(K^-1 p)``, and its residual is its
first-order (Sampson) distance to the rim's conic, ``s = (hᵀ Q h) / (2 |G|)``
with ``h = (q, 1)`` and ``G = (Q h)_{1:2}`` (Sampson 1982; its bias is
``O(d^2 kappa)``, 1e-4 px for 0.05 px noise and a 40 px hole), converted to a
distance in the DISTORTED image, where the noise lives, by ``1 / m`` with
``m = |J_pix^-T n|``, J_pix the pixel Jacobian of the distortion map and n
the unit normal ``G / |G|``, and divided by the point's sigma.

The unknowns are the free camera parameters (``model.py``), optionally the
thickness, and 6 per pose group. The Jacobian is analytic
(:meth:`BundleProblem.jacobian`): the chain rule through the undistortion
(implicit: ``J_D du = dn - dD/dk dk``), the Sampson distance, the metric
(with the distortion Jacobian's own directional derivative) and the conics,
whose derivatives are analytic in K (``dQ = -K^-T dKᵀ Q - Q dK K^-1``) and
central differences in the pose and thickness (3 x 3 per hole, all pose
groups perturbed at once: 12 conic evaluations of every hole per
Jacobian). Each point depends on the camera and on its own group's pose
only, and the Jacobian is built from those (M, n_camera + 6) blocks. The
solver is Levenberg-Marquardt on the normal equations (``levenberg.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

import estimate
from estimate import distortion_jacobian, pixels_to_normalized, undistort_normalized

from .blocks import BlockStructure, normal_equations
from .errors import CalibDidNotConvergeError
from .levenberg import LeastSquaresResult, levenberg_marquardt
from .model import DIST_NAMES, DistortionModel
from .rotation import rodrigues
from .views import ViewData
from .whiten import CommonModeWhitening

#: Residual (in sigmas) returned for every point when a trial step makes a
#: rim's image degenerate (the solver then rejects the step).
_PENALTY = 1e4

#: Central-difference steps of the conics in the pose: rotation (rad) and
#: translation (mm); their truncation error is ~1e-12 of the derivative and
#: round-off ~1e-10 (unit-norm conics).
POSE_STEP = (1e-6, 1e-4)
#: Central-difference step of the conics in the thickness (mm).
THICKNESS_STEP_MM = 1e-4


class PointModel(NamedTuple):
    """The per-point quantities of one evaluation (``BundleProblem.evaluate``):
    normalised distorted ``n`` and undistorted ``u`` coordinates, undistorted
    pixels ``q``, the active rim's conic ``Q`` (M, 3, 3) and whether it is the
    back rim, the Sampson distance ``s`` (undistorted px), the unit normal
    ``ghat`` and ``|G|``, the distortion Jacobian ``JD`` (M, 2, 2), the metric
    vector ``w`` (``J_pix^-T n``) and its norm ``m``, and the auxiliary
    ``z = J_D^-T Aᵀ n``."""

    n: np.ndarray
    u: np.ndarray
    q: np.ndarray
    Q: np.ndarray
    back: np.ndarray
    s: np.ndarray
    ghat: np.ndarray
    gnorm: np.ndarray
    JD: np.ndarray
    z: np.ndarray
    w: np.ndarray
    m: np.ndarray


def _solve2x2(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solutions (N, 2) of the 2x2 systems ``J x = b`` (Cramer's rule, vectorised)."""
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    return np.column_stack([J[:, 1, 1] * b[:, 0] - J[:, 0, 1] * b[:, 1], J[:, 0, 0] * b[:, 1] - J[:, 1, 0] * b[:, 0]]) / det[:, None]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products (M,) of (M, k) arrays (column by column: numpy's
    reductions over a length-2 or 3 axis are several times slower)."""
    out = a[:, 0] * b[:, 0]
    for i in range(1, a.shape[1]):
        out += a[:, i] * b[:, i]
    return out


def _matvec(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise products (M, i) of matrices (M, i, j) and vectors (M, j)."""
    return np.column_stack([_dot(M[:, i], v) for i in range(M.shape[1])])


def _inverse2x2(J: np.ndarray) -> np.ndarray:
    """Inverses (N, 2, 2) of 2x2 matrices (N, 2, 2)."""
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    inv = np.empty_like(J)
    inv[:, 0, 0], inv[:, 1, 1] = J[:, 1, 1] / det, J[:, 0, 0] / det
    inv[:, 0, 1], inv[:, 1, 0] = -J[:, 0, 1] / det, -J[:, 1, 0] / det
    return inv


def _sampson(q: np.ndarray, Q: np.ndarray):
    """Sampson distance (M,), unit normal (M, 2), ``|G|`` (M,) and ``Q h``
    (M, 3) of the points q (M, 2, px) to the conics Q (M, 3, 3)."""
    h = np.column_stack([q, np.ones(len(q))])
    Qh = _matvec(Q, h)
    f = _dot(h, Qh)
    gnorm = np.hypot(Qh[:, 0], Qh[:, 1])
    return f / (2 * gnorm), Qh[:, :2] / gnorm[:, None], gnorm


def _distortion_terms(u: np.ndarray, name: str) -> np.ndarray:
    """``dD/dk`` (M, 2) of the Brown-Conrady map at undistorted normalised
    points u for the coefficient ``name``."""
    x, y = u[:, 0], u[:, 1]
    r2 = x * x + y * y
    radial = {"k1": r2, "k2": r2 * r2, "k3": r2 * r2 * r2}
    if name in radial:
        return u * radial[name][:, None]
    if name == "p1":
        return np.column_stack([2 * x * y, r2 + 2 * y * y])
    return np.column_stack([r2 + 2 * x * x, 2 * x * y])


def _distortion_jacobian_derivative(u: np.ndarray, dist: np.ndarray, du: np.ndarray, dk: np.ndarray) -> np.ndarray:
    """Directional derivative (M, 2, 2) of the distortion Jacobian J_D(u; k)
    along (du (M, 2), dk (5,), OpenCV's order); exact (J_D is polynomial)."""
    k1, k2, p1, p2, k3 = dist
    e1, e2, f1, f2, e3 = dk
    x, y, dx, dy = u[:, 0], u[:, 1], du[:, 0], du[:, 1]
    r2 = x * x + y * y
    dr2 = 2 * (x * dx + y * dy)
    rho1 = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d radial / d r2
    rho2 = 2 * k2 + 6 * k3 * r2
    d_radial = r2 * (e1 + r2 * (e2 + r2 * e3)) + rho1 * dr2
    d_rho1 = e1 + r2 * (2 * e2 + 3 * e3 * r2) + rho2 * dr2
    dJ = np.empty((len(u), 2, 2))
    dJ[:, 0, 0] = d_radial + 4 * x * dx * rho1 + 2 * x * x * d_rho1 + 2 * f1 * y + 2 * p1 * dy + 6 * f2 * x + 6 * p2 * dx
    dJ[:, 0, 1] = 2 * (dx * y + x * dy) * rho1 + 2 * x * y * d_rho1 + 2 * f1 * x + 2 * p1 * dx + 2 * f2 * y + 2 * p2 * dy
    dJ[:, 1, 0] = dJ[:, 0, 1]
    dJ[:, 1, 1] = d_radial + 4 * y * dy * rho1 + 2 * y * y * d_rho1 + 6 * f1 * y + 6 * p1 * dy + 2 * f2 * x + 2 * p2 * dx
    return dJ


@dataclass
class BundleProblem:
    """The data and model of one bundle adjustment."""

    data: ViewData
    model: DistortionModel
    thickness_mm: float
    #: Generalised least squares for the holes' common-mode noise
    #: (:mod:`calib.whiten`); None: ordinary weighted least squares.
    whitening: CommonModeWhitening | None = None
    #: Estimate the plate's thickness too (one more unknown, after the
    #: camera's; ``thickness_mm`` is then its start value). Only points on
    #: back-rim arcs carry it.
    estimate_thickness: bool = False

    def __post_init__(self) -> None:
        self._cache: tuple[bytes, PointModel] | None = None

    @property
    def n_camera(self) -> int:
        """Unknowns before the poses: the camera's, then the thickness if estimated."""
        return self.model.n_camera + int(self.estimate_thickness)

    @property
    def n_params(self) -> int:
        return self.n_camera + 6 * self.data.n_groups

    def pack(self, K, dist, rvecs, tvecs) -> np.ndarray:
        thickness = [self.thickness_mm] if self.estimate_thickness else []
        return np.concatenate([self.model.pack(K, dist), thickness, np.column_stack([rvecs, tvecs]).ravel()])

    def thickness(self, x: np.ndarray) -> float:
        """The plate thickness (mm) at ``x``."""
        return float(x[self.model.n_camera]) if self.estimate_thickness else self.thickness_mm

    def unpack(self, x: np.ndarray):
        K, dist = self.model.unpack(x[: self.model.n_camera])
        poses = x[self.n_camera :].reshape(-1, 6)
        return K, dist, poses[:, :3], poses[:, 3:]

    @property
    def _thick(self) -> bool:
        return self.thickness_mm > 0 or self.estimate_thickness

    def _conics(self, K, rv, tv, T) -> tuple[np.ndarray, np.ndarray | None]:
        d = self.data
        group = d.view_group[d.hole_view]
        R = rodrigues(rv)[group]
        C = np.einsum("hij,hj->hi", R, d.hole_plate_xyz) + tv[group]
        N = R[:, :, 2]
        r = d.plate.hole_radius_mm
        Qf = estimate.project_circles(C, N, r, K)
        Qb = estimate.project_circles(C - T * N, N, r, K) if self._thick else None
        return Qf, Qb

    def rim_conics(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Front-rim (and back-rim, for a thick plate) conics (H, 3, 3), undistorted px."""
        K, _, rv, tv = self.unpack(x)
        return self._conics(K, rv, tv, self.thickness(x))

    def evaluate(self, x: np.ndarray) -> PointModel:
        """The per-point model at ``x`` (:class:`PointModel`; cached for the
        last ``x``)."""
        key = np.asarray(x, dtype=np.float64).tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        K, dist, _, _ = self.unpack(x)
        d = self.data
        A, Ainv = K[:2, :2], np.linalg.inv(K[:2, :2])
        Qf, Qb = self.rim_conics(x)
        n = pixels_to_normalized(d.points, K)
        u = undistort_normalized(n, dist)
        q = u @ A.T + K[:2, 2]
        Q = Qf[d.point_hole]
        s, ghat, gnorm = _sampson(q, Q)
        back = np.zeros(len(q), bool)
        if Qb is not None:
            Qbp = Qb[d.point_hole]
            sb, gb, nb = _sampson(q, Qbp)
            back = sb > s
            s, ghat, gnorm = np.where(back, sb, s), np.where(back[:, None], gb, ghat), np.where(back, nb, gnorm)
            Q = np.where(back[:, None, None], Qbp, Q)
        JD = distortion_jacobian(u, dist)
        z = _solve2x2(np.swapaxes(JD, 1, 2), ghat @ A)
        w = z @ Ainv
        pm = PointModel(n, u, q, Q, back, s, ghat, gnorm, JD, z, w, np.linalg.norm(w, axis=1))
        self._cache = (key, pm)
        return pm

    def signed_distances_px(self, x: np.ndarray) -> np.ndarray:
        """Signed distance (M,) of each edge point to its hole's visible aperture,
        in distorted pixels (positive outside)."""
        pm = self.evaluate(x)
        return pm.s / pm.m

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Weighted residuals (M,): signed distances divided by each point's
        sigma, whitened for the holes' common modes when ``whitening`` is set."""
        try:
            r = self.signed_distances_px(x) / self.data.point_sigma
            return r if self.whitening is None else self.whitening.apply(r)
        except (estimate.DegenerateConicError, estimate.InvalidInputError):
            # a trial step that makes a rim's image degenerate, or a distortion
            # that folds over inside the image (no unique undistortion)
            return np.full(len(self.data.points), _PENALTY)

    # -- the Jacobian --------------------------------------------------------
    def _pose_conic_derivatives(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """d(front, back conics)/d(pose component k) (6, H, 3, 3) of each hole
        with respect to its own group's pose, central differences (all groups
        at once; module docstring)."""
        K, _, rv, tv = self.unpack(x)
        T = self.thickness(x)
        dQf = np.empty((6,) + (len(self.data.hole_view), 3, 3))
        dQb = np.empty_like(dQf) if self._thick else None
        for k in range(6):
            step = POSE_STEP[k // 3]
            e = np.zeros((len(rv), 6))
            e[:, k] = step
            plus = self._conics(K, rv + e[:, :3], tv + e[:, 3:], T)
            minus = self._conics(K, rv - e[:, :3], tv - e[:, 3:], T)
            dQf[k] = (plus[0] - minus[0]) / (2 * step)
            if dQb is not None:
                dQb[k] = (plus[1] - minus[1]) / (2 * step)
        return dQf, dQb

    def jacobian_blocks(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The analytic derivatives of the weighted residuals (before
        whitening): (M, n_camera) with respect to the camera parameters (and
        the thickness) and (M, 6) with respect to each point's own group's
        pose (rx, ry, rz, tx, ty, tz); module docstring."""
        K, dist, _, _ = self.unpack(x)
        pm = self.evaluate(x)
        d = self.data
        A, Ainv, Kinv = K[:2, :2], np.linalg.inv(K[:2, :2]), np.linalg.inv(K)
        h = np.column_stack([pm.q, np.ones(len(pm.q))])
        Qh = _matvec(pm.Q, h)
        Q22 = pm.Q[:, :2, :2]
        ks = pm.s / pm.gnorm
        Q22g = _matvec(Q22, pm.ghat)
        JDinv = _inverse2x2(pm.JD)
        JDTinv = np.swapaxes(JDinv, 1, 2)
        what = pm.w / pm.m[:, None]
        scale = 1.0 / (pm.m * d.point_sigma)
        no_dk = np.zeros(5)

        def column(dq=None, dQh=None, dA=None, du=None, dk=no_dk) -> np.ndarray:
            # ds: the Sampson distance's change; dG: its gradient's (module docstring)
            ds = np.zeros(len(pm.s))
            dG = np.zeros((len(pm.s), 2))
            if dq is not None:
                ds += _dot(pm.ghat, dq) - ks * _dot(Q22g, dq)
                dG += _matvec(Q22, dq)
            if dQh is not None:
                ds += _dot(h, dQh) / (2 * pm.gnorm) - ks * _dot(pm.ghat, dQh[:, :2])
                dG += dQh[:, :2]
            dghat = (dG - pm.ghat * _dot(pm.ghat, dG)[:, None]) / pm.gnorm[:, None]
            # the metric m = |A^-T J_D^-T A^T n|: J_D^T z = A^T n, A^T w = z
            rhs = dghat @ A
            if dA is not None:
                rhs = rhs + pm.ghat @ dA
            if du is not None:
                dJD = _distortion_jacobian_derivative(pm.u, dist, du, dk)
                rhs = rhs - _matvec(np.swapaxes(dJD, 1, 2), pm.z)
            dz = _matvec(JDTinv, rhs)
            if dA is not None:
                dz = dz - pm.w @ dA
            dm = _dot(what, dz @ Ainv)
            return (ds - pm.s * dm / pm.m) * scale

        cols = []
        for name in self.model.intrinsic_names:
            dK = np.zeros((3, 3))
            dK[{"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2), "skew": (0, 1)}[name]] = 1.0
            dA, dc = dK[:2, :2], dK[:2, 2]
            dn = -(pm.n @ dA.T + dc) @ Ainv.T
            du = _matvec(JDinv, dn)
            dq = pm.u @ dA.T + dc + du @ A.T
            dKK = dK @ Kinv
            dQh = -Qh @ dKK - _matvec(pm.Q, h @ dKK.T)
            cols.append(column(dq, dQh, dA, du))
        for name in self.model.free_dist:
            dk = np.zeros(5)
            dk[DIST_NAMES.index(name)] = 1.0
            du = -_matvec(JDinv, _distortion_terms(pm.u, name))
            cols.append(column(du @ A.T, None, None, du, dk))
        K_, _, rv, tv = self.unpack(x)
        if self.estimate_thickness:
            T = self.thickness(x)
            dQb = (self._conics(K_, rv, tv, T + THICKNESS_STEP_MM)[1] - self._conics(K_, rv, tv, T - THICKNESS_STEP_MM)[1]) / (2 * THICKNESS_STEP_MM)
            dQh = np.where(pm.back[:, None], _matvec(dQb[d.point_hole], h), 0.0)
            cols.append(column(None, dQh))
        dQf, dQb = self._pose_conic_derivatives(x)
        pose = []
        for k in range(6):
            dQp = dQf[k][d.point_hole]
            if dQb is not None:
                dQp = np.where(pm.back[:, None, None], dQb[k][d.point_hole], dQp)
            pose.append(column(None, _matvec(dQp, h)))
        return np.column_stack(cols), np.column_stack(pose)

    def jacobian(self, x: np.ndarray, f0: np.ndarray | None = None) -> np.ndarray:
        """Dense Jacobian (M, n) of :meth:`residuals` (analytic; whitened
        with the residuals). ``f0`` is accepted for the solver's interface
        and not needed. Zeros where the camera at ``x`` is degenerate (the
        residuals are then the penalty and the solver rejects the point)."""
        try:
            Jc, Jp = self.jacobian_blocks(x)
        except (estimate.DegenerateConicError, estimate.InvalidInputError):
            return np.zeros((len(self.data.points), self.n_params))
        if self.whitening is not None:
            Jc, Jp = self.whitening.apply(Jc), self.whitening.apply(Jp)
        d = self.data
        J = np.zeros((len(d.points), self.n_params))
        J[:, : self.n_camera] = Jc
        g = d.view_group[d.point_view]
        J[np.arange(len(g))[:, None], self.n_camera + 6 * g[:, None] + np.arange(6)] = Jp
        return J

    @property
    def structure(self) -> BlockStructure:
        """The Jacobian's blocks: the camera's columns, each group's pose."""
        d = self.data
        return BlockStructure.of_bundle(self.n_camera, d.view_group[d.point_view], d.n_groups)


@dataclass
class BundleResult:
    """The optimum ``x``, its weighted residuals, the Jacobian there and the solver's report."""

    x: np.ndarray
    residuals: np.ndarray
    jacobian: np.ndarray
    nfev: int
    status: int
    message: str
    #: :func:`gauss_newton_promise` at ``x`` (the stationarity test).
    gauss_newton_promise: float = 0.0


#: Largest relative decrease of the cost that a Gauss-Newton step from a
#: reported optimum may still promise: at a true minimum ``J^T r = 0`` and
#: the promise is ~0 (1e-12 to 1e-9 on the test sets); the stuck solve of the
#: quick Section V-B job (Jacobian column of k2 wrong, every step rejected,
#: "xtol" at the start) promised 0.98.
STATIONARY_RTOL = 1e-4


def gauss_newton_promise(jacobian: np.ndarray, residuals: np.ndarray, structure: BlockStructure | None = None) -> float:
    """Relative cost decrease ``|P_J r|^2 / |r|^2`` a full Gauss-Newton step
    promises (P_J the projector onto J's column space): 0 where the gradient
    ``J^T r`` vanishes, 1 where the residuals could all be removed linearly.
    From the normal equations, column-scaled, with the directions below 1e-14
    of the largest eigenvalue left out (rank-deficient J)."""
    r2 = float(residuals @ residuals)
    if r2 == 0.0:
        return 0.0
    H, g = normal_equations(np.asarray(jacobian), residuals, structure)
    D = np.sqrt(np.diag(H))
    D[D == 0] = 1.0
    w, V = np.linalg.eigh(H / np.outer(D, D))
    keep = w > w[-1] * 1e-14
    c = V[:, keep].T @ (g / D)
    return float(np.sum(c**2 / w[keep]) / r2)


def _least_squares(problem: BundleProblem, x0: np.ndarray, free: np.ndarray, max_nfev: int) -> tuple[np.ndarray, LeastSquaresResult]:
    """LM over the parameters ``free`` (bool mask), the others held at ``x0``."""
    def fun(z):
        x = x0.copy()
        x[free] = z
        return problem.residuals(x)

    def jac(z):
        x = x0.copy()
        x[free] = z
        J = problem.jacobian(x)
        return J if free.all() else J[:, free]

    res = levenberg_marquardt(fun, jac, x0[free], max_nfev=max_nfev, structure=problem.structure.restrict(free))
    x = x0.copy()
    x[free] = res.x
    return x, res


def refine(problem: BundleProblem, x0: np.ndarray, max_nfev: int = 100) -> BundleResult:
    """Minimise the sum of squared weighted residuals from ``x0``.

    Levenberg-Marquardt (``levenberg.py``). Its termination tests
    (``ftol``/``xtol``) also fire when it rejects every step, returning
    ``x0`` as if converged; so the result is accepted only where it is
    stationary (:func:`gauss_newton_promise` below :data:`STATIONARY_RTOL`).
    When it is not, the solve is staged, as Tsai (1987) does in closed form
    before his nonlinear step: pose and intrinsics with the distortion held,
    then everything from there.

    Raises
    ------
    CalibDidNotConvergeError
        The solver gave up, ended on a degenerate camera, or ended (also
        after the staged retry) where a Gauss-Newton step still promised
        more than :data:`STATIONARY_RTOL` of the cost: never the start
        value reported as a calibration.
    """
    n = problem.n_params
    everything = np.ones(n, bool)
    x, res = _least_squares(problem, x0, everything, max_nfev)
    stages = ["all parameters"]
    nfev = int(res.nfev)
    promise = np.inf
    if res.status > 0 and not np.any(np.abs(res.fun) >= _PENALTY):
        promise = gauss_newton_promise(np.asarray(res.jac), res.fun, problem.structure)
    if not promise < STATIONARY_RTOL and problem.model.free_dist:
        held = everything.copy()
        held[len(problem.model.intrinsic_names) : problem.n_camera] = False
        xa, ra = _least_squares(problem, x0, held, max_nfev)
        x, res = _least_squares(problem, xa, everything, max_nfev)
        stages = ["all parameters (not stationary)", "distortion held", "all parameters"]
        nfev += int(ra.nfev) + int(res.nfev)
        promise = np.inf
        if res.status > 0 and not np.any(np.abs(res.fun) >= _PENALTY):
            promise = gauss_newton_promise(np.asarray(res.jac), res.fun, problem.structure)
    if res.status <= 0:
        raise CalibDidNotConvergeError(f"bundle adjustment failed: {res.message}")
    if np.any(np.abs(res.fun) >= _PENALTY):
        raise CalibDidNotConvergeError("bundle adjustment ended on a degenerate camera (a rim is not imaged as an ellipse)")
    if not promise < STATIONARY_RTOL:
        moved = "did not move from its start" if np.array_equal(x, x0) else "stopped short of a minimum"
        raise CalibDidNotConvergeError(
            f"bundle adjustment {moved} ({res.message}; stages: {', '.join(stages)}): a Gauss-Newton step still "
            f"promises {promise:.2g} of the cost (> {STATIONARY_RTOL:g}); the initial value may be too far off"
        )
    msg = str(res.message) + ("" if len(stages) == 1 else f" (staged: {', '.join(stages)})")
    return BundleResult(x, res.fun, np.asarray(res.jac), nfev, int(res.status), msg, float(promise))
