"""Synthetic circles with exact ground truth, no rendering (the solver's,
fits' and uncertainty's tests and benches draw from here):

- :func:`random_circles`, :func:`random_intrinsics`, :func:`best_branch_errors`,
  :func:`unit_vectors`: populations of circles in front of random cameras
  (:mod:`.circles`);
- :func:`random_circle`, :func:`arc_points`, :func:`synthetic_case`,
  :data:`K_SYNTH`: one tilted circle's image ellipse sampled at random arc
  length, with edge noise (:mod:`.arcs`);
- :mod:`.thick_plate`: the paper's thick-plate hole geometry (r = 12.5 mm,
  t = 6 mm, ~864 mm, fx = 1900 px) for the two-rim fit.
"""

from . import thick_plate
from .arcs import K_SYNTH, arc_points, random_circle, synthetic_case
from .circles import best_branch_errors, random_circles, random_intrinsics, unit_vectors

__all__ = ["K_SYNTH", "arc_points", "best_branch_errors", "random_circle", "random_circles", "random_intrinsics",
           "synthetic_case", "thick_plate", "unit_vectors"]
