"""The exception hierarchy of :mod:`estimate`.

Every failure of the package is an :class:`EstimateError`; callers that do
not care why can catch that one class. Input errors also derive from
``ValueError`` so that generic code keeps working.
"""

from __future__ import annotations


class EstimateError(Exception):
    """Base class of every error raised by :mod:`estimate`."""


class InvalidInputError(EstimateError, ValueError):
    """Input of the wrong shape, non-finite, non-symmetric, or out of range."""


class DegenerateConicError(EstimateError):
    """The conic is not a real, non-degenerate ellipse (hyperbola, parabola,
    imaginary ellipse, line pair, or the image of a plane through the centre
    of projection)."""


class NoAcceptableSolutionError(EstimateError):
    """The closed-form solution exists mathematically but no root satisfies the
    paper's physical constraints (e.g. two views that no radius explains)."""


class AmbiguousSolutionError(EstimateError):
    """More than one solution satisfies the paper's physical constraints
    within the noise (two views whose two branches both explain them, with
    different radii): no silent pick."""


class InsufficientDataError(EstimateError):
    """Too few, collinear, duplicated or too-short-arc points to fit a model."""


class ImageError(EstimateError):
    """An image that cannot be measured: empty, constant, saturated, all black."""


class FeatureNotFoundError(EstimateError):
    """No hole, sphere outline or edge could be found where one was expected."""


class FitDidNotConvergeError(EstimateError):
    """An iterative fit stopped without meeting its convergence criterion."""


class EdgeOptionsWarning(UserWarning):
    """A fallback in the edge detector's options that no result records
    (e.g. a blur that could be measured on no hole: ``blur_px = 0`` assumed)."""


__all__ = ["EdgeOptionsWarning", "EstimateError", "InvalidInputError", "DegenerateConicError", "NoAcceptableSolutionError",
           "AmbiguousSolutionError", "InsufficientDataError", "ImageError", "FeatureNotFoundError", "FitDidNotConvergeError"]
