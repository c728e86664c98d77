"""The posterior's proposals: a Laplace start and a fitted Student-t independence move.

Why: with differential-evolution moves alone the integrated autocorrelation
time of the pose is 13-17 steps (32 walkers, 5 parameters), so the rule
"chain longer than 50 tau" (:mod:`uncertainty.convergence`) asks for
750-900 steps, and at about 1 ms per log-probability call (numpy, one core)
that is the whole cost of a posterior. Away from the face-on fold the
posterior of the pose is close to Gaussian (the closed form is smooth in the
conic and the conic's likelihood is nearly Gaussian), so an *independence*
Metropolis-Hastings proposal drawn from a Student-t fitted to it is accepted
most of the time and decorrelates in about two steps (tau 1.7-2.7 steps at
5-70 deg tilt, acceptance 0.6-0.7; bench/bench_uncertainty_grid.py keeps
tau and steps per trial); the chain is then 100-200 steps long at the same
50 tau rule. Near face-on and with weak data (the modes touch) tau is 4-20:
the posterior is there a curved blob around the fold of the pose -> conic
map, where no single Gaussian fits it.

* :func:`laplace_covariance`: the Gauss-Newton covariance of the parameters
  at the closed-form pose, ``(J^T J / sigma^2 + C^-1)^-1`` with ``J`` the
  central-difference Jacobian of the orthogonal distances and ``C`` a weak
  diagonal regulariser (0.05 rad on the angles, 5 % of the depth on the
  centre) that only matters where the data do not fix a direction (the tilt
  exactly face-on, where it enters the conic quadratically);
* :class:`StudentT`: the multivariate t of a mean and a covariance (its
  heavier tails keep the importance ratio target / proposal bounded where the
  posterior has longer tails than its Gaussian fit);
* :class:`ConicProposal`: a Student-t in the image conic's coefficients,
  mapped to the pose by the closed form (short arcs, where the pose-space
  posterior is a curved ridge);
* :func:`mixture_move`: a mixture of such proposals as an
  ``emcee.moves.MHMove``, with the Metropolis-Hastings factor
  ``log g(x) - log g(x')`` of an independence sampler (Tierney 1994). It is
  valid for any target; how often it is accepted only sets the speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import emcee
import numpy as np
from scipy.special import gammaln, logsumexp

import estimate

from .shapes import shape_to_conic
from .model import PoseModel

#: Degrees of freedom of the independence proposal (tails heavier than the Gaussian fit).
PROPOSAL_DF = 6.0
#: Regulariser of the Laplace covariance: sd of the angles (rad) and of the centre (fraction of |c|).
ANGLE_CAP_RAD = 0.05
CENTRE_CAP_FRACTION = 0.05


def laplace_covariance(model: PoseModel, theta0: np.ndarray, sigma: float) -> np.ndarray:
    """Regularised Gauss-Newton covariance (D, D) of the parameters at ``theta0`` (D,).

    The log-sigma nuisance (when sampled) gets its large-N variance
    ``1 / (2 N)``, uncorrelated (its Fisher information decouples from the pose's).
    """
    D = model.ndim
    scale = max(1.0, float(np.linalg.norm(theta0[2:5])))
    h = np.where(np.arange(D) < 2, 1e-6, 1e-6 * scale)
    T = np.concatenate([theta0 + np.diag(h), theta0 - np.diag(h)])
    r = model.residuals(T)
    J = np.nan_to_num((r[:D] - r[D:]) / (2 * h[:, None])).T  # (N, D)
    cap = np.where(np.arange(D) < 2, ANGLE_CAP_RAD, CENTRE_CAP_FRACTION * scale)
    H = J.T @ J / sigma**2 + np.diag(1.0 / cap**2)
    if model.sigma is None:
        k = model.names.index("log_sigma")
        H[k, :] = H[:, k] = 0.0
        H[k, k] = 2.0 * model.n_points
    cov = np.linalg.inv(H)
    return 0.5 * (cov + cov.T)


@dataclass(frozen=True)
class StudentT:
    """Multivariate Student-t with ``df`` degrees of freedom, location ``mean``
    (D,) and scale matrix chosen so that its covariance is ``covariance`` (D, D)."""

    mean: np.ndarray
    covariance: np.ndarray
    df: float = PROPOSAL_DF

    @property
    def _chol(self) -> np.ndarray:
        # scale matrix S with cov = df / (df - 2) S
        return np.linalg.cholesky(self.covariance * (self.df - 2.0) / self.df)

    def sample(self, random, n: int) -> np.ndarray:
        """``n`` draws (n, D); ``random`` is a numpy RandomState or Generator."""
        D = len(self.mean)
        z = random.standard_normal((n, D)) @ self._chol.T
        w = random.chisquare(self.df, n) / self.df
        return self.mean + z / np.sqrt(w)[:, None]

    def log_density(self, x: np.ndarray) -> np.ndarray:
        """Log-density (M,) at points (M, D), normalised."""
        L = self._chol
        D = len(self.mean)
        y = np.linalg.solve(L, (np.atleast_2d(x) - self.mean).T)
        m = np.einsum("dm,dm->m", y, y)
        return (gammaln(0.5 * (self.df + D)) - gammaln(0.5 * self.df) - 0.5 * D * np.log(self.df * np.pi)
                - np.sum(np.log(np.diag(L))) - 0.5 * (self.df + D) * np.log1p(m / self.df))


def normalisation(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """T (3, 3) taking Hartley-normalised coordinates (centroid 0, RMS radius 1) to pixels, and its inverse."""
    m = points.mean(axis=0)
    s = float(np.sqrt(np.mean(np.sum((points - m) ** 2, axis=1))))
    T = np.array([[s, 0.0, m[0]], [0.0, s, m[1]], [0.0, 0.0, 1.0]])
    return T, np.linalg.inv(T)


def conic_coefficients(Q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """u = (A, B, C, D, E) (M, 5) of pixel conics Q (M, 3, 3) in the normalised frame ``T``, scaled to -1 there."""
    Qn = T.T @ Q @ T
    with np.errstate(divide="ignore", invalid="ignore"):
        Qn = Qn / -Qn[:, 2:3, 2:3]
    return np.stack([Qn[:, 0, 0], Qn[:, 0, 1], Qn[:, 1, 1], Qn[:, 0, 2], Qn[:, 1, 2]], axis=1)


def shape_coefficients(e: np.ndarray, T: np.ndarray) -> np.ndarray:
    """u (M, 5) of ellipses with shape parameters e (M, 5) (``estimate.fit.batched``)."""
    return conic_coefficients(shape_to_conic(e), T)


class ConicProposal:
    """Independence proposal drawn in the image conic's coefficients and mapped
    to the pose by the closed form.

    Why: the likelihood is a function of the image conic, and the orthogonal
    distances are nearly linear in the conic's coefficients (the algebraic
    residual is exactly linear in them; the gradient norm that turns it into
    a distance varies little over the posterior), so in those coefficients
    the posterior is close to Gaussian even where, in the pose, it is a long
    curved ridge: a short arc (the points fix the conic near the arc, not
    the ellipse's far side, and the poses along the family of ellipses that
    fit curve in depth and tilt together). Coefficients: the conic in
    Hartley-normalised image coordinates (centroid and RMS radius of the
    edge points), scaled to -1 at the centroid (inside every ellipse through
    the points), ``u = (A, B, C, D, E)`` of ``[[A, B, D], [B, C, E], [D, E, -1]]``.
    A draw of ``u`` from a Student-t fitted to the pilot's conics gives both
    closed-form poses; one is taken at random (so the chain moves between the
    two modes at every accepted draw; the modes are told apart afterwards,
    :mod:`uncertainty.mirror`). Its density in the sampled
    parameters is ``g(theta) = 1/2 g_u(u(theta)) |det du/dtheta|`` (the
    Jacobian by central differences of the pose -> conic map), times the
    density of the nuisance log-sigma (its own Student-t) when sampled. At
    the face-on fold the Jacobian vanishes and so does ``g``: this
    proposal is always mixed with the pose-space one (:func:`mixture_move`).
    Draws that are no ellipse, or whose closed form fails, are rejected.
    """

    def __init__(self, model: PoseModel, u: StudentT, nuisance: StudentT | None = None):
        self.model, self.u, self.nuisance = model, u, nuisance
        self.n_pose = 5
        self._T, self._T_inv = normalisation(model.views[0].points)

    @classmethod
    def from_fit(cls, model: PoseModel, e: np.ndarray, cov_e: np.ndarray, nuisance: StudentT | None = None,
                 df: float = PROPOSAL_DF) -> ConicProposal:
        """From the geometric fit's shape parameters ``e`` (5,) and their covariance (first order)."""
        T, _ = normalisation(model.views[0].points)
        h = 1e-7 * np.maximum(np.abs(e), 1e-3)
        E = np.concatenate([e[None], e + np.diag(h), e - np.diag(h)])
        u = shape_coefficients(E, T)
        J = ((u[1:6] - u[6:11]) / (2 * h[:, None])).T  # (5 du, 5 de)
        return cls(model, StudentT(u[0], J @ cov_e @ J.T, df), nuisance)

    @classmethod
    def from_samples(cls, model: PoseModel, samples: np.ndarray, df: float = PROPOSAL_DF) -> ConicProposal:
        """From posterior samples (M, D) (a pilot's): their conics' mean and covariance."""
        proposal = cls(model, StudentT(np.zeros(5), np.eye(5), df))
        u = proposal.coefficients(samples)
        nuisance = fitted(samples[:, 5:], df) if model.ndim > 5 else None
        return cls(model, fitted(u[np.all(np.isfinite(u), axis=1)], df), nuisance)

    def coefficients(self, theta: np.ndarray) -> np.ndarray:
        """u (M, 5) of the image conics of parameters ``theta`` (M, D)."""
        n, c, rad, _ = self.model.unpack(theta)
        return conic_coefficients(self.model.conics(n, c, rad, self.model.views[0]), self._T)

    def log_density(self, theta: np.ndarray) -> np.ndarray:
        theta = np.atleast_2d(theta)
        M, k = len(theta), self.n_pose
        # central differences: 1e-6 rad on the angles, 1e-6 |c| on the centre
        h = np.where(np.arange(k) < 2, 1e-6, 1e-6 * np.linalg.norm(theta[:, 2:5], axis=1, keepdims=True))  # (M, k)
        steps = np.concatenate([np.eye(k), -np.eye(k)])[None] * h[:, None, :]  # (M, 2k, k)
        T = np.repeat(theta[:, None], 2 * k, axis=1)
        T[:, :, :k] += steps
        U = self.coefficients(T.reshape(M * 2 * k, -1)).reshape(M, 2 * k, 5)
        J = (U[:, :k] - U[:, k:]) / (2 * h[:, :, None])  # (M, k: d theta_j, 5: du)
        with np.errstate(divide="ignore", invalid="ignore"):
            logdet = np.log(np.abs(np.linalg.det(J)))
            out = np.log(0.5) + self.u.log_density(self.coefficients(theta)) + logdet
        if self.nuisance is not None:
            out = out + self.nuisance.log_density(theta[:, k:])
        return np.where(np.isfinite(out), out, -np.inf)

    def sample(self, random, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Draws (n, D) and a mask of those that are poses (the rest are NaN)."""
        u = self.u.sample(random, n)
        Q = np.empty((n, 3, 3))
        Q[:, 0, 0], Q[:, 0, 1], Q[:, 1, 1], Q[:, 0, 2], Q[:, 1, 2] = u.T
        Q[:, 1, 0], Q[:, 2, 0], Q[:, 2, 1], Q[:, 2, 2] = Q[:, 0, 1], Q[:, 0, 2], Q[:, 1, 2], -1.0
        Q = self._T_inv.T @ Q @ self._T_inv
        model = self.model
        out = np.full((n, model.ndim), np.nan)
        A, B, C = Q[:, 0, 0], Q[:, 0, 1], Q[:, 1, 1]
        ok = (A * C - B * B > 0) & (A > 0)
        if model.ndim > self.n_pose:
            out[:, self.n_pose:] = self.nuisance.sample(random, n)
        if not np.any(ok):
            return out, ok
        try:
            poses = estimate.circle_poses(Q[ok] / np.linalg.norm(Q[ok], axis=(1, 2), keepdims=True),
                                          model.views[0].K, model.radius)
        except estimate.EstimateError:
            return out, np.zeros(n, dtype=bool)
        pick = random.randint(0, 2, int(ok.sum()))
        idx = np.arange(len(pick))
        out[ok, :2] = model.angles_of(poses.normals[idx, pick])
        out[ok, 2:5] = poses.centers[idx, pick]
        ok &= np.all(np.isfinite(out), axis=1)
        return out, ok


def independence_move(t: StudentT) -> emcee.moves.MHMove:
    """An emcee move proposing every walker independently from ``t`` (module docstring)."""
    return mixture_move([(1.0, t)])


def mixture_density(components):
    """log of the mixture density ``sum_k w_k g_k`` of ((w_k, proposal), ...) at points (M, D)."""
    w = np.array([c[0] for c in components], dtype=np.float64)
    log_w = np.log(w / w.sum())

    def log_g(x):
        return logsumexp(np.stack([lw + c.log_density(x) for lw, (_, c) in zip(log_w, components)]), axis=0)

    return log_g


def mixture_move(components) -> emcee.moves.MHMove:
    """An emcee independence move from the mixture ``sum_k w_k g_k`` of
    ``components`` ((w_k, proposal) pairs; a proposal has ``log_density``
    and ``sample``, which may also return a mask of valid draws). Each walker
    draws its component, then its point; the Metropolis-Hastings factor is
    ``log g(x) - log g(x')`` of the mixture density. Invalid draws are rejected
    (the walker stays). The density at the walkers' positions is kept from the
    previous call (a walker sits where it was or where it was proposed to go):
    one density evaluation per step instead of two."""
    w = np.array([c[0] for c in components], dtype=np.float64)
    w = w / w.sum()
    log_g = mixture_density(components)
    memo = {"x": None, "q": None}

    def density_at(coords: np.ndarray) -> np.ndarray:
        out = np.full(len(coords), np.nan)
        for key in ("x", "q"):
            if memo[key] is not None and memo[key][0].shape == coords.shape:
                same = np.all(coords == memo[key][0], axis=1) & np.isnan(out)
                out[same] = memo[key][1][same]
        todo = np.isnan(out)
        if np.any(todo):
            out[todo] = log_g(coords[todo])
        return out

    def propose(coords: np.ndarray, random):
        n = len(coords)
        which = random.choice(len(w), size=n, p=w)
        q = coords.copy()
        valid = np.zeros(n, dtype=bool)
        for k, (_, comp) in enumerate(components):
            rows = np.flatnonzero(which == k)
            if len(rows) == 0:
                continue
            draw = comp.sample(random, len(rows))
            ok = np.ones(len(rows), dtype=bool)
            if isinstance(draw, tuple):
                draw, ok = draw
            q[rows[ok]] = draw[ok]
            valid[rows[ok]] = True
        lg_x = density_at(coords)
        lg_q = lg_x.copy()
        if np.any(valid):
            lg_q[valid] = log_g(q[valid])
        memo["x"], memo["q"] = (coords.copy(), lg_x), (q.copy(), lg_q)
        factors = np.where(valid, lg_x - lg_q, -np.inf)
        return q, np.where(np.isfinite(factors), factors, -np.inf)

    return emcee.moves.MHMove(propose)


def fitted(samples: np.ndarray, df: float = PROPOSAL_DF, inflate: float = 1.0) -> StudentT:
    """The Student-t with the sample mean and (``inflate`` x) covariance of ``samples`` (M, D)."""
    cov = np.atleast_2d(np.cov(samples, rowvar=False)) * inflate
    # a direction the pilot did not move in (all walkers rejected) must not freeze the proposal
    d = np.diag(cov)
    cov = cov + np.diag(np.maximum(d, 1e-30) * 1e-9)
    return StudentT(samples.mean(axis=0), cov, df)
