"""A rendered frame and its files: sensor PNGs, radiance OpenEXR, JSON sidecar.

Layout of a frame directory::

    sensor_16bit.png   the digital numbers, unscaled, as a 16-bit PNG
    sensor_8bit.png    the same, 8-bit (only for 8-bit sensors)
    radiance.exr       linear radiance, float32, channel "Y"
    truth.json         the sidecar: scene, render settings, renderer and
                       versions, and the exact truth (render.truth)
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ._errors import FrameIOError
from .scene import Scene
from .scene_io import scene_from_dict
from .truth import FrameTruth

SIDECAR = "truth.json"
SENSOR_16 = "sensor_16bit.png"
SENSOR_8 = "sensor_8bit.png"
RADIANCE = "radiance.exr"
SIDECAR_VERSION = 1


@dataclass(frozen=True, eq=False)
class Frame:
    """One rendered frame.

    Attributes
    ----------
    image : ndarray (H, W), uint8 or uint16
        Sensor digital numbers (EMVA 1288 model of ``scene.sensor``).
    radiance : ndarray (H, W), float32
        Linear radiance per pixel (box-filtered area mean), before the sensor.
    truth : FrameTruth
        Exact ground truth (camera frame, mm; image, px).
    scene, spp, seed, variant :
        Everything needed to re-render the frame bit for bit.
    info : dict
        Renderer name and versions, tiling, polygon sides and error, timing.
    """

    image: np.ndarray
    radiance: np.ndarray
    truth: FrameTruth
    scene: Scene
    spp: int
    seed: int
    variant: str
    info: dict = field(default_factory=dict)

    def sidecar(self) -> dict:
        return {
            "sidecar_version": SIDECAR_VERSION,
            "renderer": self.info.get("renderer", {}),
            "render": {"spp": self.spp, "seed": self.seed, "variant": self.variant,
                       **{k: v for k, v in self.info.items() if k != "renderer"}},
            "scene": self.scene.to_dict(),
            "truth": self.truth.to_dict(),
            "conventions": "shared/CONVENTIONS.md: camera x right, y down, z forward (mm); pixels (u, v) with integer "
                           "centres; conics normalised, negative inside; poses world-to-camera",
        }

    def save(self, directory) -> Path:
        """Write the frame's files into ``directory`` (created) and return it."""
        d = Path(directory)
        try:
            d.mkdir(parents=True, exist_ok=True)
            _write_png(d / SENSOR_16, self.image.astype(np.uint16))
            if self.image.dtype == np.uint8:
                _write_png(d / SENSOR_8, self.image)
            _write_exr(d / RADIANCE, self.radiance)
            (d / SIDECAR).write_text(json.dumps(self.sidecar()))
        except OSError as exc:
            raise FrameIOError(f"cannot write frame to {d}: {exc}", "directory") from exc
        return d

    @classmethod
    def load(cls, directory) -> "Frame":
        """Read a frame written by :meth:`save`."""
        d = Path(directory)
        try:
            side = json.loads((d / SIDECAR).read_text())
        except (OSError, ValueError) as exc:
            raise FrameIOError(f"cannot read the sidecar {d / SIDECAR}: {exc}", "truth.json") from exc
        scene = scene_from_dict(side["scene"])
        img = cv2.imread(str(d / SENSOR_16), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise FrameIOError(f"cannot read {d / SENSOR_16}", SENSOR_16)
        info = {k: v for k, v in side["render"].items() if k not in ("spp", "seed", "variant")}
        info["renderer"] = side["renderer"]
        return cls(img.astype(scene.sensor.dtype), _read_exr(d / RADIANCE), FrameTruth.from_dict(side["truth"]),
                   scene, int(side["render"]["spp"]), int(side["render"]["seed"]), side["render"]["variant"], info)


def _write_png(path: Path, img: np.ndarray) -> None:
    if not cv2.imwrite(str(path), img):
        raise FrameIOError(f"OpenCV could not write {path}", path.name)


def _write_exr(path: Path, radiance: np.ndarray) -> None:
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"Y": np.ascontiguousarray(radiance, dtype=np.float32)}) as f:
        f.write(str(path))


def _read_exr(path: Path) -> np.ndarray:
    import OpenEXR

    try:
        with OpenEXR.File(str(path)) as f:
            return np.array(f.channels()["Y"].pixels, dtype=np.float32)
    except Exception as exc:  # OpenEXR raises bare RuntimeError / KeyError
        raise FrameIOError(f"cannot read {path}: {exc}", RADIANCE) from exc
