"""The target: what the camera looks at, in its own frame.

Three kinds, one per class, both read from the same files (a ``[target]``
table whose ``kind`` names the class: :data:`TARGET_KINDS`,
:func:`read_target`):

* ``kind = "grid"``, :class:`Target`: a plate with a rectangular grid of
  circular through-holes (the paper's plate; the calibration's target).
* ``kind = "circles"``, :class:`CircleTarget`: any layout of circles, each
  with its own id, centre and radius (asymmetric, mixed radii, or one circle).
* ``kind = "spheres"``, :class:`SphereSet`: balls of known radii (Section IV),
  each located on its own (no common frame).

Target frame (``docs/conventions.md``): the FRONT face is z = 0 with +z out
of it towards the camera, millimetres; the material of a plate ``thickness_mm``
thick fills ``-thickness_mm <= z <= 0``. For a grid the origin is the centre
of the reference hole (row 0, col 0), x along a row (increasing col), y along
a column (increasing row): hole (row, col) has its front-rim centre at
``(col * pitch_x_mm, row * pitch_y_mm, 0)`` and its back rim ``thickness_mm``
behind it. Back-lit, the holes image bright on a dark plate
(``polarity="bright"``); dark circles on a bright field are ``"dark"``.

Every kind of circles answers what the measuring chain asks of a target: ``kind``,
``labels`` (the holes' ids: (row, col) for a grid, the circles' own ids),
``n_holes``, ``contains``, ``hole_centers``, ``radius_of``, ``hole_radii``,
``layout_center_mm``, ``thickness_mm`` and ``polarity``.

:meth:`Target.from_spec` reads a dict, a JSON or TOML file (a ``[target]``
or ``[plate]`` table, or the fields at the top level), a ``"key=value,..."``
string, or any object with the same fields (a renderer's plate
description); :func:`read_target` does the same for every kind.
"""

from __future__ import annotations

import json
import math
import tomllib
import warnings
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, ClassVar, Mapping

import numpy as np

from ..errors import InvalidInputError
from ..validate import nonnegative_scalar, positive_scalar, whole_number

#: The two image polarities of the holes.
POLARITIES = ("bright", "dark")
#: Tables of a target file that hold its fields.
TABLES = ("target", "plate")


def _check_polarity(polarity: str) -> None:
    if polarity not in POLARITIES:
        raise InvalidInputError(f"polarity must be one of {POLARITIES}, got {polarity!r}")


def target_table(d: Mapping[str, Any]) -> dict[str, Any]:
    """The fields of a target dict: its ``"target"`` or ``"plate"`` table
    where it has one, else the dict itself (a copy)."""
    if not isinstance(d, Mapping):
        raise InvalidInputError(f"a target dict must be a mapping, got {type(d).__name__}")
    for table in TABLES:
        if isinstance(d.get(table), Mapping):
            return dict(d[table])
    return dict(d)


def read_target_file(path: str | Path) -> dict[str, Any]:
    """The dict a JSON or TOML target file holds (``.toml`` by its suffix)."""
    p = Path(path)
    if not p.is_file():
        raise InvalidInputError(f"target file {p} does not exist")
    try:
        text = p.read_text()
        return tomllib.loads(text) if p.suffix.lower() == ".toml" else json.loads(text)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InvalidInputError(f"cannot read target file {p}: {exc}") from exc


def _unknown(d: Mapping, known, what: str) -> None:
    unknown = sorted(set(d) - set(known))
    if unknown:
        raise InvalidInputError(f"unknown {what} fields {unknown}; known: {sorted(known)}")


def _kind_of(d: Mapping, default: str = "grid") -> str:
    kind = d.get("kind", default)
    if kind not in TARGET_KINDS:
        raise InvalidInputError(f"unknown target kind {kind!r}; known: {sorted(TARGET_KINDS)}")
    return kind


