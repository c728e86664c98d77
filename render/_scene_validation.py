"""Validation of a :class:`render.Scene`: each check raises :class:`SceneError`
naming the offending field (``plate.rows``, ``camera.fx``, ...).

Works on the scene's dataclasses by attribute (``scene`` below is a
:class:`render.Scene`, ``plate`` its ``PlateSpec``, ...), so it imports nothing
from ``scene.py``, which calls :func:`validate_scene` when a Scene is built.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from estimate import InvalidInputError, radial_monotonic_limit, undistort_normalized

from ._errors import SceneError


def _need(ok: bool, fieldname: str, message: str) -> None:
    if not ok:
        raise SceneError(message, fieldname)


def _finite(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and math.isfinite(x)


def _finite_vector(v, n: int) -> bool:
    return isinstance(v, (tuple, list)) and len(v) == n and all(_finite(x) for x in v)


def validate_scene(scene: Any) -> None:
    """Raise :class:`SceneError` naming the first offending field."""
    validate_plate(scene.plate)
    _validate_light(scene.light)
    _validate_camera(scene.camera)
    _validate_geometry(scene)
    for i, s in enumerate(scene.spheres):
        _need(_finite(s.radius_mm) and s.radius_mm > 0, f"spheres[{i}].radius_mm", f"must be > 0, got {s.radius_mm!r}")
        _need(_finite(s.reflectance) and 0 <= s.reflectance <= 1, f"spheres[{i}].reflectance",
              f"must be in [0, 1], got {s.reflectance!r}")
        _need(_finite_vector(s.center_mm, 3), f"spheres[{i}].center_mm",
              f"must be 3 finite numbers, got {s.center_mm!r}")
        c = scene.camera.pose.apply(np.asarray(s.center_mm)[None])[0]
        _need(np.linalg.norm(c) > s.radius_mm, f"spheres[{i}].center_mm", "the camera is inside the sphere")


def validate_plate(p: Any) -> None:
    """Check a plate's fields, raising :class:`SceneError` naming the first bad one."""
    _need(isinstance(p.rows, int) and p.rows >= 1, "plate.rows", f"must be an integer >= 1, got {p.rows!r}")
    _need(isinstance(p.cols, int) and p.cols >= 1, "plate.cols", f"must be an integer >= 1, got {p.cols!r}")
    _need(_finite(p.hole_radius_mm) and p.hole_radius_mm > 0, "plate.hole_radius_mm",
          f"must be > 0, got {p.hole_radius_mm!r}")
    for name, n in (("pitch_x_mm", p.cols), ("pitch_y_mm", p.rows)):
        pitch = getattr(p, name)
        _need(_finite(pitch), f"plate.{name}", f"must be finite, got {pitch!r}")
        _need(n == 1 or pitch > p.hole_diameter_mm, f"plate.{name}",
              f"holes overlap: pitch {pitch} mm <= hole diameter {p.hole_diameter_mm} mm")
    _need(_finite(p.border_mm) and p.border_mm > 0, "plate.border_mm",
          f"holes off the plate: the border beyond the outer rims must be > 0 mm, got {p.border_mm!r}")
    _need(_finite(p.thickness_mm) and p.thickness_mm >= 0, "plate.thickness_mm", f"must be >= 0, got {p.thickness_mm!r}")
    for name in ("face_reflectance", "wall_reflectance"):
        v = getattr(p, name)
        _need(_finite(v) and 0 <= v <= 1, f"plate.{name}", f"must be in [0, 1], got {v!r}")
    sides = p.polygon_sides
    _need(isinstance(sides, int) and not isinstance(sides, bool) and (sides == 0 or (sides >= 8 and sides % 4 == 0)),
          "plate.polygon_sides", f"must be 0 (automatic) or a multiple of 4 >= 8, got {p.polygon_sides!r}")


def _validate_light(light: Any) -> None:
    for name in ("back_radiance", "front_radiance"):
        _need(_finite(getattr(light, name)) and getattr(light, name) >= 0, f"light.{name}", "must be finite and >= 0")
    for name in ("back_distance_mm", "back_margin_mm"):
        _need(_finite(getattr(light, name)) and getattr(light, name) > 0, f"light.{name}", "must be finite and > 0")


