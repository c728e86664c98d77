"""Blob detection in a back-lit image: holes (bright) or sphere outlines (dark).

Otsu's threshold (``skimage.filters.threshold_otsu``) separates the two
grey-level populations of a back-lit image; connected components
(``cv2.connectedComponents``, 8-connected) and their moments
(``skimage.measure.regionprops``) give each blob's area, centroid and
moment ellipse. A blob is kept when it is large enough, clear of the image
border, shaped like one hole's aperture (:func:`aperture_shape`) and not
an area outlier among its neighbours; every other blob is returned in
:attr:`Detections.rejected` with its reason.

The shape test. A hole's aperture is one ellipse on a thin plate; on a
thick one, seen obliquely, it is the intersection of the two rims' images
(``estimate.visible_aperture``): a convex lens whose two arcs belong to
congruent ellipses (the rims are equal circles T mm apart, their images
nearly translates of each other), with two corners. Such a lens is far
from its moment ellipse and its pixelated hull, so a fixed solidity or
fill threshold rejects the steep views' holes (60-65 deg on the 6 mm plate:
solidity 0.90-0.93 against 0.88 for two touching discs) and cannot tell a
half-covered hole (a convex "D", fill 0.945) from a whole one. Instead the
blob's subpixel boundary (the threshold's iso-contour,
``skimage.measure.find_contours``) is fitted by one ellipse and, where that
fails, by the intersection of an ellipse and its translate (7 parameters,
``scipy.optimize.least_squares``); it is a hole's aperture when either model
explains it to :data:`SHAPE_TOL_PX` (or :data:`SHAPE_TOL_REL` of its minor
semi-axis). A concave boundary (merged blobs, a hole bitten by an occluder)
or a convex one that neither model explains (a straight cut: a half-covered
hole) is rejected, saying which.

The area test compares each blob with its neighbours (the median of its
:data:`AREA_NEIGHBOURS` nearest kept blobs), not with the whole image: on a
steep view the near holes are 3x the far ones' area (perspective, and on a
thick plate each hole's own opening angle).

scikit-image's ``(row, col)`` is converted to our ``(u, v)`` in
:func:`_rc_to_uv` only.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from skimage.filters import threshold_otsu
from scipy.optimize import least_squares
from skimage.measure import find_contours, regionprops

from ..errors import EstimateError, FeatureNotFoundError, ImageError, InvalidInputError
from ..fit.algebraic import fit_algebraic
from ..forward.conic import Ellipse
from ..validate import as_image

#: A hole's aperture boundary lies within this RMS distance (px) of its
#: model (one ellipse, or two rims' intersection). Measured: 0.05-0.09 px
#: on rendered 16 spp ccd_1990 frames (thin and 6 mm plates, 10-65 deg) and
#: on noisy area-sampled discs of radius 6-20 px; a hole cut straight at
#: 40-50 % of its width is 0.39-1.6 px from both models, two merged discs
#: 0.6-3 px.
SHAPE_TOL_PX = 0.2
#: ... or within this fraction of the model's minor semi-axis (large blobs,
#: whose rims' images depart more from one ellipse and its translate).
SHAPE_TOL_REL = 0.01
#: A boundary that dips this far (px) inside its convex hull is concave:
#: merged blobs or an occluded hole (a pixelated convex boundary stays
#: within ~0.5 px of its hull).
CONCAVE_PX = 1.0
#: A blob whose area is this many times the median of its neighbours' is merged.
MAX_AREA_RATIO = 1.8
MIN_AREA_RATIO = 0.4
#: Kept blobs the area test compares each blob with (its nearest ones).
AREA_NEIGHBOURS = 6
#: Fewest boundary points the shape test fits (a smaller blob is only
#: checked for size).
MIN_SHAPE_POINTS = 12


@dataclass(frozen=True)
class Blob:
    """One detected blob: ``label`` in :attr:`Detections.labels`, centroid
    ``(u, v)`` and ``area_px`` of the thresholded region, bounding box
    ``(u_min, v_min, u_max, v_max)`` (inclusive pixel indices) and the moment
    ellipse (``ellipse``, an :class:`estimate.Ellipse`: a coarse boundary for
    :func:`estimate.subpixel_edges`); ``shape``: which aperture model its
    boundary fits (``"ellipse"``, ``"two rims"``, or ``"small"`` for a blob
    too small to test), ``shape_rms_px`` how well (:func:`aperture_shape`)."""

    label: int
    centroid: tuple[float, float]
    area_px: float
    bbox: tuple[int, int, int, int]
    ellipse: Ellipse
    shape: str = "ellipse"
    shape_rms_px: float = float("nan")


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
    """Raise :class:`ImageError` for an all-black, saturated, constant or binary image."""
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
    if not np.any((img > lo) & (img < hi)):
        # a thresholded mask: its boundaries are pixel staircases, which no
        # subpixel edge, shape test or noise estimate can be taken from
        raise ImageError(f"image is binary (only the grey levels {lo:g} and {hi:g}): the chain needs "
                         "the grey levels of the edges")


def _default_saturation(image) -> float | None:
    dtype = np.asarray(image).dtype
    return float(np.iinfo(dtype).max) if np.issubdtype(dtype, np.integer) else None


def _size_reason(props, shape, min_area_px, border_px) -> str | None:
    r0, c0, r1, c1 = props.bbox  # skimage: (min_row, min_col, max_row + 1, max_col + 1)
    h, w = shape
    if props.area < min_area_px:
        return f"too small: {props.area:.0f} px < min_area_px = {min_area_px}"
    if r0 < border_px or c0 < border_px or r1 > h - border_px or c1 > w - border_px:
        return "cut by the image border"
    return None


def blob_boundary(signal: np.ndarray, labels: np.ndarray, label: int, bbox, level: float) -> np.ndarray:
    """Subpixel boundary (N, 2, (u, v)) of blob ``label``: the longest
    iso-contour at ``level`` of ``signal`` (the blobs above it) in the blob's
    bounding box ``(min_row, min_col, max_row + 1, max_col + 1)`` padded by
    2 px, the other blobs' pixels set below the level."""
    r0, c0, r1, c1 = bbox
    h, w = signal.shape
    r0, c0, r1, c1 = max(r0 - 2, 0), max(c0 - 2, 0), min(r1 + 2, h), min(c1 + 2, w)
    crop = signal[r0:r1, c0:c1].astype(np.float64, copy=True)
    lab = labels[r0:r1, c0:c1]
    crop[(lab != label) & (lab != 0)] = level - 1.0
    contours = find_contours(crop, level, fully_connected="high")
    if not contours:
        return np.empty((0, 2))
    rc = max(contours, key=len)[:-1]
    return np.column_stack([rc[:, 1] + c0, rc[:, 0] + r0])


