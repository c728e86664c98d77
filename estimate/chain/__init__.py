"""The measuring chain, image in, circles out (the paper's Section V-B-1).

Detect the holes (``detect.py``), identify them on the plate's grid
(``grid.py``; a circles target by its layout: ``layout.py``), then per hole: subpixel edges, lens-distortion compensation
of the edge points, ellipse fit, both closed-form poses and the coplanar
choice between them, or on a thick plate the two-rim pose with its rim
passes (``measuring.py``: :func:`measure`, :func:`plate_normal`;
``thick.py``; the plate-level choices, robust to a bad hole:
``consensus.py``). The steps the calibration repeats for every hole of every
view are written once in ``recipe.py``; the outputs are in ``results.py``.
Balls of known radius from their outlines (the paper's Section IV):
``sphere.py`` (:func:`measure_spheres`) with the three-parameter outline fit
of ``sphere_fit.py``; holes of unknown radius from two frames along the
optical axis (Section III-B-2): ``two_view.py`` (:func:`measure_two_views`,
the acceptable root on noisy data) with the two-frame fit of
``two_view_fit.py``; a measurement's sensitivity to the camera's
parameters (its calibration uncertainty): ``camera_sensitivity.py``.
"""

from .camera_sensitivity import CAMERA_PARAMETERS, camera_covariance, implicit_camera_jacobian, perturbed_camera
from .detect import Blob, Detections, Rejection, detect_holes
from .consensus import screen_holes
from .grid import GridIdentification, GridOrientation, identify_grid
from .layout import LayoutIdentification, identify_layout
from .measuring import joint_pose_covariance, measure, plate_normal, pose_covariance
from .image_file import image_file, read_image, view_name
from .recipe import RIM_PASSES, corner_mask, image_edge_options, rim_images, support_radius_px, undistort_edges
from .results import MeasureFailure, Measurement, Measurements, PlateNormal, effective_sigma_px
from .sphere import (
    SPHERE_DETECTORS,
    SphereMeasurement,
    SphereMeasurements,
    image_polarity,
    measure_sphere,
    measure_spheres,
    sphere_edges,
)
from .edge_noise import edge_noise, noise_whitening
from .two_view import (
    AMBIGUITY_FLAGS,
    FrameHole,
    RootCandidate,
    RootDecision,
    TwoViewMeasurement,
    TwoViewMeasurements,
    acceptable_root,
    decide_roots,
    frame_holes,
    measure_two_views,
)
from .two_view_fit import TwoViewFit, fit_two_views
from .sphere_fit import SphereFit, fit_sphere_outline, outline_distances, sphere_outline_conic
from .thick import distorted_rims

__all__ = [
    "read_image", "image_file", "view_name",
    "Blob", "Detections", "Rejection", "detect_holes", "GridIdentification", "GridOrientation", "identify_grid",
    "LayoutIdentification", "identify_layout", "screen_holes",
    "measure", "plate_normal", "pose_covariance", "joint_pose_covariance", "Measurement", "Measurements",
    "MeasureFailure", "PlateNormal",
    "effective_sigma_px", "distorted_rims", "RIM_PASSES", "corner_mask", "image_edge_options", "rim_images",
    "support_radius_px", "undistort_edges",
    # balls (Section IV on images)
    "SphereMeasurement", "SphereMeasurements", "measure_spheres", "measure_sphere", "sphere_edges",
    "edge_noise", "image_polarity", "SPHERE_DETECTORS", "SphereFit", "fit_sphere_outline", "noise_whitening",
    "outline_distances", "sphere_outline_conic", "edge_noise",
    # holes of unknown radius from two frames along the optical axis (Section III-B-2 on images)
    "measure_two_views", "TwoViewMeasurement", "TwoViewMeasurements", "acceptable_root", "decide_roots", "RootDecision",
    "RootCandidate", "FrameHole", "frame_holes", "TwoViewFit", "fit_two_views", "AMBIGUITY_FLAGS",
    # a measurement's sensitivity to the camera
    "CAMERA_PARAMETERS", "camera_covariance", "implicit_camera_jacobian", "perturbed_camera",
]
