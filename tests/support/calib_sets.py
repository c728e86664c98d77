"""Shared synthetic sets for the calib tests (small, deterministic, cached)."""

from __future__ import annotations

import functools


import calib
from calib import default_camera, synthetic_set


@functools.lru_cache(maxsize=None)
def small_set(thickness_mm: float, n_views: int = 6, seed: int = 3, points_per_rim: int = 90, sigma_px: float = 0.05):
    """A synthetic set: views 650-900 mm, tilts 10-60 deg, k1 = -0.12."""
    return synthetic_set(seed, n_views, calib.Plate(thickness_mm=thickness_mm), default_camera(), sigma_px, points_per_rim)


@functools.lru_cache(maxsize=None)
def calibrated(thickness_mm: float, method: str = "conics", model: str = "k1k2"):
    s = small_set(thickness_mm)
    return calib.calibrate(s.views, s.plate, model=model, method=method)


def camera_errors(cal: calib.Calibration, cam) -> dict[str, float]:
    truth = dict(fx=cam.K[0, 0], fy=cam.K[1, 1], cx=cam.K[0, 2], cy=cam.K[1, 2], k1=cam.dist_coeffs[0], k2=cam.dist_coeffs[1])
    vals = cal.camera_values
    return {k: vals[k] - v for k, v in truth.items()}