def _ellipse_distance(points: np.ndarray, p: np.ndarray) -> np.ndarray:
    """First-order signed distance (px, positive outside) of points (N, 2) to
    the ellipse ``p = (cu, cv, log a, log b, theta)``."""
    c, s = np.cos(p[4]), np.sin(p[4])
    du, dv = points[:, 0] - p[0], points[:, 1] - p[1]
    x, y = c * du + s * dv, -s * du + c * dv
    a2, b2 = np.exp(2 * p[2]), np.exp(2 * p[3])
    f = x * x / a2 + y * y / b2 - 1.0
    g = 2.0 * np.hypot(x / a2, y / b2)
    return f / np.maximum(g, 1e-12)


def _two_rim_residuals(q: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance of each point to the intersection of the ellipse ``q[:5]``
    and its translate by ``q[5:7]``: the farther out of the two."""
    return np.maximum(_ellipse_distance(points, q[:5]), _ellipse_distance(points - q[5:7], q[:5]))


def _two_rim_fit(points: np.ndarray, good_px: float = 0.0) -> tuple[float, float]:
    """RMS distance (px) of the boundary to the best intersection of an
    ellipse and its translate, and that ellipse's minor semi-axis; started
    from lenses of several opening fractions about the boundary's axes, the
    first fit within ``good_px`` taken."""
    m = points.mean(axis=0)
    w, vec = np.linalg.eigh(np.cov((points - m).T))
    major, minor = vec[:, 1], vec[:, 0]
    along, across = (points - m) @ major, (points - m) @ minor
    m = m + 0.5 * (along.max() + along.min()) * major + 0.5 * (across.max() + across.min()) * minor
    L, W = 0.5 * np.ptp(along), 0.5 * np.ptp(across)
    theta = float(np.arctan2(major[1], major[0]))
    best = (np.inf, np.nan)
    for r in (0.6, 1.0, 0.25, 1.4):  # offset of the rims / minor semi-axis
        b = W / (1.0 - r / 2)
        a = max(L / np.sqrt(1.0 - (r / 2) ** 2), b)
        d = r * b * minor
        q0 = np.array([*(m - d / 2), np.log(a), np.log(b), theta, *d])
        try:
            fit = least_squares(_two_rim_residuals, q0, args=(points,), method="lm", max_nfev=400)
        except ValueError:
            continue
        rms = float(np.sqrt(np.mean(fit.fun**2)))
        if rms < best[0]:
            best = (rms, float(np.exp(min(fit.x[2], fit.x[3]))))
        if best[0] <= max(good_px, SHAPE_TOL_REL * best[1]):
            break
    return best


def _ellipse_fit(points: np.ndarray) -> tuple[float, float]:
    """RMS first-order distance (px) of the boundary to its direct
    least-squares ellipse, and that ellipse's minor semi-axis."""
    try:
        conic = fit_algebraic(points)
        e = conic.to_ellipse()
    except EstimateError:
        return np.inf, np.nan
    return float(np.sqrt(np.mean(conic.sampson_distance(points) ** 2))), float(e.b)


def concavity_px(points: np.ndarray) -> float:
    """How far (px) a closed boundary (N, 2) dips inside its convex hull."""
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 1, 2)
    hull = cv2.convexHull(pts)
    return max(0.0, max(cv2.pointPolygonTest(hull, (float(u), float(v)), True) for u, v in pts[:, 0]))


