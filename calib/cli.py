"""The command line's entry: ``circlepose calibrate IMAGES... --plate PLATE --out calib.json``.

:func:`cli_calibrate` reads the images (16-bit PNG/TIFF or any format OpenCV
reads; colour is converted to grey), runs :func:`calib.calibrate_images` with a
tqdm progress bar, writes the JSON (``out_path``) and an OpenCV FileStorage
YAML beside it (same name, ``.yaml``), and prints per view what happened to
it (:func:`view_report`): its RMS residual and how its grid was oriented, or
why it was left out.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

from .calibration import Calibration
from .errors import InvalidCalibInputError
from .images import calibrate_images
from .plate import as_plate


def read_image(path: str | Path) -> np.ndarray:
    """A grey-level float image from a file. Raises InvalidCalibInputError."""
    if not Path(path).is_file():  # checked here: OpenCV would also print its own warning
        raise InvalidCalibInputError(f"no such image file {path}")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InvalidCalibInputError(f"cannot read image {path}")
    if img.ndim == 3:
        img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2GRAY)
    return img.astype(np.float64)


def cli_calibrate(
    image_paths: Sequence[str | Path], plate_path_or_spec, out_path: str | Path, progress: bool = True, model: str = "k1k2"
) -> Calibration:
    """Calibrate from image files, write ``out_path`` (JSON) and its ``.yaml``,
    print the per-view residual table, and return the calibration."""
    paths = [Path(p) for p in image_paths]
    if not paths:
        raise InvalidCalibInputError("no images given")
    plate = as_plate(plate_path_or_spec)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm
    images = [read_image(p) for p in paths]
    cal = calibrate_images(images, plate, model=model, names=[p.name for p in paths], progress=bar)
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


def calibrate_files(image_paths: Sequence[str | Path], plate: str | Path, out: str | Path) -> Path:
    """The entry ``experiments/calibrate_cmd.py`` looks for: :func:`cli_calibrate`
    with a progress bar; returns the JSON's path."""
    cli_calibrate(image_paths, plate, out, progress=True)
    return Path(out)
