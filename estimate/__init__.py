"""estimate: from image measurements to circles and spheres in 3-D.

The closed-form solver of Safaee-Rad, Tchoukanov, Smith and Benhabib (IEEE
T-RA 8(5), 1992) and the paper's measuring chain, one subpackage per concept:

========================  ============================================  ==============
subpackage                concept                                       paper
========================  ============================================  ==============
:mod:`estimate.forward`   conics, circles, projection, distortion,      II, V-A
                          the camera and the plate of holes
:mod:`estimate.solver`    cone, circle pose, two views, sphere,         III, IV
                          coplanar choice
:mod:`estimate.edges`     subpixel edges (moment, gradient detectors)   V-B-1
:mod:`estimate.fit`       ellipse fits, orthogonal distance, KCR bound  V-B-1
:mod:`estimate.thick`     a thick plate's two-rim aperture and pose     (V-B-2)
:mod:`estimate.chain`     detection, grid, the measuring chain; balls   V-B-1, IV
========================  ============================================  ==============

Errors: :mod:`estimate.errors` (every one an :class:`EstimateError`); input
checks: :mod:`estimate.validate`. Frames, units and conic conventions:
``docs/conventions.md``. Never imports ``render``, ``calib``,
``uncertainty`` or ``experiments``; other packages import the names below
from here.
"""

from .chain import (
    CAMERA_PARAMETERS,
    RIM_PASSES,
    SPHERE_DETECTORS,
    SphereFit,
    SphereMeasurement,
    SphereMeasurements,
    TwoViewFit,
    TwoViewMeasurement,
    TwoViewMeasurements,
    acceptable_root,
    camera_covariance,
    decide_roots,
    edge_noise,
    fit_sphere_outline,
    noise_whitening,
    outline_distances,
    image_polarity,
    implicit_camera_jacobian,
    measure_spheres,
    measure_two_views,
    fit_two_views,
    sphere_edges,
    Blob,
    Detections,
    GridIdentification,
    GridOrientation,
    LayoutIdentification,
    MeasureFailure,
    Measurement,
    Measurements,
    PlateNormal,
    Rejection,
    corner_mask,
    detect_holes,
    distorted_rims,
    identify_grid,
    identify_layout,
    image_edge_options,
    joint_pose_covariance,
    measure,
    plate_normal,
    rim_images,
    screen_holes,
    support_radius_px,
    image_file,
    read_image,
    view_name,
)
from .edges import (
    EdgePoints,
    GradientOptions,
    LimbOptions,
    MomentOptions,
    RimPair,
    detector_options,
    estimate_blur_px,
    gradient_edges,
    limb_edges,
    limb_options,
    moment_edges,
    subpixel_edges,
)
from .errors import (
    AmbiguousSolutionError,
    DegenerateConicError,
    EdgeOptionsWarning,
    EstimateError,
    FeatureNotFoundError,
    FitDidNotConvergeError,
    ImageError,
    InsufficientDataError,
    InvalidInputError,
    NoAcceptableSolutionError,
)
from .fit import (
    EllipseFit,
    conic_vector,
    ellipse_distance,
    ellipse_residuals_and_jacobian,
    fit_algebraic,
    fit_ellipse,
    foot_points_local,
    kanatani_error,
    kcr_bound,
    kcr_centre_bound,
    kcr_rms,
    SHAPE_FOOT_ITERATIONS,
    conic_to_shape,
    fit_shape_algebraic,
    fit_shapes_geometric,
    shape_axes,
    shape_distance_jacobian,
    shape_distances,
    shape_foot_iterations,
    shape_to_conic,
)
from .forward import (
    TARGET_KINDS,
    Camera,
    CameraModel,
    Circle,
    CircleTarget,
    Conic,
    Ellipse,
    PlateModel,
    Sphere,
    SphereSet,
    SphereTarget,
    Target,
    TargetCircle,
    distort_normalized,
    distort_pixels,
    distortion_jacobian,
    normalized_to_pixels,
    pixels_to_normalized,
    plane_basis,
    project_circle,
    project_circles,
    project_points,
    project_sphere,
    projected_center,
    radial_monotonic_limit,
    read_target,
    undistort_normalized,
    undistort_pixels,
)
from .solver import (
    CanonicalCone,
    CirclePoses,
    CoplanarSelection,
    TwoViewSolution,
    camera_cones,
    circle_pose,
    circle_pose_two_views,
    circle_poses,
    cone_canonical_form,
    paper_cone_coefficients,
    plane_coefficients,
    select_coplanar,
    solve_two_views,
    sphere_center,
    sphere_centers,
)
from .thick import (
    BACK_RIM,
    DROPPED,
    FRONT_RIM,
    ApertureBoundary,
    RimSplit,
    TwoRimFit,
    aperture_arcs,
    common_mode_covariance,
    fit_two_rim_pose,
    rim_circles,
    split_rims,
    visible_aperture,
)

