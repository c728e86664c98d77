"""Band windows of the moment detector (estimate.edges.moment.band) on exactly
area-sampled ellipses: exact without noise, about half (band) or a third
(matched) of the square window's noise with it, and an honest sigma_px."""

import numpy as np
import pytest
from scipy import ndimage

from estimate import Circle, Ellipse, InvalidInputError, fit_ellipse
from estimate import Conic, project_circle, split_rims, subpixel_edges
from estimate.edges.geometry import ellipse_local_geometry
from estimate.edges.moment.area import model_area, model_area_blurred, pixel_disc_area, window_ellipse_area
from estimate.edges.moment.band import band_area, pixel_coverages

from tests.support.rim_images import K as RIM_K
from tests.support.rim_images import lit_wall_image, rims_at

LO, HI = 0.1, 0.9
CU, CV = 50.3, 48.2


def _ellipse_image(shape, conic, blur=0.0):
    """Exact area coverage of each pixel by the ellipse (window_ellipse_area, h = 0)."""
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]]
    img = LO + (HI - LO) * window_ellipse_area(conic, np.column_stack([u.ravel(), v.ravel()]), 0).reshape(shape)
    return ndimage.gaussian_filter(img, blur) if blur else img


def _offsets(conic, e):
    """Signed distance (px, > 0 outside) of the edge points to the true ellipse."""
    g = ellipse_local_geometry(conic, e.xy)
    return np.sum((e.xy - g.foot) * g.normals, axis=1)


def test_band_model_tiles_the_square_window():
    # All (2h+1)^2 pixels with weight 1 tile the square: the sum of their exact
    # coverages is the square model's area (estimate.edges.moment.area.model_area).
    rng = np.random.default_rng(0)
    m, h = 50, 4
    normals = rng.normal(size=(m, 2))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    rho, d = rng.uniform(6, 80, m), rng.uniform(-3, 3, m)
    k = np.arange(-h, h + 1)
    dv, du = np.meshgrid(k, k, indexing="ij")
    off = np.broadcast_to(np.column_stack([du.ravel(), dv.ravel()]).astype(float), (m, (2 * h + 1) ** 2, 2))
    area = band_area(d, normals, rho, off, np.ones(off.shape[:2]))
    assert area == pytest.approx(model_area(d, normals, rho, h), abs=1e-9)
    # Blurred: G_s * 1_W is the sum of the pixels' G_s * 1_p, so the pixels'
    # blurred coverages add up to the blurred window model (to the
    # quadratures' accuracy, 32 nodes per pixel against the window's 64).
    blurred = np.sum(pixel_coverages(d, normals, rho, off, 0.5), axis=1)
    assert blurred == pytest.approx(model_area_blurred(d, normals, rho, h, 0.5), abs=2e-3)
    # A disc of radius 30 through the pixel's centre: half the pixel less the
    # cap, 1/2 - integral over |x| < 1/2 of (30 - sqrt(900 - x^2)).
    chord = 0.5 * np.sqrt(900 - 0.25) + 900 * np.arcsin(0.5 / 30)
    assert pixel_disc_area(np.array([[0.0, -30.0]]), 30.0)[0] == pytest.approx(chord - 29.5, abs=1e-9)


@pytest.mark.parametrize("tilt_deg, radius", [(0, 10), (0, 40), (30, 20), (60, 10), (60, 20), (60, 40)])
def test_band_noise_free_within_0p002(tilt_deg, radius):
    # The model is exact for any fixed set of weighted pixels; the residual is
    # the passes' convergence of the geometry (5 passes: measured <= 5e-4 px
    # for every window, against 0.002-0.007 px after 3 at R = 10, as the
    # square's). 60 deg, R = 10 has a radius of curvature of 2.5 px at the
    # ends of the major axis.
    b = radius * np.cos(np.deg2rad(tilt_deg))
    conic = Conic.from_ellipse(CU, CV, radius, b, 0.4)
    img = _ellipse_image((100, 100), conic)
    coarse = Ellipse(CU + 0.4, CV - 0.2, radius + 0.4, b - 0.3, 0.42)
    for window in ("square", "band", "matched"):
        e = subpixel_edges(img, coarse, window=window, passes=5)
        err = _offsets(conic, e)
        assert len(e) > 4 * radius and np.max(np.abs(err)) < 0.002, (window, np.max(np.abs(err)))


