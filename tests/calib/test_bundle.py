"""The bundle adjustment's Jacobian and its convergence test on a stage set-up.

Set: the paper's non-coplanar set-up (one plate pose, a second position 40 mm
along the normal), 6 mm plate, k1 = -0.12, 0.05 px edge noise; the start is
the DLT of the ellipse centres with zero distortion, as in the Section V-B job.
"""

from __future__ import annotations

import numpy as np
import pytest

import calib
from calib import DistortionModel, default_camera, rodrigues, synthetic_views
from calib.bundle import STATIONARY_RTOL, BundleProblem, gauss_newton_promise, refine
from calib.initial import initial_calibration
from calib.views import flatten_views

from tests.support.calib_sets import camera_errors


def _stage_views(thickness_mm: float = 6.0):
    cam = default_camera()
    plate = calib.Plate(thickness_mm=thickness_mm)
    rv = np.array([[2.9, 0.4, 0.2]] * 2)  # about 26 deg from face-on
    R = rodrigues(rv[0])[0]
    t = np.array([5.0, -3.0, 830.0]) - R @ plate.hole_centers([(2, 2.5)])[0]
    offsets = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 40.0]])
    views = synthetic_views(np.random.default_rng(5), plate, cam, rv, np.array([t, t]), 0.05, 120,
                            offsets=offsets, groups=["stage", "stage"])
    return cam, plate, views


def _problem_at_start(model: str = "k1k2"):
    _, plate, views = _stage_views()
    data = flatten_views(views, plate)
    cm = DistortionModel.parse(model)
    init = initial_calibration(data, cm)
    problem = BundleProblem(data, cm, plate.thickness_mm)
    return problem, problem.pack(init.K, init.dist, init.rvecs, init.tvecs)


def test_distortion_columns_of_the_jacobian_match_a_central_difference():
    # at k1 = k2 = 0 the old relative step (1.5e-8) moved no point by more than the
    # undistortion's tolerance and the k2 column came out 47x off; here each column
    # must agree with a central difference of a much larger step to 1e-4
    problem, x0 = _problem_at_start()
    J = problem.jacobian(x0)
    for j, name in enumerate(problem.model.camera_names):
        h = 1e-3 if name in problem.model.free_dist else 1e-6 * max(1.0, abs(x0[j]))
        e = np.zeros_like(x0)
        e[j] = h
        fd = (problem.residuals(x0 + e) - problem.residuals(x0 - e)) / (2 * h)
        assert np.linalg.norm(J[:, j] - fd) < 1e-4 * np.linalg.norm(fd), name


def test_stage_calibration_from_a_zero_distortion_start_reaches_the_truth():
    cam, plate, views = _stage_views()
    cal = calib.calibrate(views, plate, model="k1k2")
    err, std = camera_errors(cal, cam), cal.std
    for p in ("fx", "fy", "cx", "cy", "k1", "k2"):
        assert abs(err[p]) < 4 * std[p], (p, err[p], std[p])
    # not the start: the DLT has k1 = 0, the truth -0.12
    assert cal.info["initial"]["distortion_coefficients"][0] == 0.0 and abs(err["k1"]) < 0.01
    assert cal.info["gauss_newton_promise"] < STATIONARY_RTOL
    assert cal.residual_sigma_px == pytest.approx(0.05, rel=0.05)


def test_a_solver_that_cannot_move_raises_instead_of_returning_its_start(monkeypatch):
    problem, x0 = _problem_at_start()
    good = problem.jacobian
    # a Jacobian of the wrong sign: every LM step goes uphill and is rejected, and
    # MINPACK then reports "xtol" convergence at x0 (what the k2 column did)
    monkeypatch.setattr(problem, "jacobian", lambda x, f0=None: -good(x, f0))
    with pytest.raises(calib.CalibDidNotConvergeError, match="did not move from its start"):
        refine(problem, x0, max_nfev=60)


def test_gauss_newton_promise_is_zero_at_a_minimum_and_one_for_a_linear_misfit():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(50, 3))
    r_in = J @ np.array([1.0, -2.0, 0.5])
    r_out = rng.normal(size=50)
    r_out -= J @ np.linalg.lstsq(J, r_out, rcond=None)[0]  # orthogonal to J's columns: a minimum
    assert gauss_newton_promise(J, r_in) == pytest.approx(1.0, rel=1e-12)
    assert gauss_newton_promise(J, r_out) < 1e-20
    assert gauss_newton_promise(J, np.zeros(50)) == 0.0


@pytest.mark.parametrize("model, estimate_thickness", [("k1k2", False), ("full+skew", False), ("k1k2", True)])
def test_every_column_of_the_analytic_jacobian_matches_a_central_difference(model, estimate_thickness):
    # camera (incl. skew and every distortion term), thickness and pose
    # columns, whitened, at a start away from the optimum (residuals of
    # several px, so the metric's own derivative matters)
    ss = calib.synthetic_set(3, 3, calib.Plate(thickness_mm=6.0), sigma_px=0.05, points_per_rim=30)
    views = [calib.View(v.holes, v.image_size, sigmas={lab: 0.05 for lab in v.holes},
                        common_gain_px={lab: np.ones((len(p), 1)) for lab, p in v.holes.items()},
                        common_sigma={lab: np.array([0.02]) for lab in v.holes}) for v in ss.views]
    data = flatten_views(views, ss.plate)
    cm = DistortionModel.parse(model)
    init = initial_calibration(data, cm)
    from calib.whiten import common_mode_whitening

    problem = BundleProblem(data, cm, 6.0, common_mode_whitening(data), estimate_thickness)
    dist = init.dist + (np.array([0.01, 0.002, 2e-4, -2e-4, 1e-3]) if model != "k1k2" else 0.0)
    x0 = problem.pack(init.K, dist, init.rvecs, init.tvecs)
    if estimate_thickness:
        x0[cm.n_camera] = 5.5
    J = problem.jacobian(x0)
    # distortion steps that move the points far beyond the undistortion's
    # tolerance and stay in the linear range of each term
    steps = {"k1": 1e-4, "k2": 1e-3, "k3": 1e-2, "p1": 1e-4, "p2": 1e-4}
    names = list(cm.camera_names) + [""] * (problem.n_params - cm.n_camera)
    for j in range(problem.n_params):
        h = steps.get(names[j], 1e-6 * max(1.0, abs(x0[j])))
        e = np.zeros_like(x0)
        e[j] = h
        fd = (problem.residuals(x0 + e) - problem.residuals(x0 - e)) / (2 * h)
        assert np.linalg.norm(J[:, j] - fd) < 1e-4 * np.linalg.norm(fd), j
