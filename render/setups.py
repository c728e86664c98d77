"""Render set-ups beyond the paper's plate: balls seen as silhouettes or lit,
and the camera moved along its own optical axis (the paper's stage).

:func:`sphere_scene` puts balls in front of a field that fills the whole
image: the renderer's scene always holds a plate and its back light, so the
plate is one thin sheet with one hole wide enough that its rim lies outside
the field of view, ``BACKGROUND_FACTOR`` times farther than the farthest
ball; through the hole the camera sees the back light. Two lightings:

* ``"silhouette"``: the back light glows (``radiance``), nothing lights the
  front: each ball is a dark disc on a bright field, lit at grazing
  incidence by the back light along its limb;
* ``"lit"``: the back light is black and a uniform emitter all around
  (:attr:`LightSpec.front_radiance`) lights the balls: bright diffuse balls
  on a dark field, darker towards their limbs where they face the black
  light.

The world frame is the camera frame of the first view (the camera's pose is
the identity), so the balls' centres are camera-frame centres (mm).

:func:`axial_views` moves the camera by ``h`` along its own +z axis (towards
the scene for ``h > 0``): ``X_cam' = X_cam - h e_z``, the displacement of the
paper's Section III-B-2 (eq. 43). Frames and units: ``docs/conventions.md``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterable, Sequence

import numpy as np

from ._errors import SceneError
from .emva import sensor_preset
from .scene import CameraSpec, LightSpec, PlateSpec, Pose, Scene, SphereSpec, look_at_plate

#: Lightings of :func:`sphere_scene`.
LIGHTINGS = ("silhouette", "lit")
#: The background sheet lies this many times as far as the farthest ball's back.
BACKGROUND_FACTOR = 1.6
#: The sheet's hole is this many times wider than the field of view at its depth.
FIELD_MARGIN = 1.3
#: Sides of the sheet's hole polygon: its rim is outside the image, so few do.
BACKGROUND_POLYGON_SIDES = 64


def _field_half_width(camera: CameraSpec, depth_mm: float) -> float:
    """Half the diagonal of the field of view (mm) at ``depth_mm``, about the optical axis."""
    corners = np.array([[-0.5, -0.5], [camera.width - 0.5, -0.5], [-0.5, camera.height - 0.5],
                        [camera.width - 0.5, camera.height - 0.5]])
    x = (corners[:, 0] - camera.cx) / camera.fx
    y = (corners[:, 1] - camera.cy) / camera.fy
    return float(depth_mm * np.max(np.hypot(x, y)))


def sphere_scene(spheres: "SphereSpec | Sequence[SphereSpec]", lighting: str = "silhouette",
                 camera: CameraSpec | None = None, sensor: str = "ccd_1990", radiance: float = 1.0) -> Scene:
    """A scene of balls (centres in the camera frame, mm) against a field that
    fills the image, lit as ``lighting`` (module docstring) with the emitter's
    ``radiance``.

    ``camera`` defaults to the paper's (640 x 480, fx = fy = 1900 px, no
    distortion, pinhole); its pose is replaced by the identity (the world is
    the camera frame). Raises :class:`SceneError` for an unknown lighting, a
    ball not wholly in front of the camera, or a camera so wide that no
    sheet in front of it can fill its field.
    """
    balls = (spheres,) if isinstance(spheres, SphereSpec) else tuple(spheres)
    if not balls:
        raise SceneError("needs at least one sphere", "spheres")
    if lighting not in LIGHTINGS:
        raise SceneError(f"must be one of {LIGHTINGS}, got {lighting!r}", "light")
    if not (math.isfinite(radiance) and radiance > 0):
        raise SceneError(f"must be finite and > 0, got {radiance!r}", "light.radiance")
    for i, b in enumerate(balls):
        if not b.center_mm[2] - b.radius_mm > 0:
            raise SceneError(f"the ball is not wholly in front of the camera (z = {b.center_mm[2]} mm, "
                             f"radius {b.radius_mm} mm)", f"spheres[{i}].center_mm")
    cam = dataclasses.replace(camera or CameraSpec(distortion=(0.0,) * 5), pose=Pose())
    depth = BACKGROUND_FACTOR * max(b.center_mm[2] + b.radius_mm for b in balls)
    hole = FIELD_MARGIN * _field_half_width(cam, depth)
    if hole >= depth:
        raise SceneError(f"the field of view ({_field_half_width(cam, 1.0):.3g} of the depth) is too wide for a "
                         "background sheet in front of the camera", "camera")
    sheet = PlateSpec(rows=1, cols=1, hole_radius_mm=hole, thickness_mm=0.0, border_mm=0.05 * hole,
                      face_reflectance=0.0 if lighting == "lit" else 0.05, polygon_sides=BACKGROUND_POLYGON_SIDES)
    # the sheet faces the camera: plate x along camera x, plate z towards the camera
    sheet_pose = Pose.from_matrix(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, depth])
    silhouette = lighting == "silhouette"
    light = LightSpec(back_radiance=float(radiance) if silhouette else 0.0, back_distance_mm=0.1 * depth,
                      back_margin_mm=0.5 * hole, front_radiance=0.0 if silhouette else float(radiance))
    return Scene(plate=sheet, light=light, camera=cam, sensor=sensor_preset(sensor), plate_pose=sheet_pose,
                 spheres=balls)


def lighting_of(scene: Scene) -> str:
    """``"silhouette"`` or ``"lit"``: how :func:`sphere_scene` lit ``scene``."""
    return "lit" if scene.light.front_radiance > 0 and scene.light.back_radiance == 0 else "silhouette"


def moved_along_axis(scene: Scene, h_mm: float) -> Scene:
    """``scene`` with its camera moved by ``h_mm`` along its own +z axis
    (towards the scene for ``h_mm > 0``): ``X_cam' = X_cam - h e_z``."""
    if not math.isfinite(h_mm):
        raise SceneError(f"must be finite, got {h_mm!r}", "h_mm")
    pose = scene.camera.pose
    moved = Pose(pose.rvec, tuple(pose.t - np.array([0.0, 0.0, float(h_mm)])))
    return scene.with_camera(pose=moved)


