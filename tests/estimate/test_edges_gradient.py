"""The gradient detector (estimate.edges.gradient and its helpers) against
exactly area-sampled ellipses and apertures: curvature, phase ripple, the lit
wall's second step, and its noise estimates."""

import numpy as np
import pytest
from numpy.polynomial.legendre import leggauss
from scipy import ndimage, optimize, special

from estimate import InvalidInputError
from estimate import Conic, RimPair, gradient_edges, subpixel_edges
from estimate.edges.geometry import aperture_local_geometry, ellipse_local_geometry
from estimate.edges.gradient.curvature import blurred_disc_ridge_offset
from estimate.edges.gradient.detector import GRADIENT_CORRELATION_SPAN
from estimate.edges.gradient.noise import band_noise_sd, parabola_vertex
from estimate.edges.gradient.ripple import ripple_coefficients, ripple_error
from estimate.edges.gradient.wall import subtract_wall_step

_GX, _GW = leggauss(200)
IN, OUT = 194.0, 10.0  # the ccd_1990 plate's levels (DN)


def _chord(xs, q):
    """v-interval [lo, hi] of the ellipse q (cu, cv, a, b, theta) at u = xs (NaN-free: empty as lo > hi)."""
    cu, cv, a, b, th = q
    c, s = np.cos(th), np.sin(th)
    A, B, C = (c / a) ** 2 + (s / b) ** 2, 2 * c * s * (1 / a**2 - 1 / b**2), (s / a) ** 2 + (c / b) ** 2
    x = xs - cu
    disc = (B * x) ** 2 - 4 * C * (A * x * x - 1)
    sq = np.sqrt(np.maximum(disc, 0))
    lo, hi = cv + (-B * x - sq) / (2 * C), cv + (-B * x + sq) / (2 * C)
    return np.where(disc > 0, lo, 1.0), np.where(disc > 0, hi, 0.0)


def area_image(shape, *ellipses):
    """Exact fraction of each pixel inside all of ``ellipses`` (their
    intersection), by Gauss-Legendre over u of the covered v-length."""
    H, W = shape
    v, u = np.mgrid[0:H, 0:W]
    xs = u.ravel()[:, None] + 0.5 * _GX[None]
    lo, hi = np.full(xs.shape, -np.inf), np.full(xs.shape, np.inf)
    for q in ellipses:
        l, h = _chord(xs, q)
        lo, hi = np.maximum(lo, l), np.minimum(hi, h)
    y0, y1 = v.ravel()[:, None] - 0.5, v.ravel()[:, None] + 0.5
    cover = np.clip(np.minimum(hi, y1) - np.maximum(lo, y0), 0, None)
    return (0.5 * cover @ _GW).reshape(shape)


def _signed(xy, q):
    g = ellipse_local_geometry(Conic.from_ellipse(*q), xy, iterations=10)
    return np.sum((xy - g.foot) * g.normals, axis=1), g.normals


def _coarse(q, du=0.3, dv=-0.2, da=0.3, db=-0.2):
    cu, cv, a, b, th = q
    return Conic.from_ellipse(cu + du, cv + dv, a + da, b + db, th + 0.01)


# A hole of the paper's plate seen at 60 degrees: 26 x 13 px, the ends of its
# major axis curved to rho = b^2 / a = 6.5 px.
STEEP = (40.37, 40.61, 26.0, 13.0, 0.4)


def test_blurred_disc_ridge_offset_is_the_maximum_of_the_blurred_profile():
    for rho, s2 in [(6.5, 1.08), (6.5, 2.33), (26.0, 2.33), (300.0, 1.0)]:
        prof = lambda r: (r - rho) ** 2 / (2 * s2) - np.log(special.i1e(r * rho / s2))  # noqa: E731
        r = optimize.minimize_scalar(prof, bounds=(rho - 2, rho + 1), method="bounded", options={"xatol": 1e-12}).x
        assert blurred_disc_ridge_offset(rho, s2) == pytest.approx(r - rho, abs=1e-7)
    # first order -s^2 / (2 rho) for a flat arc; 0 for a straight edge
    assert blurred_disc_ridge_offset(300.0, 1.0) == pytest.approx(-1 / 600, rel=1e-3)
    assert blurred_disc_ridge_offset(np.inf, 1.0) == 0.0


