"""render: physically based synthetic frames of back-lit plates and spheres.

Mitsuba 3 renders of a plate of cylindrical through-holes (a watertight
numpy mesh) in front of a diffuse back light, seen through a custom sensor
plugin with OpenCV intrinsics and Brown-Conrady distortion (pinhole or thin
lens), digitised by an EMVA 1288 sensor model (presets from published data
sheets); every frame comes with its exact ground truth. Frames and units:
``docs/conventions.md``. Importing this package sets no Mitsuba variant.
"""

from ._backend import DEFAULT_VARIANT, SUPPORTED_VARIANTS, check_llvm
from ._errors import (
    BackendError,
    FrameIOError,
    RenderError,
    SceneError,
    SceneFileError,
    SettingsError,
    UnknownPresetError,
)
from ._mesh import PlateMesh, build_plate_mesh, polygon_sides_for
from ._scene_validation import validate_scene
from .emva import (
    CCD_1990,
    CMOS_MODERN,
    IMX183_BLACKFLY,
    IMX264_ALVIUM,
    IMX421_ALVIUM,
    SENSOR_PRESETS,
    FixedPatterns,
    SensorModel,
    apply_sensor,
    sensor_preset,
)
from .frame import Frame
from .renderer import render, render_from_sidecar, render_radiance, render_to_dir, tile_rows
from .scene import CameraSpec, LightSpec, PlateSpec, Pose, Scene, SphereSpec, default_scene, look_at_plate
from .scene_io import load_scene, save_scene, scene_from_dict
from .setups import LIGHTINGS, axial_views, lighting_of, moved_along_axis, plate_x_axis_px, sphere_scene, turned_view
from .truth import FrameTruth, HoleTruth, SphereTruth, frame_truth

#: The sensor model parameters of a scene (alias: the scene's ``sensor`` field).
SensorSpec = SensorModel

__all__ = [
    # rendering
    "render", "render_radiance", "render_to_dir", "render_from_sidecar", "tile_rows",
    "DEFAULT_VARIANT", "SUPPORTED_VARIANTS", "check_llvm",
    # scenes
    "Scene", "PlateSpec", "LightSpec", "CameraSpec", "SphereSpec", "Pose", "default_scene", "look_at_plate",
    "validate_scene", "load_scene", "save_scene", "scene_from_dict",
    # set-ups beyond the plate: balls, the camera moved along its axis
    "sphere_scene", "lighting_of", "LIGHTINGS", "moved_along_axis", "axial_views", "turned_view", "plate_x_axis_px",
    # the sensor
    "SensorModel", "SensorSpec", "FixedPatterns", "apply_sensor", "sensor_preset", "SENSOR_PRESETS",
    "CCD_1990", "CMOS_MODERN", "IMX264_ALVIUM", "IMX421_ALVIUM", "IMX183_BLACKFLY",
    # frames and truth
    "Frame", "FrameTruth", "HoleTruth", "SphereTruth", "frame_truth",
    # the plate mesh
    "PlateMesh", "build_plate_mesh", "polygon_sides_for",
    # errors
    "RenderError", "SceneError", "SceneFileError", "SettingsError", "UnknownPresetError", "BackendError",
    "FrameIOError",
]
