"""Section V-B's uncertainty budget: the components' algebra (correlated
common parts, no sqrt(6) for a shared calibration), the Type B terms'
propagation matrices, and the shift of the calibration views' edge points."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from experiments.section_vb.arcs import shifted_views
from experiments.section_vb.bias import ChainBias, floor_hole_scatter, method_covariance
from experiments.section_vb.calibration import stage_views
from experiments.section_vb.circles import CircleResults
from experiments.section_vb.tables import components

N_HOLES = 6
N_OUT = 3 + 6 * N_HOLES


def _results(cov_edge, cov_calib, cov_bias=None, cov_method=None) -> CircleResults:
    return CircleResults([(0, i) for i in range(N_HOLES)], np.zeros(N_OUT), cov_edge, cov_calib, np.zeros(N_OUT),
                         cov_bias=cov_bias, cov_method=cov_method)


def _beta_weights():
    """w of (mean of the six circles' beta) and of (reference beta - that mean)."""
    w_avg = np.zeros(N_OUT)
    w_avg[[3 + 6 * i + 1 for i in range(N_HOLES)]] = 1.0 / N_HOLES
    w_ref = np.zeros(N_OUT)
    w_ref[1] = 1.0
    return w_avg, w_ref - w_avg


def test_average_divides_independent_edge_noise_by_sqrt6_but_not_a_shared_calibration():
    u_e, u_k = 0.03, 0.02
    cov_edge = np.eye(N_OUT) * u_e**2
    cov_edge[:3, :3] = 0.0  # the reference has no edge noise of the measured frame
    # a calibration error that moves beta of every circle AND of the reference alike (fully correlated)
    g = np.zeros(N_OUT)
    g[1] = 1.0
    g[[3 + 6 * i + 1 for i in range(N_HOLES)]] = 1.0
    cov_calib = u_k**2 * np.outer(g, g)
    c = _results(cov_edge, cov_calib)
    w_avg, w_dev = _beta_weights()
    avg = components(c, w_avg)
    assert avg["edge"] == pytest.approx(u_e / math.sqrt(N_HOLES))
    assert avg["calib"] == pytest.approx(u_k)  # not u_k / sqrt(6): one calibration for all six
    assert avg["c"] == pytest.approx(math.hypot(u_e / math.sqrt(N_HOLES), u_k))
    dev = components(c, w_dev)
    assert dev["calib"] == pytest.approx(0.0, abs=1e-12)  # common to reference and circles: cancels
    assert dev["edge"] == pytest.approx(u_e / math.sqrt(N_HOLES))
    # the Type A scatter floors the edge part only
    floored = components(c, w_avg, type_a=0.05)
    assert floored["edge"] == 0.05 and floored["calib"] == pytest.approx(u_k)


def test_chain_bias_enters_every_circle_fully_correlated_and_not_the_reference():
    b = ChainBias((0.01, -0.06, 0.06), (0.002, 0.004, 0.004), (0.0, 0.0, -0.8), (0.01, 0.01, 0.05), 60, 0, (8.0, 22.0))
    np.testing.assert_allclose(b.u_type_b[:3], np.hypot([0.01, -0.06, 0.06], [0.002, 0.004, 0.004]))
    assert ChainBias.from_dict(b.to_dict()) == b
    # with per-tilt means the spread over the tilts is part of u_B: sqrt(mean_t(b_t^2) + u(b)^2)
    per_tilt = ((8.0, 30, 0.0, -0.02, 0.02, 0.0, 0.0, -0.9), (22.0, 30, 0.02, -0.10, 0.10, 0.0, 0.0, -0.7))
    bt = ChainBias((0.01, -0.06, 0.06), (0.002, 0.004, 0.004), (0.0, 0.0, -0.8), (0.01, 0.01, 0.05), 60, 0,
                   (8.0, 22.0), per_tilt)
    assert bt.u_type_b[1] == pytest.approx(math.sqrt((0.02**2 + 0.10**2) / 2 + 0.004**2))
    assert bt.u_type_b[5] == pytest.approx(math.sqrt((0.9**2 + 0.7**2) / 2 + 0.05**2))
    assert ChainBias.from_dict(bt.to_dict()) == bt
    # a plate rotated 90 deg about the camera's x axis: camera z is world -y
    R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    cov = method_covariance(N_HOLES, R, b)
    assert np.all(cov[:3, :] == 0) and np.all(cov[:, :3] == 0)
    c = _results(np.zeros((N_OUT, N_OUT)), np.zeros((N_OUT, N_OUT)), cov_method=cov)
    w_avg, w_dev = _beta_weights()
    assert components(c, w_avg)["method"] == pytest.approx(b.u_type_b[1])  # no sqrt(6)
    assert components(c, w_dev)["method"] == pytest.approx(b.u_type_b[1])  # the reference does not cancel it
    # the camera-frame depth bias lands on world y (R^T maps camera to world)
    i_y, i_z = 3 + 6 * 2 + 4, 3 + 6 * 2 + 5
    assert cov[i_y, i_y] == pytest.approx(b.u_type_b[5] ** 2) and cov[i_z, i_z] == pytest.approx(b.u_type_b[4] ** 2)


def test_shifted_views_move_each_arc_outward_by_its_delta():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    pts = np.column_stack([50 + 10 * np.cos(t), 40 + 10 * np.sin(t)])
    labels = (t > np.pi).astype(int)  # the lower half is "front", the upper "back"
    (moved,) = shifted_views([{(0, 0): pts}], [{(0, 0): labels}], (0.0, 0.05))
    r = np.linalg.norm(moved[(0, 0)] - [50, 40], axis=1)
    np.testing.assert_allclose(r[labels == 0], 10.0, atol=1e-9)
    np.testing.assert_allclose(r[labels == 1], 10.05, atol=2e-4)  # the centroid moves a little with the shift


def test_stage_views_carry_points_per_independent_to_the_calibration():
    scene = SimpleNamespace(camera=SimpleNamespace(width=640, height=480))
    xy = np.column_stack([np.cos(np.linspace(0, 6, 50)), np.sin(np.linspace(0, 6, 50))]) + 100
    m = SimpleNamespace(edges=SimpleNamespace(xy=xy, sigma_px=np.full(50, 0.02), points_per_independent=2.2))
    (view,) = stage_views([{(0, 0): xy}], [{(0, 0): m}], [0.0], scene)
    assert view.points_per_independent == {(0, 0): 2.2}
    assert view.pose_group == "stage" and view.stage_offset_mm == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(view.sigmas[(0, 0)], 0.02)


def test_hole_scatter_floors_each_circles_variances_and_keeps_their_correlations():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6))
    block = (A @ A.T) * 1e-4  # a propagated per-hole covariance (deg^2, mm^2)
    cov = np.zeros((N_OUT, N_OUT))
    for i in range(N_HOLES):
        cov[3 + 6 * i:9 + 6 * i, 3 + 6 * i:9 + 6 * i] = block
    sd = np.sqrt(np.diag(block))
    # the scatter: twice the propagated sd for alpha, half for the rest (camera = world here: R = I)
    target = np.r_[2 * sd[0], 0.5 * sd[1:]]
    b = ChainBias((0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), 60, 0, (8.0,), (),
                  tuple(map(tuple, np.diag(target**2).tolist())))
    out = floor_hole_scatter(cov, N_HOLES, np.eye(3), b)
    s = slice(3 + 6 * 4, 9 + 6 * 4)
    np.testing.assert_allclose(np.sqrt(np.diag(out[s, s])), np.r_[2 * sd[0], sd[1:]])  # floored, never lowered
    corr = lambda m: m / np.sqrt(np.outer(np.diag(m), np.diag(m)))  # noqa: E731
    np.testing.assert_allclose(corr(out[s, s]), corr(block), atol=1e-12)
    assert np.all(out[:3, :] == 0) and np.all(out[3:9, 9:15] == 0)  # no new correlation between holes
