"""The calibration plate: a grid of circular through-holes.

Plate frame (``shared/CONVENTIONS.md``): origin at the centre of the reference
hole (row 0, col 0) on the FRONT face, x along a row (increasing col), y along
a column (increasing row), z out of the front face towards the camera; the
material fills ``-thickness_mm <= z <= 0``. Hole (row, col) has its front-rim
centre at ``(col * pitch_x_mm, row * pitch_y_mm, 0)`` and its back-rim centre
``thickness_mm`` behind it, at ``z = -thickness_mm``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._errors import InvalidCalibInputError


@dataclass(frozen=True)
class Plate:
    """A ``rows`` x ``cols`` grid of holes of radius ``hole_radius_mm`` at pitches
    ``pitch_x_mm`` (along a row) and ``pitch_y_mm`` (along a column), in a plate
    ``thickness_mm`` thick (0: a thin plate, the front rim only).

    The default is the paper's plate (Section V-B-2): 6 x 5 holes of 25 mm
    diameter in a 6 mm plate at 37 mm pitch (Table II: columns at
    x = 0..185 mm, rows at y = 0..148 mm), as ``render.default_scene``.
    """

    rows: int = 5
    cols: int = 6
    pitch_x_mm: float = 37.0
    pitch_y_mm: float = 37.0
    hole_radius_mm: float = 12.5
    thickness_mm: float = 6.0

    def __post_init__(self) -> None:
        if int(self.rows) < 1 or int(self.cols) < 1 or int(self.rows) * int(self.cols) < 4:
            raise InvalidCalibInputError(f"a plate needs at least 4 holes, got {self.rows} x {self.cols}")
        for name in ("pitch_x_mm", "pitch_y_mm", "hole_radius_mm"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0:
                raise InvalidCalibInputError(f"{name} must be a finite positive number, got {v}")
        if not np.isfinite(self.thickness_mm) or self.thickness_mm < 0:
            raise InvalidCalibInputError(f"thickness_mm must be >= 0, got {self.thickness_mm}")
        if 2 * self.hole_radius_mm >= min(self.pitch_x_mm, self.pitch_y_mm):
            raise InvalidCalibInputError("holes overlap: 2 * hole_radius_mm must be below the pitches")

    @property
    def labels(self) -> list[tuple[int, int]]:
        """Every hole's (row, col), row-major."""
        return [(r, c) for r in range(self.rows) for c in range(self.cols)]

    def contains(self, label: tuple[int, int]) -> bool:
        """True when (row, col) is a hole of this plate."""
        r, c = label
        return 0 <= r < self.rows and 0 <= c < self.cols

    def hole_centers(self, labels) -> np.ndarray:
        """Front-rim centres (N, 3) in the plate frame (mm) of holes (row, col)."""
        lab = np.asarray(labels, dtype=np.float64).reshape(-1, 2)
        return np.column_stack([lab[:, 1] * self.pitch_x_mm, lab[:, 0] * self.pitch_y_mm, np.zeros(len(lab))])

    def to_dict(self) -> dict[str, Any]:
        """The plate as a plain JSON-able dict."""
        return asdict(self)

    @classmethod
    def from_spec(cls, spec: "Plate | dict | str | Path | None") -> "Plate":
        """A plate from a :class:`Plate`, a dict of its fields, a JSON file, a
        JSON string, ``"key=value,..."`` or ``None``/``"default"`` (the paper's)."""
        if spec is None or isinstance(spec, Plate):
            return spec if isinstance(spec, Plate) else cls()
        if isinstance(spec, dict):
            return cls._from_dict(spec)
        if all(hasattr(spec, f) for f in ("rows", "cols", "pitch_x_mm", "pitch_y_mm", "hole_radius_mm")):
            # estimate.PlateModel or any object with the same fields
            return cls(**{f: getattr(spec, f) for f in cls.__dataclass_fields__ if hasattr(spec, f)})
        text = str(spec).strip()
        if text in ("", "default"):
            return cls()
        path = Path(text)
        if path.suffix.lower() == ".json" or path.is_file():
            if not path.is_file():
                raise InvalidCalibInputError(f"plate file {path} does not exist")
            return cls._from_dict(json.loads(path.read_text()))
        if text.startswith("{"):
            return cls._from_dict(json.loads(text))
        try:
            pairs = dict(item.split("=", 1) for item in text.split(","))
        except ValueError as exc:
            raise InvalidCalibInputError(f"cannot read plate spec {text!r}: want a JSON file or key=value,...") from exc
        return cls._from_dict({k.strip(): float(v) for k, v in pairs.items()})

    @classmethod
    def _from_dict(cls, d: dict) -> "Plate":
        d = dict(d.get("plate", d))
        known = {f for f in cls.__dataclass_fields__}
        unknown = set(d) - known
        if unknown:
            raise InvalidCalibInputError(f"unknown plate fields {sorted(unknown)}; known: {sorted(known)}")
        for k in ("rows", "cols"):
            if k in d:
                d[k] = int(d[k])
        return cls(**d)
