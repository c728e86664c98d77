"""The limb detector on synthetic outlines whose truth is exact.

Images: a disc of radius 30 px (a ball's orthographic outline) with the
shading a ball makes (``S0 + S1 u``, ``u = sqrt(1 - (rho/R)^2)`` the normal's
tilt towards the camera), area-sampled by 16 x 16 subpixels, optionally
blurred; no renderer.
"""

import numpy as np
import pytest
from scipy import ndimage

import estimate
from estimate import InvalidInputError, LimbOptions, limb_edges
from estimate.edges.limb import profile_basis

CENTRE = (50.3, 48.7)
RADIUS = 30.0


def shaded_disc(inside=(0.06, -0.05), outside=1.0, radius=RADIUS, size=100, sub=16, blur_px=0.0):
    """Area mean over each pixel of ``outside`` beyond the disc and
    ``S0 + S1 u`` on it, after a Gaussian blur of ``blur_px`` (applied to the
    subpixels: a continuous blur before the pixels' area sampling)."""
    g = (np.arange(size * sub) + 0.5) / sub - 0.5
    U, V = np.meshgrid(g, g)
    rho = np.hypot(U - CENTRE[0], V - CENTRE[1])
    u = np.sqrt(np.clip(1.0 - (rho / radius) ** 2, 0.0, 1.0))
    f = np.where(rho < radius, inside[0] + inside[1] * u, outside)
    if blur_px:
        f = ndimage.gaussian_filter(f, blur_px * sub, mode="nearest")
    return f.reshape(size, sub, size, sub).mean(axis=(1, 3))


def true_conic(radius=RADIUS):
    return estimate.Conic.from_ellipse(CENTRE[0], CENTRE[1], radius, radius, 0.0)


def _offsets(points, radius=RADIUS):
    return np.hypot(points[:, 0] - CENTRE[0], points[:, 1] - CENTRE[1]) - radius


def test_profile_basis_matches_a_brute_force_average():
    rng = np.random.default_rng(1)
    n = 12
    x = rng.uniform(-2.5, 2.5, n)
    phi = rng.uniform(0, np.pi / 2, n)
    phi[:3] = 0.004  # slivers: the box side along the normal below MIN_BOX_SIDE
    a, b = np.abs(np.cos(phi)), np.abs(np.sin(phi))
    R = np.full(n, 25.0)
    for kernel, var in (("gaussian", 0.0), ("gaussian", 0.3**2), ("disc", 0.5)):
        m = 240 if var == 0 else 60  # subpixels per side: the brute force is good to ~1/(2 m) of the step
        s = (np.arange(m) + 0.5) / m - 0.5
        S1, S2 = np.meshgrid(s, s)
        val, _ = profile_basis(x, a, b, var, R, ("step", "u", "u2"), kernel)
        if kernel == "gaussian":
            z = np.linspace(-6, 6, 481) if var else np.zeros(1)
            w = np.exp(-0.5 * z**2) / np.sum(np.exp(-0.5 * z**2))
            scale = np.sqrt(var)
        else:
            z = np.linspace(-1, 1, 801)
            w = np.sqrt(1 - z**2) / np.sum(np.sqrt(1 - z**2))
            scale = 2 * np.sqrt(var)
        for i in range(n):
            t = (x[i] + a[i] * S1.ravel() + b[i] * S2.ravel())[None, :] + scale * z[:, None]
            y = np.maximum(-t, 0.0)
            q = np.minimum(y / R[i], 1.0)
            expect = [(w[:, None] * f).sum(0).mean() for f in ((t < 0) * 1.0, np.sqrt(q * (2 - q)), q * (2 - q))]
            np.testing.assert_allclose(val[i], expect, atol=0.6 / m, err_msg=f"{kernel} var {var} x {x[i]:.2f}")


@pytest.mark.parametrize("inside, outside", [((0.06, -0.05), 1.0), ((0.45, 0.05), 0.0)], ids=["silhouette", "lit"])
def test_limb_points_on_the_shaded_outline(inside, outside):
    img = shaded_disc(inside, outside)
    blob = estimate.detect_holes(img, polarity="dark" if outside > inside[0] else "bright").blobs[0]
    e = limb_edges(img, blob)
    off = _offsets(e.xy)
    # noise-free: only the 16 x 16 supersampling's coverage error (1/256 of the step per pixel)
    assert abs(off.mean()) < 2e-3, off.mean()
    assert np.sqrt(np.mean(off**2)) < 0.01
    assert e.method == "limb" and e.profile_sigma_px < 0.05 and len(e) >= 40
    # the step detectors' flat levels miss this outline inwards
    g = estimate.subpixel_edges(img, blob, "gradient")
    assert _offsets(g.xy).mean() < -0.01


def test_limb_points_through_a_blur():
    img = shaded_disc(blur_px=0.8)
    blob = estimate.detect_holes(img, polarity="dark").blobs[0]
    e = limb_edges(img, blob)
    assert abs(_offsets(e.xy).mean()) < 3e-3
    assert abs(e.profile_sigma_px - 0.8) < 0.05


def test_point_sds_match_their_scatter_over_noise_draws():
    clean = shaded_disc()
    blob = estimate.detect_holes(clean, polarity="dark").blobs[0]
    coarse = estimate.Conic.from_ellipse(CENTRE[0] + 0.2, CENTRE[1] - 0.1, RADIUS + 0.3, RADIUS - 0.2, 0.3)
    rng = np.random.default_rng(7)
    draws, sds = [], []
    for _ in range(12):
        e = limb_edges(clean + rng.normal(0.0, 0.02, clean.shape), coarse)
        draws.append(_offsets(e.xy))
        sds.append(e.sigma_px)
    ratio = np.median(np.std(draws, axis=0) / np.mean(sds, axis=0))
    # 12 draws give each point's sd to +-20 %; the median over ~47 points to a few percent
    assert 0.8 < ratio < 1.2, ratio
    del blob


def test_bad_options_raise_typed_errors():
    img = shaded_disc()
    blob = estimate.detect_holes(img, polarity="dark").blobs[0]
    with pytest.raises(InvalidInputError, match="shading"):
        LimbOptions(shading="glossy")
    with pytest.raises(InvalidInputError, match="kernel"):
        LimbOptions(kernel="box")
    with pytest.raises(InvalidInputError, match="band_px"):
        LimbOptions(band_px=1.0)
    with pytest.raises(InvalidInputError, match="unknown option 'half_width'"):
        limb_edges(img, blob, half_width=3)
