"""calib: camera calibration from images of a plate of circular holes, circle-aware.

Initial value from OpenCV on ellipse centres (``initial.py``), refined by a
bundle adjustment over the exact projected conics of each hole's rims with
the two-rim model of thick plates (``bundle.py``), with the covariance of the
result (``covariance.py``: the sandwich for correlated edge points;
``whiten.py``: the common-mode noise); ``core.py`` runs it from edge points
(:func:`calibrate_from_edges`), ``images.py`` from images: the measuring
chain's detection, identification and edges, then on a thick plate edges
again on the calibrated rims (``rims.py``), with the chain's own recipe
(``estimate.chain.recipe``). ``front_door.py``: :func:`calibrate` takes
either. The result and its files: ``calibration.py``. The plate is
:class:`estimate.Target` (``calib.Plate``), the camera
:class:`estimate.Camera` (``Calibration.camera``). Synthetic views with
exact truth: ``synthetic.py``. Imports :mod:`estimate`, never ``render`` or
``experiments``. Conventions: ``docs/conventions.md``.
"""

from .calibration import Calibration, LeftOutView, load_calibration, validated_calibration
from .cli import calibrate_files, cli_calibrate
from .core import calibrate_from_edges
from .errors import (
    CalibDidNotConvergeError,
    CalibError,
    DegenerateViewsError,
    ImageSizeMismatchError,
    InvalidCalibInputError,
    TooFewIdentifiedViewsError,
    TooFewViewsError,
    UnidentifiedHolesError,
)
from .front_door import calibrate
from .images import (
    MIN_VIEWS,
    DetectedView,
    calibrate_detected,
    calibrate_images,
    detect_view,
    detect_views,
    edge_view,
    identify_views,
    views_from_images,
)
from .model import DistortionModel
from .plate import Plate, as_plate
from .rims import front_arc_mask, predicted_rims
from .rotation import rodrigues, rotation_angle_deg
from .synthetic import SyntheticSet, default_camera, random_poses, synthetic_set, synthetic_views
from .views import View

__all__ = [
    "CalibDidNotConvergeError",
    "CalibError",
    "Calibration",
    "DetectedView",
    "DistortionModel",
    "DegenerateViewsError",
    "ImageSizeMismatchError",
    "InvalidCalibInputError",
    "LeftOutView",
    "MIN_VIEWS",
    "Plate",
    "SyntheticSet",
    "TooFewIdentifiedViewsError",
    "TooFewViewsError",
    "UnidentifiedHolesError",
    "View",
    "as_plate",
    "calibrate",
    "calibrate_from_edges",
    "calibrate_detected",
    "calibrate_files",
    "calibrate_images",
    "load_calibration",
    "validated_calibration",
    "cli_calibrate",
    "default_camera",
    "detect_view",
    "detect_views",
    "edge_view",
    "front_arc_mask",
    "identify_views",
    "predicted_rims",
    "random_poses",
    "rodrigues",
    "rotation_angle_deg",
    "synthetic_set",
    "synthetic_views",
    "views_from_images",
]
