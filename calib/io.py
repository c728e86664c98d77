"""Calibration files: JSON (complete, human-readable) and OpenCV FileStorage YAML.

The YAML holds what OpenCV tools read (``camera_matrix``,
``distortion_coefficients``, ``image_width``, ``image_height``, the per-view
``extrinsic_parameters`` as rows (rvec, tvec), ``avg_reprojection_error``),
as OpenCV's own ``calibration.cpp`` sample writes them; read it with
``cv2.FileStorage(path, cv2.FILE_STORAGE_READ).getNode("camera_matrix").mat()``.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from ._errors import InvalidCalibInputError
from .calibration import Calibration

FORMAT = "circlepose.calibration/1"


def _to_jsonable(cal: Calibration) -> dict:
    return {
        "format": FORMAT,
        "model": cal.model,
        "method": cal.method,
        "image_size": [int(x) for x in cal.image_size],
        "camera_matrix": np.asarray(cal.K).tolist(),
        "distortion_coefficients": np.asarray(cal.dist_coeffs).tolist(),
        "distortion_order": ["k1", "k2", "p1", "p2", "k3"],
        "std": cal.std,
        "views": [
            {"name": n, "group": int(g), "rvec": np.asarray(r).tolist(), "tvec_mm": np.asarray(t).tolist(), "rms_px": float(e)}
            for n, g, r, t, e in zip(cal.view_names, cal.view_groups, cal.rvecs, cal.tvecs, cal.per_view_rms_px)
        ],
        "rms_px": float(cal.rms_px),
        "residual_sigma_px": float(cal.residual_sigma_px),
        "parameter_names": list(cal.parameter_names),
        "covariance": np.asarray(cal.covariance).tolist(),
        "info": cal.info,
    }


def save_json(cal: Calibration, path: str | Path) -> None:
    """Write the whole calibration as JSON (floats round-trip exactly)."""
    Path(path).write_text(json.dumps(_to_jsonable(cal), indent=1, default=_json_default))


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


def load_json(path: str | Path) -> Calibration:
    """Read a calibration written by :func:`save_json`.

    Raises :class:`InvalidCalibInputError` for a file of another format.
    """
    d = json.loads(Path(path).read_text())
    if d.get("format") != FORMAT:
        raise InvalidCalibInputError(f"{path}: not a {FORMAT} file (format = {d.get('format')!r})")
    views = d["views"]
    return Calibration(
        K=np.array(d["camera_matrix"], dtype=float),
        dist_coeffs=np.array(d["distortion_coefficients"], dtype=float),
        image_size=tuple(d["image_size"]),
        rvecs=np.array([v["rvec"] for v in views], dtype=float).reshape(-1, 3),
        tvecs=np.array([v["tvec_mm"] for v in views], dtype=float).reshape(-1, 3),
        model=d["model"],
        method=d["method"],
        parameter_names=list(d["parameter_names"]),
        covariance=np.array(d["covariance"], dtype=float),
        per_view_rms_px=np.array([v["rms_px"] for v in views], dtype=float),
        rms_px=float(d["rms_px"]),
        view_names=[v["name"] for v in views],
        view_groups=[int(v["group"]) for v in views],
        residual_sigma_px=float(d["residual_sigma_px"]),
        info=d.get("info", {}),
    )


def save_opencv_yaml(cal: Calibration, path: str | Path) -> None:
    """Write an OpenCV FileStorage YAML with ``camera_matrix`` (3x3) and
    ``distortion_coefficients`` (5x1), image size and per-view extrinsics."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    if not fs.isOpened():
        raise InvalidCalibInputError(f"cannot open {path} for writing")
    try:
        fs.write("calibration_model", cal.model)
        fs.write("image_width", int(cal.image_size[0]))
        fs.write("image_height", int(cal.image_size[1]))
        fs.write("camera_matrix", np.asarray(cal.K, dtype=np.float64))
        fs.write("distortion_coefficients", np.asarray(cal.dist_coeffs, dtype=np.float64).reshape(5, 1))
        if len(cal.rvecs):
            fs.write("extrinsic_parameters", np.hstack([cal.rvecs, cal.tvecs]).astype(np.float64))
        fs.write("avg_reprojection_error", float(cal.rms_px))
    finally:
        fs.release()
