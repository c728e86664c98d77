"""calib: camera calibration from images of a plate of circular holes, circle-aware.

Initial value from OpenCV on ellipse centres (``initial.py``), refined by a
bundle adjustment over the exact projected conics of each hole's rims with
the two-rim model of thick plates (``bundle.py``), with the covariance of the
result (``covariance.py``: the sandwich for correlated edge points); from
images, edges detected again on the calibrated rims of a thick plate
(``images.py``, ``rims.py``). Imports :mod:`estimate`, never ``render`` or
``experiments``. Conventions: ``shared/CONVENTIONS.md``.
"""

from ._errors import (
    CalibDidNotConvergeError,
    CalibError,
    DegenerateViewsError,
    ImageSizeMismatchError,
    InvalidCalibInputError,
    TooFewViewsError,
    UnidentifiedHolesError,
)
from .calibrate import calibrate, calibrate_from_edges
from .calibration import Calibration
from .cli import calibrate_files, cli_calibrate
from .images import DetectedView, calibrate_detected, calibrate_images, detect_views, views_from_images
from .model import DistortionModel
from .plate import Plate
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
    "Plate",
    "TooFewViewsError",
    "UnidentifiedHolesError",
    "View",
    "calibrate",
    "calibrate_from_edges",
    "calibrate_detected",
    "calibrate_files",
    "calibrate_images",
    "cli_calibrate",
    "detect_views",
    "views_from_images",
]
