"""The core: calibrate a camera from the edge points of identified holes.

Pipeline: check and flatten the views (``views.py``); initial value from
``cv2.calibrateCamera`` on ellipse centres, or the DLT for a single
stage-moved pose (``initial.py``); refinement by the bundle adjustment over
conics with the two-rim model for thick plates (``bundle.py``); covariance
(``covariance.py``). ``method="centres"`` runs the alternative (``centres.py``)
and ``method="opencv"`` stops at the initial value (the baseline).

Why the conic bundle is the default: it fits the quantity that is measured
(edge points, with their own sigmas) with the exact image of each rim, so the
thick-plate aperture, the distortion's effect on each edge and the points'
weights are all modelled; the centre correction needs a model of how the
ellipse fit responds to a non-elliptic aperture, and treats centres as
independent points. On the synthetic sets of ``bench/bench_calib.py`` both
remove the ellipse-centre bias; see the report for the measured difference.
"""

from __future__ import annotations

import numpy as np

from .bundle import BundleProblem, refine
from .calibration import Calibration
from .centres import refine_centres
from .covariance import parameter_covariance
from .errors import InvalidCalibInputError
from .initial import InitialCalibration, initial_calibration, initial_from_calibration
from .model import DistortionModel
from .plate import Plate, as_plate
from .rotation import rodrigues
from .views import View, ViewData, flatten_views
from .whiten import common_mode_whitening

METHODS = ("conics", "centres", "opencv")
WEIGHTINGS = ("gls", "ols")


def _pose_names(n_groups: int) -> list[str]:
    return [f"{p}{g}{a}" for g in range(n_groups) for p in ("r", "t") for a in "xyz"]


def _view_poses(data: ViewData, rv: np.ndarray, tv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-view (rvec, tvec) of per-group poses: ``t_v = t_g + R_g d_v``."""
    R = rodrigues(rv)[data.view_group]
    return rv[data.view_group], tv[data.view_group] + np.einsum("vij,vj->vi", R, data.offsets)


def _per_view_rms(data: ViewData, d_px: np.ndarray) -> np.ndarray:
    pv = data.point_view
    return np.sqrt(np.bincount(pv, d_px**2, data.n_views) / np.bincount(pv, minlength=data.n_views))


def _initial_info(init: InitialCalibration) -> dict:
    return {
        "method": init.method,
        "camera_matrix": init.K.tolist(),
        "distortion_coefficients": init.dist.tolist(),
        "rms_px": init.rms_px,
    }


def _from_initial(data: ViewData, cam: DistortionModel, init: InitialCalibration, method: str) -> Calibration:
    """A Calibration holding OpenCV's result (the baseline, or the centre method)."""
    names = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]
    std = init.opencv_std if init.opencv_std is not None else np.full(9, np.nan)
    keep = [names.index(n) for n in ("fx", "fy", "cx", "cy") + cam.free_dist]
    rv, tv = init.view_rvecs, init.view_tvecs
    return Calibration(
        K=init.K.copy(),
        dist_coeffs=init.dist.copy(),
        image_size=data.image_size,
        rvecs=rv,
        tvecs=tv.copy(),
        model=cam.name,
        method=method,
        parameter_names=[names[i] for i in keep],
        covariance=np.diag(std[keep] ** 2),
        per_view_rms_px=np.asarray(init.per_view_rms_px, float),
        rms_px=float(init.rms_px),
        view_names=list(data.names),
        view_groups=data.view_group.tolist(),
        info={"note": "OpenCV calibrateCamera on ellipse centres; residuals are centre reprojection errors", "plate": data.plate.to_dict()},
    )


