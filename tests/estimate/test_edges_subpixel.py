"""Subpixel edges (moment and gradient detectors) on exactly area-sampled discs."""

import numpy as np
import pytest
from scipy import ndimage

from estimate import Ellipse, EstimateError, InsufficientDataError, InvalidInputError
from estimate import Conic, estimate_blur_px, subpixel_edges
from estimate.edges.geometry import ellipse_local_geometry
from estimate.edges.moment.area import rect_disc_area

LO, HI = 0.1, 0.9


def disc_image(shape, cu, cv, R, blur=0.0, noise=0.0, seed=0, lo=LO, hi=HI):
    """Exact area coverage of each pixel [u-1/2, u+1/2] x [v-1/2, v+1/2] by the disc."""
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]].astype(float)
    img = lo + (hi - lo) * rect_disc_area(u - 0.5 - cu, u + 0.5 - cu, v - 0.5 - cv, v + 0.5 - cv, R)
    if blur:
        img = ndimage.gaussian_filter(img, blur, mode="nearest")
    if noise:
        img = img + np.random.default_rng(seed).normal(0, noise * (hi - lo), img.shape)
    return img


def radial_error(e, cu, cv, R):
    return np.hypot(e.xy[:, 0] - cu, e.xy[:, 1] - cv) - R


CU, CV = 41.37, 40.81
COARSE_OFF = (0.4, -0.3, 0.5, -0.3, 0.2)  # coarse ellipse a pixel-ish off, as from detection


def coarse(R):
    return Ellipse(CU + COARSE_OFF[0], CV + COARSE_OFF[1], R + COARSE_OFF[2], R + COARSE_OFF[3], COARSE_OFF[4])


def test_rect_disc_area_against_quadrature():
    # Reference: midpoint rule with 20000 columns of the exact chord; error ~1e-7 px^2.
    x0, x1, y0, y1, r = -1.3, 2.9, -3.7, 0.6, 3.1
    x = np.linspace(x0, x1, 20001)
    xm = 0.5 * (x[1:] + x[:-1])
    s = np.sqrt(np.maximum(r * r - xm * xm, 0))
    ref = np.sum(np.clip(np.minimum(y1, s) - np.maximum(y0, -s), 0, None)) * (x[1] - x[0])
    assert rect_disc_area(x0, x1, y0, y1, r) == pytest.approx(ref, abs=1e-5)


@pytest.mark.parametrize("R", [10.0, 20.0])
def test_moment_noise_free_disc_within_0p02(R):
    # The area model is exact for an area-sampled disc; 3 passes converge the
    # geometry to ~2e-3 px (R = 10), so 0.02 px is the bound with margin.
    img = disc_image((90, 90), CU, CV, R)
    e = subpixel_edges(img, coarse(R), method="moment")
    err = radial_error(e, CU, CV, R)
    assert len(e) > 5 * R  # about one point per pixel of arc (2 pi R)
    assert np.max(np.abs(err)) < 0.02
    assert abs(err.mean()) < 0.002
    radial = (e.xy - (CU, CV)) / np.hypot(*(e.xy - (CU, CV)).T)[:, None]
    assert np.min(np.sum(e.normals * radial, axis=1)) > 0.999  # outward normals


def test_moment_straight_edge_model_is_biased_inwards():
    # Tabatabai-Mitchell's straight-edge model on a disc: the chord misses the
    # cap, ~ h^2/(6R) = 0.27 px for h = 4, R = 10 (measured 0.44 with the
    # square window's corners); the circular model removes it.
    img = disc_image((90, 90), CU, CV, 10.0)
    err = radial_error(subpixel_edges(img, coarse(10.0), method="moment", circular=False), CU, CV, 10.0)
    assert -0.6 < err.mean() < -0.2


@pytest.mark.parametrize("blur", [1.0, 1.5])
def test_moment_blurred_disc_with_blur_model(blur):
    # Plain window sums are pulled inwards by blur (measured -0.025 px at
    # R = 10, blur 1); the blurred-window model removes it to < 0.01 px.
    R = 10.0
    img = disc_image((90, 90), CU, CV, R, blur=blur)
    plain = radial_error(subpixel_edges(img, coarse(R), method="moment"), CU, CV, R)
    assert plain.mean() < -0.015
    est = estimate_blur_px(img, coarse(R))
    assert est == pytest.approx(blur, abs=0.05)  # measured 1.018, 1.525
    err = radial_error(subpixel_edges(img, coarse(R), method="moment", blur_px=est, half_width=5), CU, CV, R)
    assert abs(err.mean()) < 0.01
    assert np.max(np.abs(err)) < 0.02


