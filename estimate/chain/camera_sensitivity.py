"""How a measurement moves with the camera's parameters: its calibration uncertainty.

A measurement ``theta`` (a sphere's centre, a circle's pose and radius) is
the minimiser of a whitened residual vector ``e(theta; camera)`` over edge
points that were detected in the distorted image and undistorted with the
camera. By the implicit function theorem its sensitivity to a camera
parameter ``k`` is, to first order,

    d theta / d k = -(J^T J)^-1 J^T (d e / d k),

``J = d e / d theta`` at the solution, with ``d e / d k`` by central
differences of the residuals (the points undistorted again, the conics
projected again) at fixed ``theta``: no refit. A calibration's covariance
of those parameters then gives the measurement's calibration covariance
``S C S^T`` (:func:`camera_covariance`, with the parameters matched by
name: those the calibration held fixed contribute nothing).

Parameter names and order: :data:`CAMERA_PARAMETERS`, as ``calib``'s
``Calibration.parameter_names`` writes them (``docs/conventions.md``: K and
OpenCV's distortion order).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..errors import InvalidInputError
from ..forward.camera import Camera

#: The camera's parameters, by the names calibrations give them.
CAMERA_PARAMETERS = ("fx", "fy", "cx", "cy", "skew", "k1", "k2", "p1", "p2", "k3")
#: Central-difference steps: pixels for K's entries, plain numbers for the distortion.
CAMERA_STEPS = {"fx": 0.1, "fy": 0.1, "cx": 0.05, "cy": 0.05, "skew": 0.05, "k1": 1e-4, "k2": 1e-4, "p1": 1e-5,
                "p2": 1e-5, "k3": 1e-4}
_K_INDEX = {"fx": (0, 0), "fy": (1, 1), "cx": (0, 2), "cy": (1, 2), "skew": (0, 1)}
_DIST_INDEX = {"k1": 0, "k2": 1, "p1": 2, "p2": 3, "k3": 4}


def perturbed_camera(camera: Camera, name: str, step: float) -> Camera:
    """``camera`` with parameter ``name`` moved by ``step``."""
    K = camera.K.copy()
    dist = camera.dist_coeffs.copy()
    if name in _K_INDEX:
        K[_K_INDEX[name]] += step
    elif name in _DIST_INDEX:
        dist[_DIST_INDEX[name]] += step
    else:
        raise InvalidInputError(f"unknown camera parameter {name!r}; known: {CAMERA_PARAMETERS}")
    return Camera(K, dist, camera.image_size)


def implicit_camera_jacobian(residuals: Callable[[Camera], np.ndarray], whitened_jacobian: np.ndarray,
                             camera: Camera, names: Sequence[str] = CAMERA_PARAMETERS) -> np.ndarray:
    """``d theta / d k`` (P, len(names)) of a least-squares estimate ``theta``
    whose whitened residuals at the solution, as a function of the camera,
    are ``residuals(camera)`` and whose whitened Jacobian in ``theta`` is
    ``whitened_jacobian`` (module docstring)."""
    J = np.asarray(whitened_jacobian, dtype=np.float64)
    pinv = np.linalg.solve(J.T @ J, J.T)
    cols = []
    for name in names:
        h = CAMERA_STEPS[name]
        de = (residuals(perturbed_camera(camera, name, h)) - residuals(perturbed_camera(camera, name, -h))) / (2 * h)
        cols.append(-pinv @ de)
    return np.column_stack(cols)


def camera_covariance(jacobian: np.ndarray, names: Sequence[str], parameter_names: Sequence[str],
                      covariance: np.ndarray) -> np.ndarray:
    """The measurement's covariance ``S C S^T`` from a calibration's
    ``covariance`` over ``parameter_names`` (extra names, such as the poses
    of the calibration's views, are ignored; camera parameters it does not
    name were held fixed and contribute nothing). ``jacobian`` (P, len(names))
    is the measurement's sensitivity to ``names``."""
    S = np.asarray(jacobian, dtype=np.float64)
    C = np.asarray(covariance, dtype=np.float64)
    pnames = list(parameter_names)
    if C.shape != (len(pnames), len(pnames)):
        raise InvalidInputError(f"covariance must be {len(pnames)} x {len(pnames)} for its {len(pnames)} parameter "
                                f"names, got {C.shape}")
    shared = [n for n in names if n in pnames]
    if not shared:
        return np.zeros((S.shape[0], S.shape[0]))
    cols = [list(names).index(n) for n in shared]
    rows = [pnames.index(n) for n in shared]
    Ss = S[:, cols]
    return Ss @ C[np.ix_(rows, rows)] @ Ss.T


__all__ = ["CAMERA_PARAMETERS", "CAMERA_STEPS", "perturbed_camera", "implicit_camera_jacobian", "camera_covariance"]
