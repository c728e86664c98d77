"""The exception hierarchy of :mod:`calib`.

Every failure of the package is a :class:`CalibError` carrying a sentence that
says why; callers that do not care why catch that one class. Input errors also
derive from ``ValueError`` so that generic code keeps working.
"""

from __future__ import annotations


class CalibError(Exception):
    """Base class of every error raised by :mod:`calib`."""


class InvalidCalibInputError(CalibError, ValueError):
    """Input of the wrong shape or type, non-finite, or out of range."""


class TooFewViewsError(CalibError, ValueError):
    """Not enough views, holes or edge points to determine the camera model."""


class DegenerateViewsError(CalibError):
    """The views do not determine the model: e.g. every view face-on (the focal
    length is then not determined), or a rank-deficient Jacobian."""


class ImageSizeMismatchError(CalibError, ValueError):
    """The views or images do not all have the same size."""


class UnidentifiedHolesError(CalibError):
    """Holes that cannot be identified with the plate's grid: labels outside the
    grid, duplicates, too few holes in a view, or a failed identification."""


class CalibDidNotConvergeError(CalibError):
    """The refinement stopped without meeting its convergence criterion."""


class TooFewIdentifiedViewsError(TooFewViewsError, UnidentifiedHolesError):
    """Fewer images than the calibration needs were usable, the others left
    out because their holes could not be detected, identified or edged (the
    message gives each one's reason): both too few views and unidentified
    holes."""
