"""The calibrated camera as a parameter vector with its covariance: what the
calibration term of a measurement's uncertainty moves.

A :class:`calib.Calibration` estimates the camera's free parameters
(``fx, fy, cx, cy``, optionally ``skew``, and the model's distortion
coefficients, OpenCV's ``k1, k2, p1, p2, k3``: ``calib.model``) together
with each calibration view's pose; its covariance is over all of them
(``Calibration.parameter_names``). A new image's measurement depends on the
camera only, so its calibration term is the camera block of that covariance
(the views' poses are not shared with the new image). A camera without a
covariance (an OpenCV file without one, an :class:`estimate.Camera`) is
taken as exact, and the result says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import calib
import estimate

#: The camera parameters a calibration may free, by their names in
#: ``Calibration.parameter_names``: where each sits in K (row, col) or in
#: the distortion coefficients (index).
K_ENTRIES = {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2), "skew": (0, 1)}
DIST_ENTRIES = {"k1": 0, "k2": 1, "p1": 2, "p2": 3, "k3": 4}


@dataclass(frozen=True, eq=False)
class CameraParameters:
    """The camera ``camera`` (:class:`estimate.Camera`) and its calibrated
    parameters: ``names`` (a subset of fx, fy, cx, cy, skew, k1, k2, p1, p2,
    k3), their ``values`` and ``covariance`` (n, n) (pixels; distortion
    coefficients dimensionless), or no names and ``covariance`` None for a
    camera taken as exact; ``source`` says where the covariance came from."""

    camera: estimate.Camera
    names: tuple[str, ...]
    values: np.ndarray
    covariance: np.ndarray | None
    source: str

    @property
    def exact(self) -> bool:
        """True when the camera carries no covariance (taken as exact)."""
        return self.covariance is None or len(self.names) == 0

    @property
    def sd(self) -> np.ndarray:
        """Standard deviations of the parameters (n,)."""
        return np.zeros(0) if self.exact else np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    def unpack(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(K, dist_coeffs)`` with the named parameters set to ``values``."""
        K = np.array(self.camera.K, dtype=np.float64)
        dist = np.array(self.camera.dist_coeffs, dtype=np.float64)
        for name, v in zip(self.names, values):
            if name in K_ENTRIES:
                K[K_ENTRIES[name]] = v
            else:
                dist[DIST_ENTRIES[name]] = v
        return K, dist

    @classmethod
    def of_camera(cls, camera, source: str = "camera given without a covariance: intrinsics taken as exact") \
            -> "CameraParameters":
        """A camera (anything :meth:`estimate.Camera.from_spec` reads) taken as exact."""
        return cls(estimate.Camera.from_spec(camera), (), np.zeros(0), None, source)

    @classmethod
    def of_calibration(cls, cal: calib.Calibration, source: str = "calibration") -> "CameraParameters":
        """The camera block of a calibration's covariance (module docstring);
        exact when the calibration has none."""
        camera = cal.camera
        if not cal.has_covariance:
            return cls.of_camera(camera, f"{source} has no covariance: intrinsics taken as exact")
        names = [n for n in cal.parameter_names if n in K_ENTRIES or n in DIST_ENTRIES]
        idx = [list(cal.parameter_names).index(n) for n in names]
        cov = np.asarray(cal.covariance, dtype=np.float64)[np.ix_(idx, idx)]
        K, dist = camera.K, camera.dist_coeffs
        values = np.array([K[K_ENTRIES[n]] if n in K_ENTRIES else dist[DIST_ENTRIES[n]] for n in names])
        return cls(camera, tuple(names), values, 0.5 * (cov + cov.T),
                   f"{source}: covariance of {', '.join(names)}")


__all__ = ["CameraParameters", "K_ENTRIES", "DIST_ENTRIES"]
