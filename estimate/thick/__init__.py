"""The thick plate: a through-hole seen through both of its rims.

A hole in a plate of thickness t shows, against the back light, the
intersection of its front and back rims' images (``aperture.py``: the
visible aperture, its arcs and corners); the two-rim model writes both rims'
image conics as functions of one pose (``model.py``) and fits that pose to
the aperture's edge points (``pose.py``: :func:`fit_two_rim_pose`), with
the covariance from the edge errors common to all points
(``common_mode.py``). With t = 0 it is the single-ellipse pose of the paper's
Section III.
"""

from .aperture import BACK_RIM, DROPPED, FRONT_RIM, ApertureBoundary, aperture_arcs, rim_circles, visible_aperture
from .common_mode import common_mode_covariance
from .model import CORNER_MARGIN_PX, RimSplit, split_rims
from .pose import TwoRimFit, fit_two_rim_pose, two_rim_fit_at

__all__ = [
    "ApertureBoundary", "visible_aperture", "aperture_arcs", "rim_circles", "FRONT_RIM", "BACK_RIM", "DROPPED",
    "RimSplit", "split_rims", "CORNER_MARGIN_PX", "TwoRimFit", "fit_two_rim_pose", "two_rim_fit_at",
    "common_mode_covariance",
]
