"""The inputs of a measurement, read and checked: the image (8-bit, 16-bit or
floating point, as the file holds it), the calibration (the JSON of
``circlepose calibrate`` or an OpenCV FileStorage YAML,
:meth:`calib.Calibration.load`) and the target (a TOML or JSON file,
:func:`estimate.read_target`). Every failure is a
:class:`experiments.MeasureInputError` saying which input and why.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

import calib
import estimate

from ..errors import MeasureInputError
from .camera import CameraParameters


def read_image(path: str | Path) -> np.ndarray:
    """A grey-level image from a file (or a frame folder, or its truth
    sidecar), in the file's own type: 8- or 16-bit integers (PNG, TIFF, ...:
    any format OpenCV reads; colour is converted to grey), floating point
    (TIFF, OpenEXR), or a ``.npy`` array (:func:`estimate.read_image`)."""
    try:
        return estimate.read_image(path)
    except estimate.InvalidInputError as exc:
        raise MeasureInputError(str(exc)) from exc


def as_image(image) -> np.ndarray:
    """An image array as given, or read from its file (:func:`read_image`)."""
    if isinstance(image, (str, Path)):
        return read_image(image)
    img = np.asarray(image)
    if img.ndim != 2 or img.size == 0 or not (np.issubdtype(img.dtype, np.integer)
                                              or np.issubdtype(img.dtype, np.floating)):
        raise MeasureInputError(f"the image must be a 2-D array of numbers, got {img.dtype} {img.shape}")
    return img


def camera_parameters(calibration) -> CameraParameters:
    """The camera and its covariance from a :class:`calib.Calibration`, a
    calibration file, or an :class:`estimate.Camera` (taken as exact); a
    :class:`CameraParameters` is itself."""
    if isinstance(calibration, CameraParameters):
        return calibration
    if isinstance(calibration, calib.Calibration):
        try:
            return CameraParameters.of_calibration(calib.validated_calibration(calibration))
        except calib.CalibError as exc:
            raise MeasureInputError(f"calibration: {exc}") from exc
    if isinstance(calibration, (str, Path)):
        try:
            cal = calib.Calibration.load(calibration)
        except calib.CalibError as exc:
            raise MeasureInputError(str(exc)) from exc
        return CameraParameters.of_calibration(cal, f"calibration {Path(calibration).name}")
    try:
        return CameraParameters.of_camera(calibration)
    except estimate.EstimateError as exc:
        raise MeasureInputError(f"calibration: {exc}") from exc


def read_target(target):
    """The target (:func:`estimate.read_target`: a file, a dict, a target)."""
    try:
        return estimate.read_target(target)
    except estimate.EstimateError as exc:
        raise MeasureInputError(f"target: {exc}") from exc


def check_image_size(image: np.ndarray, camera: estimate.Camera) -> None:
    """Refuse an image whose size is not the calibration's."""
    if camera.image_size is None:
        return
    w, h = camera.image_size
    if image.shape != (h, w):
        raise MeasureInputError(f"the image is {image.shape[1]} x {image.shape[0]} px, the calibration's "
                                f"{w} x {h} px: a calibration holds for the image size it was made at")


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with Path(path).open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


__all__ = ["read_image", "as_image", "camera_parameters", "read_target", "check_image_size", "file_sha256"]
