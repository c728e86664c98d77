"""From images of the plate to calibration views: the measuring chain per image.

Per image: ``estimate.detect_holes`` (back-lit holes, bright blobs),
``estimate.identify_grid`` (each blob's (row, col) in the plate frame of
``docs/conventions.md``: columns along +x, rows along +y, the 180-degree
ambiguity of a rectangular grid resolved by the caller's ``x_axis_px``, the
rough image direction of the plate's +x; without it the labelling nearest
the image's +u, at any roll: the intrinsics are the same for every
labelling the grid's symmetry allows) and ``estimate.subpixel_edges``
(edge points with per-point sigmas, in the image as given, i.e. distorted
pixels), then the core (:func:`calib.calibrate_from_edges`). The edge
detector gets the options the measuring chain gives it
(``estimate.image_edge_options``, the chain's recipe): for the moment
detector the image's own blur, and local outside levels on a thick plate,
whose lit hole walls make the outside level vary around a hole.
Each hole's noise model goes into its :class:`calib.View` for the
covariance (``covariance.py``): the moment window's size (neighbouring
windows share pixels, so their points' errors are correlated), the
detector's ``points_per_independent`` and its common grey-level gains.

On a thick plate the edges are then detected again on the rims the
calibration predicts (:func:`calibrate_detected`, ``rims.py``) and the
calibration repeated: the measuring chain's rim passes, for all holes at once,
each pass's bundle started from the last one's result, and no further pass
once the rims have settled (:data:`RIM_SETTLED_PX`).

An image whose holes cannot be detected, identified or edged is left out of
:func:`calibrate_images` with its reason (``Calibration.left_out``), as long
as :data:`MIN_VIEWS` (or the caller's ``min_views``) remain; below that the
calibration stops with :class:`TooFewIdentifiedViewsError` listing every
image's reason.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

import estimate
from estimate import GradientOptions, MomentOptions

from .calibration import Calibration, LeftOutView
from .core import calibrate_from_edges
from .errors import ImageSizeMismatchError, InvalidCalibInputError, TooFewIdentifiedViewsError, UnidentifiedHolesError
from .plate import Plate, as_plate
from .rims import ARCS, front_arc_mask, predicted_rims
from .views import View

#: Edge detector options as the entries take them.
EdgeOptions = MomentOptions | GradientOptions | Mapping[str, Any] | None

#: Fewest usable images :func:`calibrate_images` calibrates from: two views
#: of a plane in different orientations determine fx, fy, cx, cy and the
#: distortion (Zhang 2000, Sec. 3.1: each view gives two constraints on the
#: image of the absolute conic); a model with skew needs three.
MIN_VIEWS = 2
#: The rim passes stop early once the rims the calibration predicts move by
#: less than this (px, the largest Sampson distance of the previous pass's
#: rims to the new ones over all holes). The detectors solve for each
#: point's offset from its rim, so a rim error moves the points only at
#: second order (through the local normal and curvature, and which points
#: the corner mask drops): on the rendered 6 mm set of
#: ``bench/bench_calib.py`` the rims moved by 0.08 px after the first pass
#: and the second pass changed fx, fy, cx, cy by 0.004-0.006 px (0.1-0.2
#: sigma), its rims then moving 0.0005 px.
RIM_SETTLED_PX = 0.1


def _check_sizes(images: Sequence[np.ndarray], names: Sequence[str]) -> tuple[int, int]:
    shapes = {}
    for img, name in zip(images, names):
        if img.ndim != 2:
            raise InvalidCalibInputError(f"{name}: a grey-level (H, W) image is needed, got shape {img.shape}")
        shapes.setdefault(img.shape, []).append(name)
    if len(shapes) > 1:
        desc = "; ".join(f"{w}x{h}: {', '.join(n[:3])}" for (h, w), n in shapes.items())
        raise ImageSizeMismatchError(f"images have different sizes ({desc}); one camera has one size")
    h, w = next(iter(shapes))
    return w, h


@dataclass
class DetectedView:
    """One image's identified holes: the image, each hole's blob (its coarse
    ellipse and grey levels) by (row, col), the detector's options
    (:class:`estimate.MomentOptions` or :class:`estimate.GradientOptions`; a
    dict of them, or None for the defaults, is converted)."""

    image: np.ndarray
    blobs: dict
    options: EdgeOptions = None
    name: str = ""
    #: The grid identification (``estimate.GridIdentification``: its
    #: ``orientation`` says how the plate frame was laid on the image).
    identification: Any = None
    #: The fallbacks taken for this image, one sentence each (e.g. an edge
    #: blur measured on no hole: ``blur_px = 0`` assumed); the calibration
    #: keeps them in ``info["notes"]``.
    notes: tuple[str, ...] = ()


def detect_view(
    image: np.ndarray,
    plate: Plate,
    name: str = "",
    edge_method: str = "moment",
    x_axis_px=None,
    edge_options: EdgeOptions = None,
) -> DetectedView:
    """Detect and identify the holes of one image (``estimate.detect_holes``
    with the plate's polarity, ``estimate.identify_grid``) and set the edge
    detector's options (``estimate.image_edge_options``). Raises
    :class:`UnidentifiedHolesError` as :func:`view_from_image`."""
    img = np.asarray(image)
    n = plate.rows * plate.cols
    try:
        det = estimate.detect_holes(img, expected_count=n, polarity=plate.polarity)
        hint = None if x_axis_px is None else tuple(float(x) for x in x_axis_px)
        gid = estimate.identify_grid(det, plate.rows, plate.cols, x_axis_px=hint)
    except estimate.EstimateError as exc:
        raise UnidentifiedHolesError(f"{name}: the plate's holes cannot be identified: {exc}") from exc
    if gid.offset_ambiguous:
        raise UnidentifiedHolesError(
            f"{name}: fewer rows or columns of holes than the plate's {plate.rows} x {plate.cols} are visible; which hole is which is ambiguous"
        )
    notes: list[str] = []
    try:
        options = estimate.image_edge_options(img, det.blobs, edge_method, plate.thickness_mm, edge_options,
                                              notes=notes)
    except estimate.InvalidInputError as exc:
        raise InvalidCalibInputError(f"{name}: bad edge options: {exc}") from exc
    blobs = {(int(r), int(c)): b for b, (r, c) in zip(det.blobs, np.asarray(gid.ids)) if r >= 0}
    return DetectedView(img, blobs, options, name, gid, tuple(notes))


def edge_view(det: DetectedView, edge_method: str = "moment", rims: dict | None = None, arcs: str = "front") -> View:
    """The :class:`View` of a detected image: each hole's subpixel edges
    (``estimate.subpixel_edges`` with ``det.options``), on its coarse ellipse
    or, with ``rims`` ((row, col) -> :class:`estimate.RimPair`, distorted
    pixels), on the rims' aperture, less the points whose detector support
    reaches a corner of it (``estimate.corner_mask`` at the detector's
    ``estimate.support_radius_px``) and, with ``arcs="front"``, less the
    back-rim arc's points (:func:`calib.rims.front_arc_mask`)."""
    if arcs not in ARCS:
        raise InvalidCalibInputError(f"arcs must be one of {ARCS}, got {arcs!r}")
    try:
        options = estimate.detector_options(edge_method, det.options)
    except estimate.EstimateError as exc:
        raise InvalidCalibInputError(f"{det.name}: bad edge options: {exc}") from exc
    holes, sigmas, per_independent, windows, gains, level_sigmas = {}, {}, {}, {}, {}, {}
    radius = options.support_radius_px
    for lab, blob in det.blobs.items():
        hole_rims = rims.get(lab) if rims is not None else None
        try:
            edges = estimate.subpixel_edges(det.image, blob, edge_method, options, rims=hole_rims)
        except estimate.EstimateError as exc:
            raise UnidentifiedHolesError(f"{det.name}: hole {lab}: no edge: {exc}") from exc
        keep = np.ones(len(edges.xy), bool)
        if hole_rims is not None:
            keep = estimate.corner_mask(np.asarray(edges.xy), hole_rims, radius)
            if arcs == "front":
                keep &= front_arc_mask(np.asarray(edges.xy), hole_rims)
        holes[lab], sigmas[lab] = np.asarray(edges.xy)[keep], np.asarray(edges.sigma_px)[keep]
        per_independent[lab] = max(float(edges.points_per_independent), 1.0)
        if isinstance(options, MomentOptions):
            windows[lab] = options.window_px
        if edges.common_gain_px is not None and edges.common_sigma is not None:
            gains[lab], level_sigmas[lab] = np.asarray(edges.common_gain_px)[keep], np.asarray(edges.common_sigma)
    h, w = det.image.shape
    good = all(np.all(np.isfinite(s) & (s > 0)) for s in sigmas.values())
    # A noise-free image gives zero sigmas: weight its points equally (the
    # covariance is scaled by the fitted residual variance either way), and
    # then no common-level noise either.
    return View(
        holes, (w, h), sigmas=sigmas if good else None, name=det.name, points_per_independent=per_independent,
        window_px=windows or None, common_gain_px=gains if good and gains else None,
        common_sigma=level_sigmas if good and gains else None,
    )


def view_from_image(
    image: np.ndarray,
    plate: Plate,
    name: str = "",
    edge_method: str = "moment",
    x_axis_px=None,
    edge_options: EdgeOptions = None,
) -> View:
    """Detect, identify and edge one image of the plate.

    Parameters
    ----------
    image : (H, W) array
        Grey-level image of the back-lit plate (bright holes), as the lens formed it.
    plate : Plate
    name : str
        For messages and the calibration's view names.
    edge_method : {"moment", "gradient"}
        Detector of ``estimate.subpixel_edges``.
    x_axis_px : (du, dv), optional
        Rough image direction of the plate's +x axis (``estimate.identify_grid``),
        which makes the views' poses the plate's own; without it the grid's
        labelling nearest the image's +u is taken at any roll (the intrinsics
        do not depend on which of the grid's symmetric labellings is used).
    edge_options : MomentOptions, GradientOptions or dict, optional
        Detector options that override the defaults (module docstring), e.g.
        ``{"blur_px": 0.0}`` for the moment detector's closed form, 3x faster
        where the image is sharp (a rendered pinhole frame's 0.1 px blur moves
        its edges by < 1e-4 px).

    Raises
    ------
    UnidentifiedHolesError
        The grid cannot be identified or its offset on the plate is ambiguous
        (whole border rows or columns missing), or a hole has no edge.
    """
    return edge_view(detect_view(image, plate, name, edge_method, x_axis_px, edge_options), edge_method)


def _x_axes(x_axis_px, n: int) -> list:
    """One (du, dv) per image from one hint for all or a sequence of n; None
    (no hint) for each where none is given."""
    if x_axis_px is None:
        return [None] * n
    a = np.asarray(x_axis_px, dtype=np.float64)
    if a.shape == (2,):
        return [a] * n
    if a.shape != (n, 2) or not np.all(np.isfinite(a)):
        raise InvalidCalibInputError(f"x_axis_px must be one (du, dv) or one per image ({n}, 2), got shape {a.shape}")
    return list(a)


def _named_images(images, names, x_axis_px, progress):
    """(image, name, x_axis_px) of each image, after checking they share one
    size; wrapped in ``progress`` where given."""
    images = [np.asarray(im) for im in images]
    names = list(names) if names is not None else [f"image{i}" for i in range(len(images))]
    _check_sizes(images, names)
    it = zip(images, names, _x_axes(x_axis_px, len(images)))
    if progress is not None:
        it = progress(it, total=len(images), desc="detecting holes", unit="image")
    return it


def detect_views(
    images: Iterable[np.ndarray],
    plate: Plate,
    names: Sequence[str] | None = None,
    edge_method: str = "moment",
    progress=None,
    x_axis_px=None,
    edge_options: EdgeOptions = None,
) -> list[DetectedView]:
    """:func:`detect_view` for each image, after checking they share one size
    (arguments as :func:`views_from_images`)."""
    return [detect_view(im, plate, nm, edge_method, ax, edge_options)
            for im, nm, ax in _named_images(images, names, x_axis_px, progress)]


def views_from_images(
    images: Iterable[np.ndarray],
    plate: Plate,
    names: Sequence[str] | None = None,
    edge_method: str = "moment",
    progress=None,
    x_axis_px=None,
    edge_options: EdgeOptions = None,
) -> list[View]:
    """:func:`view_from_image` for each image, after checking they share one size.
    ``progress`` optionally wraps the iteration (e.g. ``tqdm.tqdm``);
    ``x_axis_px`` is one (du, dv) for every image or one per image (default
    none: :func:`view_from_image`);
    ``edge_options`` as :func:`view_from_image`."""
    dets = detect_views(images, plate, names, edge_method, progress, x_axis_px, edge_options)
    return [edge_view(d, edge_method) for d in dets]


def identify_views(
    images: Iterable[np.ndarray],
    plate: Plate,
    names: Sequence[str] | None = None,
    edge_method: str = "moment",
    progress=None,
    x_axis_px=None,
    edge_options: EdgeOptions = None,
) -> tuple[list[DetectedView], list[LeftOutView]]:
    """Each image detected and identified (:func:`detect_view`), the ones
    where that fails left out: (detected views, the left-out images with
    their reasons). Arguments as :func:`views_from_images`; images of
    different sizes are still an error."""
    dets, left_out = [], []
    for im, nm, ax in _named_images(images, names, x_axis_px, progress):
        try:
            dets.append(detect_view(im, plate, nm, edge_method, ax, edge_options))
        except (UnidentifiedHolesError, InvalidCalibInputError) as exc:
            left_out.append(LeftOutView(nm, _reason(exc, nm)))
    return dets, left_out


def _reason(exc: Exception, name: str) -> str:
    """An error's message without the view's name it starts with."""
    return str(exc).removeprefix(f"{name}: ")


def _rims_moved_px(old: list, new: list) -> float:
    """Largest first-order distance (px) of the rims ``old`` (RimPairs) from
    ``new``, over both rims of every hole."""
    worst = 0.0
    for a, b in zip(old, new):
        for ca, cb in ((a.front, b.front), (a.back, b.back)):
            worst = max(worst, float(np.max(np.abs(cb.sampson_distance(ca.boundary_points(36))))))
    return worst


def calibrate_detected(
    dets: Sequence[DetectedView],
    plate: Plate,
    model: str = "k1k2",
    edge_method: str = "moment",
    rim_passes: int | None = None,
    thickness_mm: float | None = None,
    arcs: str = "front",
    first_views: Sequence[View] | None = None,
    **kw,
) -> Calibration:
    """Calibrate from detected images, alternating edge detection and
    calibration (``calib/rims.py``): edges on each hole's coarse ellipse,
    calibrate, then up to ``rim_passes`` times (default ``estimate.RIM_PASSES``,
    the measuring chain's count, on a thick plate, 0 on a thin one) edges on
    the rims the calibration predicts, corners dropped, and calibrate again,
    from the last pass's result; a pass after which the rims moved by less
    than :data:`RIM_SETTLED_PX` is the last. ``thickness_mm`` (default the
    plate's) is the two-rim model's, for the bundle and the rims alike;
    ``first_views`` are the first edges if the caller has them (``edge_view``
    of each of ``dets``); keyword arguments go to
    :func:`calib.calibrate_from_edges`. The result's ``info["rim_passes"]``
    lists each pass's fx, fy, cx, cy, RMS residual and how far its rims
    moved (``rims_moved_px``), ``info["seconds"]`` the time spent on edges
    and on the bundle."""
    plate = as_plate(plate)
    T = plate.thickness_mm if thickness_mm is None else float(thickness_mm)
    # The rims come from the bundle's poses; the OpenCV baseline and the
    # centre method keep their own (first) edges unless asked.
    conics = kw.get("method", "conics") == "conics"
    default = estimate.RIM_PASSES if T > 0 and conics else 0
    n_pass = default if rim_passes is None else int(rim_passes)
    if n_pass < 0:
        raise InvalidCalibInputError(f"rim_passes must be >= 0, got {rim_passes}")
    clock = {"edges": 0.0, "bundle": 0.0}
    t0 = time.process_time()
    views = list(first_views) if first_views is not None else [edge_view(d, edge_method) for d in dets]
    clock["edges"] += time.process_time() - t0
    if len(views) != len(dets):
        raise InvalidCalibInputError(f"{len(views)} first views for {len(dets)} detected images")
    t0 = time.process_time()
    cal = calibrate_from_edges(views, plate, model=model, thickness_mm=T, **kw)
    clock["bundle"] += time.process_time() - t0
    history = [_pass_summary(cal)]
    if kw.get("estimate_thickness") and arcs != "both":
        # Front-rim arcs alone do not see the thickness: the rim passes hold
        # the first calibration's estimate (from the whole apertures).
        T = float(cal.info["thickness_mm"])
        kw = dict(kw, estimate_thickness=False)
    used_rims = None
    for _ in range(n_pass):
        T = float(cal.info.get("thickness_mm", T))
        rims = [predicted_rims(cal.K, cal.dist_coeffs, rv, tv, plate, list(d.blobs), T)
                for d, rv, tv in zip(dets, cal.rvecs, cal.tvecs)]
        if used_rims is not None:
            moved = max(_rims_moved_px(a, b) for a, b in zip(used_rims, rims))
            history[-1]["rims_moved_px"] = moved
            if moved < RIM_SETTLED_PX:
                break
        t0 = time.process_time()
        views = [edge_view(d, edge_method, dict(zip(list(d.blobs), r)), arcs) for d, r in zip(dets, rims)]
        clock["edges"] += time.process_time() - t0
        t0 = time.process_time()
        cal = calibrate_from_edges(views, plate, model=model, thickness_mm=T, start=cal if conics else None, **kw)
        clock["bundle"] += time.process_time() - t0
        history.append(_pass_summary(cal))
        used_rims = rims
    if used_rims is not None and "rims_moved_px" not in history[-1]:
        rims = [predicted_rims(cal.K, cal.dist_coeffs, rv, tv, plate, list(d.blobs), T)
                for d, rv, tv in zip(dets, cal.rvecs, cal.tvecs)]
        history[-1]["rims_moved_px"] = max(_rims_moved_px(a, b) for a, b in zip(used_rims, rims))
    cal.info["rim_passes"] = history
    cal.info["notes"] = [f"{d.name}: {n}" for d in dets for n in d.notes]
    cal.info["edge_method"] = edge_method
    cal.info["arcs"] = arcs if len(history) > 1 else "all (no rim pass)"
    cal.info["seconds"] = {**{f"{k}_cpu": v for k, v in clock.items()}}
    cal.info["identification"] = {
        d.name: d.identification.orientation.to_dict()
        for d in dets if d.identification is not None and d.identification.orientation is not None
    }
    return cal


def _pass_summary(cal: Calibration) -> dict:
    return {**{k: float(v) for k, v in cal.camera_values.items()}, "rms_px": float(cal.rms_px)}


def calibrate_images(
    images: Iterable[np.ndarray],
    plate,
    model: str = "k1k2",
    names: Sequence[str] | None = None,
    edge_method: str = "moment",
    progress=None,
    x_axis_px=None,
    edge_options: EdgeOptions = None,
    rim_passes: int | None = None,
    arcs: str = "front",
    min_views: int | None = None,
    **kw,
) -> Calibration:
    """Calibrate from grey-level images of the back-lit plate: detect,
    identify and edge the holes of each image (:func:`identify_views`;
    ``x_axis_px`` and ``edge_options`` as :func:`views_from_images`), leaving
    out the images where that fails (``Calibration.left_out``, with the
    reasons), then :func:`calibrate_detected` (edges, calibration, and on a
    thick plate ``rim_passes`` re-detections on the calibrated rims);
    keyword arguments go to :func:`calib.calibrate_from_edges`.

    Raises
    ------
    TooFewIdentifiedViewsError
        (a :class:`TooFewViewsError` and an :class:`UnidentifiedHolesError`)
        Fewer than ``min_views`` images usable (default :data:`MIN_VIEWS`,
        one more for a model with skew); the message lists why each
        image was left out.
    """
    plate = as_plate(plate)
    need = (MIN_VIEWS + int(str(model).endswith("+skew"))) if min_views is None else int(min_views)
    t0 = time.process_time()
    found, left_out = identify_views(images, plate, names, edge_method, progress, x_axis_px, edge_options)
    t_detect = time.process_time() - t0
    t0 = time.process_time()
    dets, first = [], []
    for d in found:
        try:
            first.append(edge_view(d, edge_method))
        except (UnidentifiedHolesError, InvalidCalibInputError) as exc:
            left_out.append(LeftOutView(d.name, _reason(exc, d.name)))
            continue
        dets.append(d)
    t_edges = time.process_time() - t0
    if len(dets) < need:
        why = "; ".join(f"{v.name}: {v.reason}" for v in left_out)
        raise TooFewIdentifiedViewsError(
            f"{len(dets)} of {len(dets) + len(left_out)} images usable, at least {need} needed; left out: {why}"
        )
    cal = calibrate_detected(dets, plate, model, edge_method, rim_passes, arcs=arcs, first_views=first, **kw)
    cal.left_out = left_out
    seconds = cal.info["seconds"]
    seconds["detection_cpu"] = t_detect
    seconds["edges_cpu"] += t_edges
    return cal
