"""``circlepose measure``: a user's own image, calibration and target in;
each hole's 3-D pose with the uncertainty a metrologist reports out, as
files (JSON, CSV) and as a picture (the overlay).

- :func:`measure_image` (``api.py``): the Python entry, one image;
- the uncertainty: ``camera.py`` (the calibration's camera parameters and
  covariance), ``points.py`` (the chain from a hole's edge points to its
  pose), ``budget.py`` (edge noise, calibration, edge offset: every term and
  their correlations), ``offset_prior.py`` (the detector's characterised
  offset), ``plate.py`` (the plate's pose), ``posterior.py`` (``--posterior``);
- ``result.py`` (:class:`MeasureResult`, :class:`HolePose`), ``inputs.py``
  (images, calibrations and targets read and checked), ``overlay.py`` (the
  picture), ``files.py`` (the per-image JSON, CSV and PNG), ``command.py``
  (:func:`run_measure`, what the command runs).
"""

from __future__ import annotations

from .api import BRANCH_NOTE, measure_image
from .budget import TERMS, PoseBudget
from .camera import CameraParameters
from .command import run_measure
from .files import write_outputs
from .inputs import read_image
from .offset_prior import EDGE_OFFSETS, default_edge_offset
from .overlay import draw_overlay
from .plate import PlatePose
from .result import COMPONENTS, FORMAT, HolePose, MeasureResult, RejectedBlob

__all__ = ["measure_image", "run_measure", "write_outputs", "draw_overlay", "read_image", "MeasureResult",
           "HolePose", "PlatePose", "RejectedBlob", "PoseBudget", "CameraParameters", "TERMS", "COMPONENTS",
           "FORMAT", "BRANCH_NOTE", "EDGE_OFFSETS", "default_edge_offset"]