def test_ripple_coefficients_reproduce_the_fit_on_an_axis_aligned_edge():
    # The three-sample log-parabola on exact pixel values of a straight edge,
    # directly, against the harmonic model: agree to 2e-4 px (6 harmonics).
    sigma = 1.5
    j = np.arange(48.0)
    for f in (-0.4, -0.17, 0.08, 0.3):
        m = np.abs(ndimage.gaussian_filter1d(np.clip(24 + f - j + 0.5, 0, 1), sigma, order=1, mode="nearest"))
        k = int(np.argmax(m))
        vertex = parabola_vertex(np.array([[k - 1.0, k, k + 1]]), np.log(m[None, k - 1 : k + 2]))[0][0]
        assert vertex - (24 + f) == pytest.approx(ripple_error(np.array([f]), np.array([0.0]), sigma)[0], abs=2e-4)
    b = ripple_coefficients(sigma)
    assert 0.019 < b[0] < 0.022 and abs(b[1]) < 0.15 * b[0]  # 0.020 px at its largest
    # damped away for oblique edges (rows at different phases)
    assert abs(ripple_error(np.array([0.25]), np.array([np.tan(np.deg2rad(25))]), sigma)[0]) < 1e-4


def test_ripple_removed_on_a_nearly_straight_edge():
    # A disc of R = 3000 px through the image: a vertical edge whose phase
    # sweeps 0.3 px over the rows. Uncorrected: 0.020 px at the worst phase.
    R = 3000.0
    q = (40.3 - R, 40.0, R, R, 0.0)
    img = OUT + (IN - OUT) * area_image((81, 81), q)
    conic = Conic.from_ellipse(*q)
    for ripple, lo, hi in ((False, 0.015, 0.03), (True, 0.0, 0.003)):
        e = gradient_edges(img, conic, sigma_px=1.5, passes=1, correct_curvature=False, correct_ripple=ripple)
        d = _signed(e.xy, q)[0][np.abs(e.xy[:, 0] - 40.3) < 3]
        assert len(d) > 60 and lo <= np.max(np.abs(d)) < hi, (ripple, np.max(np.abs(d)))


@pytest.mark.parametrize("sigma", [1.0, 1.5])
def test_noise_free_steep_ellipse_has_no_orientation_or_curvature_bias(sigma):
    # Devernay's parabola along the pixel axis is pulled towards the centre of
    # curvature by kappa sin(phi)^2 / 2 (0.01 px at 45 deg on this hole); the
    # fit across the boundary model and the blurred-disc correction remove it.
    # Measured: mean 1e-4 px, rms 0.003 (sigma 1.5) and 0.005 px (sigma 1).
    img = OUT + (IN - OUT) * area_image((81, 81), STEEP)
    e = gradient_edges(img, _coarse(STEEP), sigma_px=sigma)
    d, n = _signed(e.xy, STEEP)
    assert len(d) > 100
    assert abs(d.mean()) < 0.001
    assert np.sqrt(np.mean(d**2)) < (0.005 if sigma == 1.5 else 0.008)
    ang = np.rad2deg(np.arctan2(np.abs(n[:, 1]), np.abs(n[:, 0])))
    diag = (ang > 35) & (ang < 55)
    assert abs(d[diag].mean()) < 0.0015  # was -0.008 px with the axis parabola
    raw = gradient_edges(img, _coarse(STEEP), sigma_px=sigma, correct_curvature=False)
    # uncorrected: inwards by s^2 / (2 rho) to first order (0.01-0.18 px here),
    # rho the true ellipse's at each point
    rho = ellipse_local_geometry(Conic.from_ellipse(*STEEP), raw.xy).radius
    s2 = sigma**2 + 1 / 12
    assert _signed(raw.xy, STEEP)[0].mean() == pytest.approx(-np.mean(s2 / (2 * rho)), rel=0.1)


def test_first_order_noise_and_correlation_span_match_monte_carlo():
    # 24 noise draws of 1 DN on one ellipse: the sd of the mean offset (what
    # moves the radius and the depth) against sigma_px * sqrt(ppi / N). The
    # MC's own sd of an sd is ~15 %: a 30 % tolerance.
    rng = np.random.default_rng(7)
    q = (40.3, 40.6, 26.0, 22.5, 0.4)
    clean = OUT + (IN - OUT) * area_image((81, 81), q)
    coarse = _coarse(q)
    means, pred = [], []
    for _ in range(24):
        e = gradient_edges(clean + rng.normal(0, 1.0, clean.shape), coarse, measured_noise=False)
        means.append(_signed(e.xy, q)[0].mean())
        pred.append(np.median(e.sigma_px) * np.sqrt(e.points_per_independent / len(e)))
    assert np.std(means, ddof=1) / np.median(pred) == pytest.approx(1.0, abs=0.3)
    assert e.points_per_independent == pytest.approx(GRADIENT_CORRELATION_SPAN * 1.5 * len(e) / (2 * np.pi * 24.2),
                                                     rel=0.1)


