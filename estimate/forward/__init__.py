"""The forward camera model: from circles and spheres in 3-D to their images.

Image conics (``conic.py``: :class:`Conic`, :class:`Ellipse`), circles and
spheres in the camera frame (``geometry.py``), their exact pinhole images
(``projection.py``), Brown-Conrady lens distortion (``distortion.py``), the
camera (``camera.py``: :class:`Camera`) and the plate of holes
(``target.py``: :class:`Target`, :class:`CircleTarget`, :func:`read_target`). The renderer draws its ground truth with
it; the solver inverts it. Conventions: ``docs/conventions.md``.
"""

from .camera import Camera, CameraModel
from .conic import Conic, Ellipse
from .distortion import (
    distort_normalized,
    distort_pixels,
    distortion_jacobian,
    normalized_to_pixels,
    pixels_to_normalized,
    radial_monotonic_limit,
    undistort_normalized,
    undistort_pixels,
)
from .geometry import Circle, Sphere, plane_basis
from .projection import project_circle, project_circles, project_points, project_sphere, projected_center
from .target import TARGET_KINDS, CircleTarget, PlateModel, SphereSet, SphereTarget, Target, TargetCircle, read_target

__all__ = [
    "Camera", "CameraModel", "Target", "PlateModel", "CircleTarget", "TargetCircle", "SphereSet", "SphereTarget",
    "TARGET_KINDS",
    "read_target", "Conic", "Ellipse", "Circle", "Sphere", "plane_basis",
    "project_circle", "project_circles", "project_points", "project_sphere", "projected_center",
    "distort_normalized", "distort_pixels", "distortion_jacobian", "normalized_to_pixels", "pixels_to_normalized",
    "radial_monotonic_limit", "undistort_normalized", "undistort_pixels",
]