def aperture_shape(points: np.ndarray) -> tuple[str | None, float, str]:
    """Which model of a hole's aperture a blob's boundary (N, 2, px) fits:
    ``("ellipse" | "two rims" | None, RMS distance px, reason)``, the reason
    saying why neither fits (module docstring)."""
    rms1, b1 = _ellipse_fit(points)
    if rms1 <= max(SHAPE_TOL_PX, SHAPE_TOL_REL * b1):
        return "ellipse", rms1, ""
    depth = concavity_px(points)
    if depth > CONCAVE_PX:
        return None, rms1, (f"merged or occluded: its boundary is concave ({depth:.1f} px inside its hull), "
                            "unlike one hole's aperture (one ellipse, or two rims' intersection)")
    rms2, b2 = _two_rim_fit(points, SHAPE_TOL_PX)
    if rms2 <= max(SHAPE_TOL_PX, SHAPE_TOL_REL * b2):
        return "two rims", rms2, ""
    return None, min(rms1, rms2), (
        f"partly covered or not a hole: convex, but {rms1:.2f} px RMS from one ellipse and {rms2:.2f} px from "
        f"two rims' intersection (limit {SHAPE_TOL_PX} px)"
    )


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
    signal = img if polarity == "bright" else -img
    level = t if polarity == "bright" else -t
    kept, rejected = [], []
    for props in regionprops(labels):
        reason = _size_reason(props, img.shape, min_area_px, border_px)
        centroid = _rc_to_uv(props.centroid)
        shape, rms = "small", float("nan")
        if reason is None:
            boundary = blob_boundary(signal, labels, props.label, props.bbox, level)
            if len(boundary) >= MIN_SHAPE_POINTS:
                shape, rms, reason = aperture_shape(boundary)
                reason = reason or None
        if reason is not None:
            rejected.append(Rejection(props.label, centroid, float(props.area), reason))
            continue
        r0, c0, r1, c1 = props.bbox
        kept.append(Blob(props.label, centroid, float(props.area), (c0, r0, c1 - 1, r1 - 1), _moment_ellipse(props),
                         shape, rms))
    kept, rejected = _area_outliers(kept, rejected, *area_ratios)
    if expected_count is not None and len(kept) > expected_count:
        kept, rejected = _surplus(kept, rejected, int(expected_count))
    if not kept:
        why = "; ".join(sorted({r.reason.split(":")[0] for r in rejected})) or "no blob above the threshold"
        raise FeatureNotFoundError(f"no {polarity} blob found (threshold {t:.4g}): {len(rejected)} rejected ({why})")
    return Detections(tuple(kept), tuple(rejected), t, polarity, labels, img.shape)


def _area_outliers(kept, rejected, min_ratio=MIN_AREA_RATIO, max_ratio=MAX_AREA_RATIO):
    """Blobs whose area is far from their neighbours' (module docstring),
    outside ``(min_ratio, max_ratio)`` times their median."""
    if len(kept) < 3:
        return kept, rejected
    areas = np.array([b.area_px for b in kept])
    c = np.array([b.centroid for b in kept])
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    np.fill_diagonal(d, np.inf)
    k = min(AREA_NEIGHBOURS, len(kept) - 1)
    local = np.median(areas[np.argsort(d, axis=1)[:, :k]], axis=1)
    good = []
    for b, a, med in zip(kept, areas, local):
        if a > max_ratio * med:
            rejected.append(Rejection(b.label, b.centroid, b.area_px, f"merged: area {a / med:.2f} x its neighbours' median"))
        elif a < min_ratio * med:
            rejected.append(Rejection(b.label, b.centroid, b.area_px, f"too small: area {a / med:.2f} x its neighbours' median"))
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


__all__ = ["Blob", "Detections", "Rejection", "detect_holes", "aperture_shape", "blob_boundary", "concavity_px",
           "SHAPE_TOL_PX", "SHAPE_TOL_REL", "CONCAVE_PX"]
