"""Scenes as plain files: TOML or JSON, validated on load."""

from __future__ import annotations

import json
from dataclasses import fields, replace
from pathlib import Path

from ._errors import SceneError
from .emva import SensorModel, sensor_preset
from .scene import CameraSpec, LightSpec, PlateSpec, Pose, Scene, SphereSpec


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

        text = tomli_w.dumps(data)
    else:
        text = json.dumps(data, indent=2)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)  # atomic: a reader never sees half a scene
    return path
