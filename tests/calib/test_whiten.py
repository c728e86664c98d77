"""Generalised least squares for the holes' common-mode edge noise (calib/whiten.py)."""

from __future__ import annotations

import numpy as np
import pytest

import calib
import estimate
from calib import synthetic_set
from calib.covariance import window_correlation
from calib.views import flatten_views
from calib.whiten import common_mode_whitening

PLATE = calib.Plate()  # the paper's plate, 6 mm thick
PARAMS = ("fx", "fy", "cx", "cy")


@pytest.fixture(scope="module")
def exact_set():
    return synthetic_set(3, 6, PLATE, sigma_px=0.0, points_per_rim=60)


def _outward_normals(points: np.ndarray) -> np.ndarray:
    """Unit normals (n, 2) of the ellipse through ``points``, pointing outwards."""
    Q = estimate.fit_ellipse(points).conic.matrix
    g = (np.column_stack([points, np.ones(len(points))]) @ Q)[:, :2]
    n = g / np.linalg.norm(g, axis=1)[:, None]
    return n * np.sign(np.sum((points - points.mean(0)) * n, axis=1))[:, None]


def _dilated_views(ss, rng, iid_px: float, common_px: float, window_px: float | None = None) -> list[calib.View]:
    """The exact views with each hole's points moved together along the
    normal by one draw of sd ``common_px`` (a grey-level error's effect) plus
    independent noise ``iid_px``; the views carry that noise model."""
    views = []
    for v in ss.views:
        holes = {lab: p + rng.normal(0.0, common_px) * _outward_normals(p) + rng.normal(0.0, iid_px, p.shape)
                 for lab, p in v.holes.items()}
        views.append(calib.View(
            holes, v.image_size, sigmas={lab: iid_px for lab in holes},
            window_px=None if window_px is None else {lab: window_px for lab in holes},
            common_gain_px={lab: np.ones((len(p), 1)) for lab, p in holes.items()},
            common_sigma={lab: np.array([common_px]) for lab in holes}))
    return views


def test_whitening_is_the_inverse_square_root_of_the_mode_covariance(exact_set):
    """W (I + A A^T / kappa) W = I on every hole, W from the rank-k update."""
    views = _dilated_views(exact_set, np.random.default_rng(0), 0.01, 0.03, window_px=9.0)
    data = flatten_views(views, PLATE)
    W = common_mode_whitening(data)
    A = data.point_common_gain / data.point_sigma[:, None] * data.hole_common_sigma[data.point_hole]
    for h in (0, 17, len(data.hole_slices) - 1):
        s = data.hole_slices[h]
        n = s.stop - s.start
        eye = np.zeros((len(data.points), n))
        eye[np.arange(s.start, s.stop), np.arange(n)] = 1.0
        Wh = W.apply(eye)[s]
        u = A[s, 0] / np.linalg.norm(A[s, 0])
        kappa = u @ window_correlation(data.points[s], 9.0) @ u
        C = np.eye(n) + np.outer(A[s, 0], A[s, 0]) / kappa
        np.testing.assert_allclose(Wh @ C @ Wh, np.eye(n), atol=1e-10)
        assert not np.any(W.apply(eye)[: s.start]) and not np.any(W.apply(eye)[s.stop:])  # one hole only


def test_without_common_modes_gls_is_ols(exact_set):
    rng = np.random.default_rng(1)
    views = [calib.View({lab: p + rng.normal(0, 0.02, p.shape) for lab, p in v.holes.items()}, v.image_size)
             for v in exact_set.views]
    a = calib.calibrate(views, PLATE, weighting="gls")
    b = calib.calibrate(views, PLATE, weighting="ols")
    assert a.info["weighting"] == "ols"  # nothing to whiten
    np.testing.assert_array_equal(a.K, b.K)


def test_gls_removes_the_common_mode_error_and_reports_it(exact_set):
    """Holes dilated by 0.05 px each (10x the independent noise): ordinary least
    squares follows the sizes (fx, cx off by ~0.5 px over 5 draws, its
    sandwich sigma ~6 px since the unexplained dilation also inflates the
    residual scale); generalised least squares is >= 10x closer, and its
    reported sigmas describe its errors (z RMS over 5 draws x 4 parameters
    within 0.4-1.8, the 99 % range of a chi with 20 degrees of freedom being
    0.6-1.5, widened for the synthetic set's few views)."""
    K0 = exact_set.camera.K
    truth = np.array([K0[0, 0], K0[1, 1], K0[0, 2], K0[1, 2]])
    err = {"ols": [], "gls": []}
    z = []
    for d in range(5):
        views = _dilated_views(exact_set, np.random.default_rng(10 + d), 0.005, 0.05)
        for w in err:
            cal = calib.calibrate(views, PLATE, weighting=w)
            e = np.array([cal.K[0, 0], cal.K[1, 1], cal.K[0, 2], cal.K[1, 2]]) - truth
            err[w].append(e)
            if w == "gls":
                z.append(e / np.array([cal.std[p] for p in PARAMS]))
    rms = {w: np.sqrt(np.mean(np.square(v))) for w, v in err.items()}
    assert rms["gls"] < rms["ols"] / 10
    assert 0.4 < np.sqrt(np.mean(np.square(z))) < 1.8


def test_unknown_weighting_is_a_typed_error(exact_set):
    with pytest.raises(calib.CalibError, match="weighting"):
        calib.calibrate(exact_set.views, PLATE, weighting="irls")


# --------------------------------------------------------------------------- thickness as an unknown
def test_thickness_is_estimated_from_exact_apertures():
    """A 6 mm plate's exact apertures (both rims' arcs), 0.02 px noise, the
    bundle started at 5 mm: the thickness comes back within 4 sigma of 6 mm,
    sigma below 0.1 mm, and fx within 4 sigma of the truth."""
    plate = calib.Plate(thickness_mm=6.0)
    ss = synthetic_set(4, 6, plate, sigma_px=0.02, points_per_rim=60)
    cal = calib.calibrate(ss.views, plate, thickness_mm=5.0, estimate_thickness=True)
    s = cal.std["thickness_mm"]
    assert cal.info["thickness_estimated"] and s < 0.1
    assert abs(cal.info["thickness_mm"] - 6.0) < 4 * s
    assert abs(cal.fx - ss.camera.K[0, 0]) < 4 * cal.std["fx"]


def test_thickness_estimate_needs_a_start_value():
    thin = calib.Plate(thickness_mm=0.0)
    ss = synthetic_set(5, 5, thin, sigma_px=0.02, points_per_rim=40)
    with pytest.raises(calib.CalibError, match="thickness_mm > 0"):
        calib.calibrate(ss.views, thin, estimate_thickness=True)