def calibrate_from_edges(
    views: list[View],
    plate: "Plate | dict | str",
    model: "str | DistortionModel" = "k1k2",
    method: str = "conics",
    thickness_mm: float | None = None,
    max_nfev: int = 100,
    weighting: str = "gls",
    estimate_thickness: bool = False,
    start: Calibration | None = None,
    extra_sigma_px: float = 0.0,
) -> Calibration:
    """Calibrate from the edge points of identified holes.

    Parameters
    ----------
    views : list of :class:`calib.View`, edge points in distorted pixels.
    plate : the plate (:class:`calib.Plate`, dict, JSON path or ``key=value`` spec).
    model : camera model name (``calib.model``), e.g. ``"k1k2"``, ``"full"``, ``"k1+skew"``.
    method : ``"conics"`` (default, the bundle over conics), ``"centres"``
        (iteratively corrected ellipse centres) or ``"opencv"`` (the baseline).
    thickness_mm : plate thickness for the two-rim model; default the plate's.
    max_nfev : the bundle's evaluation budget.
    weighting : ``"gls"`` (default): the bundle's residuals are whitened for
        each hole's common-mode (grey-level) noise where the views carry it
        (:mod:`calib.whiten`); ``"ols"``: ordinary weighted least squares,
        the common modes only in the covariance. Views without common-mode
        gains give the same result either way.
    estimate_thickness : also estimate the plate's thickness (mm; start value
        ``thickness_mm``, which must then be > 0) in the conic bundle, from the
        points on back-rim arcs: ``info["thickness_mm"]`` and
        ``std["thickness_mm"]``. Views with front-rim arcs only do not
        determine it (:class:`DegenerateViewsError`, no point depends on it).
    start : an earlier calibration of the same views to start the conic
        bundle from, instead of OpenCV's on ellipse centres (the rim passes
        of :func:`calib.calibrate_detected`: the edges moved by hundredths of
        a pixel, and the bundle converges in a few steps from there).
    extra_sigma_px : edge noise (px, along the normal, independent per
        pixel like the sensor's) that the points' own sigmas leave out,
        added to each in quadrature, e.g. a renderer's sampling noise
        (``bench/bench_calib.py`` measures it from two renders of the same
        view). The views must carry sigmas.

    Returns
    -------
    Calibration

    Raises
    ------
    CalibError
        TooFewViewsError, DegenerateViewsError (e.g. all views face-on),
        ImageSizeMismatchError, UnidentifiedHolesError, InvalidCalibInputError,
        CalibDidNotConvergeError, each with the reason.

    References
    ----------
    Tsai 1987 (IEEE J. Robot. Autom. 3(4)); Zhang 2000 (IEEE PAMI 22(11));
    Heikkila 2000 (IEEE PAMI 22(10)); Datta, Kim & Kanade 2009 (ICCV
    workshops); OpenCV issue #7030 (ellipse centres vs projected circle centres).
    """
    plate = as_plate(plate)
    cam = DistortionModel.parse(model)
    if method not in METHODS:
        raise InvalidCalibInputError(f"unknown method {method!r}; known: {METHODS}")
    T = plate.thickness_mm if thickness_mm is None else float(thickness_mm)
    if not np.isfinite(T) or T < 0:
        raise InvalidCalibInputError(f"thickness_mm must be >= 0, got {T}")
    if weighting not in WEIGHTINGS:
        raise InvalidCalibInputError(f"unknown weighting {weighting!r}; known: {WEIGHTINGS}")
    if estimate_thickness and (method != "conics" or not T > 0):
        raise InvalidCalibInputError("estimate_thickness needs method 'conics' and a start value thickness_mm > 0")
    data = flatten_views(views, plate)
    extra = float(extra_sigma_px)
    if not np.isfinite(extra) or extra < 0:
        raise InvalidCalibInputError(f"extra_sigma_px must be >= 0, got {extra_sigma_px}")
    if extra > 0:
        if any(v.sigmas is None for v in views):
            raise InvalidCalibInputError("extra_sigma_px needs views with per-point sigmas (px) to add it to")
        data.point_sigma = np.hypot(data.point_sigma, extra)
    if start is not None and method == "conics":
        cal = _bundle(data, cam, initial_from_calibration(data, start), T, max_nfev, weighting, estimate_thickness)
        cal.info["noise_model"]["extra_sigma_px"] = extra
        return cal
    init = initial_calibration(data, cam)
    if method == "opencv":
        if init.method != "opencv":
            raise InvalidCalibInputError("method 'opencv' needs views in two or more pose groups (OpenCV cannot use a single stage-moved pose)")
        return _from_initial(data, cam, init, "opencv")
    if method == "centres":
        return _from_initial(data, cam, refine_centres(data, cam, T), "centres")
    cal = _bundle(data, cam, init, T, max_nfev, weighting, estimate_thickness)
    cal.info["noise_model"]["extra_sigma_px"] = extra
    return cal


def _bundle(data: ViewData, cam: DistortionModel, init: InitialCalibration, T: float, max_nfev: int,
            weighting: str = "gls", estimate_thickness: bool = False) -> Calibration:
    problem = BundleProblem(data, cam, T, common_mode_whitening(data) if weighting == "gls" else None, estimate_thickness)
    result = refine(problem, problem.pack(init.K, init.dist, init.rvecs, init.tvecs), max_nfev=max_nfev)
    names = list(cam.camera_names) + (["thickness_mm"] if estimate_thickness else []) + _pose_names(data.n_groups)
    cov, s2 = parameter_covariance(result.jacobian, result.residuals, names, data, problem.whitening)
    K, dist, rv, tv = problem.unpack(result.x)
    vr, vt = _view_poses(data, rv, tv)
    d_px = problem.signed_distances_px(result.x)
    noise = {
        "point_sigma_rms_px": float(np.sqrt(np.mean(data.point_sigma**2))),
        "covariance_scale": float(s2),
        "note": "covariance = residual_sigma_px^2 x the sandwich of the modelled edge noise (calib.covariance)",
    }
    return Calibration(
        K=K,
        dist_coeffs=dist,
        image_size=data.image_size,
        rvecs=vr,
        tvecs=vt,
        model=cam.name,
        method="conics",
        parameter_names=names,
        covariance=cov,
        per_view_rms_px=_per_view_rms(data, d_px),
        rms_px=float(np.sqrt(np.mean(d_px**2))),
        view_names=list(data.names),
        view_groups=data.view_group.tolist(),
        residual_sigma_px=float(np.sqrt(s2)),
        info={
            "thickness_mm": problem.thickness(result.x),
            "thickness_estimated": estimate_thickness,
            "n_points": int(len(d_px)),
            "nfev": result.nfev,
            "solver": result.message,
            "gauss_newton_promise": result.gauss_newton_promise,
            "weighting": "gls" if problem.whitening is not None else "ols",
            "noise_model": noise,
            "initial": _initial_info(init),
            "plate": data.plate.to_dict(),
        },
    )


__all__ = ["calibrate_from_edges", "METHODS", "WEIGHTINGS"]