@pytest.mark.parametrize("R, blur", [(10.0, 1.0), (20.0, 0.5), (30.0, 1.5)])
def test_gradient_curvature_bias_measured_and_corrected(R, blur):
    img = disc_image((100, 100), CU + 5, CV + 5, R, blur=blur)
    b = Ellipse(CU + 5.4, CV + 4.7, R + 0.5, R - 0.3, 0.2)
    raw = subpixel_edges(img, b, method="gradient", correct_curvature=False)
    s2 = raw.profile_sigma_px**2
    err_raw = radial_error(raw, CU + 5, CV + 5, R)
    # The raw bias is the predicted s^2 / (2R) inwards, to 15 % (next order is O(s^4/R^3)).
    assert err_raw.mean() == pytest.approx(-s2 / (2 * R), rel=0.15)
    fixed = subpixel_edges(img, b, method="gradient")
    err = radial_error(fixed, CU + 5, CV + 5, R)
    assert abs(err.mean()) < 0.01  # the bound after correction
    assert np.sqrt(np.mean(err**2)) < 0.02


def test_noise_estimate_matches_scatter():
    # sigma_px is first-order from the pixel noise; the observed scatter on a
    # scatter about the mean radius, less the noise-free scatter of the same
    # detector (its systematic ripple), must agree within 30 %.
    R = 30.0
    b = Ellipse(CU + 3, CV + 3, R, R, 0)
    for det, opts in (("moment", {"blur_px": 0.7}), ("gradient", {})):
        var = []
        for noise in (0.0, 0.005):
            img = disc_image((90, 90), CU + 3, CV + 3, R, blur=0.7, noise=noise, seed=3)
            e = subpixel_edges(img, b, method=det, **opts)
            var.append(np.var(radial_error(e, CU + 3, CV + 3, R)))
        ratio = np.sqrt(var[1] - var[0]) / np.median(e.sigma_px)
        assert 0.7 < ratio < 1.3, (det, ratio)


def test_ellipse_boundary_moment_and_gradient():
    # 16x16 supersampled ellipse: quantisation of the coverage ~ 1/256 px^2 per
    # pixel, ~1e-3 px on an edge point; bound 0.02 px (moment), 0.03 px (gradient,
    # whose sampled-filter ripple is ~0.015 px rms on sharp edges).
    cu, cv, a, b, th = 50.2, 45.6, 28.0, 16.0, 0.5
    q = Conic.from_ellipse(cu, cv, a, b, th)
    n = 16
    v, u = np.mgrid[0:90, 0:100]
    off = (np.arange(n) + 0.5) / n - 0.5
    su = np.broadcast_to(u[..., None, None] + off[None, None, None, :], (90, 100, n, n)).reshape(-1)
    sv = np.broadcast_to(v[..., None, None] + off[None, None, :, None], (90, 100, n, n)).reshape(-1)
    inside = q(np.column_stack([su, sv])) < 0
    img = LO + (HI - LO) * inside.reshape(90, 100, n * n).mean(-1)
    img = ndimage.gaussian_filter(img, 0.8)
    for det, tol in (("moment", 0.02), ("gradient", 0.03)):
        opts = {"blur_px": 0.8} if det == "moment" else {}
        e = subpixel_edges(img, Ellipse(cu + 0.5, cv - 0.4, a - 0.6, b + 0.5, th + 0.03), method=det, **opts)
        geo = ellipse_local_geometry(q, e.xy)
        dist = np.linalg.norm(e.xy - geo.foot, axis=1)
        assert np.sqrt(np.mean(dist**2)) < tol / 2 and np.max(dist) < 2 * tol, det
        assert np.min(np.sum(e.normals * geo.normals, axis=1)) > 0.995


def test_dark_blob_normals_point_out_of_it():
    img = disc_image((90, 90), CU, CV, 15.0, lo=0.9, hi=0.1)  # dark disc on bright light
    e = subpixel_edges(img, coarse(15.0), method="gradient")
    radial = (e.xy - (CU, CV)) / np.hypot(*(e.xy - (CU, CV)).T)[:, None]
    assert np.min(np.sum(e.normals * radial, axis=1)) > 0.99
    assert abs(radial_error(e, CU, CV, 15.0).mean()) < 0.01


def test_fewer_than_five_points_raises():
    # A disc of radius 4 in the image's corner: windows of half-width 6 need a
    # 7-pixel margin, which leaves fewer than 5 of them on its boundary.
    img = disc_image((40, 40), 4.5, 4.5, 4.0)
    with pytest.raises(InsufficientDataError, match="fewer than the 5"):
        subpixel_edges(img, Ellipse(4.5, 4.5, 4.0, 4.0, 0.0), method="moment", half_width=6)


