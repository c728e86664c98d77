"""The paper's thick-plate geometry for the two-rim tests and bench: 25 mm
holes (r = 12.5 mm) in a 6 mm plate at about 864 mm, fx = fy = 1900 px,
640 x 480 image; tilt = angle between the plate normal and -z (camera frame,
mm; see docs/conventions.md)."""

from __future__ import annotations

import numpy as np

from estimate import Circle

RADIUS_MM = 12.5
THICKNESS_MM = 6.0
DEPTH_MM = 864.0
#: The camera's intrinsics (px).
K = np.array([[1900.0, 0.0, 320.0], [0.0, 1900.0, 240.0], [0.0, 0.0, 1.0]])
WIDTH, HEIGHT = 640, 480
#: Centres are drawn this far from the image border so that a 27 px hole stays inside.
MARGIN_PX = 40.0


def hole(tilt_deg: float, azimuth_rad: float, u: float, v: float, depth_mm: float = DEPTH_MM) -> Circle:
    """Front rim whose centre images at pixel (u, v), tilted by tilt_deg towards azimuth."""
    th = np.deg2rad(tilt_deg)
    normal = np.array([np.sin(th) * np.cos(azimuth_rad), np.sin(th) * np.sin(azimuth_rad), -np.cos(th)])
    center = depth_mm * np.linalg.solve(K, [u, v, 1.0])
    return Circle(center, normal, RADIUS_MM)


def random_hole(rng: np.random.Generator, tilt_deg: float) -> Circle:
    """A hole anywhere in the image at the given tilt, random azimuth."""
    return hole(
        tilt_deg,
        rng.uniform(0, 2 * np.pi),
        rng.uniform(MARGIN_PX, WIDTH - 1 - MARGIN_PX),
        rng.uniform(MARGIN_PX, HEIGHT - 1 - MARGIN_PX),
    )


def normal_error_deg(a: Circle, b: Circle) -> float:
    """Angle (deg) between two circles' normals."""
    return float(np.rad2deg(np.arccos(np.clip(a.normal @ b.normal, -1.0, 1.0))))


def center_error_mm(a: Circle, b: Circle) -> float:
    """Distance (mm) between two circles' centres."""
    return float(np.linalg.norm(a.center - b.center))