@dataclass(frozen=True)
class Target:
    """A ``rows`` x ``cols`` grid of holes of radius ``hole_radius_mm`` at
    pitches ``pitch_x_mm`` (along a row) and ``pitch_y_mm`` (along a column),
    in a plate ``thickness_mm`` thick (0: a thin plate, the front rim only),
    imaged with ``polarity`` ``"bright"`` (back-lit holes) or ``"dark"``.

    The default is the paper's plate (Section V-B-2): 5 x 6 holes of 25 mm
    diameter at 37 mm pitch in a 6 mm plate (Table II: columns at
    x = 0..185 mm, rows at y = 0..148 mm), back-lit.

    Raises :class:`estimate.InvalidInputError`, naming the field, for a bad
    one (and for holes that overlap along a row or a column).
    """

    rows: int = 5
    cols: int = 6
    pitch_x_mm: float = 37.0
    pitch_y_mm: float = 37.0
    hole_radius_mm: float = 12.5
    thickness_mm: float = 6.0
    polarity: str = "bright"

    #: The target file's ``kind`` of this class.
    kind: ClassVar[str] = "grid"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "rows", whole_number(self.rows, "rows", 1))
        set_(self, "cols", whole_number(self.cols, "cols", 1))
        for name in ("pitch_x_mm", "pitch_y_mm", "hole_radius_mm"):
            set_(self, name, positive_scalar(getattr(self, name), name))
        set_(self, "thickness_mm", nonnegative_scalar(self.thickness_mm, "thickness_mm"))
        _check_polarity(self.polarity)
        # Only the pitches along which there are neighbours must clear a hole's diameter.
        for name, n in (("pitch_x_mm", self.cols), ("pitch_y_mm", self.rows)):
            if n > 1 and 2 * self.hole_radius_mm >= getattr(self, name):
                raise InvalidInputError(
                    f"holes overlap: 2 * hole_radius_mm = {2 * self.hole_radius_mm} must be below {name} = "
                    f"{getattr(self, name)}")

    # -- the grid ---------------------------------------------------------------
    @property
    def labels(self) -> list[tuple[int, int]]:
        """Every hole's (row, col), row-major."""
        return [(r, c) for r in range(self.rows) for c in range(self.cols)]

    @property
    def n_holes(self) -> int:
        return self.rows * self.cols

    def contains(self, label) -> bool:
        """True when (row, col) is a hole of this target."""
        try:
            r, c = label
        except (TypeError, ValueError):
            return False
        return 0 <= r < self.rows and 0 <= c < self.cols

    def hole_centers(self, labels=None) -> np.ndarray:
        """Front-rim centres (N, 3) in the plate frame (mm) of holes (row, col)
        (all of them, row-major, by default)."""
        lab = np.asarray(self.labels if labels is None else labels, dtype=np.float64).reshape(-1, 2)
        return np.column_stack([lab[:, 1] * self.pitch_x_mm, lab[:, 0] * self.pitch_y_mm, np.zeros(len(lab))])

    def radius_of(self, label) -> float:
        """The radius (mm) of hole ``label``: every hole's ``hole_radius_mm``."""
        return self.hole_radius_mm

    def hole_radii(self, labels=None) -> np.ndarray:
        """Radii (N,) in mm of holes ``labels`` (all, row-major, by default)."""
        n = self.n_holes if labels is None else len(labels)
        return np.full(n, self.hole_radius_mm)

    @property
    def layout_center_mm(self) -> np.ndarray:
        """The centre of the grid (3,) in the plate frame (mm), on the front face."""
        return np.array([0.5 * (self.cols - 1) * self.pitch_x_mm, 0.5 * (self.rows - 1) * self.pitch_y_mm, 0.0])

    # -- files and specs ------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The target as a plain JSON-able dict of its fields, with its ``kind``."""
        return {"kind": self.kind, **asdict(self)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Target":
        """A target from a dict of its fields, or of one table ``"target"`` or
        ``"plate"`` holding them; ``kind``, when given, must be ``"grid"``
        (:func:`read_target` reads every kind). ``hole_diameter_mm`` is read
        as twice the radius (deprecated: a DeprecationWarning). An unknown
        field raises :class:`InvalidInputError` naming it."""
        d = target_table(d)
        kind = _kind_of(d, cls.kind)
        if kind != cls.kind:
            raise InvalidInputError(f"a {kind!r} target is not a {cls.__name__}: read it with estimate.read_target")
        d.pop("kind", None)
        if "hole_diameter_mm" in d:
            if "hole_radius_mm" in d:
                raise InvalidInputError("give hole_radius_mm or hole_diameter_mm, not both")
            warnings.warn("hole_diameter_mm is deprecated: give hole_radius_mm", DeprecationWarning, stacklevel=2)
            d["hole_radius_mm"] = 0.5 * positive_scalar(d.pop("hole_diameter_mm"), "hole_diameter_mm")
        _unknown(d, [f.name for f in fields(cls)] + ["kind"], "target")
        return cls(**d)

    @classmethod
    def load(cls, path: str | Path) -> "Target":
        """A target from a JSON or TOML file (``.toml``: a ``[target]`` or
        ``[plate]`` table, or the fields at the top level)."""
        return cls.from_dict(read_target_file(path))

    @classmethod
    def from_spec(cls, spec: "Target | Mapping | str | Path | Any | None" = None) -> "Target":
        """A target from: a :class:`Target` (itself); None or ``"default"``
        (the paper's plate); a dict (:meth:`from_dict`); a JSON or TOML file
        (:meth:`load`); a JSON string; ``"key=value,..."``; or any object
        with the fields (others take their defaults; e.g. a renderer's plate
        description, whose ``hole_radius_mm`` is a property)."""
        if spec is None or isinstance(spec, cls):
            return cls() if spec is None else spec
        if isinstance(spec, Mapping):
            return cls.from_dict(spec)
        if not isinstance(spec, (str, Path)):
            names = [f.name for f in fields(cls)]
            if not all(hasattr(spec, f) for f in ("rows", "cols", "hole_radius_mm")):
                raise InvalidInputError(f"cannot read a target from {type(spec).__name__}: it has no rows, cols, "
                                        "hole_radius_mm")
            return cls(**{f: getattr(spec, f) for f in names if hasattr(spec, f)})
        text = str(spec).strip()
        if text in ("", "default"):
            return cls()
        if text.startswith("{"):
            return cls.from_dict(_json_spec(text))
        path = Path(text)
        if path.suffix.lower() in (".json", ".toml") or path.is_file():
            return cls.load(path)
        try:
            pairs = dict(item.split("=", 1) for item in text.split(","))
        except ValueError as exc:
            raise InvalidInputError(f"cannot read target spec {text!r}: want a JSON or TOML file or key=value,...") \
                from exc
        return cls.from_dict({k.strip(): v.strip() if k.strip() in ("polarity", "kind") else _number(k, v)
                              for k, v in pairs.items()})


def _number(key: str, value: str) -> float:
    try:
        return float(value)
    except ValueError as exc:
        raise InvalidInputError(f"{key.strip()} must be a number, got {value.strip()!r}") from exc


def _json_spec(text: str) -> dict:
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"cannot read target spec {text!r}: {exc}") from exc