def test_bad_arguments_raise_typed_errors():
    img = disc_image((60, 60), 30, 30, 10)
    with pytest.raises(InvalidInputError):
        subpixel_edges(img, coarse(10), method="canny")
    with pytest.raises(InvalidInputError):
        subpixel_edges(img, "not a boundary")
    with pytest.raises(EstimateError):
        subpixel_edges(np.zeros((0, 0)), coarse(10))
    with pytest.raises(InvalidInputError):
        subpixel_edges(img, Ellipse(30, 30, 10, 10, 0), method="gradient", sigma_px=0.1)


def test_window_ellipse_area_exact():
    # A circle: the polygon-in-disc area equals the rectangle-in-disc one; an
    # ellipse: against the integral of its exact chords over 20000 columns
    # (midpoint rule; ~1e-5 px^2 where a vertical tangent makes a chord a sqrt).
    from estimate.edges.moment.area import window_ellipse_area

    circle = Conic.from_ellipse(3.2, -1.1, 7.0, 7.0, 0.3)
    cen = np.array([[0, 0], [5, 2], [10, -1], [-3, 4], [30, 30]])
    u, v = cen[:, 0] - 3.2, cen[:, 1] + 1.1
    ref = rect_disc_area(u - 4.5, u + 4.5, v - 4.5, v + 4.5, 7.0)
    assert window_ellipse_area(circle, cen, 4) == pytest.approx(ref, abs=1e-9)
    ell = Conic.from_ellipse(0.3, 0.2, 26.6, 12.7, 0.4)
    Q = ell.matrix
    for c in ([24, 10], [20, 14], [0, 13], [0, 0]):
        x = c[0] - 4.5 + (np.arange(20000) + 0.5) / 20000 * 9
        # [x y 1] Q [x y 1]^T = 0 as a quadratic in y: its roots bound the chord.
        qa, qb, qc = Q[1, 1], 2 * (Q[0, 1] * x + Q[1, 2]), Q[0, 0] * x * x + 2 * Q[0, 2] * x + Q[2, 2]
        disc = np.sqrt(np.maximum(qb * qb - 4 * qa * qc, 0))
        lo, hi = np.sort([(-qb - disc) / (2 * qa), (-qb + disc) / (2 * qa)], axis=0)
        chord = np.clip(np.minimum(hi, c[1] + 4.5) - np.maximum(lo, c[1] - 4.5), 0, None)
        assert window_ellipse_area(ell, np.array([c]), 4)[0] == pytest.approx(chord.sum() * 9 / 20000, abs=1e-4)


def _ellipse_image(shape, conic, lo=LO, hi=HI):
    """Exact area coverage of each pixel by the ellipse (window half-width 0)."""
    from estimate.edges.moment.area import window_ellipse_area

    v, u = np.mgrid[0 : shape[0], 0 : shape[1]]
    cov = window_ellipse_area(conic, np.column_stack([u.ravel(), v.ravel()]), 0)
    return lo + (hi - lo) * cov.reshape(shape)


def test_moment_steep_ellipse_no_curvature_change_bias(monkeypatch):
    # A 60 deg view of the paper's hole: a = 26.6, b = 12.7 px, radius of
    # curvature 6 px at the ends of the major axis against a window
    # half-diagonal of 6.4 px. The osculating circle alone is off there by
    # ~0.03 px (the thin 60 deg plate's -0.7 mm of depth); with the ellipse's
    # own window area (estimate.edges.moment.area.shape_correction) the residual is
    # the passes' convergence (measured max 0.002 px).
    import estimate.edges.moment.square as square

    conic = Conic.from_ellipse(CU + 4.2, CV + 0.3, 26.6, 12.7, 0.4)
    img = _ellipse_image((90, 100), conic)
    coarse_e = Ellipse(CU + 4.6, CV, 27.0, 12.4, 0.42)

    def errors(e):
        g = ellipse_local_geometry(conic, e.xy)
        return np.sum((e.xy - g.foot) * g.normals, axis=1)

    err = errors(subpixel_edges(img, coarse_e, method="moment"))
    assert np.max(np.abs(err)) < 0.006 and abs(err.mean()) < 0.001
    monkeypatch.setattr(square, "square_shape_corrections", lambda *a: 0.0)
    err_circle = errors(subpixel_edges(img, coarse_e, method="moment"))
    assert np.max(np.abs(err_circle)) > 0.015
