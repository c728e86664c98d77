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

Noise: to first order, ``sd(eta) = sqrt(2) sd(M) / (2 |M_- - 2 M_0 + M_+|)``
along the axis, with ``sd(M)`` the filtered noise; the three samples'
correlation through the filter is ignored.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ._errors import InvalidInputError
from .edges import (
    EdgePoints,
    as_image,
    blob_levels,
    check_count,
    coarse_conic,
    ellipse_local_geometry,
    fit_coarse_ellipse,
)


def _roi(conic, shape, margin):
    e = conic.to_ellipse()
    h, w = shape
    u0, u1 = max(int(np.floor(e.cu - e.a - margin)), 0), min(int(np.ceil(e.cu + e.a + margin)) + 1, w)
    v0, v1 = max(int(np.floor(e.cv - e.a - margin)), 0), min(int(np.ceil(e.cv + e.a + margin)) + 1, h)
    return u0, u1, v0, v1


def _filtered_noise_gain(sigma: float) -> float:
    """Standard deviation of one gradient component per unit white pixel noise."""
    size = int(8 * sigma) + 9
    delta = np.zeros((size, size))
    delta[size // 2, size // 2] = 1.0
    return float(np.sqrt(np.sum(ndimage.gaussian_filter(delta, sigma, order=(0, 1)) ** 2)))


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
    lin_curv = np.abs(mm - 2 * m0 + mp)
    return xy, normals, s2, lin_curv, along, int((~is_max).sum())


def gradient_edges(
    image,
    boundary,
    *,
    sigma_px: float = 1.0,
    correct_curvature: bool = True,
    band_px: int = 2,
    passes: int = 2,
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
    gain = _filtered_noise_gain(sigma) * max(levels.sigma_inside, levels.sigma_outside)
    for k in range(max(int(passes), 1)):
        xy, normals, s2, lin_curv, along, n_rej = _maxima(img, conic, sigma, int(band_px))
        normals = sign * normals
        sd = np.sqrt(2) * gain / (2 * np.maximum(lin_curv, 1e-300)) * along
        pts = check_count(EdgePoints(xy, normals, sd, "gradient", (levels.inside, levels.outside), None, n_rej))
        conic = fit_coarse_ellipse(pts.xy)
    shift = np.zeros(len(xy))
    profile_sigma = float(np.sqrt(np.median(s2)))
    if correct_curvature:
        rho = ellipse_local_geometry(conic, xy).radius
        shift = float(np.median(s2)) / (2 * rho)
        xy = xy + shift[:, None] * normals
    return EdgePoints(xy, normals, sd, "gradient", (levels.inside, levels.outside), shift, n_rej, profile_sigma)


def estimate_blur_px(image, boundary, *, sigma_px: float = 1.0) -> float:
    """Standard deviation (pixels) of the image's own blur at a blob's edge.

    The median width ``s`` of the log-gradient profiles across the edge
    (:func:`gradient_edges`) is the blur, the filter and the pixel's box in
    quadrature: ``blur^2 = s^2 - sigma_px^2 - 1/12`` (clipped at 0).
    """
    s = gradient_edges(image, boundary, sigma_px=sigma_px, correct_curvature=False).profile_sigma_px
    return float(np.sqrt(max(s * s - sigma_px**2 - 1.0 / 12.0, 0.0)))


__all__ = ["gradient_edges", "estimate_blur_px"]