def axial_views(scene: Scene, h_mm: "float | Iterable[float]") -> list[Scene]:
    """``scene`` and the same scene after each camera displacement in ``h_mm``
    along the camera's own axis (each from the first view)."""
    steps = [h_mm] if isinstance(h_mm, (int, float)) else list(h_mm)
    return [scene] + [moved_along_axis(scene, h) for h in steps]


def _rot_z(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


def turned_view(scene: Scene, tilt_deg: float, distance_mm: float, turn_deg: float = 0.0,
                roll_deg: float = 0.0) -> Scene:
    """``scene`` seen as a calibration view: the camera looking at the plate's
    layout centre from ``distance_mm`` with ``tilt_deg`` of tilt
    (:func:`render.look_at_plate`), the plate turned by ``turn_deg`` about its
    own normal through that centre, and the camera rolled by ``roll_deg``
    about its optical axis (degrees; positive counter-clockwise about +z)."""
    p = scene.plate
    c = np.asarray(p.layout_center_mm, dtype=np.float64)
    look = look_at_plate(p, Pose(), tilt_deg, distance_mm)
    turn = Pose.from_matrix(_rot_z(turn_deg), c - _rot_z(turn_deg) @ c)
    return scene.with_camera(pose=Pose.from_matrix(_rot_z(roll_deg), np.zeros(3)).compose(look.compose(turn)))


def plate_x_axis_px(scene: Scene) -> tuple[float, float]:
    """Image direction (du, dv) of the plate's +x at its layout centre, one
    pitch long (pinhole, px): the hint ``x_axis_px`` of the grid's
    identification for this view."""
    p = scene.plate
    c = np.asarray(p.layout_center_mm, dtype=np.float64)
    h = scene.plate_to_camera.apply(np.stack([c, c + [p.pitch_x_mm, 0.0, 0.0]])) @ np.asarray(scene.camera.K).T
    d = h[1, :2] / h[1, 2] - h[0, :2] / h[0, 2]
    return float(d[0]), float(d[1])


__all__ = ["sphere_scene", "lighting_of", "moved_along_axis", "axial_views", "turned_view", "plate_x_axis_px",
           "LIGHTINGS", "BACKGROUND_FACTOR", "FIELD_MARGIN"]
