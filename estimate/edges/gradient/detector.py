"""Gradient-based subpixel edges: Devernay's gradient maxima, interpolated
across the boundary model.

The image is smoothed by a Gaussian of standard deviation ``sigma_px`` and
differentiated (``scipy.ndimage.gaussian_filter`` with ``order``); a pixel
is an edge pixel where the gradient magnitude ``M`` is a maximum along the
image axis closest to the gradient direction (Devernay 1995: comparing with
the two axis neighbours, rather than interpolating ``M`` along the gradient,
needs no interpolation of ``M`` between pixels).

Subpixel offset. Devernay fits a parabola to the three samples as a function
of the position *along the axis*; on a boundary of curvature ``kappa`` whose
normal makes an angle ``phi`` with the axis, the distance to the edge along
the axis is ``x cos(phi) + kappa x^2 sin(phi)^2 / 2``, the profile is not
symmetric in ``x`` and the vertex moves by ``kappa sin(phi)^2 / 2`` along the
normal (0.01 px at 45 degrees on a 26 px hole, always towards the centre of
curvature). Here the abscissa of each sample is instead its signed distance
``d_i`` to the boundary model (the coarse ellipse fitted to the previous
pass's points, or the two rims' images, :class:`estimate.RimPair`),
measured along that model's normal, and the parabola is fitted to
``y_i = log M_i`` (a Gaussian fit, exact for the Gaussian profile of a
smoothed step):

    log M(d) ~ -(d - d*)^2 / (2 s^2):  d* = vertex, s^2 = -1 / (2 a)

(:func:`estimate.edges.gradient.noise.parabola_vertex`), with ``s^2`` the
profile's width (smoothing, optical blur and the pixel's 1/12 together).
The edge point is the model's foot point of the middle sample moved by
``d*`` along the model's normal.

Curvature bias. The ridge of the smoothed gradient of a curved edge lies
towards its centre of curvature: by ``s^2 / (2 rho)`` to first order, exactly
by the blurred-disc offset of :mod:`estimate.edges.gradient.curvature` for
the osculating circle of radius ``rho``; with ``correct_curvature`` each
point is moved out by it, with ``s^2`` the median of the measured widths.

Phase ripple. On an area-sampled image (box pixels) the log-parabola
through three samples misses a straight edge by a periodic function of the
edge's subpixel phase (0.042 px at its largest for ``sigma = 1``, 0.020 px
for 1.5), damped on oblique edges: :mod:`estimate.edges.gradient.ripple`
computes it from the filter's own taps and removes it (``correct_ripple``).

Thick plates. With ``rims``, the back-rim arc of the aperture has the lit
wall and then the front face beyond it: the second step's ridge, within the
filter's reach, is subtracted (:mod:`estimate.edges.gradient.wall`).

Filter width. :data:`DEFAULT_SIGMA_PX` = 1.5: against sigma = 1 the ripple
to remove is half as large, the noise of a boundary's mean offset (what
moves the radius and the depth) 10 % larger (Monte Carlo on 26 px
ellipses), and the curvature offset up to 0.18 px at the 6.5 px radius of
curvature of a hole seen at 60 degrees (modelled exactly).

Noise: first order from the flat grey levels' noise through the filter
(:func:`estimate.edges.gradient.noise.vertex_sd`), and at least the scatter
the points show about their own boundary model
(:func:`estimate.edges.gradient.noise.measured_scatter_sd`): noise that only
the boundary's pixels carry (a path tracer's coverage noise, larger than the
ccd_1990 sensor's on those pixels at 64 spp) is noise of the frame too.
Neighbouring points share the filter's support: about
:data:`GRADIENT_CORRELATION_SPAN` ``* sigma_px`` px of arc per independent
point (:attr:`EdgePoints.points_per_independent`).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
from scipy import ndimage

from ...errors import InvalidInputError
from ...validate import as_image
from ..geometry import RimPair, aperture_local_geometry, coarse_conic, ellipse_local_geometry, fit_coarse_ellipse
from ..levels import blob_levels
from ..options import DEFAULT_SIGMA_PX, GradientOptions, detector_options
from ..points import EdgePoints, check_count
from .curvature import blurred_disc_ridge_offset
from .noise import (
    MIN_SCATTER_POINTS,
    gradient_autocorrelation,
    measured_scatter_sd,
    parabola_vertex,
    vertex_sd,
)
from .ripple import ripple_error
from .wall import local_wall_levels, subtract_wall_step, wall_level

#: Arc length (in filter sigmas) per independent gradient edge point: the
#: points' errors share the smoothing kernel's support along the edge, whose
#: profile along the tangent is the Gaussian of sd ``sigma``; the sum of the
#: correlation coefficients of points 1 px apart is then the integral of its
#: autocorrelation ``exp(-x^2 / 4 sigma^2)``: ``sqrt(4 pi) sigma``. Checked by
#: Monte Carlo (80 draws, area-sampled ellipses of 26 px at 0 and 60
#: degrees, sigma 1 and 1.5): the mean offset's sd is 0.92-1.03 times the
#: one predicted from ``sigma_px`` and this span.
GRADIENT_CORRELATION_SPAN = float(np.sqrt(4 * np.pi))
#: Fewest (effective) wall pixels for the wall model (as the moment detector's).
MIN_WALL_PIXELS = 4.0


def _roi(conic, shape, margin):
    e = conic.to_ellipse()
    h, w = shape
    u0, u1 = max(int(np.floor(e.cu - e.a - margin)), 0), min(int(np.ceil(e.cu + e.a + margin)) + 1, w)
    v0, v1 = max(int(np.floor(e.cv - e.a - margin)), 0), min(int(np.ceil(e.cv + e.a + margin)) + 1, h)
    return u0, u1, v0, v1


def _model_geometry(conic, rims, pts):
    """Foot point, outward normal, radius of curvature and signed distance
    (px, > 0 outside) of each point on the boundary model."""
    if rims is None:
        g = ellipse_local_geometry(conic, pts)
        return g.foot, g.normals, g.radius, np.sum((pts - g.foot) * g.normals, axis=1)
    g, d, _ = aperture_local_geometry(rims, pts)
    return g.foot, g.normals, g.radius, d


def _maxima(img, conic, rims, sigma, band_px, ripple=True, wall=None):
    """Devernay edge pixels within ``band_px`` of the boundary model and their
    vertex along its normal: foot points, normals, radii of curvature,
    vertices ``d*``, widths ``s^2``, and what the noise needs."""
    margin = int(np.ceil(4 * sigma)) + band_px + 3
    u0, u1, v0, v1 = _roi(conic if rims is None else rims.front, img.shape, margin)
    roi = img[v0:v1, u0:u1]
    gu = ndimage.gaussian_filter(roi, sigma, order=(0, 1), mode="nearest")  # d/du: axis 1 is u
    gv = ndimage.gaussian_filter(roi, sigma, order=(1, 0), mode="nearest")
    mag = np.hypot(gu, gv)
    vv, uu = np.mgrid[1 : roi.shape[0] - 1, 1 : roi.shape[1] - 1]
    r, c = vv.ravel(), uu.ravel()
    pts = np.column_stack([c + u0, r + v0]).astype(np.float64)
    if rims is None:
        with np.errstate(divide="ignore", invalid="ignore"):  # the centre's zero gradient
            near = np.abs(conic.sampson_distance(pts)) <= band_px
    else:
        near = np.abs(_model_geometry(None, rims, pts)[3]) <= band_px
    r, c = r[near], c[near]
    horiz = np.abs(gu[r, c]) >= np.abs(gv[r, c])
    dr, dc = np.where(horiz, 0, 1), np.where(horiz, 1, 0)
    m0, mm, mp = mag[r, c], mag[r - dr, c - dc], mag[r + dr, c + dc]
    is_max = (m0 > mm) & (m0 >= mp) & (mm > 0) & (mp > 0)
    r, c, dr, dc, horiz, m0, mm, mp = (x[is_max] for x in (r, c, dr, dc, horiz, m0, mm, mp))
    g_hat = np.column_stack([gu[r, c], gv[r, c]]) / m0[:, None]
    centre = np.column_stack([c + u0, r + v0]).astype(np.float64)
    step = np.column_stack([dc, dr]).astype(np.float64)
    geo = [_model_geometry(conic, rims, centre + k * step) for k in (-1, 0, 1)]
    d = np.column_stack([g[3] for g in geo])
    mags = np.column_stack([mm, m0, mp])
    ok = np.all(np.abs(np.diff(d, axis=1)) > 0.3, axis=1)  # the samples cross the boundary
    vertex, a, grad = parabola_vertex(d[ok], np.log(mags[ok]))
    if rims is not None and wall is not None:
        vertex, a, grad, valid = _without_wall(vertex, a, grad, d[ok], mags[ok], centre[ok], step[ok], rims, wall)
        a = np.where(valid, a, np.nan)
    ok_v = (a < 0) & (np.abs(vertex - d[ok, 1]) <= 1.0)  # a maximum, between the outer samples
    keep = np.flatnonzero(ok)[ok_v]
    foot, normals, radius = geo[1][0][keep], geo[1][1][keep], geo[1][2][keep]
    vertex = vertex[ok_v]
    if ripple:
        vertex = _remove_ripple(vertex, d[keep], centre[keep], horiz[keep], normals, sigma)
    return (foot, normals, radius, vertex, -1.0 / (2 * a[ok_v]),
            (grad[ok_v], mags[keep], g_hat[keep], horiz[keep]), int(len(is_max) - len(keep)))


def _without_wall(vertex, a, grad, d, mags, centre, step, rims, wall):
    """The fit of the back-rim arc's samples with the wall-face ridge removed
    (:mod:`estimate.edges.gradient.wall`); ``s^2`` is the median width on the
    front-rim arc (a single step), the front rim's ridge offset by its own
    curvature, the wall level each point's own. Returns the fit and a mask of
    points left valid."""
    img, levels, radius = wall
    label = aperture_local_geometry(rims, centre)[2]
    back = label == 1
    valid = np.ones(len(d), bool)
    s2_all = -1.0 / (2 * a[a < 0])
    s2_front = -1.0 / (2 * a[(~back) & (a < 0)])
    s2 = float(np.median(s2_front if len(s2_front) >= 10 else s2_all)) if len(s2_all) else np.nan
    if not np.any(back) or not np.isfinite(s2):
        return vertex, a, grad, valid
    e = np.empty((int(back.sum()), 3))
    for i, k in enumerate((-1, 0, 1)):
        g = ellipse_local_geometry(rims.front, centre[back] + k * step[back])
        e[:, i] = np.sum((centre[back] + k * step[back] - g.foot) * g.normals, axis=1)
        if k == 0:
            ridge = blurred_disc_ridge_offset(np.minimum(g.radius, 1e4), s2)
    l_wall = local_wall_levels(img, rims, centre[back], radius, levels.outside)
    ratio = np.nan_to_num((l_wall - levels.outside) / (levels.inside - l_wall))
    vb, ab, gb, okb = subtract_wall_step(d[back], mags[back], e - ridge[:, None], ratio, s2)
    vertex, a, grad = vertex.copy(), a.copy(), grad.copy()
    vertex[back], a[back], grad[back] = vb, ab, gb
    valid[back] = okb
    return vertex, a, grad, valid


def _remove_ripple(vertex, d, centre, horiz, normals, sigma, steps: int = 3):
    """Vertices less the phase ripple of the three-sample fit
    (:mod:`estimate.edges.gradient.ripple`): the crossing's position along the
    sampling axis is ``x = x_centre + (d* - d_0) / slope`` with ``slope`` the
    change of the model distance per axis pixel; the ripple moves it along the
    axis by ``e(phase of the true x)``, found by fixed-point steps."""
    slope = 0.5 * (d[:, 2] - d[:, 0])
    x_meas = np.where(horiz, centre[:, 0], centre[:, 1]) + (vertex - d[:, 1]) / slope
    along, across = np.where(horiz, normals[:, 0], normals[:, 1]), np.where(horiz, normals[:, 1], normals[:, 0])
    tan_phi = np.abs(across) / np.maximum(np.abs(along), 1e-12)
    x = x_meas
    for _ in range(steps):
        x = x_meas - ripple_error(x - np.round(x), tan_phi, sigma)
    return vertex + (x - x_meas) * slope


def gradient_edges(
    image,
    boundary,
    options: "GradientOptions | Mapping | None" = None,
    *,
    rims: RimPair | None = None,
    **kw,
) -> EdgePoints:
    """Devernay subpixel edges of Gaussian-smoothed gradient maxima.

    Parameters
    ----------
    image : (H, W) array
        Grey-level image.
    boundary : Blob, Ellipse or Conic
        Coarse boundary, within ``band_px - 1`` pixels of the edge.
    options : GradientOptions or dict, optional
        The other parameters below (:class:`estimate.GradientOptions`), or a
        dict of them; they may also be given as keyword arguments (``**kw``,
        on top of ``options``). An unknown one raises :class:`InvalidInputError`.
    rims : RimPair, optional
        The images of a through-hole's two rims: one pass whose boundary
        model is the visible aperture (each point's distance, normal and
        radius of curvature from the rim it lies on) rather than one ellipse
        through the whole (non-elliptic) aperture. ``boundary`` still gives
        the grey levels.

    Other Parameters
    ----------------
    sigma_px : float
        Standard deviation of the Gaussian derivative filter (pixels).
    correct_curvature : bool
        Remove the ridge's curvature bias (module docstring).
    band_px : int
        Candidate pixels lie within this distance of the boundary model.
    passes : int
        Passes; each after the first takes its boundary model from an
        ellipse fitted to the previous pass's points.
    correct_ripple : bool
        Remove the three-sample fit's phase ripple on an area-sampled image
        (:mod:`estimate.edges.gradient.ripple`; for an image blurred before
        its sampling the ripple is smaller than modelled: set False).
    wall_model : bool
        With ``rims``: remove the lit wall's second step from the back-rim
        arc's fit (:mod:`estimate.edges.gradient.wall`).
    measured_noise : bool
        Raise each point's first-order ``sigma_px`` to the scatter the points
        show about their boundary model where that is larger (module
        docstring of :mod:`estimate.edges.gradient.noise`).
    local_outside : bool, optional
        Accepted for the moment detector's interface
        (:func:`estimate.moment_edges`) and ignored: the
        gradient's fit uses no outside level.

    Returns
    -------
    EdgePoints
        About one point per boundary pixel, ``method="gradient"``;
        ``normals`` (the boundary model's) point out of the blob.

    References
    ----------
    F. Devernay, "A non-maxima suppression method for edge detection with
    sub-pixel accuracy", INRIA RR-2724, 1995.
    """
    img = as_image(image)
    opts = detector_options("gradient", options, **kw)
    sigma = opts.sigma_px
    if rims is not None and not isinstance(rims, RimPair):
        raise InvalidInputError(f"rims must be an estimate.RimPair, got {type(rims).__name__}")
    conic = coarse_conic(boundary)
    levels = blob_levels(img, conic, inner_px=3 * sigma + 2.5, outer_px=3 * sigma + 8.0)
    A = gradient_autocorrelation(sigma)
    # An edge pixel's noise lies between the two sides': their mean variance
    # (photon transfer: the variance is linear in the level).
    # (The levels' clipped sds: :func:`estimate.edges.gradient.noise.band_noise_sd` of the same bands.)
    noise_var = 0.5 * (levels.sigma_inside**2 + levels.sigma_outside**2)
    wall = None
    if rims is not None and opts.wall_model:
        l_wall, n_wall = wall_level(img, rims, levels.outside)
        if n_wall >= MIN_WALL_PIXELS and l_wall != levels.inside:
            wall = (img, levels, 3 * sigma + 1.0)
    n_pass = 1 if rims is not None else opts.passes
    for k in range(n_pass):
        model = conic
        foot, normals, rho, vertex, s2, noise_terms, n_rej = _maxima(img, model, rims, sigma, opts.band_px,
                                                                    opts.correct_ripple, wall)
        s2_med = float(np.median(s2)) if len(s2) else np.nan
        shift = -blurred_disc_ridge_offset(rho, s2_med) if opts.correct_curvature else np.zeros(len(vertex))
        offset = vertex + shift  # from the boundary model, along its normal
        xy = foot + offset[:, None] * normals
        check_count(EdgePoints(xy, normals, np.zeros(len(xy)), "gradient", (levels.inside, levels.outside), None,
                               n_rej))
        if k < n_pass - 1:
            conic = fit_coarse_ellipse(xy)
    sd = vertex_sd(*noise_terms, A, noise_var)
    ref = model if rims is None else rims.front
    centre = np.asarray(ref.to_ellipse()[:2])
    ang = np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0])
    if rims is None:
        arc = np.sum(np.linalg.norm(np.diff(ref.boundary_points(721), axis=0), axis=1))
    else:  # the aperture's perimeter: the closed polyline of the points in angular order
        ring = xy[np.argsort(ang)]
        arc = np.sum(np.linalg.norm(np.diff(ring, axis=0, append=ring[:1]), axis=1))
    per_independent = max(GRADIENT_CORRELATION_SPAN * sigma * len(xy) / arc, 1.0)
    if opts.measured_noise:
        clear = np.ones(len(xy), bool)
        if rims is not None:
            # Points whose filter reaches a corner of the aperture (where the
            # rims' distances meet) follow neither rim's model: not noise.
            gap = np.abs(np.subtract(*[_model_geometry(c, None, xy)[3] for c in rims]))
            clear = gap > 3 * sigma + 1.0
            if np.count_nonzero(clear) < MIN_SCATTER_POINTS:
                clear[:] = True
        scatter = measured_scatter_sd(offset[clear], ang[clear], per_independent)
        if np.isfinite(scatter):
            sd = np.maximum(sd, scatter)
    return EdgePoints(xy, normals, sd, "gradient", (levels.inside, levels.outside), shift, n_rej,
                      float(np.sqrt(s2_med)), float(per_independent))


def estimate_blur_px(image, boundary, *, sigma_px: float = 1.0) -> float:
    """Standard deviation (pixels) of the image's own blur at a blob's edge.

    The median width ``s`` of the log-gradient profiles across the edge
    (:func:`gradient_edges`) is the blur, the filter and the pixel's box in
    quadrature: ``blur^2 = s^2 - sigma_px^2 - 1/12`` (clipped at 0).
    """
    s = gradient_edges(image, boundary, sigma_px=sigma_px, correct_curvature=False,
                       measured_noise=False).profile_sigma_px
    return float(np.sqrt(max(s * s - sigma_px**2 - 1.0 / 12.0, 0.0)))


__all__ = ["gradient_edges", "estimate_blur_px", "DEFAULT_SIGMA_PX", "GRADIENT_CORRELATION_SPAN"]
