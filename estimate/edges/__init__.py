"""Subpixel edges along a blob's boundary (the paper's Section V-B-1).

:func:`subpixel_edges` (``subpixel.py``) is the front door of the two
detectors, :mod:`estimate.edges.moment` and :mod:`estimate.edges.gradient`,
with their options (``options.py``: :class:`MomentOptions`,
:class:`GradientOptions`). What they share: the points they return
(``points.py``: :class:`EdgePoints`), the local geometry of the coarse
boundary (``geometry.py``: one ellipse, or a thick plate's two rims,
:class:`RimPair`) and the grey levels on either side of it (``levels.py``).
A ball's outline, whose shading the step detectors' models leave out, has
its own detector: :func:`limb_edges` (``limb.py``).
"""

from .geometry import RimPair
from .gradient import estimate_blur_px, gradient_edges
from .limb import LimbOptions, limb_edges, limb_options
from .moment import moment_edges
from .options import GradientOptions, MomentOptions, detector_options
from .points import EdgePoints
from .subpixel import subpixel_edges

__all__ = ["EdgePoints", "RimPair", "MomentOptions", "GradientOptions", "detector_options", "subpixel_edges",
           "moment_edges", "gradient_edges", "estimate_blur_px", "LimbOptions", "limb_edges", "limb_options"]
