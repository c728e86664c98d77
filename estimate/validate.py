"""Input checks shared by the public functions of :mod:`estimate`.

Each check fails with a typed error (:mod:`estimate.errors`) and a sentence
that names the argument and the expected shape or range (scikit-image's
``_check_data_dim`` pattern).
"""

from __future__ import annotations

import numpy as np

from .errors import ImageError, InvalidInputError


def as_finite_array(value, name: str, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a float64 array, checking finiteness and shape.

    ``shape`` may hold ``None`` for a free dimension, e.g. ``(None, 2)``.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be numeric, got {type(value).__name__}") from exc
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s is None or s == d for s, d in zip(shape, arr.shape))
        if not ok:
            want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
            raise InvalidInputError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} contains NaN or infinite values")
    return arr


def as_symmetric_3x3(value, name: str = "conic", rtol: float = 1e-9, symmetrize: bool = True) -> np.ndarray:
    """Return a finite symmetric (..., 3, 3) float64 array or raise. With
    ``symmetrize=False`` the checked array is returned as given (symmetric to
    ``rtol``), for callers that read one triangle only."""
    arr = as_finite_array(value, name)
    if arr.ndim < 2 or arr.shape[-2:] != (3, 3):
        raise InvalidInputError(f"{name} must have shape (..., 3, 3), got {arr.shape}")
    scale = np.abs(arr).max(axis=(-2, -1))
    if np.any(scale == 0):
        raise InvalidInputError(f"{name} is the zero matrix")
    # only the three off-diagonal pairs can differ: cheaper than |Q - Q^T| on stacks
    asym = np.maximum.reduce([np.abs(arr[..., i, j] - arr[..., j, i]) for i, j in ((0, 1), (0, 2), (1, 2))])
    if np.any(asym > rtol * scale):
        raise InvalidInputError(f"{name} is not symmetric (max |Q - Q^T| = {asym.max():.3g})")
    return 0.5 * (arr + np.swapaxes(arr, -1, -2)) if symmetrize else arr


def as_intrinsics(K, name: str = "K") -> np.ndarray:
    """Return an upper-triangular 3x3 intrinsic matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]]."""
    K = as_finite_array(K, name, (3, 3))
    if np.any(K[[1, 2, 2], [0, 0, 1]] != 0) or K[2, 2] != 1:
        raise InvalidInputError(f"{name} must be upper triangular with K[2, 2] = 1, got {K.tolist()}")
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise InvalidInputError(f"{name} is singular or mirrored: fx = {K[0, 0]}, fy = {K[1, 1]} must be > 0")
    return K


def _number(value, name: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a number, got {value!r}") from exc


def positive_scalar(value, name: str) -> float:
    """Return ``value`` as a float, checking that it is finite and > 0."""
    x = _number(value, name)
    if not np.isfinite(x) or x <= 0:
        raise InvalidInputError(f"{name} must be finite and > 0, got {value!r}")
    return x


def nonnegative_scalar(value, name: str) -> float:
    """Return ``value`` as a float, checking that it is finite and >= 0."""
    x = _number(value, name)
    if not np.isfinite(x) or x < 0:
        raise InvalidInputError(f"{name} must be finite and >= 0, got {value!r}")
    return x


def whole_number(value, name: str, minimum: int = 0) -> int:
    """Return ``value`` as an int, checking that it is a whole number >= ``minimum``
    (``4.0`` is accepted, ``4.5`` is not)."""
    x = _number(value, name)
    if not np.isfinite(x) or x != int(x) or x < minimum:
        raise InvalidInputError(f"{name} must be a whole number >= {minimum}, got {value!r}")
    return int(x)


def as_image(image) -> np.ndarray:
    """Return a 2-D float64 image, or raise :class:`ImageError` (empty,
    non-finite) / :class:`InvalidInputError` (not 2-D; not grey levels: a
    boolean mask, complex, text, or objects that are not numbers)."""
    try:
        img = np.asarray(image)
    except (TypeError, ValueError) as exc:  # ragged nested sequences
        raise InvalidInputError(f"image must be a 2-D grey-level array (H, W): {exc}") from exc
    if img.dtype == np.bool_:
        raise InvalidInputError("image is boolean (a mask): the chain needs a grey-level image "
                                "(uint8, uint16 or float) to place subpixel edges")
    if img.dtype.kind not in "uifO":
        raise InvalidInputError(f"image must hold real grey levels (uint, int or float), got dtype {img.dtype}")
    if img.size == 0:
        raise ImageError("image is empty (no pixels)")
    if img.ndim != 2:
        raise InvalidInputError(f"image must be a 2-D grey-level array (H, W), got shape {img.shape}")
    try:
        img = img.astype(np.float64, copy=False)
    except (TypeError, ValueError) as exc:  # an object array of non-numbers
        raise InvalidInputError(f"image must hold real grey levels, got {img.dtype} pixels: {exc}") from exc
    if not np.all(np.isfinite(img)):
        raise ImageError("image contains NaN or infinite pixels")
    return img


__all__ = ["as_finite_array", "as_symmetric_3x3", "as_intrinsics", "positive_scalar", "nonnegative_scalar", "whole_number",
           "as_image"]
