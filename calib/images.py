"""From images of the plate to calibration views: the measuring chain per image.

Per image: ``estimate.detect_holes`` (back-lit holes, bright blobs),
``estimate.identify_grid`` (each blob's (row, col)) and
``estimate.subpixel_edges`` (edge points with per-point sigmas, in the image as
given, i.e. distorted pixels), then the core (:func:`calib.calibrate_from_edges`).

Labels: ``identify_grid`` orients the lattice with columns towards +u and rows
towards +v. Seen from the camera (x right, y down, z forward) a plate frame
whose z points towards the camera and whose y grew towards +v would be
left-handed, so the image labelling is the mirror image of the plate's; the
rows are therefore reversed, ``row = rows - 1 - row_image``, which gives the
right-handed plate frame of ``shared/CONVENTIONS.md`` (up to the 180-degree
in-plane rotation that no image of a symmetric plate can resolve).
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


def view_from_image(image: np.ndarray, plate: Plate, name: str = "", edge_method: str = "moment") -> View:
    """Detect, identify and edge one image of the plate.

    Raises :class:`UnidentifiedHolesError` when the grid cannot be identified
    or its offset on the plate is ambiguous (whole border rows or columns missing).
    """
    img = np.asarray(image)
    n = plate.rows * plate.cols
    try:
        det = estimate.detect_holes(img, expected_count=n)
        gid = estimate.identify_grid(det, plate.rows, plate.cols)
    except estimate.EstimateError as exc:
        raise UnidentifiedHolesError(f"{name}: the plate's holes cannot be identified: {exc}") from exc
    if gid.offset_ambiguous:
        raise UnidentifiedHolesError(
            f"{name}: fewer rows or columns of holes than the plate's {plate.rows} x {plate.cols} are visible; which hole is which is ambiguous"
        )
    holes, sigmas = {}, {}
    for blob, (r, c) in zip(det.blobs, np.asarray(gid.ids)):
        if r < 0:
            continue
        try:
            edges = estimate.subpixel_edges(img, blob, method=edge_method)
        except estimate.EstimateError as exc:
            raise UnidentifiedHolesError(f"{name}: hole ({r}, {c}): no edge: {exc}") from exc
        lab = (plate.rows - 1 - int(r), int(c))
        holes[lab], sigmas[lab] = np.asarray(edges.xy), np.asarray(edges.sigma_px)
    h, w = img.shape
    good = all(np.all(np.isfinite(s) & (s > 0)) for s in sigmas.values())
    # A noise-free image gives zero sigmas: weight its points equally (the
    # covariance is scaled by the fitted residual variance either way).
    return View(holes, (w, h), sigmas=sigmas if good else None, name=name)


def views_from_images(
    images: Iterable[np.ndarray], plate: Plate, names: Sequence[str] | None = None, edge_method: str = "moment", progress=None
) -> list[View]:
    """:func:`view_from_image` for each image, after checking they share one size.
    ``progress`` optionally wraps the iteration (e.g. ``tqdm.tqdm``)."""
    images = [np.asarray(im) for im in images]
    names = list(names) if names is not None else [f"image{i}" for i in range(len(images))]
    _check_sizes(images, names)
    it = zip(images, names)
    if progress is not None:
        it = progress(it, total=len(images), desc="measuring holes", unit="image")
    return [view_from_image(im, plate, nm, edge_method) for im, nm in it]


def calibrate_images(
    images: Iterable[np.ndarray],
    plate,
    model: str = "k1k2",
    names: Sequence[str] | None = None,
    edge_method: str = "moment",
    progress=None,
    **kw,
) -> Calibration:
    """Calibrate from grey-level images of the back-lit plate (see the module
    docstring); keyword arguments go to :func:`calib.calibrate_from_edges`."""
    from .calibrate import calibrate_from_edges

    plate = Plate.from_spec(plate)
    views = views_from_images(images, plate, names, edge_method, progress)
    return calibrate_from_edges(views, plate, model=model, **kw)
