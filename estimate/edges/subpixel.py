"""Subpixel edges along a blob's boundary: the front door of the detectors.

Two detectors sit behind :func:`subpixel_edges`, one subpackage each:

* ``"moment"`` (:mod:`estimate.edges.moment`): area (zeroth sample moment)
  preservation in a square window with a locally circular boundary, after
  Tabatabai & Mitchell (1984) and the paper's reference [46];
* ``"gradient"`` (:mod:`estimate.edges.gradient`): Devernay's (1995)
  interpolation of gradient-magnitude maxima, with the curvature bias of the
  Gaussian smoothing corrected.

Both need a coarse boundary (an ellipse, from :func:`estimate.detect_holes`
or given by the caller) for the local normal and radius of curvature and for
the inside and outside grey levels; each runs several passes, each after the
first with the geometry of an ellipse fitted to the previous pass's points,
or one pass on the two rims of a through-hole (:class:`estimate.RimPair`).

Pixels follow ``docs/conventions.md``: ``(u, v) = (column, row)``,
integer coordinates at pixel centres.
"""

from __future__ import annotations

from typing import Mapping

from .geometry import RimPair
from .gradient.detector import gradient_edges
from .moment.detector import moment_edges
from .options import DetectorOptions, detector_options
from .points import EdgePoints


def subpixel_edges(
    image,
    boundary,
    method: str = "moment",
    options: "DetectorOptions | Mapping | None" = None,
    *,
    rims: RimPair | None = None,
    **kw,
) -> EdgePoints:
    """Subpixel edge points along one blob's boundary.

    Parameters
    ----------
    image : (H, W) array or CheckedImage
        Grey-level image (any real dtype), pixel ``[v, u]``; a
        :class:`estimate.edges.image.CheckedImage` (validated once for
        several detections) is taken as it is.
    boundary : Blob, Ellipse or Conic
        Coarse boundary of the blob, within about a pixel of the true edge
        (a ``Blob`` from :func:`estimate.detect_holes` carries one).
    method : {"moment", "gradient"}
        ``"moment"``: :func:`estimate.moment_edges`;
        ``"gradient"``: :func:`estimate.gradient_edges`.
    options : MomentOptions, GradientOptions or dict, optional
        The detector's options (:mod:`estimate.edges.options`); a dict of
        their fields is converted, an unknown key raises.
    rims : RimPair, optional
        The images of a through-hole's two rims (see the detectors).
    **kw
        Options as keyword arguments (``half_width=3``), on top of ``options``.

    Returns
    -------
    EdgePoints
        At least :data:`estimate.edges.points.MIN_EDGE_POINTS` points, else
        :class:`InsufficientDataError`.
    """
    opts = detector_options(method, options, **kw)
    if method == "moment":
        return moment_edges(image, boundary, opts, rims=rims)
    return gradient_edges(image, boundary, opts, rims=rims)


__all__ = ["subpixel_edges"]
