"""estimate: from image measurements to circles and spheres in 3-D.

The closed-form solver of Safaee-Rad, Tchoukanov, Smith and Benhabib (IEEE
T-RA 8(5), 1992): orientation and position of a circle of known radius
(Section III), a circle of unknown radius from two views along the optical
axis (III-B-2), and a sphere from its outline (IV); plus the measuring chain
(subpixel edges, distortion compensation, ellipse fitting). Frames, units
and conic conventions: ``shared/CONVENTIONS.md``. Never imports ``render``.
"""

from ._errors import (
    DegenerateConicError,
    EstimateError,
    FeatureNotFoundError,
    FitDidNotConvergeError,
    ImageError,
    InsufficientDataError,
    InvalidInputError,
    NoAcceptableSolutionError,
)
from .cone import CanonicalCone, camera_cones, cone_canonical_form, paper_cone_coefficients, plane_coefficients
from .conic import Conic, Ellipse
from .coplanar import CoplanarSelection, select_coplanar
from .geometry import Circle, Sphere, plane_basis
from .position import CirclePoses, circle_pose, circle_poses
from .projection import project_circle, project_circles, project_points, project_sphere, projected_center
from .sphere import sphere_center, sphere_centers
from .two_views import TwoViewSolution, circle_pose_two_views, solve_two_views

# --- ellipse fitting (fit_*.py) -------------------------------------------
from .ellipse_distance import ellipse_distance
from .fit import EllipseFit, fit_ellipse
from .fit_algebraic import fit_algebraic
from .kcr import conic_vector, kanatani_error, kcr_bound, kcr_centre_bound, kcr_rms

# --- measuring chain (edges, detection, distortion, two-rim, measure) -----
from .aperture import BACK_RIM, DROPPED, FRONT_RIM, ApertureBoundary, aperture_arcs, rim_circles, visible_aperture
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
from .detect import Blob, Detections, Rejection, detect_holes
from .edges import EdgePoints, RimPair, subpixel_edges
from .edges_gradient import estimate_blur_px, gradient_edges
from .edges_moment import moment_edges
from .grid import GridIdentification, identify_grid
from .two_rim import RimSplit, TwoRimFit, common_mode_covariance, fit_two_rim_pose, split_rims
from .measure import CameraModel, Measurement, MeasureFailure, PlateModel, PlateNormal, distorted_rims, measure, plate_normal

__all__ = [name for name in dir() if not name.startswith("_")]