def test_band_noise_half_of_the_square():
    # 40 draws of white pixel noise (1.25 % of the contrast) on an R = 16 px
    # ellipse at 30 deg, one pass on the true ellipse (the same windows every
    # draw). Measured (px): per-point RMS 0.0127 square, 0.0058 band, 0.0044
    # matched (2.2x, 2.9x); centre RMS (geometric fit) 0.0075, 0.0037, 0.0029
    # (2.0x, 2.6x: the band gains less on the centre than on the points, its
    # errors are correlated over more of the arc, see estimate.edges.moment.band;
    # 1.8x with 3 passes at R = 20, bench/bench_edges_band.py). Issue #5's
    # floor is 1.8x; the bounds leave ~12 % for the 40 draws' own scatter.
    conic = Conic.from_ellipse(CU, CV, 16.0, 16.0 * np.cos(np.deg2rad(30)), 0.4)
    clean = _ellipse_image((100, 100), conic)
    noise = 0.01
    rng = np.random.default_rng(7)
    stats = {w: {"err": [], "centre": [], "sigma": [], "gain": []} for w in ("square", "band", "matched")}
    for _ in range(40):
        img = clean + rng.normal(0, noise, clean.shape)
        for w, s in stats.items():
            e = subpixel_edges(img, conic, window=w, passes=1)
            s["err"].append(_offsets(conic, e))
            s["centre"].append(np.asarray(fit_ellipse(e.xy).ellipse[:2]) - (CU, CV))
            s["sigma"].append(e.sigma_px)
            s["gain"].append(np.mean(np.abs(e.common_gain_px[:, 0])))
    rms, centre = {}, {}
    for w, s in stats.items():
        err = np.array(s["err"])  # (draws, points): the same windows every draw
        rms[w] = np.sqrt(np.mean(err**2))
        centre[w] = np.sqrt(np.mean(np.sum(np.array(s["centre"]) ** 2, axis=1)))
        # sigma_px is each point's own noise; the scatter also holds the
        # common-level errors (measured scatter / sigma: 1.10 square, 1.05
        # band, 1.04 matched).
        scatter = np.sqrt(np.mean(np.var(err, axis=0)))
        assert 0.85 < scatter / np.sqrt(np.mean(np.array(s["sigma"]) ** 2)) < 1.15, w
    assert rms["square"] / rms["band"] > 1.8
    assert rms["square"] / rms["matched"] > 2.4
    assert centre["square"] / centre["matched"] > 1.8
    assert centre["square"] / centre["band"] > 1.7
    # The common-level gains (A_in / (C l)) fall with the band's inside area.
    assert np.mean(stats["square"]["gain"]) > 3 * np.mean(stats["band"]["gain"])


def test_band_blurred_disc():
    # A gaussian-filtered area-sampled disc (blur 0.7 px) with the blurred
    # per-pixel model: the square's accuracy (the existing bound, < 0.01 px;
    # both measured 0.0005 px max at R = 20, 0 deg).
    conic = Conic.from_ellipse(CU, CV, 12.0, 12.0, 0.0)
    img = _ellipse_image((100, 100), conic, blur=0.7)
    coarse = Ellipse(CU + 0.3, CV - 0.2, 12.3, 11.8, 0.1)
    sq = _offsets(conic, subpixel_edges(img, coarse, blur_px=0.7))
    band = _offsets(conic, subpixel_edges(img, coarse, blur_px=0.7, window="band", passes=2))
    assert np.max(np.abs(band)) < 0.01 and abs(band.mean() - sq.mean()) < 0.002


def test_band_thick_plate_keeps_the_wall_windows_square():
    # A 6 mm plate's hole at 30 deg (tests/support/rim_images.py's geometry):
    # the back-rim windows on the lit-wall model are the square's, bit for
    # bit; the front-rim arc's band points lie on the front rim.
    front, rims = rims_at(30.0)
    img = lit_wall_image(rims)
    coarse = project_circle(Circle(front.center - 3.0 * front.normal, front.normal, 12.0), RIM_K)
    opts = dict(method="moment", rims=rims, local_outside=True)
    sq = subpixel_edges(img, coarse, **opts)
    band = subpixel_edges(img, coarse, window="band", **opts)
    lab_sq = split_rims(sq.xy, *rims, corner_margin_px=0.0).labels
    sp = split_rims(band.xy, *rims, corner_margin_px=0.0)
    assert np.array_equal(band.xy[sp.labels == 1], sq.xy[lab_sq == 1])
    far = np.min(np.linalg.norm(band.xy[:, None] - sp.corners[None], axis=2), axis=1) > 6.5
    front_err = np.max(sp.distances, axis=1)[far & (sp.labels == 0)]
    assert len(front_err) > 40 and np.sqrt(np.mean(front_err**2)) < 0.006


def test_band_bad_options_raise():
    conic = Conic.from_ellipse(CU, CV, 15.0, 12.0, 0.3)
    img = _ellipse_image((100, 100), conic)
    with pytest.raises(InvalidInputError, match="window must be one of"):
        subpixel_edges(img, conic, window="disc")
    for bad in (0.0, -1.0, np.nan, "wide"):
        with pytest.raises(InvalidInputError, match="band_px"):
            subpixel_edges(img, conic, window="band", band_px=bad)
    with pytest.raises(InvalidInputError, match="band_px applies"):
        subpixel_edges(img, conic, band_px=1.0)
    with pytest.raises(InvalidInputError, match="blur_px = 0"):
        subpixel_edges(img, conic, window="matched", blur_px=0.5)
