"""The result of a calibration: camera, distortion, view poses and their uncertainty.

Conventions (``shared/CONVENTIONS.md``): K maps normalised coordinates to
pixels, ``dist_coeffs`` are OpenCV's (k1, k2, p1, p2, k3), each view's pose is
world(plate)-to-camera ``X_cam = R(rvec) X_plate + tvec`` (mm). Files:
:mod:`calib.io` (JSON, and OpenCV FileStorage YAML).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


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
    residual_sigma_px : ``s``, the fitted scale of the point sigmas.
    info : free-form notes (solver report, initial value, plate).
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

    # -- views ---------------------------------------------------------------
    @property
    def std(self) -> dict[str, float]:
        """Standard deviation of every estimated parameter, by name."""
        return dict(zip(self.parameter_names, np.sqrt(np.diag(self.covariance)).tolist()))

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
        """A per-view table of RMS residuals (pixels), plain text."""
        lines = [f"{'view':<24} {'group':>5} {'RMS px':>9}"]
        for name, g, r in zip(self.view_names, self.view_groups, self.per_view_rms_px):
            lines.append(f"{name:<24} {g:>5d} {r:>9.4f}")
        lines.append(f"{'all':<24} {'':>5} {self.rms_px:>9.4f}")
        return "\n".join(lines)

    # -- files ---------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write JSON (see :func:`calib.io.save_json`)."""
        from .io import save_json

        save_json(self, path)

    @classmethod
    def load(cls, path: str | Path) -> "Calibration":
        """Read JSON written by :meth:`save`."""
        from .io import load_json

        return load_json(path)

    def save_opencv_yaml(self, path: str | Path) -> None:
        """Write an OpenCV FileStorage YAML (see :func:`calib.io.save_opencv_yaml`)."""
        from .io import save_opencv_yaml

        save_opencv_yaml(self, path)
