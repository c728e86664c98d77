"""Images from files, as the chain takes them: one grey-level plane in the
file's own type (8- or 16-bit integers, floating point), so that the grey
levels keep their quantisation (:mod:`estimate.edges.levels` models it).

A frame folder written by ``render.Frame.save`` (its ``truth.json``
sidecar beside ``sensor_16bit.png`` / ``sensor_8bit.png``) may be given as
the folder or as its sidecar: the image is its 16-bit PNG where present
(the sensor's full depth), else the 8-bit one.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..errors import InvalidInputError

#: A frame folder's images, in order of preference (full depth first).
FRAME_IMAGES = ("sensor_16bit.png", "sensor_8bit.png")
#: A frame folder's truth sidecar.
FRAME_SIDECAR = "truth.json"


def image_file(path: str | Path) -> Path:
    """The image file ``path`` names: itself, or the image of a frame folder
    or of its truth sidecar (module docstring). Raises
    :class:`estimate.InvalidInputError` for a missing path or a folder
    without an image."""
    p = Path(path)
    if p.is_file() and p.name == FRAME_SIDECAR:
        p = p.parent
    if p.is_dir():
        for name in FRAME_IMAGES:
            if (p / name).is_file():
                return p / name
        raise InvalidInputError(f"image {p} is a folder without a frame's image ({' or '.join(FRAME_IMAGES)})")
    if not p.is_file():
        raise InvalidInputError(f"image {p} does not exist")
    return p


def view_name(path: str | Path) -> str:
    """A short name for the image ``path`` names: a frame folder's name (its
    image files are named alike in every folder), else the file's name."""
    p = Path(path)
    if p.is_dir() or p.name == FRAME_SIDECAR or p.name in FRAME_IMAGES:
        return (p if p.is_dir() else p.parent).name
    return p.name


def read_image(path: str | Path) -> np.ndarray:
    """A grey-level image (H, W) from ``path`` (:func:`image_file`), in the
    file's own type: any format OpenCV reads (colour is made grey) or a
    ``.npy`` array. Raises :class:`estimate.InvalidInputError` naming the
    file for anything else."""
    p = image_file(path)
    if p.suffix.lower() == ".npy":
        try:
            img = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise InvalidInputError(f"cannot read image {p}: {exc}") from exc
    else:
        img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise InvalidInputError(f"cannot read image {p}: not an image file OpenCV reads")
        if img.ndim == 3:
            img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2GRAY)
    if img.ndim != 2 or img.size == 0:
        raise InvalidInputError(f"image {p} must be one grey-level plane, got shape {img.shape}")
    if not (np.issubdtype(img.dtype, np.integer) or np.issubdtype(img.dtype, np.floating)):
        raise InvalidInputError(f"image {p} must hold numbers, got {img.dtype}")
    return img


__all__ = ["read_image", "image_file", "view_name", "FRAME_IMAGES", "FRAME_SIDECAR"]