def test_measured_noise_sees_noise_that_lives_on_the_edge_only():
    # A path tracer's coverage noise lives on the partly covered pixels only,
    # which the flat bands' noise does not see: add 3 DN * 4 p (1 - p) there.
    # Its scatter: the variance over the noise-free image's (the detector's
    # own systematic ripple) removed.
    rng = np.random.default_rng(3)
    q = (40.3, 40.6, 26.0, 20.0, 0.9)
    p = area_image((81, 81), q)
    clean = OUT + (IN - OUT) * p
    img = clean + rng.normal(0, 0.5, p.shape) + rng.normal(0, 3.0, p.shape) * 4 * p * (1 - p)
    first = gradient_edges(img, _coarse(q), measured_noise=False)
    both = gradient_edges(img, _coarse(q))
    var0 = np.var(_signed(gradient_edges(clean, _coarse(q)).xy, q)[0])
    actual = np.sqrt(np.var(_signed(both.xy, q)[0]) - var0)
    assert np.median(first.sigma_px) < 0.6 * actual  # blind to it
    assert np.median(both.sigma_px) == pytest.approx(actual, rel=0.2)


def test_band_noise_is_not_quantised_by_the_mad():
    # 1 DN of noise on 8-bit data: 1.4826 MAD reads 1.48 DN (the MAD is an
    # integer); the clipped sd reads the truth.
    rng = np.random.default_rng(1)
    q = (40.3, 40.6, 20.0, 18.0, 0.0)
    img = np.round(OUT + (IN - OUT) * area_image((81, 81), q) + rng.normal(0, 1.0, (81, 81)))
    sd_in, sd_out = band_noise_sd(img, Conic.from_ellipse(*q), 5.0, 12.0)
    assert sd_in == pytest.approx(1.0 * np.sqrt(1 + 1 / 12), rel=0.1)
    assert sd_out == pytest.approx(1.0 * np.sqrt(1 + 1 / 12), rel=0.1)


def test_subtract_wall_step_recovers_the_first_ridge():
    # Two Gaussian ridges 2 px apart, the second a tenth of the first: the
    # plain three-sample fit is pulled out by ~0.07 px; the subtraction is exact.
    s2 = 1.5**2 + 1 / 12
    d = np.array([[-1.1, -0.1, 0.9], [-0.7, 0.3, 1.3]])
    true = np.array([-0.05, 0.2])
    g = lambda x: np.exp(-0.5 * x**2 / s2)  # noqa: E731
    mags = 50 * g(d - true[:, None]) + 5 * g(d - true[:, None] - 2.0)
    plain = parabola_vertex(d, np.log(mags))[0]
    assert np.all(plain - true > 0.04)
    vertex, a, _, valid = subtract_wall_step(d, mags, d - true[:, None] - 2.0, 0.1, s2)
    assert valid.all() and np.max(np.abs(vertex - true)) < 1e-6
    assert -1 / (2 * a) == pytest.approx(np.full(2, s2), rel=1e-6)


def _aperture_scene(wall):
    # A thick plate's hole at ~20 deg: the back rim's image shifted 3 px
    # (the crescent of lit wall up to 3 px wide), levels as rendered.
    front = (40.4, 40.3, 24.0, 22.0, 0.3)
    back = (43.2, 41.3, 24.0, 22.0, 0.3)
    img = (OUT + (wall - OUT) * area_image((81, 81), front)
           + (IN - wall) * area_image((81, 81), front, back))
    rims = RimPair(Conic.from_ellipse(*front), Conic.from_ellipse(*back))
    return img, rims


def test_wall_model_removes_the_second_step_on_the_back_rim_arc():
    img, rims = _aperture_scene(wall=25.0)
    coarse = Conic.from_ellipse(41.8, 40.8, 22.5, 21.0, 0.3)
    res = {}
    for model in (False, True):
        e = subpixel_edges(img, coarse, method="gradient", rims=rims, wall_model=model)
        geo, d, lab = aperture_local_geometry(rims, e.xy)
        gap = np.abs(np.subtract(*[np.sum((e.xy - g.foot) * g.normals, axis=1)
                                   for g in (ellipse_local_geometry(c, e.xy) for c in rims)]))
        clear = gap > 1.0  # where the crescent is at least 1 px wide, away from the corners
        res[model] = (d[clear & (lab == 1)], d[clear & (lab == 0)])
    back_plain, back_model = res[False][0], res[True][0]
    assert len(back_model) > 30
    assert back_plain.mean() > 0.02  # pulled out by the wall-face ridge
    assert abs(back_model.mean()) < 0.005 and np.sqrt(np.mean(back_model**2)) < 0.012
    assert abs(res[True][1].mean()) < 0.003  # the front-rim arc: one step, untouched


def test_bad_arguments_raise_typed_errors():
    img = OUT + (IN - OUT) * area_image((60, 60), (30, 30, 10, 10, 0))
    with pytest.raises(InvalidInputError, match="sigma_px"):
        gradient_edges(img, Conic.from_ellipse(30, 30, 10, 10, 0), sigma_px=np.nan)
    with pytest.raises(InvalidInputError, match="RimPair"):
        gradient_edges(img, Conic.from_ellipse(30, 30, 10, 10, 0), rims=(1, 2))
