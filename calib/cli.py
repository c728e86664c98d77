"""The command line's entry: ``circlepose calibrate IMAGES... --plate PLATE --out calib.json``.

:func:`cli_calibrate` reads the images (16-bit PNG/TIFF or any format OpenCV
reads; colour is converted to grey; a frame folder of ``render.Frame.save``
or its ``truth.json``: :func:`estimate.read_image`), runs :func:`calib.calibrate_images` with a
tqdm progress bar, writes the JSON (``out_path``) and an OpenCV FileStorage
YAML beside it (same name, ``.yaml``), and prints per view what happened to
it (:func:`view_report`): its RMS residual and how its grid was oriented, or
why it was left out.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

import numpy as np

import estimate

from .calibration import Calibration
from .errors import InvalidCalibInputError
from .images import calibrate_images
from .plate import as_plate


def read_image(path: str | Path) -> np.ndarray:
    """A grey-level float image from a file, a frame folder or its truth
    sidecar (:func:`estimate.read_image`). Raises InvalidCalibInputError."""
    try:
        return estimate.read_image(path).astype(np.float64)
    except estimate.InvalidInputError as exc:
        raise InvalidCalibInputError(str(exc)) from exc


def view_names(paths: Sequence[str | Path]) -> list[str]:
    """Each image's name in messages and in the calibration: a frame folder's
    name, else the file's (:func:`estimate.view_name`), made unique by its
    position where two are alike."""
    names = [estimate.view_name(p) for p in paths]
    return [n if names.count(n) == 1 else f"{n}#{i}" for i, n in enumerate(names)]


def cli_calibrate(
    image_paths: Sequence[str | Path], plate_path_or_spec, out_path: str | Path, progress: bool = True,
    model: str = "k1k2", x_axis_px=None,
) -> Calibration:
    """Calibrate from image files (or frame folders, or their truth sidecars),
    write ``out_path`` (JSON) and its ``.yaml``, print the per-view residual
    table, and return the calibration. ``model``: the distortion model
    (:class:`calib.DistortionModel`, e.g. ``"k1k2"``, ``"k1k2p1p2+skew"``); ``x_axis_px``: the rough image direction
    of the plate's +x in every image (None: the labelling nearest +u)."""
    paths = [Path(p) for p in image_paths]
    if not paths:
        raise InvalidCalibInputError("no images given")
    plate = as_plate(plate_path_or_spec)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm
    images = [read_image(p) for p in paths]
    cal = calibrate_images(images, plate, model=model, names=view_names(paths), progress=bar, x_axis_px=x_axis_px)
    out = Path(out_path)
    cal.save(out)
    cal.save_opencv_yaml(out.with_suffix(".yaml"))
    print(view_report(cal), file=sys.stdout)
    return cal


def view_report(cal: Calibration) -> str:
    """Per image, plain text: the residual table (used views, RMS px; the
    left-out ones with their reasons, ``Calibration.residual_table``), then
    each used view's grid orientation (the image direction taken as the
    plate's +x and the hint's angle to it, ``estimate.GridOrientation``),
    then the fallbacks taken (``info["notes"]``), one per line."""
    lines = [cal.residual_table()]
    ident = cal.info.get("identification", {})
    if ident:
        lines.append("grid orientation (plate +x in the image; angle to the x_axis_px hint):")
        for name, o in ident.items():
            x = o["x_axis_px"]
            lines.append(f"{name:<24} +x ({x[0]:+.2f}, {x[1]:+.2f}), {o['hint_angle_deg']:.0f} deg from the hint, "
                         f"axes by {o['axes_from']}, {o['labellings']} labellings")
    lines += [f"note: {n}" for n in cal.info.get("notes", [])]  # the fallbacks taken, shown
    return "\n".join(lines)


def calibrate_files(image_paths: Sequence[str | Path], plate: str | Path, out: str | Path, model: str = "k1k2",
                    x_axis_px=None) -> Path:
    """The entry ``experiments/calibrate_cmd.py`` looks for: :func:`cli_calibrate`
    with a progress bar; returns the JSON's path."""
    cli_calibrate(image_paths, plate, out, progress=True, model=model, x_axis_px=x_axis_px)
    return Path(out)
