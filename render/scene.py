"""The scene description: plain, validated, serialisable data.

A :class:`Scene` is a tree of frozen dataclasses that round-trips through
TOML or JSON (:func:`save_scene`, :func:`load_scene`) and is validated when
built, so that a bad field fails with a :class:`SceneError` naming it.
Frames and units follow ``shared/CONVENTIONS.md``: millimetres, radians in
code (degrees only in the ``*_deg`` helpers' arguments), plate frame with its
origin at the centre of hole (0, 0) on the front face, z out of the front
face, poses world-to-camera as OpenCV (``X_cam = R X_world + t``).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from estimate.distortion import radial_monotonic_limit, undistort_normalized
from estimate import InvalidInputError

from ._errors import SceneError
from .emva import SensorModel, sensor_preset


# --------------------------------------------------------------------------- poses
@dataclass(frozen=True)
class Pose:
    """A rigid transform ``X' = R X + t`` stored as a Rodrigues vector (rad) and
    a translation (mm), as OpenCV's ``rvec, tvec``."""

    rvec: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tvec: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("rvec", "tvec"):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 3 or not all(math.isfinite(x) for x in v):
                raise SceneError(f"must be 3 finite numbers, got {getattr(self, name)!r}", f"pose.{name}")
            object.__setattr__(self, name, v)

    @classmethod
    def from_matrix(cls, R, t) -> "Pose":
        """The pose with rotation matrix ``R`` (3, 3) and translation ``t`` (mm)."""
        rvec = Rotation.from_matrix(np.asarray(R, dtype=np.float64)).as_rotvec()
        return cls(tuple(rvec), tuple(np.asarray(t, dtype=np.float64)))

    @property
    def R(self) -> np.ndarray:
        """Rotation matrix (3, 3)."""
        return Rotation.from_rotvec(self.rvec).as_matrix()

    @property
    def t(self) -> np.ndarray:
        """Translation (3,), mm."""
        return np.asarray(self.tvec, dtype=np.float64)

    @property
    def matrix(self) -> np.ndarray:
        """Homogeneous 4x4 matrix."""
        M = np.eye(4)
        M[:3, :3], M[:3, 3] = self.R, self.t
        return M

    def apply(self, points) -> np.ndarray:
        """Transform points (N, 3) (mm)."""
        return np.asarray(points, dtype=np.float64) @ self.R.T + self.t

    def inverse(self) -> "Pose":
        R = self.R
        return Pose.from_matrix(R.T, -R.T @ self.t)

    def compose(self, other: "Pose") -> "Pose":
        """``self`` after ``other``: ``X -> self(other(X))``."""
        return Pose.from_matrix(self.R @ other.R, self.R @ other.t + self.t)


