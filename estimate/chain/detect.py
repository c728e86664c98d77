"""Blob detection in a back-lit image: holes (bright) or sphere outlines (dark).

Otsu's threshold (``skimage.filters.threshold_otsu``) separates the two
grey-level populations of a back-lit image; connected components
(``cv2.connectedComponentsWithStats``, 8-connected) and their moments
(``skimage.measure.regionprops``) give each blob's area, centroid and
moment ellipse. A blob is kept when it is large enough, clear of the image
border, and shaped like one ellipse (a merged pair or an occluded hole fails
the solidity and moment-ellipse fill tests, or is an area outlier); every
other blob is returned in :attr:`Detections.rejected` with its reason.

scikit-image's ``(row, col)`` is converted to our ``(u, v)`` in
:func:`_rc_to_uv` only.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from skimage.filters import threshold_otsu
from skimage.measure import regionprops

from ..errors import FeatureNotFoundError, ImageError, InvalidInputError
from ..forward.conic import Ellipse
from ..validate import as_image

#: Minimum of (area / convex-hull area) for one ellipse (a pixelated disc of
#: radius 5 px reaches 0.95; two touching equal discs 0.88).
MIN_SOLIDITY = 0.93
#: Allowed band of (area / area of the moment ellipse): 1 for an ellipse,
#: 0.89 for two touching equal discs.
FILL_BAND = (0.94, 1.06)
#: A blob whose area is this many times the median of the others is merged.
MAX_AREA_RATIO = 1.8
MIN_AREA_RATIO = 0.4


@dataclass(frozen=True)
class Blob:
    """One detected blob: ``label`` in :attr:`Detections.labels`, centroid
    ``(u, v)`` and ``area_px`` of the thresholded region, bounding box
    ``(u_min, v_min, u_max, v_max)`` (inclusive pixel indices) and the moment
    ellipse (``ellipse``, an :class:`estimate.Ellipse`: a coarse boundary for
    :func:`estimate.subpixel_edges`)."""

    label: int
    centroid: tuple[float, float]
    area_px: float
    bbox: tuple[int, int, int, int]
    ellipse: Ellipse


@dataclass(frozen=True)
class Rejection:
    """A blob that was not kept, with its centroid ``(u, v)``, area and why."""

    label: int
    centroid: tuple[float, float]
    area_px: float
    reason: str


@dataclass(frozen=True, eq=False)
class Detections:
    """Result of :func:`detect_holes`: kept ``blobs``, ``rejected`` ones with
    reasons, the ``threshold`` used, ``polarity`` and the label image."""

    blobs: tuple[Blob, ...]
    rejected: tuple[Rejection, ...]
    threshold: float
    polarity: str
    labels: np.ndarray
    image_shape: tuple[int, int]

    def __len__(self) -> int:
        return len(self.blobs)


def _rc_to_uv(rc) -> tuple[float, float]:
    """scikit-image's (row, col) to our (u, v) = (col, row)."""
    return float(rc[1]), float(rc[0])


def _moment_ellipse(props) -> Ellipse:
    """The ellipse with the region's area-normalised second moments, in (u, v).

    For a filled ellipse the covariance is diag(a^2, b^2)/4 in its own frame.
    skimage's ``orientation`` is the angle from the row axis to the major axis;
    we recompute it from the (u, v) covariance rather than convert it.
    """
    cu, cv = _rc_to_uv(props.centroid)
    mrr, mrc, mcc = props.moments_central[2, 0], props.moments_central[1, 1], props.moments_central[0, 2]
    m00 = props.moments_central[0, 0]
    cov = np.array([[mcc, mrc], [mrc, mrr]]) / m00  # (u, v) covariance; +1/12 pixel box below
    cov += np.eye(2) / 12.0
    w, vec = np.linalg.eigh(cov)
    a, b = 2 * np.sqrt(w[1]), 2 * np.sqrt(max(w[0], 1e-12))
    theta = float(np.arctan2(vec[1, 1], vec[0, 1]) % np.pi)
    return Ellipse(cu, cv, float(a), float(b), theta)


def check_image(img: np.ndarray, saturation: float | None, max_saturated_fraction: float) -> None:
    """Raise :class:`ImageError` for an all-black, saturated or constant image."""
    lo, hi = float(img.min()), float(img.max())
    if hi <= 0:
        raise ImageError("image is all black (no pixel above 0)")
    if saturation is not None:
        frac = float(np.mean(img >= saturation))
        if frac > max_saturated_fraction:
            raise ImageError(
                f"image is saturated: {100 * frac:.1f} % of pixels at or above {saturation} "
                f"(allowed {100 * max_saturated_fraction:.0f} %)"
            )
    if hi == lo:
        raise ImageError(f"image is constant (every pixel is {lo})")


def _default_saturation(image) -> float | None:
    dtype = np.asarray(image).dtype
    return float(np.iinfo(dtype).max) if np.issubdtype(dtype, np.integer) else None


