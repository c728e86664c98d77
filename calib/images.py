"""From images of the plate to calibration views: the measuring chain per image.

Per image: ``estimate.detect_holes`` (back-lit holes, bright blobs),
``estimate.identify_grid`` (each blob's (row, col) in the plate frame of
``shared/CONVENTIONS.md``: columns along +x, rows along +y, the 180-degree
ambiguity of a rectangular grid resolved by the caller's ``x_axis_px``, the
rough image direction of the plate's +x) and ``estimate.subpixel_edges``
(edge points with per-point sigmas, in the image as given, i.e. distorted
pixels), then the core (:func:`calib.calibrate_from_edges`). The moment
detector gets the options the measuring chain gives it
(``estimate.measure``): the image's own blur, and local outside levels on a
thick plate, whose lit hole walls make the outside level vary around a hole.
Each hole's ``points_per_independent`` (neighbouring moment windows share
pixels) goes into its :class:`calib.View`, so the covariance counts the
information of correlated points once (``covariance.py``).
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

import estimate

from ._errors import ImageSizeMismatchError, InvalidCalibInputError, UnidentifiedHolesError
from .calibration import Calibration
from .plate import Plate
from .views import View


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


#: Holes whose blur the moment detector's options are measured on (the
#: measuring chain's choice: the median over a few holes).
_BLUR_HOLES = 5


def _edge_options(img: np.ndarray, blobs, edge_method: str, thickness_mm: float, given: dict | None) -> dict:
    """The edge detector's options, as ``estimate.measure`` sets them: for the
    moment detector the image's blur (median of ``estimate.estimate_blur_px``
    over a few holes) unless given and, on a thick plate, local outside levels;
    ``given`` overrides."""
    options = dict(given or {})
    if edge_method != "moment":
        return options
    options.setdefault("local_outside", thickness_mm > 0)
    if "blur_px" in options:
        return options
    blurs = []
    for b in blobs[:_BLUR_HOLES]:
        try:
            blurs.append(estimate.estimate_blur_px(img, b))
        except estimate.EstimateError:
            continue
    options["blur_px"] = float(np.median(blurs)) if blurs else 0.0
    return options


def view_from_image(
    image: np.ndarray,
    plate: Plate,
    name: str = "",
    edge_method: str = "moment",
    x_axis_px=(1.0, 0.0),
    edge_options: dict | None = None,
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
    x_axis_px : (du, dv)
        Rough image direction of the plate's +x axis (``estimate.identify_grid``).
    edge_options : dict, optional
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
    img = np.asarray(image)
    n = plate.rows * plate.cols
    try:
        det = estimate.detect_holes(img, expected_count=n)
        gid = estimate.identify_grid(det, plate.rows, plate.cols, x_axis_px=tuple(float(x) for x in x_axis_px))
    except estimate.EstimateError as exc:
        raise UnidentifiedHolesError(f"{name}: the plate's holes cannot be identified: {exc}") from exc
    if gid.offset_ambiguous:
        raise UnidentifiedHolesError(
            f"{name}: fewer rows or columns of holes than the plate's {plate.rows} x {plate.cols} are visible; which hole is which is ambiguous"
        )
    options = _edge_options(img, det.blobs, edge_method, plate.thickness_mm, edge_options)
    holes, sigmas, per_independent = {}, {}, {}
    for blob, (r, c) in zip(det.blobs, np.asarray(gid.ids)):
        if r < 0:
            continue
        try:
            edges = estimate.subpixel_edges(img, blob, method=edge_method, **options)
        except estimate.EstimateError as exc:
            raise UnidentifiedHolesError(f"{name}: hole ({r}, {c}): no edge: {exc}") from exc
        lab = (int(r), int(c))
        holes[lab], sigmas[lab] = np.asarray(edges.xy), np.asarray(edges.sigma_px)
        per_independent[lab] = max(float(edges.points_per_independent), 1.0)
    h, w = img.shape
    good = all(np.all(np.isfinite(s) & (s > 0)) for s in sigmas.values())
    # A noise-free image gives zero sigmas: weight its points equally (the
    # covariance is scaled by the fitted residual variance either way).
    return View(holes, (w, h), sigmas=sigmas if good else None, name=name, points_per_independent=per_independent)


def _x_axes(x_axis_px, n: int) -> list:
    """One (du, dv) per image from one hint for all or a sequence of n."""
    a = np.asarray((1.0, 0.0) if x_axis_px is None else x_axis_px, dtype=np.float64)
    if a.shape == (2,):
        return [a] * n
    if a.shape != (n, 2) or not np.all(np.isfinite(a)):
        raise InvalidCalibInputError(f"x_axis_px must be one (du, dv) or one per image ({n}, 2), got shape {a.shape}")
    return list(a)


def views_from_images(
    images: Iterable[np.ndarray],
    plate: Plate,
    names: Sequence[str] | None = None,
    edge_method: str = "moment",
    progress=None,
    x_axis_px=None,
    edge_options: dict | None = None,
) -> list[View]:
    """:func:`view_from_image` for each image, after checking they share one size.
    ``progress`` optionally wraps the iteration (e.g. ``tqdm.tqdm``);
    ``x_axis_px`` is one (du, dv) for every image or one per image (default +u);
    ``edge_options`` as :func:`view_from_image`."""
    images = [np.asarray(im) for im in images]
    names = list(names) if names is not None else [f"image{i}" for i in range(len(images))]
    _check_sizes(images, names)
    it = zip(images, names, _x_axes(x_axis_px, len(images)))
    if progress is not None:
        it = progress(it, total=len(images), desc="measuring holes", unit="image")
    return [view_from_image(im, plate, nm, edge_method, ax, edge_options) for im, nm, ax in it]


def calibrate_images(
    images: Iterable[np.ndarray],
    plate,
    model: str = "k1k2",
    names: Sequence[str] | None = None,
    edge_method: str = "moment",
    progress=None,
    x_axis_px=None,
    **kw,
) -> Calibration:
    """Calibrate from grey-level images of the back-lit plate (see the module
    docstring; ``x_axis_px`` as :func:`views_from_images`); keyword arguments
    go to :func:`calib.calibrate_from_edges`."""
    from .calibrate import calibrate_from_edges

    plate = Plate.from_spec(plate)
    views = views_from_images(images, plate, names, edge_method, progress, x_axis_px)
    return calibrate_from_edges(views, plate, model=model, **kw)
