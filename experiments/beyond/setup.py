"""The set-up of the section beyond the paper's numerical examples: its
configuration and scenes.

Balls (Section IV on images): a ball of each radius at each distance, off
the optical axis where its outline fits (a perspective, elliptical outline),
silhouetted against the back light or lit by a uniform field
(:func:`render.sphere_scene`), seen by the paper's camera (fx = fy = 1900
px, k1 = -0.15; 640 x 480 in the benches, the central 400 x 300 in the
paper job, which holds its 2 x 3 holes and its balls) and its ccd_1990 sensor.

Two views (Section III-B-2 on images): the paper's plate (or its first
``plate_rows`` x ``plate_cols`` holes) inclined ``tilt_deg`` at
``distance_mm``, thin or thick, seen from ``distance + h`` and then from
``distance`` (the camera moved by ``h`` along its own axis, towards the
plate: :func:`render.moved_along_axis`), ``h`` a fraction of the distance.
Frames and units: ``docs/conventions.md``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

import render

from ..errors import ExperimentError

#: The paper's camera (Section V-B-2) at scale 1.
PAPER_WIDTH, PAPER_HEIGHT, PAPER_FX = 640, 480, 1900.0
#: A ball's outline keeps this many pixels from the image's border.
BORDER_MARGIN_PX = 10.0
#: The ball's image is put this far (fractions of the half-width, half-height) off the principal point.
BALL_OFFSET = (0.35, -0.25)


@dataclass(frozen=True)
class BeyondConfig:
    """Settings of the section (the defaults are the quick configuration of
    ``circlepose paper``; :meth:`full` is the benches')."""

    scale: float = 1.0
    image_size: tuple[int, int] = (400, 300)
    spp: int = 16
    seed: int = 0
    sensor: str = "ccd_1990"
    distortion: tuple[float, ...] = (-0.15, 0.0, 0.0, 0.0, 0.0)
    f_number: float = 0.0
    focus_distance_mm: float = 864.0
    limb_kernel: str = "gaussian"
    sphere_radii_mm: tuple[float, ...] = (10.0, 20.0)
    sphere_distances_mm: tuple[float, ...] = (500.0, 1000.0)
    lightings: tuple[str, ...] = ("silhouette", "lit")
    sphere_trials: int = 2
    #: Renders per ball (sampler seeds ``seed``, ``seed + 1``, ...), trial k on render k mod this: the
    #: renderer's own sampling noise then varies between trials as the sensor's does, rather than
    #: repeating in every trial as a bias the bound does not know (measured at 64 spp on a 38 px
    #: silhouette: -0.049, +0.010, +0.018, +0.002 mm of depth on four seeds against a bound of 0.019 mm).
    sphere_renders: int = 1
    thicknesses_mm: tuple[float, ...] = (0.0, 6.0)
    h_fractions: tuple[float, ...] = (0.02, 0.05, 0.2)
    two_view_trials: int = 1
    plate_rows: int = 2
    plate_cols: int = 3
    tilt_deg: float = 15.0
    distance_mm: float = 864.0
    sigma_h_mm: float = 0.01
    progress: bool = False

    @classmethod
    def full(cls) -> "BeyondConfig":
        """The benches' grid: the paper's 640 x 480 camera, 64 spp, radii
        5-30 mm at 300-1000 mm, the whole 6 x 5 plate, h from 0.5 % to 20 %
        of the distance."""
        return cls(scale=1.0, image_size=(PAPER_WIDTH, PAPER_HEIGHT), spp=64, sphere_radii_mm=(5.0, 10.0, 20.0, 30.0),
                   sphere_distances_mm=(300.0, 500.0, 1000.0), sphere_trials=8, sphere_renders=8, plate_rows=5,
                   plate_cols=6,
                   h_fractions=(0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2), two_view_trials=3, progress=True)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def scaled_camera(cfg: BeyondConfig) -> render.CameraSpec:
    """The paper's camera scaled by ``cfg.scale`` (pixels and focal length
    together), cropped to ``cfg.image_size`` (scaled too) about the
    principal point, with ``cfg.distortion`` and its thin lens (``f_number``
    0: a pinhole)."""
    s = float(cfg.scale)
    w, h = int(round(cfg.image_size[0] * s)), int(round(cfg.image_size[1] * s))
    if w < 64 or h < 48:
        raise ExperimentError(f"scale {s} gives a {w} x {h} sensor: too small for the section's balls and holes")
    d = tuple(float(x) for x in cfg.distortion) + (0.0,) * (5 - len(cfg.distortion))
    return render.CameraSpec(width=w, height=h, fx=PAPER_FX * s, fy=PAPER_FX * s, cx=0.5 * w - 0.5, cy=0.5 * h - 0.5,
                             distortion=d, f_number=float(cfg.f_number), focus_distance_mm=float(cfg.focus_distance_mm))


def ball_center(cfg: BeyondConfig, radius_mm: float, distance_mm: float) -> tuple[float, float, float]:
    """The ball's centre (camera frame, mm): at ``distance_mm`` along the
    ray to :data:`BALL_OFFSET` of the image, pulled towards the axis as far
    as its outline needs to stay inside the image."""
    cam = scaled_camera(cfg)
    r_px = cam.fx * radius_mm / np.sqrt(distance_mm**2 - radius_mm**2)
    room = np.array([0.5 * cam.width, 0.5 * cam.height]) - r_px * 1.1 - BORDER_MARGIN_PX
    if np.any(room < 0):
        raise ExperimentError(f"a {radius_mm} mm ball at {distance_mm} mm ({r_px:.0f} px) does not fit the "
                              f"{cam.width} x {cam.height} image")
    off = np.array(BALL_OFFSET) * np.array([0.5 * cam.width, 0.5 * cam.height])
    off = np.sign(off) * np.minimum(np.abs(off), room)
    ray = np.array([off[0] / cam.fx, off[1] / cam.fy, 1.0])
    c = distance_mm * ray / np.linalg.norm(ray)
    return tuple(float(x) for x in c)


def ball_scene(cfg: BeyondConfig, radius_mm: float, distance_mm: float, lighting: str) -> render.Scene:
    """One ball of the sphere grid (module docstring)."""
    ball = render.SphereSpec(ball_center(cfg, radius_mm, distance_mm), float(radius_mm))
    return render.sphere_scene(ball, lighting, camera=scaled_camera(cfg), sensor=cfg.sensor)


def plate_scene(cfg: BeyondConfig, thickness_mm: float) -> render.Scene:
    """The plate of the two-view grid seen from ``distance_mm`` (the second view)."""
    base = render.default_scene(tilt_deg=cfg.tilt_deg, thickness_mm=thickness_mm, distance_mm=cfg.distance_mm,
                                distortion=cfg.distortion, sensor=cfg.sensor)
    base = base.with_plate(rows=cfg.plate_rows, cols=cfg.plate_cols).with_tilt(cfg.tilt_deg, cfg.distance_mm)
    cam = scaled_camera(cfg)
    return base.with_camera(width=cam.width, height=cam.height, fx=cam.fx, fy=cam.fy, cx=cam.cx, cy=cam.cy)


def two_view_scenes(cfg: BeyondConfig, thickness_mm: float, h_fraction: float) -> tuple[render.Scene, render.Scene, float]:
    """The first view (``h`` farther) and the second (at ``distance_mm``), and ``h`` (mm)."""
    if not 0 < h_fraction < 1:
        raise ExperimentError(f"h / distance must be in (0, 1), got {h_fraction}")
    near = plate_scene(cfg, thickness_mm)
    h = float(h_fraction) * cfg.distance_mm
    return render.moved_along_axis(near, -h), near, h


__all__ = ["BeyondConfig", "scaled_camera", "ball_center", "ball_scene", "plate_scene", "two_view_scenes"]
