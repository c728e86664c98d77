"""The result of a calibration: camera, distortion, view poses and their
uncertainty, and its files.

Conventions (``docs/conventions.md``): K maps normalised coordinates to
pixels, ``dist_coeffs`` are OpenCV's (k1, k2, p1, p2, k3), each view's pose is
world(plate)-to-camera ``X_cam = R(rvec) X_plate + tvec`` (mm).

Files: JSON (complete, human-readable: :func:`save_json`, :func:`load_json`)
and OpenCV FileStorage YAML (:func:`save_opencv_yaml`). The YAML holds what
OpenCV tools read (``camera_matrix``, ``distortion_coefficients``,
``image_width``, ``image_height``, the per-view ``extrinsic_parameters`` as
rows (rvec, tvec), ``avg_reprojection_error``), as OpenCV's own
``calibration.cpp`` sample writes them; read it with
``cv2.FileStorage(path, cv2.FILE_STORAGE_READ).getNode("camera_matrix").mat()``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

import estimate

from .errors import InvalidCalibInputError

FORMAT = "circlepose.calibration/1"


@dataclass(frozen=True)
class LeftOutView:
    """An image :func:`calib.calibrate_images` could not use: its name and why
    (e.g. its holes could not be identified on the plate's grid)."""

    name: str
    reason: str


@dataclass
class Calibration:
    """A calibrated camera.

    Attributes
    ----------
    K : (3, 3) intrinsics, pixels.
    dist_coeffs : (5,) OpenCV's (k1, k2, p1, p2, k3).
    image_size : (width, height), pixels.
    rvecs, tvecs : (V, 3) each view's pose (Rodrigues, mm).
    model : the camera model's name (``calib.model``).
    method : ``"conics"`` (the bundle over conics), ``"centres"`` (corrected
        ellipse centres) or ``"opencv"`` (ellipse centres, uncorrected).
    parameter_names : names of the estimated parameters, in ``covariance``'s
        order: the free camera parameters then ``r{g}x, r{g}y, r{g}z,
        t{g}x, t{g}y, t{g}z`` per pose group g.
    covariance : (n, n) their first-order covariance (``calib.covariance``).
    per_view_rms_px : (V,) RMS residual of each view, pixels.
    rms_px : RMS residual of all points, pixels.
    view_names, view_groups : per view.
    residual_sigma_px : ``s``, the ratio of the residuals to their modelled
        noise (``sqrt(chi^2 / (m - n))``); the covariance is scaled by its
        square (``calib.covariance``).
    info : free-form notes (solver report, initial value, plate, per-view
        identification).
    left_out : the images that were not used, each with its reason
        (:class:`LeftOutView`); empty for a calibration from edge views.
    """

    K: np.ndarray
    dist_coeffs: np.ndarray
    image_size: tuple[int, int]
    rvecs: np.ndarray
    tvecs: np.ndarray
    model: str
    method: str
    parameter_names: list[str]
    covariance: np.ndarray
    per_view_rms_px: np.ndarray
    rms_px: float
    view_names: list[str] = field(default_factory=list)
    view_groups: list[int] = field(default_factory=list)
    residual_sigma_px: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)
    left_out: list[LeftOutView] = field(default_factory=list)

    # -- views ---------------------------------------------------------------
    @property
    def std(self) -> dict[str, float]:
        """Standard deviation of every estimated parameter, by name."""
        return dict(zip(self.parameter_names, np.sqrt(np.diag(self.covariance)).tolist()))

    @property
    def camera(self) -> estimate.Camera:
        """The calibrated camera as :class:`estimate.Camera` (K, distortion,
        image size), for :func:`estimate.measure`."""
        return estimate.Camera(self.K, self.dist_coeffs, self.image_size)

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def camera_values(self) -> dict[str, float]:
        """fx, fy, cx, cy, skew, k1, k2, p1, p2, k3 by name."""
        names = ("k1", "k2", "p1", "p2", "k3")
        out = {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy, "skew": float(self.K[0, 1])}
        out.update({n: float(v) for n, v in zip(names, self.dist_coeffs)})
        return out

    def residual_table(self) -> str:
        """A per-view table of RMS residuals (pixels), plain text, then the
        images left out with their reasons."""
        lines = [f"{'view':<24} {'group':>5} {'RMS px':>9}"]
        for name, g, r in zip(self.view_names, self.view_groups, self.per_view_rms_px):
            lines.append(f"{name:<24} {g:>5d} {r:>9.4f}")
        lines.append(f"{'all':<24} {'':>5} {self.rms_px:>9.4f}")
        for v in self.left_out:
            lines.append(f"{v.name:<24} left out: {v.reason}")
        return "\n".join(lines)

    # -- files ---------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write JSON (see :func:`save_json`)."""
        save_json(self, path)

    @classmethod
    def load(cls, path: str | Path) -> "Calibration":
        """Read JSON written by :meth:`save`."""
        return load_json(path)

    def save_opencv_yaml(self, path: str | Path) -> None:
        """Write an OpenCV FileStorage YAML (see :func:`save_opencv_yaml`)."""
        save_opencv_yaml(self, path)


# -- files ---------------------------------------------------------------------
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
        "left_out_views": [{"name": v.name, "reason": v.reason} for v in cal.left_out],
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
    """Read a calibration written by :func:`save_json` (files without
    ``left_out_views``, written before it existed, read as none left out).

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
        left_out=[LeftOutView(v["name"], v["reason"]) for v in d.get("left_out_views", [])],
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


__all__ = ["Calibration", "LeftOutView", "save_json", "load_json", "save_opencv_yaml", "FORMAT"]
