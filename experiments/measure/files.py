"""The files of one measured image: ``<stem>.json`` (everything), ``<stem>.csv``
(one row per reported pose, the JSON's scalars) and ``<stem>_overlay.png``
(:func:`experiments.measure.draw_overlay`), each written atomically
(:mod:`experiments.store`). The JSON records the inputs' SHA-256 and the
software versions (:func:`experiments.software_versions`)."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import cv2
import numpy as np

from ..store import atomic_write_bytes, atomic_write_text
from ..versions import software_versions
from .inputs import file_sha256
from .overlay import draw_overlay
from .result import FORMAT, MeasureResult

#: What the JSON's numbers mean (``docs/conventions.md``).
FRAMES_NOTE = ("camera frame: x right, y down, z forward along the optical axis, origin at the centre of "
               "projection; millimetres; unit normals towards the camera; covariances in mm^2 (centre) and "
               "rad^2 (normal); angles alpha, beta, gamma (deg) of the normal pointing into the plate (the "
               "paper's Table I); u_*: standard uncertainties (k = 1) by term")


def plain(value):
    """``value`` as JSON data: arrays as lists, NaN and infinities as None."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def _input(path: Path | None, what: str) -> dict:
    if path is None:
        return {"path": None, "sha256": None, "given": f"{what} given as an object"}
    return {"path": str(path), "sha256": file_sha256(path)}


def measurement_json(result: MeasureResult, image: np.ndarray, target, image_path=None, calibration_path=None,
                     target_path=None) -> dict:
    """The JSON document of one image (module docstring)."""
    cam = result.camera
    return plain({
        "format": FORMAT,
        "frames": FRAMES_NOTE,
        "image": {**_input(image_path, "image"), "width": int(image.shape[1]), "height": int(image.shape[0]),
                  "dtype": str(image.dtype)},
        "calibration": {**_input(calibration_path, "calibration"), "K": cam.K, "dist_coeffs": cam.dist_coeffs,
                        "image_size": cam.image_size, "covariance": result.settings.get("calibration_covariance")},
        "target": {**_input(target_path, "target"), **target.to_dict()},
        "software": software_versions(),
        **result.to_dict(),
    })


def csv_text(result: MeasureResult, image_name: str) -> str:
    """The CSV of one image: one row per reported pose."""
    rows = [{"image": image_name, **h.csv_row()} for h in [*result.holes, *result.spheres]]
    names = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=names, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.10g}" if isinstance(v, (float, np.floating)) else v) for k, v in r.items()})
    return buf.getvalue()


def write_outputs(result: MeasureResult, image: np.ndarray, target, out_dir: str | Path, stem: str, *,
                  overlay: bool = True, image_path=None, calibration_path=None, target_path=None) -> list[Path]:
    """Write ``out_dir/<stem>.json``, ``.csv`` and (``overlay``)
    ``<stem>_overlay.png``; return their paths."""
    out = Path(out_dir)
    doc = measurement_json(result, image, target, image_path, calibration_path, target_path)
    paths = [atomic_write_text(out / f"{stem}.json", json.dumps(doc, indent=1, allow_nan=False) + "\n"),
             atomic_write_text(out / f"{stem}.csv", csv_text(result, stem))]
    if overlay:
        ok, png = cv2.imencode(".png", draw_overlay(image, result, target))
        if ok:
            paths.append(atomic_write_bytes(out / f"{stem}_overlay.png", png.tobytes()))
    return paths


__all__ = ["write_outputs", "measurement_json", "csv_text", "plain", "FRAMES_NOTE"]