def _reject_reason(props, shape, min_area_px, border_px) -> str | None:
    r0, c0, r1, c1 = props.bbox  # skimage: (min_row, min_col, max_row + 1, max_col + 1)
    h, w = shape
    if props.area < min_area_px:
        return f"too small: {props.area:.0f} px < min_area_px = {min_area_px}"
    if r0 < border_px or c0 < border_px or r1 > h - border_px or c1 > w - border_px:
        return "cut by the image border"
    if props.solidity < MIN_SOLIDITY:
        return f"not one ellipse (merged or occluded): solidity {props.solidity:.3f} < {MIN_SOLIDITY}"
    e = _moment_ellipse(props)
    fill = props.area / (np.pi * e.a * e.b)
    if not FILL_BAND[0] <= fill <= FILL_BAND[1]:
        return f"not one ellipse (merged or occluded): area / moment-ellipse area = {fill:.3f}"
    return None


def detect_holes(
    image,
    *,
    expected_count: int | None = None,
    polarity: str = "bright",
    threshold: float | None = None,
    min_area_px: float = 20.0,
    border_px: int = 2,
    saturation: float | None = None,
    max_saturated_fraction: float = 0.5,
    area_ratios: tuple[float, float] = (MIN_AREA_RATIO, MAX_AREA_RATIO),
) -> Detections:
    """Find the back-lit holes (bright blobs) or sphere outlines (dark blobs).

    Parameters
    ----------
    image : (H, W) array
        Grey-level image, pixel ``[v, u]``.
    expected_count : int, optional
        Number of blobs the scene holds; surplus blobs (those whose area is
        farthest from the median) are rejected with that reason.
    polarity : {"bright", "dark"}
        Bright holes on a dark plate, or dark silhouettes on a bright light.
    threshold : float, optional
        Grey-level threshold; Otsu's by default.
    min_area_px : float
        Smaller blobs are rejected as noise.
    border_px : int
        Blobs whose bounding box comes within this many pixels of the image's
        edge are rejected as cut by the border.
    saturation : float, optional
        Saturation level; by default the dtype's maximum for integer images
        and none for floating-point ones.
    max_saturated_fraction : float
        An image with more saturated pixels than this is refused.
    area_ratios : (float, float)
        Blobs whose area is below the first or above the second times the
        median blob's are rejected (too small, merged); widen it for holes of
        several sizes.

    Returns
    -------
    Detections

    Raises
    ------
    ImageError
        Empty, non-finite, all-black, saturated or constant image.
    FeatureNotFoundError
        No blob survives (the reasons are in the message).

    References
    ----------
    N. Otsu, "A threshold selection method from gray-level histograms",
    IEEE T-SMC 9(1), 1979.
    """
    if polarity not in ("bright", "dark"):
        raise InvalidInputError(f"polarity must be 'bright' or 'dark', got {polarity!r}")
    img = as_image(image)
    sat = _default_saturation(image) if saturation is None else float(saturation)
    check_image(img, sat, max_saturated_fraction)
    t = float(threshold_otsu(img)) if threshold is None else float(threshold)
    mask = img > t if polarity == "bright" else img < t
    _, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    kept, rejected = [], []
    for props in regionprops(labels):
        reason = _reject_reason(props, img.shape, min_area_px, border_px)
        centroid = _rc_to_uv(props.centroid)
        if reason is not None:
            rejected.append(Rejection(props.label, centroid, float(props.area), reason))
            continue
        r0, c0, r1, c1 = props.bbox
        kept.append(Blob(props.label, centroid, float(props.area), (c0, r0, c1 - 1, r1 - 1), _moment_ellipse(props)))
    kept, rejected = _area_outliers(kept, rejected, *area_ratios)
    if expected_count is not None and len(kept) > expected_count:
        kept, rejected = _surplus(kept, rejected, int(expected_count))
    if not kept:
        why = "; ".join(sorted({r.reason.split(":")[0] for r in rejected})) or "no blob above the threshold"
        raise FeatureNotFoundError(f"no {polarity} blob found (threshold {t:.4g}): {len(rejected)} rejected ({why})")
    return Detections(tuple(kept), tuple(rejected), t, polarity, labels, img.shape)


def _area_outliers(kept, rejected, min_ratio=MIN_AREA_RATIO, max_ratio=MAX_AREA_RATIO):
    if len(kept) < 3:
        return kept, rejected
    areas = np.array([b.area_px for b in kept])
    med = np.median(areas)
    good = []
    for b, a in zip(kept, areas):
        if a > max_ratio * med:
            rejected.append(Rejection(b.label, b.centroid, b.area_px, f"merged: area {a / med:.2f} x the median blob's"))
        elif a < min_ratio * med:
            rejected.append(Rejection(b.label, b.centroid, b.area_px, f"too small: area {a / med:.2f} x the median blob's"))
        else:
            good.append(b)
    return good, rejected


def _surplus(kept, rejected, n):
    areas = np.array([b.area_px for b in kept])
    order = np.argsort(np.abs(np.log(areas / np.median(areas))))
    keep = set(order[:n].tolist())
    for i, b in enumerate(kept):
        if i not in keep:
            rejected.append(Rejection(b.label, b.centroid, b.area_px, f"surplus: more blobs than expected_count = {n}"))
    return [b for i, b in enumerate(kept) if i in keep], rejected


__all__ = ["Blob", "Detections", "Rejection", "detect_holes"]
