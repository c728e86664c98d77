"""Section V-B, the six circles of Table II and the reference together: each
circle's outputs (:mod:`experiments.section_vb.outputs`: angles of its normal,
world-frame centre) and their joint covariance from the edge noise (the
two-rim fit's covariance) and from the calibration's covariance (central
differences of the whole chain). The Type B terms are
:mod:`experiments.section_vb.offset` and :mod:`experiments.section_vb.bias`;
the job is :mod:`experiments.section_vb.job`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from ..errors import ExperimentError
from ..propagation import central_jacobian, parameter_steps, propagated_covariance
from .calibration import calibration_parameters
from .outputs import circle_outputs, hole_points, paper_angles_deg, truth_vector


def _fit_output_jacobian(fit, R) -> np.ndarray:
    """d(angles [deg], world xyz) / d(two-rim params c (3), a, b) (6, 5)."""
    c, n = fit.front.center, fit.front.normal
    a, b = fit.params[3], fit.params[4]
    scale = math.sqrt(1.0 + a * a + b * b)
    P = (np.eye(3) - np.outer(n, n)) / scale
    dn = P @ fit.normal_basis.T  # (3, 2)
    m = -n  # into the plate
    dang_dm = np.diag(-1.0 / np.sqrt(np.maximum(1.0 - m**2, 1e-300))) * (180.0 / math.pi)
    G = np.zeros((6, 5))
    G[:3, 3:5] = dang_dm @ (-dn)
    G[3:, :3] = R.T
    del c
    return G


@dataclass
class CircleResults:
    """The six circles of Table II and the reference, with their joint covariance.

    ``values`` is the vector ``[ref alpha, beta, gamma, then per circle alpha,
    beta, gamma, x_w, y_w, z_w]`` (deg, mm); ``cov_edge`` its covariance from
    the edge noise (per-circle blocks), ``cov_calib`` from the calibration."""

    holes: list[tuple[int, int]]
    values: np.ndarray
    cov_edge: np.ndarray
    cov_calib: np.ndarray
    truth: np.ndarray
    fits: list = field(default_factory=list)
    measurements: dict = field(default_factory=dict)
    #: Covariance of the edge detector's systematic offset (Type B) through the
    #: calibration (:mod:`experiments.section_vb.offset`): common to all circles and the reference.
    cov_bias: np.ndarray | None = None
    #: d values / d (front-arc, back-arc offset) (n_out, 2), per px, through the calibration.
    offset_jacobian: np.ndarray | None = None
    #: Covariance of the measuring chain's bias on independent renders (Type B,
    #: :mod:`experiments.section_vb.bias`): common to the circles, not the reference.
    cov_method: np.ndarray | None = None

    @property
    def cov(self) -> np.ndarray:
        """The combined covariance: every component present."""
        out = self.cov_edge + self.cov_calib
        for extra in (self.cov_bias, self.cov_method):
            if extra is not None:
                out = out + extra
        return out

    def ref_slice(self) -> slice:
        return slice(0, 3)

    def circle_slice(self, i: int) -> slice:
        return slice(3 + 6 * i, 9 + 6 * i)


def circle_uncertainties(measurements: dict, holes, cal, scene, progress: bool = False) -> CircleResults:
    """Estimates and standard uncertainties of the six circles and the reference.

    Edge noise: each hole's two-rim fit covariance ``s^2 (J^T J)^-1`` (first
    order; ``s`` the edge detector's per-point sigma) mapped to angles and world
    coordinates. Calibration: central differences of the whole chain
    (undistortion of the edge points, two-rim fit, world mapping, reference
    normal) in each calibrated parameter (:mod:`experiments.propagation`),
    ``J Sigma_calib J^T`` with the calibration's full covariance (intrinsics
    and pose together)."""
    names, theta, unpack = calibration_parameters(cal)
    Sigma = np.asarray(cal.covariance, float)
    K, dist, R, t = unpack(theta)
    plate = scene.plate
    radius, thick = plate.hole_radius_mm, plate.thickness_mm
    missing = [h for h in holes if h not in measurements]
    if missing:
        raise ExperimentError(f"holes {missing} of Table II were not measured")

    def outputs(th, starts):
        Kt, dt, Rt, tt = unpack(th)
        ref = paper_angles_deg(Rt[:, 2])
        vals, fits = [ref], []
        for i, h in enumerate(holes):
            v, fit = circle_outputs(hole_points(measurements[h]), Kt, dt, Rt, tt, radius, thick, starts[i])
            vals.append(v)
            fits.append(fit)
        return np.concatenate(vals), fits

    # start from the chain's own pose: its branch was chosen by the plate's coplanarity,
    # which a lone refit from both branches (smaller residual) does not reproduce
    y0, fits = outputs(theta, [None if measurements[h].two_rim is None else measurements[h].two_rim.front
                               for h in holes])
    n_out = len(y0)
    cov_edge = np.zeros((n_out, n_out))
    for i, fit in enumerate(fits):
        G = _fit_output_jacobian(fit, R)
        s = slice(3 + 6 * i, 9 + 6 * i)
        cov_edge[s, s] = G @ fit.covariance[:5, :5] @ G.T
    starts = [f.front for f in fits]
    bar = (lambda it: tqdm(it, desc="calibration sensitivities", leave=False)) if progress else None
    J = central_jacobian(lambda th: outputs(th, starts)[0], theta,
                         parameter_steps(theta, np.sqrt(np.maximum(np.diag(Sigma), 0.0))), bar)
    truth = truth_vector(scene, holes)
    return CircleResults(list(holes), y0, cov_edge, propagated_covariance(J, Sigma), truth, fits,
                         {h: measurements[h] for h in holes})