__all__ = [
    # ellipses in shape parameters, batched (the propagation's)
    "SHAPE_FOOT_ITERATIONS", "conic_to_shape", "shape_to_conic", "shape_axes", "shape_foot_iterations",
    "shape_distances", "shape_distance_jacobian", "fit_shape_algebraic", "fit_shapes_geometric",
    # errors
    "EstimateError", "EdgeOptionsWarning", "InvalidInputError", "DegenerateConicError", "NoAcceptableSolutionError", "AmbiguousSolutionError",
    "InsufficientDataError", "ImageError", "FeatureNotFoundError", "FitDidNotConvergeError",
    # forward model: conics, circles, projection, distortion, camera, target
    "Conic", "Ellipse", "Circle", "Sphere", "plane_basis", "Camera", "CameraModel", "Target", "PlateModel",
    "CircleTarget", "TargetCircle", "SphereSet", "TARGET_KINDS", "read_target",
    "project_circle", "project_circles", "project_points", "project_sphere", "projected_center",
    "distort_normalized", "distort_pixels", "distortion_jacobian", "normalized_to_pixels", "pixels_to_normalized",
    "radial_monotonic_limit", "undistort_normalized", "undistort_pixels",
    # solver (Sections III-IV)
    "CanonicalCone", "camera_cones", "cone_canonical_form", "paper_cone_coefficients", "plane_coefficients",
    "CirclePoses", "circle_pose", "circle_poses", "TwoViewSolution", "circle_pose_two_views", "solve_two_views",
    "sphere_center", "sphere_centers", "CoplanarSelection", "select_coplanar",
    # edges
    "EdgePoints", "RimPair", "MomentOptions", "GradientOptions", "detector_options", "subpixel_edges",
    "moment_edges", "gradient_edges", "estimate_blur_px", "LimbOptions", "limb_edges", "limb_options",
    # ellipse fits
    "EllipseFit", "fit_ellipse", "fit_algebraic", "ellipse_distance", "foot_points_local",
    "ellipse_residuals_and_jacobian", "conic_vector", "kanatani_error", "kcr_bound", "kcr_centre_bound", "kcr_rms",
    # thick plate
    "ApertureBoundary", "visible_aperture", "aperture_arcs", "rim_circles", "FRONT_RIM", "BACK_RIM", "DROPPED",
    "RimSplit", "split_rims", "TwoRimFit", "fit_two_rim_pose", "common_mode_covariance",
    # measuring chain
    "Blob", "Detections", "Rejection", "detect_holes", "GridIdentification", "GridOrientation", "identify_grid",
    "LayoutIdentification", "identify_layout", "screen_holes", "joint_pose_covariance",
    "Measurement", "Measurements", "MeasureFailure", "PlateNormal", "measure", "plate_normal", "distorted_rims",
    "read_image", "image_file", "view_name", "RIM_PASSES", "image_edge_options", "support_radius_px", "rim_images", "corner_mask",
    # balls (Section IV on images), the camera's share of a measurement's uncertainty
    "SphereTarget", "SphereMeasurement", "SphereMeasurements", "measure_spheres", "sphere_edges", "image_polarity",
    "SPHERE_DETECTORS", "SphereFit", "fit_sphere_outline", "CAMERA_PARAMETERS", "camera_covariance",
    "implicit_camera_jacobian",
    # holes of unknown radius from two frames along the optical axis (III-B-2 on images)
    "measure_two_views", "TwoViewMeasurement", "TwoViewMeasurements", "acceptable_root", "decide_roots", "TwoViewFit",
    "fit_two_views", "edge_noise", "noise_whitening", "outline_distances",
]