# --------------------------------------------------------------------------- any layout of circles
#: Fields of one circle of a ``kind = "circles"`` target.
CIRCLE_FIELDS = ("id", "x_mm", "y_mm", "radius_mm")


@dataclass(frozen=True)
class TargetCircle:
    """One circle of a :class:`CircleTarget`: its ``id`` (an integer or a
    name), its centre ``(x_mm, y_mm)`` on the front face and ``radius_mm``."""

    id: int | str
    x_mm: float
    y_mm: float
    radius_mm: float

    def __post_init__(self) -> None:
        if isinstance(self.id, bool) or not isinstance(self.id, (int, str)) or self.id == "":
            raise InvalidInputError(f"a circle's id must be an integer or a non-empty name, got {self.id!r}")
        for name in ("x_mm", "y_mm"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidInputError(f"circle {self.id!r}: {name} must be a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        object.__setattr__(self, "radius_mm", positive_scalar(self.radius_mm, f"circle {self.id!r}: radius_mm"))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TargetCircle":
        if not isinstance(d, Mapping):
            raise InvalidInputError(f"a circle must be a table of {list(CIRCLE_FIELDS)}, got {type(d).__name__}")
        _unknown(d, CIRCLE_FIELDS, "circle")
        missing = [f for f in CIRCLE_FIELDS if f not in d]
        if missing:
            raise InvalidInputError(f"a circle needs {list(CIRCLE_FIELDS)}; {dict(d)} has no {missing}")
        return cls(**d)


@dataclass(frozen=True)
class CircleTarget:
    """Circles at any positions on a target's front face (``kind = "circles"``):
    ``circles`` (:class:`TargetCircle`, each with its own id, centre and
    radius), in a plate ``thickness_mm`` thick (0: printed or thin, the front
    rim only), imaged ``polarity`` ``"bright"`` or ``"dark"``. The circles
    must not overlap and their ids must be unique. In a target file they are
    a ``[[target.circle]]`` array of tables (or a ``circles`` list).

    Raises :class:`estimate.InvalidInputError`, naming the field, for a bad
    one.
    """

    circles: tuple[TargetCircle, ...]
    thickness_mm: float = 0.0
    polarity: str = "bright"

    #: The target file's ``kind`` of this class.
    kind: ClassVar[str] = "circles"

    def __post_init__(self) -> None:
        try:
            circles = tuple(c if isinstance(c, TargetCircle) else TargetCircle.from_dict(c) for c in self.circles)
        except TypeError as exc:
            raise InvalidInputError(f"circles must be a sequence of circles, got {self.circles!r}") from exc
        if not circles:
            raise InvalidInputError("a circles target needs at least one circle")
        ids = [c.id for c in circles]
        dup = sorted({str(i) for i in ids if ids.count(i) > 1})
        if dup:
            raise InvalidInputError(f"circle ids must be unique; repeated: {dup}")
        if len({type(i) for i in ids}) > 1:
            raise InvalidInputError("circle ids must be all integers or all names")
        object.__setattr__(self, "circles", circles)
        object.__setattr__(self, "thickness_mm", nonnegative_scalar(self.thickness_mm, "thickness_mm"))
        _check_polarity(self.polarity)
        xy = np.array([[c.x_mm, c.y_mm] for c in circles])
        r = np.array([c.radius_mm for c in circles])
        gap = np.linalg.norm(xy[:, None] - xy[None], axis=2) - (r[:, None] + r[None])
        np.fill_diagonal(gap, np.inf)
        if np.any(gap <= 0):
            i, j = np.unravel_index(int(np.argmin(gap)), gap.shape)
            raise InvalidInputError(f"circles {ids[i]!r} and {ids[j]!r} overlap")

    @property
    def labels(self) -> list:
        """Every circle's id, in the file's order."""
        return [c.id for c in self.circles]

    @property
    def n_holes(self) -> int:
        return len(self.circles)

    def contains(self, label) -> bool:
        """True when ``label`` is the id of one of the circles."""
        return any(label == c.id and type(label) is type(c.id) for c in self.circles)

    def circle(self, label) -> TargetCircle:
        """The circle with id ``label``."""
        for c in self.circles:
            if c.id == label and type(label) is type(c.id):
                return c
        raise InvalidInputError(f"no circle with id {label!r}; ids: {self.labels}")

    def hole_centers(self, labels=None) -> np.ndarray:
        """Centres (N, 3) in the target frame (mm) of the circles ``labels``
        (all, in order, by default)."""
        cs = self.circles if labels is None else [self.circle(k) for k in labels]
        return np.array([[c.x_mm, c.y_mm, 0.0] for c in cs]).reshape(-1, 3)

    def radius_of(self, label) -> float:
        """The radius (mm) of circle ``label``."""
        return self.circle(label).radius_mm

    def hole_radii(self, labels=None) -> np.ndarray:
        cs = self.circles if labels is None else [self.circle(k) for k in labels]
        return np.array([c.radius_mm for c in cs])

    @property
    def layout_center_mm(self) -> np.ndarray:
        """The centroid of the circles' centres (3,), target frame, mm."""
        return self.hole_centers().mean(axis=0)

    def to_dict(self) -> dict[str, Any]:
        """The target as a plain JSON-able dict (``circle``: one table per circle)."""
        return {"kind": self.kind, "thickness_mm": self.thickness_mm, "polarity": self.polarity,
                "circle": [asdict(c) for c in self.circles]}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "CircleTarget":
        """A circles target from a dict (or its ``"target"`` table) with
        ``kind = "circles"``, ``circle`` (or ``circles``): a list of tables of
        :data:`CIRCLE_FIELDS`, and optionally ``thickness_mm`` and ``polarity``."""
        d = target_table(d)
        if _kind_of(d, cls.kind) != cls.kind:
            raise InvalidInputError(f"a {d.get('kind')!r} target is not a {cls.__name__}")
        _unknown(d, ("kind", "circle", "circles", "thickness_mm", "polarity"), "circles target")
        if "circle" in d and "circles" in d:
            raise InvalidInputError("give the circles as circle or circles, not both")
        circles = d.get("circle", d.get("circles"))
        if not isinstance(circles, (list, tuple)):
            raise InvalidInputError("a circles target needs its circles: [[target.circle]] tables with "
                                    f"{list(CIRCLE_FIELDS)}")
        return cls(tuple(TargetCircle.from_dict(c) for c in circles), d.get("thickness_mm", 0.0),
                   d.get("polarity", "bright"))

    @classmethod
    def load(cls, path: str | Path) -> "CircleTarget":
        """A circles target from a JSON or TOML file."""
        return cls.from_dict(read_target_file(path))


@dataclass(frozen=True)
class SphereTarget:
    """One ball of a target: its ``id``, ``radius_mm`` and optionally an
    approximate centre (camera frame, mm) that tells it from the others."""

    id: str
    radius_mm: float
    approx_center_mm: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", str(self.id))
        object.__setattr__(self, "radius_mm", positive_scalar(self.radius_mm, "radius_mm"))
        c = self.approx_center_mm
        if c is not None:
            try:
                c = tuple(float(x) for x in c)
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(f"approx_center_mm must be three numbers, got {c!r}") from exc
            if len(c) != 3 or not all(math.isfinite(x) for x in c) or c[2] <= 0:
                raise InvalidInputError(f"approx_center_mm must be three finite numbers with z > 0 (in front of "
                                        f"the camera), got {self.approx_center_mm!r}")
            object.__setattr__(self, "approx_center_mm", c)

    @classmethod
    def from_spec(cls, spec: "SphereTarget | Mapping[str, Any] | float", index: int = 0) -> "SphereTarget":
        """A target ball from itself, a dict (``id``, ``radius_mm``[,
        ``approx_center_mm``]) or a bare radius (id ``sphere{index}``)."""
        if isinstance(spec, cls):
            return spec
        if isinstance(spec, Mapping):
            unknown = sorted(set(spec) - {"id", "radius_mm", "approx_center_mm"})
            if unknown:
                raise InvalidInputError(f"unknown field {unknown[0]!r} of a sphere target; known: id, radius_mm, "
                                        "approx_center_mm")
            if "radius_mm" not in spec:
                raise InvalidInputError("a sphere target needs radius_mm")
            return cls(spec.get("id", f"sphere{index}"), spec["radius_mm"], spec.get("approx_center_mm"))
        return cls(f"sphere{index}", spec)


@dataclass(frozen=True)
class SphereSet:
    """Balls in front of the camera (``kind = "spheres"``): each a
    :class:`SphereTarget` (``id``, ``radius_mm``, optionally
    ``approx_center_mm`` in the camera frame, which tells the balls apart;
    without it they are matched left to right in the image), imaged with
    ``polarity`` ``"dark"`` (silhouettes against a back light), ``"bright"``
    (lit balls on a dark field) or None (decided from the image,
    :func:`estimate.image_polarity`).

    A target file::

        [target]
        kind = "spheres"
        [[target.sphere]]
        id = "A"
        radius_mm = 20.0
    """

    spheres: tuple[SphereTarget, ...]
    polarity: str | None = None
    #: The target file's ``kind`` of this class.
    kind: ClassVar[str] = "spheres"
    #: Balls have no plate: what the chain's other kinds call thickness.
    thickness_mm: ClassVar[float] = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.spheres, (str, bytes, Mapping)) or not hasattr(self.spheres, "__iter__"):
            raise InvalidInputError(f"spheres must be a sequence of spheres, got {type(self.spheres).__name__}")
        balls = tuple(SphereTarget.from_spec(b, i) for i, b in enumerate(self.spheres))
        if not balls:
            raise InvalidInputError("a spheres target needs at least one sphere")
        ids = [b.id for b in balls]
        if len(set(ids)) != len(ids):
            raise InvalidInputError(f"sphere ids must be unique, got {ids}")
        object.__setattr__(self, "spheres", balls)
        if self.polarity is not None:
            _check_polarity(self.polarity)

    @property
    def labels(self) -> list[str]:
        return [b.id for b in self.spheres]

    @property
    def n_holes(self) -> int:
        """The number of balls (the name the chain's other kinds share)."""
        return len(self.spheres)

    def contains(self, label) -> bool:
        return label in self.labels

    def to_dict(self) -> dict[str, Any]:
        """The target as a plain JSON-able dict (``sphere``: one table per ball)."""
        balls = [{k: v for k, v in asdict(b).items() if v is not None} for b in self.spheres]
        return {"kind": self.kind, "polarity": self.polarity, "sphere": balls}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "SphereSet":
        """A spheres target from a dict (or its ``"target"`` table) with
        ``kind = "spheres"``, ``sphere`` (or ``spheres``): a list of tables of
        ``id``, ``radius_mm`` and optionally ``approx_center_mm``, and
        optionally ``polarity``."""
        d = target_table(d)
        if _kind_of(d, cls.kind) != cls.kind:
            raise InvalidInputError(f"a {d.get('kind')!r} target is not a {cls.__name__}")
        _unknown(d, ("kind", "sphere", "spheres", "polarity"), "spheres target")
        if "sphere" in d and "spheres" in d:
            raise InvalidInputError("give the balls as sphere or spheres, not both")
        balls = d.get("sphere", d.get("spheres"))
        if not isinstance(balls, (list, tuple)) or not all(isinstance(b, Mapping) for b in balls):
            raise InvalidInputError("a spheres target needs its balls: [[target.sphere]] tables with id, radius_mm "
                                    "(and optionally approx_center_mm)")
        return cls(tuple(SphereTarget.from_spec(b, i) for i, b in enumerate(balls)), d.get("polarity"))

    @classmethod
    def load(cls, path: str | Path) -> "SphereSet":
        """A spheres target from a JSON or TOML file."""
        return cls.from_dict(read_target_file(path))


#: The kinds a target file may name (``[target] kind = ...``) and the class of
#: each. A kind is added here with a class that has ``from_dict``; the
#: measuring chain reads the fields listed in the module docstring.
TARGET_KINDS: dict[str, type] = {"grid": Target, "circles": CircleTarget, "spheres": SphereSet}


def read_target(spec: Any = None):
    """The target ``spec`` describes, of its ``kind`` (:data:`TARGET_KINDS`;
    ``"grid"`` where it names none): a target of any kind (itself), a dict,
    a JSON or TOML file, a JSON string, or what :meth:`Target.from_spec`
    reads (None, ``"default"``, ``"key=value,..."``, a renderer's plate).

    Raises :class:`estimate.InvalidInputError` for an unknown kind or field,
    an unreadable file, or a bad value (naming it).
    """
    if isinstance(spec, tuple(TARGET_KINDS.values())):
        return spec
    d = None
    if isinstance(spec, Mapping):
        d = spec
    elif isinstance(spec, (str, Path)):
        text = str(spec).strip()
        if text.startswith("{"):
            d = _json_spec(text)
        elif Path(text).suffix.lower() in (".json", ".toml") or (text and Path(text).is_file()):
            d = read_target_file(text)
    if d is None:
        return Target.from_spec(spec)
    return TARGET_KINDS[_kind_of(target_table(d))].from_dict(d)


#: The measuring chain's former name of :class:`Target`.
PlateModel = Target

__all__ = ["Target", "PlateModel", "CircleTarget", "TargetCircle", "SphereSet", "SphereTarget", "TARGET_KINDS", "POLARITIES", "CIRCLE_FIELDS",
           "read_target", "read_target_file", "target_table"]
