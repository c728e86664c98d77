"""Rendered calibration sets for ``bench_calib.py``: poses, renders, a disk cache.

A set is ``n_views`` Mitsuba renders of ``render.default_scene`` (640 x 480,
fx = fy = 1900 px, the ccd_1990 sensor) with k1 = -0.12, the plate 0 or 6 mm
thick, each view aimed at the hole grid's centre (``render.look_at_plate``)
from 650-900 mm at a tilt of 10-60 degrees, the plate turned at random about
its normal and the camera rolled about its axis. Two view sets (``VIEW_SETS``):

* ``"azimuth"`` (the default): the roll is uniform over 360 degrees, so the
  views' tilt axes point every way in the image, as when a plate is tilted
  left, right, up and down by hand;
* ``"axis"``: the roll within +-15 degrees, so every tilt axis lies within 15
  degrees of the camera's x axis (a tilting stage; session 2's set). Its
  perspective leaves cy 3x less well determined than cx (ours with
  independent 0.011 px edge noise: sigma cy 0.067 px against 0.020 px on the
  azimuth set) and puts OpenCV's ellipse-centre bias into cy (6 mm plate:
  -0.7 to -0.9 px noise-free).

Turning the plate about its normal alone does not turn its tilt axis in the
camera frame. Poses whose holes come within ``MARGIN_PX`` of the image border
are redrawn (nothing else: identification holds at every pose of the
set, ``bench/bench_identify.py``).

Only the linear radiance is cached (``.cache/bench_calib/<hash>.npz``, the hash
of the scene, spp, seed and variant): the sensor noise is re-applied per draw
(``render.apply_sensor``), which is what makes 50 noise draws cheap.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

import render

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / ".cache" / "bench_calib"
#: Every hole's aperture stays this far inside the image (detection rejects
#: blobs cut by the border).
MARGIN_PX = 10.0


@dataclass
class RenderedView:
    """One view: its scene, the cached radiance and the truth pose (plate -> camera)."""

    scene: render.Scene
    radiance: np.ndarray
    R: np.ndarray
    t: np.ndarray
    tilt_deg: float
    distance_mm: float

    @property
    def x_axis_px(self) -> tuple[float, float]:
        """Image direction of the plate's +x at the grid's centre (what a user
        knows of the set-up; under perspective it is not ``R[:2, 0]``)."""
        p = self.scene.plate
        c = np.array([0.5 * (p.cols - 1) * p.pitch_x_mm, 0.5 * (p.rows - 1) * p.pitch_y_mm, 0.0])
        h = (np.stack([c, c + [p.pitch_x_mm, 0.0, 0.0]]) @ self.R.T + self.t) @ self.scene.camera.K.T
        d = h[1, :2] / h[1, 2] - h[0, :2] / h[0, 2]
        return float(d[0]), float(d[1])


def view_pose(plate: render.PlateSpec, tilt_deg: float, distance_mm: float, phi_deg: float, roll_deg: float) -> render.Pose:
    """Plate-to-camera pose of :func:`render.turned_view` (the plate turned by
    ``phi_deg`` about its normal through the grid centre, seen at ``tilt_deg``
    from ``distance_mm``, the camera rolled by ``roll_deg``)."""
    base = replace(render.default_scene(), plate=plate)
    return render.turned_view(base, tilt_deg, distance_mm, phi_deg, roll_deg).camera.pose


def holes_inside(scene: render.Scene, margin_px: float = MARGIN_PX) -> bool:
    """Every hole's front rim at least ``margin_px`` inside the image
    (detection rejects blobs cut by the border)."""
    truth = render.frame_truth(scene, n_points=64)
    pts = np.concatenate([h.front_boundary_px for h in truth.holes])
    w, h = scene.camera.width, scene.camera.height
    return bool(np.all((pts > margin_px) & (pts < np.array([w - 1, h - 1]) - margin_px)))


#: How far the back light extends beyond the plate (mm). The default 30 mm
#: does not cover what a 60-degree view sees through the far holes (the light
#: is 30 mm behind the plate: an offset of 30 tan 60 = 52 mm), which would cut
#: those holes' apertures.
LIGHT_MARGIN_MM = 150.0


def base_scene(thickness_mm: float, k1: float = -0.12) -> render.Scene:
    """The default scene with the plate ``thickness_mm`` thick, k1, a wide light."""
    scene = render.default_scene(thickness_mm=thickness_mm, distortion=(k1, 0.0, 0.0, 0.0, 0.0))
    return scene.with_light(back_margin_mm=LIGHT_MARGIN_MM)


#: Camera roll range (degrees) of each view set (see the module docstring).
VIEW_SETS = {"azimuth": 180.0, "axis": 15.0}


def draw_scenes(thickness_mm: float, n_views: int, seed: int, view_set: str = "azimuth") -> list[tuple[render.Scene, float, float]]:
    """``n_views`` scenes (with their tilt and distance) whose holes all fit the
    image; tilts spread over 10-60 degrees, the rest drawn at random."""
    roll = VIEW_SETS[view_set]
    rng = np.random.default_rng(seed)
    base = base_scene(thickness_mm)
    tilts = np.linspace(10.0, 60.0, n_views)
    out = []
    for tilt in tilts:
        while True:
            d = rng.uniform(650.0, 900.0)
            pose = view_pose(base.plate, tilt, d, rng.uniform(0.0, 360.0), rng.uniform(-roll, roll))
            scene = base.with_camera(pose=pose)
            if holes_inside(scene):
                out.append((scene, float(tilt), float(d)))
                break
    return out


def _key(scene: render.Scene, spp: int, seed: int, variant: str) -> str:
    blob = json.dumps({"scene": scene.to_dict(), "spp": spp, "seed": seed, "variant": variant}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def cached_radiance(scene: render.Scene, spp: int, seed: int, variant: str = render.DEFAULT_VARIANT) -> np.ndarray:
    """The scene's linear radiance, rendered once and then read from the cache."""
    path = CACHE / f"{_key(scene, spp, seed, variant)}.npz"
    if path.is_file():
        return np.load(path)["radiance"]
    radiance, _ = render.render_radiance(scene, spp, seed, variant)
    CACHE.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, radiance=radiance)
    tmp.replace(path)
    return radiance


def rendered_set(thickness_mm: float, n_views: int = 10, spp: int = 64, seed: int = 5,
                 view_set: str = "azimuth", render_seed: int | None = None) -> list[RenderedView]:
    """The rendered views of one plate (see the module docstring): poses from
    ``seed``; view i rendered with the sampler seed ``render_seed + i``
    (default ``100 seed``), so that the same poses can be rendered again with
    other sampling noise."""
    base = 100 * seed if render_seed is None else int(render_seed)
    views = []
    for i, (scene, tilt, d) in enumerate(draw_scenes(thickness_mm, n_views, seed, view_set)):
        T = scene.plate_to_camera
        views.append(RenderedView(scene, cached_radiance(scene, spp, base + i), T.R, T.t, tilt, d))
    return views


# --------------------------------------------------------------------------- the rendered-image benchmark
