"""An image validated once for many detections (:class:`CheckedImage`).

Every detector validates its image (:func:`estimate.validate.as_image`: 2-D,
float64, every pixel finite), which for a 640 x 480 8-bit frame is a
conversion and a pass over 300 000 pixels, ~1 ms: more than one hole's
detection. A chain that detects ~100 boundaries in one frame validates it
once (:func:`checked_image`) and hands the detectors the result, which they
take as it is (:func:`image_pixels`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..validate import as_image


class CheckedImage(NamedTuple):
    """A grey-level image (H, W) that :func:`estimate.validate.as_image` has
    accepted: float64 and finite. Not to be modified while in use."""

    pixels: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.pixels.shape


def checked_image(image) -> CheckedImage:
    """``image`` validated (:func:`estimate.validate.as_image`) once; a
    :class:`CheckedImage` is returned as it is."""
    return image if isinstance(image, CheckedImage) else CheckedImage(as_image(image))


def image_pixels(image) -> np.ndarray:
    """The float64 pixels of ``image``: those of a :class:`CheckedImage`, or
    ``image`` validated (:func:`estimate.validate.as_image`)."""
    return image.pixels if isinstance(image, CheckedImage) else as_image(image)


__all__ = ["CheckedImage", "checked_image", "image_pixels"]
