"""Moment-preserving subpixel edges with a locally circular boundary.

The detector (:func:`moment_edges`) and its model; the pieces live beside it:
the window's exact area inside a disc or an ellipse (``area.py``), the
square window (``square.py``) and the band windows (``band.py``), the lit
wall of a thick plate's hole (``wall.py``), and what one pass returns
(``solution.py``).

Tabatabai & Mitchell (1984) locate an edge by preserving the sample moments
of the grey levels in a window: with the inside and outside levels ``L_in``
and ``L_out`` known, the zeroth moment (the window's sum) fixes the area of
the window that lies inside the boundary,

    A_in = (sum_W I - N L_out) / (L_in - L_out),

and the boundary's position follows from a model of its shape. Their
operator, and Tchoukanov et al.'s version for ellipses (reference [46] of
Safaee-Rad et al. 1992), assume a boundary that is locally a circular arc
rather than a straight line; here the arc is the osculating circle of the
coarse ellipse (normal ``n`` and radius of curvature ``rho`` at the window),
and the edge point is the ``d`` that solves

    area(square W  intersect  disc(centre w + (d - rho) n, radius rho)) = A_in,

with the exact area of a disc and an axis-aligned rectangle.

Why a square, pixel-aligned window (rather than Tabatabai-Mitchell's
fractionally weighted circular mask): the pixels tile it exactly, so on an
area-sampled image the window's sum *is* the inside area, with no
quantisation error, and the circular-arc model leaves no curvature bias
(``circular=False``, a straight edge, shows the bias it removes: about
``half_width^2 / (6 rho)``). An optical blur G_s before sampling makes the
window sum the integral of ``G_s * 1_W`` over the disc: where the boundary
crosses the window's sides the blur's loss and gain differ by the boundary's
slope there, which pulls the plain operator inwards by up to ``s^2 / (2 rho)``
depending on the orientation; with ``blur_px = s`` the model integrates the
blurred window instead (closed form across, Gauss-Legendre along), which
removes it. The window must hold the blurred transition: keep
``half_width >= 3 s + 1``.

Where the curvature changes within a window the osculating circle is not
enough: at the ends of the major axis of a steep ellipse (60 deg: radius of
curvature ~10 px against the window's half-diagonal of 6.4 px) it put the
edge 0.026 px out at the end and 0.014 px in beside it (-0.7 mm of depth on
the thin plate). Each window's measured area is therefore corrected by the
exact area of the window inside the coarse ellipse (or the rim it lies on)
minus the osculating circle's (:func:`estimate.edges.moment.area.shape_correction`),
so the circle model finds the ellipse's edge; the blurred model keeps the
circle for the blur's own (second-order) term.

On a thick plate's back-rim arc, with ``rims`` and ``local_outside``, the
window holds the lit wall of the hole too: :mod:`estimate.edges.moment.wall`.

Passes. Each pass before the last only places the next one's coarse
ellipse (its normals, curvatures and window pixels): the square windows
solve the exact (unblurred) model there, and the blurred one in the last
pass. The blur moves an edge by ~``s^2 / 2 rho`` (2e-4 px at the chain's
0.1 px on 27 px holes, 7e-4 px at 0.2 px), which moves the next pass's
points by its square, far below their noise; the blurred model costs 3x
the exact one.

``window="band"`` or ``"matched"`` keeps (or weights) only the pixels the
boundary crosses, with the same model pixel by pixel: about a half or a
third of the square's noise (:mod:`estimate.edges.moment.band`).

Noise: the window sum's variance is ``A_in s_in^2 + (N - A_in) s_out^2``; it
maps to the edge through ``dA/dd`` (the arc's length in the window). Windows
one pixel apart share most of their pixels: neighbouring points' errors are
strongly correlated: a point's window spans ``(2 h + 1)`` px times
:data:`WINDOW_TANGENT_SPAN` of arc, so there are about that many points per
independent one (:attr:`EdgePoints.points_per_independent`; a fit that treats
the points as independent must inflate its variances by this factor).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ...errors import InvalidInputError
from ..geometry import RimPair, coarse_conic, fit_coarse_ellipse
from ..image import image_pixels
from ..levels import blob_levels
from ..options import MomentOptions, detector_options
from ..points import EdgePoints, check_count
from .area import rect_disc_area
from .band import band_solution
from .square import square_solution

#: Mean span of a square window along the boundary's tangent, in units of its
#: side, over tangent directions (the chord through a square's centre: from
#: 1 along an axis to sqrt(2) along a diagonal; its mean over angles is
#: 4 asinh(1) / pi = 1.122).
WINDOW_TANGENT_SPAN = 4 * np.arcsinh(1.0) / np.pi


def _one_pass(img, conic, levels, h, circular, blur, local_outside=False, rims=None, window="square", band_px=None,
              last=True):
    """One pass of the detector: square windows, or the band windows of
    :mod:`estimate.edges.moment.band` (half-width ``band_px``, None: its
    default); square windows before the ``last`` pass on the exact model
    (module docstring, "Passes")."""
    if window == "square":
        sol = square_solution(img, conic, levels, h, circular, blur, local_outside, rims, blurred_model=last)
    else:
        sol = band_solution(img, conic, levels, h, circular, blur, local_outside, rims, band_px, window == "matched")
    xy = sol.centres + sol.d[:, None] * sol.geo.normals
    ok = sol.ok
    ring = conic.boundary_points(720)
    arc = np.hypot(*np.diff(ring, axis=0, append=ring[:1]).T).sum()
    per_independent = (2 * h + 1) * WINDOW_TANGENT_SPAN * len(sol.centres) / arc
    return EdgePoints(
        xy[ok], sol.geo.normals[ok], sol.sigma[ok], "moment",
        (levels.inside, levels.outside), np.zeros(int(ok.sum())), int((~ok).sum()),
        points_per_independent=float(max(per_independent, 1.0)),
        common_gain_px=sol.gains[ok], common_sigma=sol.level_sigmas,
    )


def _rim_levels(img: np.ndarray, levels, rims: RimPair, h: int):
    """``levels`` with the outside (face) level and its noise taken from a
    band outside the front rim's image rather than outside the aperture: on
    the back-rim side the band beyond the aperture starts on the lit wall."""
    face = blob_levels(img, rims.front, inner_px=h + 1.5, outer_px=h + 6.0)
    return levels._replace(outside=face.outside, sigma_outside=face.sigma_outside, n_outside=face.n_outside)


def moment_edges(
    image,
    boundary,
    options: "MomentOptions | Mapping | None" = None,
    *,
    rims: RimPair | None = None,
    **kw,
) -> EdgePoints:
    """Moment-preserving (area) subpixel edges with a circular-arc boundary.

    Parameters
    ----------
    image : (H, W) array or CheckedImage
        Grey-level image (a :class:`estimate.edges.image.CheckedImage`: one
        validated once for several detections).
    boundary : Blob, Ellipse or Conic
        Coarse boundary, within about a pixel of the edge.
    options : MomentOptions or dict, optional
        The other parameters below (:class:`estimate.MomentOptions`), or a
        dict of them; they may also be given as keyword arguments (``**kw``, on top of
        ``options``). An unknown one raises :class:`InvalidInputError`.
    rims : RimPair, optional
        The images of a through-hole's two rims (e.g. from a first pose fit):
        one pass whose windows follow the aperture's boundary and take their
        normal and curvature from the rim each lies on, instead of from an
        ellipse fitted to the whole (non-elliptic) aperture. ``boundary``
        still gives the grey levels.

    Other Parameters
    ----------------
    half_width : int
        Window of (2 half_width + 1)^2 pixels; keep it >= 3 sigma_blur + 1 and
        below the blob's radius.
    circular : bool
        Model the boundary in each window as its osculating circle (True,
        Tchoukanov et al.'s assumption) or as a straight line (False,
        Tabatabai-Mitchell's; biased inwards by about ``half_width^2 / (6 rho)``
        on a convex blob).
    blur_px : float
        Standard deviation (pixels) of a Gaussian blur of the image before its
        area sampling (optics, defocus); 0 for an exactly area-sampled image.
        Blur pulls the plain window sum inwards by up to ``blur^2 / (2 rho)``
        (orientation-dependent); the model then integrates the blurred window
        over the disc instead (see :func:`estimate.estimate_blur_px`).
    local_outside : bool
        Take each window's outside level from its own pixels that lie clearly
        outside the boundary (more than :data:`LOCAL_CLEARANCE_PX` + 3 blur
        sigmas) instead of the blob's single median. Needed where the
        outside is not one level: the visible aperture of a hole in a thick
        plate, whose back-rim arc borders the lit wall of the hole and whose
        front-rim arc the dark front face. Costs some noise (the level's own,
        included in ``sigma_px``).
    passes : int
        Passes (the geometry converges about 5x per pass); each after the first
        takes the normals and curvatures of an
        ellipse fitted (``cv2.fitEllipseDirect``) to the previous one's points.
    window : {"square", "band", "matched"}
        Each point's window (:mod:`estimate.edges.moment.band`): all
        (2 half_width + 1)^2 pixels of its square (``"square"``); only those
        whose centres lie within ``band_px`` of the coarse boundary
        (``"band"``: about half the noise per point, a quarter of the
        common-level gains); or those pixels weighted by their coverage's
        slope (``"matched"``: about a third of the noise, needs
        ``blur_px=0``). The back-rim windows on the lit-wall model keep the
        square.
    band_px : float, optional
        ``"band"``: its half-width (px); by default, per window, the
        distance within which a pixel's centre can have the boundary cross
        it (0.5 to 0.71 px with the normal's direction), plus
        :data:`estimate.edges.moment.band.BAND_MARGIN_PX` and 3 blur_px.
        ``"matched"``: the coarse boundary's uncertainty (px) its weights
        are averaged over (default ``BAND_MARGIN_PX``).

    Returns
    -------
    EdgePoints
        One point per boundary pixel, ``method="moment"``.

    References
    ----------
    A. J. Tabatabai and O. R. Mitchell, "Edge location to subpixel values in
    digital imagery", IEEE T-PAMI 6(2), 188-201, 1984.
    Safaee-Rad et al., IEEE T-RA 8(5), 1992, reference [46].
    """
    img = image_pixels(image)
    opts = detector_options("moment", options, **kw)
    if rims is not None and not isinstance(rims, RimPair):
        raise InvalidInputError(f"rims must be an estimate.RimPair, got {type(rims).__name__}")
    h, circular, blur = opts.half_width, opts.circular, opts.blur_px
    window, band = opts.window, opts.band_px
    conic = coarse_conic(boundary)
    levels = blob_levels(img, conic, inner_px=h + 1.5, outer_px=h + 6.0)
    if rims is not None:
        return check_count(_one_pass(img, conic, _rim_levels(img, levels, rims, h), h, circular, blur,
                                     opts.local_outside, rims, window, band))
    points = _one_pass(img, conic, levels, h, circular, blur, window=window, band_px=band, last=opts.passes == 1)
    for k in range(1, opts.passes):
        conic = fit_coarse_ellipse(check_count(points).xy)
        # The local level needs the boundary within ~0.3 px: from the second pass on.
        points = _one_pass(img, conic, levels, h, circular, blur, opts.local_outside, window=window, band_px=band,
                           last=k == opts.passes - 1)
    return check_count(points)


__all__ = ["moment_edges", "rect_disc_area", "WINDOW_TANGENT_SPAN"]