# --------------------------------------------------------------------------- parts
@dataclass(frozen=True)
class PlateSpec:
    """A plate of ``rows x cols`` cylindrical through-holes (plate frame, mm).

    Hole (row, col) is centred at ``(col * pitch_x_mm, row * pitch_y_mm, 0)``
    on the front face. The plate extends ``border_mm`` beyond the rims of the
    outermost holes; its material fills ``-thickness_mm <= z <= 0``
    (``thickness_mm = 0`` is an infinitely thin sheet). Reflectances are
    diffuse albedos in [0, 1]. ``polygon_sides`` = 0 picks the number of
    sides of each hole polygon from the image size of the holes (see
    :func:`render._mesh.polygon_sides_for`).
    """

    rows: int = 5
    cols: int = 6
    hole_diameter_mm: float = 25.0
    pitch_x_mm: float = 37.0
    pitch_y_mm: float = 37.0
    thickness_mm: float = 6.0
    border_mm: float = 6.0
    face_reflectance: float = 0.05
    wall_reflectance: float = 0.2
    polygon_sides: int = 0

    @property
    def hole_radius_mm(self) -> float:
        return 0.5 * self.hole_diameter_mm

    def hole_centers_mm(self) -> np.ndarray:
        """Front-face hole centres (rows*cols, 3) in the plate frame, row-major."""
        r, c = np.meshgrid(np.arange(self.rows), np.arange(self.cols), indexing="ij")
        return np.column_stack([c.ravel() * self.pitch_x_mm, r.ravel() * self.pitch_y_mm, np.zeros(r.size)])

    def hole_ids(self) -> list[tuple[int, int]]:
        return [(r, c) for r in range(self.rows) for c in range(self.cols)]

    def extent_mm(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the plate in the plate frame."""
        m = self.hole_radius_mm + self.border_mm
        return (-m, (self.cols - 1) * self.pitch_x_mm + m, -m, (self.rows - 1) * self.pitch_y_mm + m)


@dataclass(frozen=True)
class LightSpec:
    """The back light: a diffuse area emitter of the plate's size, parallel to
    it, ``back_distance_mm`` behind its back face; ``front_radiance`` > 0 adds
    a uniform ambient emitter that lights the front (for spheres)."""

    back_radiance: float = 1.0
    back_distance_mm: float = 30.0
    back_margin_mm: float = 30.0
    front_radiance: float = 0.0


@dataclass(frozen=True)
class SphereSpec:
    """A diffuse ball, centre in the world frame (mm)."""

    center_mm: tuple[float, float, float] = (0.0, 0.0, 50.0)
    radius_mm: float = 10.0
    reflectance: float = 0.5


@dataclass(frozen=True)
class CameraSpec:
    """Intrinsics (pixels), Brown-Conrady distortion (OpenCV order), optional
    thin lens, and pose (world-to-camera).

    ``f_number = 0`` is a pinhole; otherwise the aperture radius is
    ``focal_length_mm / (2 f_number)`` and the plane in focus is
    ``z_cam = focus_distance_mm``. ``fy / fx`` is the pixel aspect (Tsai's
    horizontal scale factor).
    """

    width: int = 640
    height: int = 480
    fx: float = 1900.0
    fy: float = 1900.0
    cx: float = 319.5
    cy: float = 239.5
    skew: float = 0.0
    distortion: tuple[float, float, float, float, float] = (-0.15, 0.0, 0.0, 0.0, 0.0)
    focal_length_mm: float = 25.0
    f_number: float = 0.0
    focus_distance_mm: float = 864.0
    pose: Pose = field(default_factory=Pose)

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def aperture_radius_mm(self) -> float:
        return 0.0 if self.f_number == 0 else self.focal_length_mm / (2.0 * self.f_number)


@dataclass(frozen=True)
class Scene:
    """Everything that determines a frame except the render settings."""

    plate: PlateSpec = field(default_factory=PlateSpec)
    light: LightSpec = field(default_factory=LightSpec)
    camera: CameraSpec = field(default_factory=CameraSpec)
    sensor: SensorModel = field(default_factory=lambda: sensor_preset("ccd_1990"))
    plate_pose: Pose = field(default_factory=Pose)
    spheres: tuple[SphereSpec, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "spheres", tuple(self.spheres))
        validate_scene(self)

    # -- derived ------------------------------------------------------------
    @property
    def plate_to_camera(self) -> Pose:
        """Plate frame -> camera frame."""
        return self.camera.pose.compose(self.plate_pose)

    def to_dict(self) -> dict:
        return asdict(self)

    # -- variations (dataclasses.replace friendly) ---------------------------
    def with_plate(self, **changes) -> "Scene":
        return replace(self, plate=replace(self.plate, **changes))

    def with_camera(self, **changes) -> "Scene":
        return replace(self, camera=replace(self.camera, **changes))

    def with_light(self, **changes) -> "Scene":
        return replace(self, light=replace(self.light, **changes))

    def with_sensor(self, preset: str | None = None, **changes) -> "Scene":
        base = sensor_preset(preset) if preset is not None else self.sensor
        return replace(self, sensor=replace(base, **changes))

    def with_thickness(self, thickness_mm: float) -> "Scene":
        return self.with_plate(thickness_mm=thickness_mm)

    def with_distortion(self, coeffs) -> "Scene":
        c = tuple(float(x) for x in coeffs) + (0.0,) * (5 - len(coeffs))
        return self.with_camera(distortion=c)

    def with_tilt(self, tilt_deg: float, distance_mm: float | None = None) -> "Scene":
        """The camera re-aimed at the hole grid's centre at ``tilt_deg``."""
        d = distance_mm if distance_mm is not None else _camera_distance(self)
        return self.with_camera(pose=look_at_plate(self.plate, self.plate_pose, tilt_deg, d))


def _camera_distance(scene: Scene) -> float:
    target = scene.plate_pose.apply(_grid_center(scene.plate)[None])[0]
    return float(np.linalg.norm(scene.camera.pose.inverse().t - target))


def _grid_center(plate: PlateSpec) -> np.ndarray:
    return np.array([0.5 * (plate.cols - 1) * plate.pitch_x_mm, 0.5 * (plate.rows - 1) * plate.pitch_y_mm, 0.0])


def look_at_plate(plate: PlateSpec, plate_pose: Pose, tilt_deg: float, distance_mm: float) -> Pose:
    """World-to-camera pose looking at the centre of the hole grid from
    ``distance_mm``, the optical axis at ``tilt_deg`` from the plate normal
    (a rotation about the plate's x axis; camera x along plate x)."""
    a = math.radians(tilt_deg)
    target = _grid_center(plate)
    z_c = np.array([0.0, math.sin(a), -math.cos(a)])  # optical axis, plate frame
    x_c = np.array([1.0, 0.0, 0.0])
    y_c = np.cross(z_c, x_c)
    R_cp = np.stack([x_c, y_c, z_c])  # plate -> camera rotation
    centre_p = target - distance_mm * z_c
    plate_to_cam = Pose.from_matrix(R_cp, -R_cp @ centre_p)
    return plate_to_cam.compose(plate_pose.inverse())


def default_scene(
    tilt_deg: float = 15.0,
    thickness_mm: float = 6.0,
    distance_mm: float = 864.0,
    distortion=(-0.15, 0.0, 0.0, 0.0, 0.0),
    sensor: str = "ccd_1990",
) -> Scene:
    """The paper's set-up (Section V-B-2): a back-lit 6 x 5 plate of 25 mm
    through-holes at 37 mm pitch (Table II: columns x = 0..185 mm, rows
    y = 0..148 mm), 6 mm thick, inclined ``tilt_deg`` (Table I: the normal at
    13.3 deg from the optical axis) at 864 mm; a 25 mm lens on a 2/3-inch CCD
    digitised at 640 x 480 (fx = fy = 1900 px: a field of view of about
    290 x 220 mm at 864 mm, the paper quotes 275 x 200 mm), radial distortion
    k1 = -0.15."""
    plate = PlateSpec(thickness_mm=thickness_mm)
    camera = CameraSpec(
        distortion=tuple(float(x) for x in distortion) + (0.0,) * (5 - len(distortion)),
        pose=look_at_plate(plate, Pose(), tilt_deg, distance_mm),
    )
    return Scene(plate=plate, camera=camera, sensor=sensor_preset(sensor))


# --------------------------------------------------------------------------- validation
def _need(ok: bool, fieldname: str, message: str) -> None:
    if not ok:
        raise SceneError(message, fieldname)


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def validate_scene(scene: Scene) -> None:
    """Raise :class:`SceneError` naming the first offending field."""
    _validate_plate(scene.plate)
    _validate_light(scene.light)
    _validate_camera(scene.camera)
    _validate_geometry(scene)
    for i, s in enumerate(scene.spheres):
        _need(s.radius_mm > 0 and _finite(s.radius_mm), f"spheres[{i}].radius_mm", f"must be > 0, got {s.radius_mm}")
        _need(0 <= s.reflectance <= 1, f"spheres[{i}].reflectance", f"must be in [0, 1], got {s.reflectance}")
        c = scene.camera.pose.apply(np.asarray(s.center_mm)[None])[0]
        _need(np.linalg.norm(c) > s.radius_mm, f"spheres[{i}].center_mm", "the camera is inside the sphere")


def _validate_plate(p: PlateSpec) -> None:
    _need(isinstance(p.rows, int) and p.rows >= 1, "plate.rows", f"must be an integer >= 1, got {p.rows!r}")
    _need(isinstance(p.cols, int) and p.cols >= 1, "plate.cols", f"must be an integer >= 1, got {p.cols!r}")
    _need(_finite(p.hole_diameter_mm) and p.hole_diameter_mm > 0, "plate.hole_diameter_mm",
          f"must be > 0, got {p.hole_diameter_mm!r}")
    for name, n in (("pitch_x_mm", p.cols), ("pitch_y_mm", p.rows)):
        pitch = getattr(p, name)
        _need(_finite(pitch), f"plate.{name}", f"must be finite, got {pitch!r}")
        _need(n == 1 or pitch > p.hole_diameter_mm, f"plate.{name}",
              f"holes overlap: pitch {pitch} mm <= hole diameter {p.hole_diameter_mm} mm")
    _need(_finite(p.border_mm) and p.border_mm > 0, "plate.border_mm",
          f"holes off the plate: the border beyond the outer rims must be > 0 mm, got {p.border_mm!r}")
    _need(_finite(p.thickness_mm) and p.thickness_mm >= 0, "plate.thickness_mm", f"must be >= 0, got {p.thickness_mm!r}")
    for name in ("face_reflectance", "wall_reflectance"):
        _need(0 <= getattr(p, name) <= 1, f"plate.{name}", f"must be in [0, 1], got {getattr(p, name)!r}")
    _need(isinstance(p.polygon_sides, int) and (p.polygon_sides == 0 or (p.polygon_sides >= 8 and p.polygon_sides % 4 == 0)),
          "plate.polygon_sides", f"must be 0 (automatic) or a multiple of 4 >= 8, got {p.polygon_sides!r}")


def _validate_light(light: LightSpec) -> None:
    for name in ("back_radiance", "front_radiance"):
        _need(_finite(getattr(light, name)) and getattr(light, name) >= 0, f"light.{name}", "must be finite and >= 0")
    for name in ("back_distance_mm", "back_margin_mm"):
        _need(_finite(getattr(light, name)) and getattr(light, name) > 0, f"light.{name}", "must be finite and > 0")


def _validate_camera(c: CameraSpec) -> None:
    for name in ("width", "height"):
        v = getattr(c, name)
        _need(isinstance(v, int) and 1 <= v <= 16384, f"camera.{name}", f"must be an integer in [1, 16384], got {v!r}")
    for name in ("fx", "fy"):
        v = getattr(c, name)
        _need(_finite(v) and v > 0, f"camera.{name}", f"must be > 0 (a real, unmirrored focal length in px), got {v!r}")
    for name in ("cx", "cy", "skew"):
        _need(_finite(getattr(c, name)), f"camera.{name}", f"must be finite, got {getattr(c, name)!r}")
    _need(len(c.distortion) == 5 and all(_finite(x) for x in c.distortion), "camera.distortion",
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


def _validate_distortion_invertible(c: CameraSpec) -> None:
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


def _validate_geometry(scene: Scene) -> None:
    plate, cam = scene.plate, scene.camera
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


# --------------------------------------------------------------------------- I/O
def scene_from_dict(d: dict) -> Scene:
    """Build (and validate) a :class:`Scene` from its plain-data form."""
    if not isinstance(d, dict):
        raise SceneError(f"a scene must be a table/object, got {type(d).__name__}", "scene")
    _no_unknown(d, Scene, "")
    kw = {}
    if "plate" in d:
        kw["plate"] = _build(PlateSpec, d["plate"], "plate")
    if "light" in d:
        kw["light"] = _build(LightSpec, d["light"], "light")
    if "camera" in d:
        cam = dict(d["camera"])
        if "pose" in cam:
            cam["pose"] = _build(Pose, cam["pose"], "camera.pose")
        if "distortion" in cam:
            cam["distortion"] = tuple(cam["distortion"]) + (0.0,) * (5 - len(cam["distortion"]))
        kw["camera"] = _build(CameraSpec, cam, "camera")
    if "sensor" in d:
        s = dict(d["sensor"])
        preset = s.pop("preset", "custom")
        kw["sensor"] = SensorModel(**s) if preset == "custom" else sensor_preset(preset, **s)
        if preset != "custom":
            kw["sensor"] = replace(kw["sensor"], preset=preset)
    if "plate_pose" in d:
        kw["plate_pose"] = _build(Pose, d["plate_pose"], "plate_pose")
    if "spheres" in d:
        kw["spheres"] = tuple(_build(SphereSpec, s, f"spheres[{i}]") for i, s in enumerate(d["spheres"]))
    return Scene(**kw)


def _no_unknown(d: dict, cls, prefix: str) -> None:
    names = {f.name for f in fields(cls)}
    for key in d:
        if key not in names:
            raise SceneError(f"unknown field (known: {sorted(names)})", f"{prefix}{key}")


def _build(cls, d, prefix: str):
    if not isinstance(d, dict):
        raise SceneError(f"must be a table/object, got {type(d).__name__}", prefix)
    _no_unknown(d, cls, prefix + ".")
    kw = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
    try:
        return cls(**kw)
    except TypeError as exc:
        raise SceneError(str(exc), prefix) from exc


def load_scene(path) -> Scene:
    """Load and validate a scene from a ``.toml`` or ``.json`` file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SceneError(f"cannot read {path}: {exc}", "path") from exc
    try:
        if path.suffix.lower() == ".toml":
            import tomllib

            data = tomllib.loads(text)
        else:
            data = json.loads(text)
    except ValueError as exc:
        raise SceneError(f"cannot parse {path}: {exc}", "path") from exc
    return scene_from_dict(data)


def save_scene(scene: Scene, path) -> Path:
    """Write ``scene`` as TOML (``.toml``) or JSON (any other suffix)."""
    path = Path(path)
    data = scene.to_dict()
    if path.suffix.lower() == ".toml":
        import tomli_w

        path.write_text(tomli_w.dumps(data))
    else:
        path.write_text(json.dumps(data, indent=2))
    return path
