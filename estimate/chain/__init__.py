"""The measuring chain, image in, circles out (the paper's Section V-B-1).

Detect the holes (``detect.py``), identify them on the plate's grid
(``grid.py``; a circles target by its layout: ``layout.py``), then per hole: subpixel edges, lens-distortion compensation
of the edge points, ellipse fit, both closed-form poses and the coplanar
choice between them, or on a thick plate the two-rim pose with its rim
passes (``measuring.py``: :func:`measure`, :func:`plate_normal`;
``thick.py``; the plate-level choices, robust to a bad hole:
``consensus.py``). The steps the calibration repeats for every hole of every
view are written once in ``recipe.py``; the outputs are in ``results.py``.
"""

from .detect import Blob, Detections, Rejection, detect_holes
from .consensus import screen_holes
from .grid import GridIdentification, GridOrientation, identify_grid
from .layout import LayoutIdentification, identify_layout
from .measuring import joint_pose_covariance, measure, plate_normal, pose_covariance
from .recipe import RIM_PASSES, corner_mask, image_edge_options, rim_images, support_radius_px, undistort_edges
from .results import MeasureFailure, Measurement, Measurements, PlateNormal, effective_sigma_px
from .thick import distorted_rims

__all__ = [
    "Blob", "Detections", "Rejection", "detect_holes", "GridIdentification", "GridOrientation", "identify_grid",
    "LayoutIdentification", "identify_layout", "screen_holes",
    "measure", "plate_normal", "pose_covariance", "joint_pose_covariance", "Measurement", "Measurements",
    "MeasureFailure", "PlateNormal",
    "effective_sigma_px", "distorted_rims", "RIM_PASSES", "corner_mask", "image_edge_options", "rim_images",
    "support_radius_px", "undistort_edges",
]