def _validate_camera(c: Any) -> None:
    for name in ("width", "height"):
        v = getattr(c, name)
        _need(isinstance(v, int) and 1 <= v <= 16384, f"camera.{name}", f"must be an integer in [1, 16384], got {v!r}")
    for name in ("fx", "fy"):
        v = getattr(c, name)
        _need(_finite(v) and v > 0, f"camera.{name}", f"must be > 0 (a real, unmirrored focal length in px), got {v!r}")
    for name in ("cx", "cy", "skew"):
        _need(_finite(getattr(c, name)), f"camera.{name}", f"must be finite, got {getattr(c, name)!r}")
    _need(_finite_vector(c.distortion, 5), "camera.distortion",
          f"must be 5 finite numbers (k1, k2, p1, p2, k3), got {c.distortion!r}")
    _need(_finite(c.f_number) and c.f_number >= 0, "camera.f_number", f"must be >= 0 (0 = pinhole), got {c.f_number!r}")
    _need(_finite(c.focal_length_mm) and c.focal_length_mm > 0, "camera.focal_length_mm", "must be > 0")
    _need(_finite(c.focus_distance_mm) and c.focus_distance_mm > 0, "camera.focus_distance_mm", "must be > 0")
    _validate_distortion_invertible(c)


def image_border_pixels(width: int, height: int, n_per_side: int = 64) -> np.ndarray:
    """Points (N, 2) along the border of the image area [-0.5, W-0.5] x [-0.5, H-0.5]."""
    u = np.linspace(-0.5, width - 0.5, n_per_side)
    v = np.linspace(-0.5, height - 0.5, n_per_side)
    return np.concatenate([
        np.column_stack([u, np.full_like(u, -0.5)]), np.column_stack([u, np.full_like(u, height - 0.5)]),
        np.column_stack([np.full_like(v, -0.5), v]), np.column_stack([np.full_like(v, width - 0.5), v]),
    ])


def _validate_distortion_invertible(c: Any) -> None:
    """The lens model must have a unique inverse at every pixel of the image:
    the radial model must stay monotonic out to the image corners, and the
    inverse must exist along the image border (every image ray is then
    defined, as the model is smooth and star-shaped inside)."""
    Kinv = np.linalg.inv(c.K)
    uv = image_border_pixels(c.width, c.height)
    xy_d = (np.column_stack([uv, np.ones(len(uv))]) @ Kinv.T)[:, :2]
    limit = radial_monotonic_limit(c.distortion)
    if math.isfinite(limit):
        k1, k2, _, _, k3 = c.distortion
        r2 = limit**2
        r_d_max = limit * (1 + k1 * r2 + k2 * r2**2 + k3 * r2**3)
        r_img = float(np.max(np.hypot(xy_d[:, 0], xy_d[:, 1])))
        _need(r_d_max > r_img, "camera.distortion",
              f"the radial model {c.distortion} folds over at normalised radius {limit:.4g} (distorted {r_d_max:.4g}), "
              f"inside the image (corner radius {r_img:.4g}): its inverse does not exist there")
    try:
        undistort_normalized(xy_d, c.distortion)
    except InvalidInputError as exc:
        raise SceneError(f"not invertible inside the image: {exc}", "camera.distortion") from exc


def _validate_geometry(scene: Any) -> None:
    plate = scene.plate
    centre_plate = scene.plate_to_camera.inverse().t  # camera centre in the plate frame
    x0, x1, y0, y1 = plate.extent_mm()
    over = x0 <= centre_plate[0] <= x1 and y0 <= centre_plate[1] <= y1
    _need(not (over and -plate.thickness_mm <= centre_plate[2] <= 0), "camera.pose",
          f"the camera centre {centre_plate.round(3).tolist()} (plate frame, mm) is inside the plate")
    _need(centre_plate[2] > 0, "camera.pose",
          f"the camera is behind the plate (plate-frame z = {centre_plate[2]:.3f} mm <= 0): it must see the front face")
    rims = scene.plate_to_camera.apply(
        np.concatenate([plate.hole_centers_mm(), plate.hole_centers_mm() - [0, 0, plate.thickness_mm]])
    )
    _need(np.all(rims[:, 2] > plate.hole_radius_mm), "camera.pose",
          "some hole rims are not in front of the camera (z_cam <= radius)")


