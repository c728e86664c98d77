"""Gradient-based subpixel edges: Devernay's interpolated gradient maxima.

The image is smoothed by a Gaussian of standard deviation ``sigma_px`` and
differentiated (``scipy.ndimage.gaussian_filter`` with ``order``); a pixel
is an edge pixel where the gradient magnitude ``M`` is a maximum along the
image axis closest to the gradient direction (Devernay 1995: comparing with
the two axis neighbours, rather than interpolating ``M`` along the gradient,
makes the subpixel offset along that axis exact for a straight edge). The
offset is the vertex of a parabola through the three samples; we fit it to
``log M`` (a Gaussian fit), which is exact for the Gaussian profile of a
smoothed step,

    eta = (log M_- - log M_+) / (2 (log M_- - 2 log M_0 + log M_+)),

and whose curvature gives the profile's width ``s^2`` (smoothing, optical
blur and the pixel's 1/12 together) along the normal.

Curvature bias. On a blob with radius of curvature ``rho`` the smoothed
edge is the straight-edge profile shifted towards the centre of curvature
by ``s^2 / (2 rho)`` to leading order (the kernel's tangential spread
samples the curved boundary; equivalently, the disc's blurred profile is
``exp(-(r-R)^2 / 2 s^2) I1e(r R / s^2)``, whose maximum is at
``R - s^2 / (2R) + O(s^4 / R^3)``). With ``correct_curvature`` each point is
moved out along its normal by ``s^2 / (2 rho)``, with ``s^2`` the median of
the measured widths and ``rho`` from an ellipse through the points.

Noise: to first order, ``eta`` is a linear function of ``log M`` at the three
samples, and ``M`` of the gradient component along the normal; the three
samples share the filter's support, so their covariance is the white pixel
noise's variance times the derivative kernels' autocorrelation at lags 0, 1
and 2 (:func:`_offset_sd`; ignoring it, as ``sqrt(2) sd(M) / (2 |M_- - 2 M_0
+ M_+|)`` does, made ``sigma_px`` 2.6x too small on blurred images).
Neighbouring points share the filter's support too: about
:data:`GRADIENT_CORRELATION_SPAN` ``* sigma_px`` px of arc per independent point
(:attr:`EdgePoints.points_per_independent`).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ._errors import InvalidInputError
from .edges import (
    EdgePoints,
    RimPair,
    aperture_local_geometry,
    as_image,
    blob_levels,
    check_count,
    coarse_conic,
    ellipse_local_geometry,
    fit_coarse_ellipse,
)


#: Arc length (in filter sigmas) per independent gradient edge point: the
#: points' errors share the smoothing kernel's support along the edge. A
#: Monte Carlo of the mean radius of an area-sampled disc (R = 22 px, sigma
#: 1, blur 0 and 1, 40 noise draws) gives 2.2 points per independent one at
#: 0.9 points per px of arc: 2.45 sigma (the autocorrelation of a Gaussian
#: would give sqrt(4 pi) = 3.5; the log-parabola's differencing shortens it).
GRADIENT_CORRELATION_SPAN = 2.45


def _roi(conic, shape, margin):
    e = conic.to_ellipse()
    h, w = shape
    u0, u1 = max(int(np.floor(e.cu - e.a - margin)), 0), min(int(np.ceil(e.cu + e.a + margin)) + 1, w)
    v0, v1 = max(int(np.floor(e.cv - e.a - margin)), 0), min(int(np.ceil(e.cv + e.a + margin)) + 1, h)
    return u0, u1, v0, v1


def _gradient_autocorrelation(sigma: float) -> np.ndarray:
    """Autocorrelations of the two derivative-of-Gaussian kernels per unit
    white pixel noise: ``A[i, j, k]`` = cov(g_i(x), g_j(x + k e_axis(k)))
    for components i, j in (u, v) and lags k = 0..4 where lags 0-2 run
    along u and 3-4 (lags 1, 2) along v."""
    size = int(8 * sigma) + 9
    delta = np.zeros((size, size))
    delta[size // 2, size // 2] = 1.0
    ku = ndimage.gaussian_filter(delta, sigma, order=(0, 1))
    kv = ndimage.gaussian_filter(delta, sigma, order=(1, 0))
    kern = (ku, kv)
    shifts = ((0, 0), (0, 1), (0, 2), (1, 0), (2, 0))  # (dv, du)
    A = np.empty((2, 2, len(shifts)))
    for i in range(2):
        for j in range(2):
            for k, (dv, du) in enumerate(shifts):
                A[i, j, k] = np.sum(kern[i] * np.roll(kern[j], (dv, du), axis=(0, 1)))
    return A


def _offset_sd(eta, curv, m, normals, horiz, A, noise_var):
    """First-order sd of the offset ``eta`` (along the axis) from white pixel
    noise of variance ``noise_var``, with the three magnitude samples'
    correlation through the filter: ``M ~ g . n`` to first order, so
    cov(M_a, M_b) = noise_var n^T A(b - a) n, and
    d eta / d(log M_-, log M_0, log M_+) = ((1/2 - eta), 2 eta, -(1/2 + eta)) / curv."""
    lag = np.where(horiz[:, None], [[0, 1, 2]], [[0, 3, 4]])  # lags 0, 1, 2 along the axis
    nu, nv = normals[:, 0], normals[:, 1]
    # symmetrised directional autocorrelation R(k) = n^T A(k) n
    R = (nu**2)[:, None] * A[0, 0][lag] + (nv**2)[:, None] * A[1, 1][lag] + (nu * nv)[:, None] * (A[0, 1] + A[1, 0])[lag]
    c = np.column_stack([(0.5 - eta) / m[:, 0], 2 * eta / m[:, 1], -(0.5 + eta) / m[:, 2]]) / curv[:, None]
    r0, r1, r2 = R[:, 0], R[:, 1], R[:, 2]
    var = (c[:, 0] ** 2 + c[:, 1] ** 2 + c[:, 2] ** 2) * r0 + 2 * r1 * (c[:, 0] * c[:, 1] + c[:, 1] * c[:, 2])
    var += 2 * r2 * c[:, 0] * c[:, 2]
    return np.sqrt(np.maximum(var * noise_var, 0.0))


def _maxima(img, conic, sigma, band_px):
    """Devernay edge pixels near the coarse ellipse: positions, outward
    normals, profile widths s^2 and first-order sd (before any correction)."""
    margin = int(np.ceil(4 * sigma)) + band_px + 3
    u0, u1, v0, v1 = _roi(conic, img.shape, margin)
    roi = img[v0:v1, u0:u1]
    gu = ndimage.gaussian_filter(roi, sigma, order=(0, 1), mode="nearest")  # d/du: axis 1 is u
    gv = ndimage.gaussian_filter(roi, sigma, order=(1, 0), mode="nearest")
    mag = np.hypot(gu, gv)
    vv, uu = np.mgrid[1 : roi.shape[0] - 1, 1 : roi.shape[1] - 1]
    pts = np.column_stack([uu.ravel() + u0, vv.ravel() + v0]).astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):  # the centre's zero gradient
        near = np.abs(conic.sampson_distance(pts)) <= band_px
    r, c = vv.ravel()[near], uu.ravel()[near]
    horiz = np.abs(gu[r, c]) >= np.abs(gv[r, c])
    dr, dc = np.where(horiz, 0, 1), np.where(horiz, 1, 0)
    m0, mm, mp = mag[r, c], mag[r - dr, c - dc], mag[r + dr, c + dc]
    is_max = (m0 > mm) & (m0 >= mp) & (mm > 0) & (mp > 0)
    r, c, dr, dc, horiz, m0, mm, mp = (x[is_max] for x in (r, c, dr, dc, horiz, m0, mm, mp))
    lm, l0, lp = np.log(mm), np.log(m0), np.log(mp)
    curv = lm - 2 * l0 + lp  # < 0 at a maximum
    eta = 0.5 * (lm - lp) / curv
    normals = -np.column_stack([gu[r, c], gv[r, c]]) / m0[:, None]
    xy = np.column_stack([c + u0 + eta * dc, r + v0 + eta * dr]).astype(np.float64)
    along = np.where(horiz, np.abs(normals[:, 0]), np.abs(normals[:, 1]))  # |cos| axis-to-normal
    s2 = -along**2 / curv
    mags = np.column_stack([mm, m0, mp])
    return xy, normals, s2, (eta, curv, mags, horiz), along, int((~is_max).sum())


def gradient_edges(
    image,
    boundary,
    *,
    sigma_px: float = 1.0,
    correct_curvature: bool = True,
    band_px: int = 2,
    passes: int = 2,
    rims: RimPair | None = None,
) -> EdgePoints:
    """Devernay subpixel edges of Gaussian-smoothed gradient maxima.

    Parameters
    ----------
    image : (H, W) array
        Grey-level image.
    boundary : Blob, Ellipse or Conic
        Coarse boundary, within ``band_px - 1`` pixels of the edge.
    sigma_px : float
        Standard deviation of the Gaussian derivative filter (pixels).
    correct_curvature : bool
        Remove the ``s^2 / (2 rho)`` curvature bias (module docstring).
    band_px : int
        Candidate pixels lie within this distance of the coarse boundary.
    passes : int
        Passes; each after the first searches along an ellipse fitted to the
        previous pass's points.
    rims : RimPair, optional
        The images of a through-hole's two rims: the curvature correction then
        takes each point's radius of curvature from the rim it lies on rather
        than from an ellipse through the whole (non-elliptic) aperture.

    Returns
    -------
    EdgePoints
        About one point per boundary pixel, ``method="gradient"``;
        ``normals`` point from the inside level to the outside one.

    References
    ----------
    F. Devernay, "A non-maxima suppression method for edge detection with
    sub-pixel accuracy", INRIA RR-2724, 1995.
    """
    img = as_image(image)
    sigma = float(sigma_px)
    if not np.isfinite(sigma) or sigma < 0.3:
        raise InvalidInputError(f"sigma_px must be >= 0.3 (a sampled Gaussian below that is not one), got {sigma_px}")
    conic = coarse_conic(boundary)
    levels = blob_levels(img, conic, inner_px=3 * sigma + 2.5, outer_px=3 * sigma + 8.0)
    sign = 1.0 if levels.inside > levels.outside else -1.0
    A = _gradient_autocorrelation(sigma)
    # An edge pixel's noise lies between the two sides': their mean variance.
    noise_var = 0.5 * (levels.sigma_inside**2 + levels.sigma_outside**2)
    for k in range(max(int(passes), 1)):
        xy, normals, s2, (eta, curv, mags, horiz), along, n_rej = _maxima(img, conic, sigma, int(band_px))
        sd = _offset_sd(eta, curv, mags, normals, horiz, A, noise_var) * along
        normals = sign * normals
        pts = check_count(EdgePoints(xy, normals, sd, "gradient", (levels.inside, levels.outside), None, n_rej))
        conic = fit_coarse_ellipse(pts.xy)
    shift = np.zeros(len(xy))
    profile_sigma = float(np.sqrt(np.median(s2)))
    if correct_curvature:
        if rims is None:
            rho = ellipse_local_geometry(conic, xy).radius
        elif isinstance(rims, RimPair):
            rho = aperture_local_geometry(rims, xy)[0].radius
        else:
            raise InvalidInputError(f"rims must be an estimate.edges.RimPair, got {type(rims).__name__}")
        shift = float(np.median(s2)) / (2 * rho)
        xy = xy + shift[:, None] * normals
    arc = np.sum(np.linalg.norm(np.diff(conic.boundary_points(721), axis=0), axis=1))
    per_independent = max(GRADIENT_CORRELATION_SPAN * sigma * len(xy) / arc, 1.0)
    return EdgePoints(xy, normals, sd, "gradient", (levels.inside, levels.outside), shift, n_rej, profile_sigma,
                      float(per_independent))


def estimate_blur_px(image, boundary, *, sigma_px: float = 1.0) -> float:
    """Standard deviation (pixels) of the image's own blur at a blob's edge.

    The median width ``s`` of the log-gradient profiles across the edge
    (:func:`gradient_edges`) is the blur, the filter and the pixel's box in
    quadrature: ``blur^2 = s^2 - sigma_px^2 - 1/12`` (clipped at 0).
    """
    s = gradient_edges(image, boundary, sigma_px=sigma_px, correct_curvature=False).profile_sigma_px
    return float(np.sqrt(max(s * s - sigma_px**2 - 1.0 / 12.0, 0.0)))


__all__ = ["gradient_edges", "estimate_blur_px"]
