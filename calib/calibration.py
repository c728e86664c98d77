"""The result of a calibration: camera, distortion, view poses and their
uncertainty, and its files.

Conventions (``docs/conventions.md``): K maps normalised coordinates to
pixels, ``dist_coeffs`` are OpenCV's (k1, k2, p1, p2, k3), each view's pose is
world(plate)-to-camera ``X_cam = R(rvec) X_plate + tvec`` (mm).

Files: JSON (complete, human-readable: :func:`save_json`, :func:`load_json`)
and OpenCV FileStorage YAML (:func:`save_opencv_yaml`, :func:`load_opencv_yaml`).
The YAML holds what OpenCV tools read (``camera_matrix``,
``distortion_coefficients``, ``image_width``, ``image_height``, the per-view
``extrinsic_parameters`` as rows (rvec, tvec), ``avg_reprojection_error``),
as OpenCV's own ``calibration.cpp`` sample writes them, plus
``calibration_model``, ``calibration_method``, ``residual_sigma_px`` and the
parameters' ``covariance`` with their names (``covariance_parameters``); read
it with ``cv2.FileStorage(path, cv2.FILE_STORAGE_READ).getNode("camera_matrix").mat()``.
:meth:`Calibration.load` reads either (by content), a YAML written by
OpenCV's tools too (without a covariance: ``has_covariance`` is False, the
intrinsics are then taken as exact by whoever propagates them), and
validates what it reads (:func:`validated_calibration`): finite values of the right
shapes, a valid K, known keys, a symmetric positive semi-definite
covariance that matches its names; any failure is an
:class:`calib.InvalidCalibInputError` naming the file and the field.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

import estimate

from .errors import InvalidCalibInputError

FORMAT = "circlepose.calibration/1"


@dataclass(frozen=True)
class LeftOutView:
    """An image :func:`calib.calibrate_images` could not use: its name and why
    (e.g. its holes could not be identified on the plate's grid)."""

    name: str
    reason: str


@dataclass
class Calibration:
    """A calibrated camera.

    Attributes
    ----------
    K : (3, 3) intrinsics, pixels.
    dist_coeffs : (5,) OpenCV's (k1, k2, p1, p2, k3).
    image_size : (width, height), pixels.
    rvecs, tvecs : (V, 3) each view's pose (Rodrigues, mm).
    model : the camera model's name (``calib.model``).
    method : ``"conics"`` (the bundle over conics), ``"centres"`` (corrected
        ellipse centres) or ``"opencv"`` (ellipse centres, uncorrected).
    parameter_names : names of the estimated parameters, in ``covariance``'s
        order: the free camera parameters then ``r{g}x, r{g}y, r{g}z,
        t{g}x, t{g}y, t{g}z`` per pose group g.
    covariance : (n, n) their first-order covariance (``calib.covariance``).
    per_view_rms_px : (V,) RMS residual of each view, pixels.
    rms_px : RMS residual of all points, pixels.
    view_names, view_groups : per view.
    residual_sigma_px : ``s``, the ratio of the residuals to their modelled
        noise (``sqrt(chi^2 / (m - n))``); the covariance is scaled by its
        square (``calib.covariance``).
    info : free-form notes (solver report, initial value, plate, per-view
        identification).
    left_out : the images that were not used, each with its reason
        (:class:`LeftOutView`); empty for a calibration from edge views.
    """

    K: np.ndarray
    dist_coeffs: np.ndarray
    image_size: tuple[int, int]
    rvecs: np.ndarray
    tvecs: np.ndarray
    model: str
    method: str
    parameter_names: list[str]
    covariance: np.ndarray
    per_view_rms_px: np.ndarray
    rms_px: float
    view_names: list[str] = field(default_factory=list)
    view_groups: list[int] = field(default_factory=list)
    residual_sigma_px: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)
    left_out: list[LeftOutView] = field(default_factory=list)

    # -- views ---------------------------------------------------------------
    @property
    def std(self) -> dict[str, float]:
        """Standard deviation of every estimated parameter, by name."""
        return dict(zip(self.parameter_names, np.sqrt(np.diag(self.covariance)).tolist()))

    @property
    def camera(self) -> estimate.Camera:
        """The calibrated camera as :class:`estimate.Camera` (K, distortion,
        image size), for :func:`estimate.measure`."""
        return estimate.Camera(self.K, self.dist_coeffs, self.image_size)

    # the camera's own accessors (estimate.Camera), not a second copy
    fx = property(lambda self: self.camera.fx, doc="K[0, 0] (px)")
    fy = property(lambda self: self.camera.fy, doc="K[1, 1] (px)")
    cx = property(lambda self: self.camera.cx, doc="K[0, 2] (px)")
    cy = property(lambda self: self.camera.cy, doc="K[1, 2] (px)")

    @property
    def camera_values(self) -> dict[str, float]:
        """fx, fy, cx, cy, skew, k1, k2, p1, p2, k3 by name."""
        cam = self.camera
        out = {"fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy, "skew": cam.skew}
        out.update({n: float(v) for n, v in zip(("k1", "k2", "p1", "p2", "k3"), cam.dist_coeffs)})
        return out

    def residual_table(self) -> str:
        """A per-view table of RMS residuals (pixels), plain text, then the
        images left out with their reasons."""
        lines = [f"{'view':<24} {'group':>5} {'RMS px':>9}"]
        for name, g, r in zip(self.view_names, self.view_groups, self.per_view_rms_px):
            lines.append(f"{name:<24} {g:>5d} {r:>9.4f}")
        lines.append(f"{'all':<24} {'':>5} {self.rms_px:>9.4f}")
        for v in self.left_out:
            lines.append(f"{v.name:<24} left out: {v.reason}")
        return "\n".join(lines)

    # -- files ---------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write JSON (see :func:`save_json`)."""
        save_json(self, path)

    @property
    def has_covariance(self) -> bool:
        """True when the calibration carries its parameters' covariance."""
        return np.asarray(self.covariance).size > 0 and len(self.parameter_names) > 0

    @classmethod
    def load(cls, path: str | Path) -> "Calibration":
        """Read a calibration file: the JSON of :meth:`save`, or an OpenCV
        FileStorage YAML (:func:`load_opencv_yaml`), told apart by content;
        validated (:func:`validated_calibration`)."""
        return load_calibration(path)

    def save_opencv_yaml(self, path: str | Path) -> None:
        """Write an OpenCV FileStorage YAML (see :func:`save_opencv_yaml`)."""
        save_opencv_yaml(self, path)


# -- files ---------------------------------------------------------------------
#: Keys of a JSON calibration file (:func:`save_json` writes them all).
JSON_KEYS = ("format", "model", "method", "image_size", "camera_matrix", "distortion_coefficients",
             "distortion_order", "std", "views", "rms_px", "residual_sigma_px", "parameter_names", "covariance",
             "info", "left_out_views")
#: Keys of a view in a JSON calibration file.
JSON_VIEW_KEYS = ("name", "group", "rvec", "tvec_mm", "rms_px")
#: Top-level keys of an OpenCV FileStorage calibration: what OpenCV's
#: ``calibration.cpp`` sample and :func:`save_opencv_yaml` write.
YAML_KEYS = ("calibration_time", "nr_of_frames", "nframes", "image_width", "image_height", "board_width",
             "board_height", "square_size", "aspectRatio", "fix_aspect_ratio", "flags", "flagValue",
             "fisheye_model", "camera_matrix", "distortion_coefficients", "avg_reprojection_error",
             "per_view_reprojection_errors", "extrinsic_parameters", "image_points", "grid_points",
             "calibration_model", "calibration_method", "residual_sigma_px", "covariance", "covariance_parameters")
#: The camera parameters a covariance may name, in OpenCV's order of
#: ``stdDeviationsIntrinsics`` (skew last: OpenCV has none); a YAML
#: covariance without names covers the first n of them.
CAMERA_PARAMETERS = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "skew")
#: Relative tolerance of the covariance's symmetry and of its eigenvalues' sign.
COVARIANCE_RTOL = 1e-9


def _given(x) -> float | None:
    """A statistic as JSON: its value, or null where it is not given (NaN:
    e.g. a calibration read from an OpenCV file without it), never NaN."""
    x = float(x)
    return x if np.isfinite(x) else None


def _to_jsonable(cal: Calibration) -> dict:
    return {
        "format": FORMAT,
        "model": cal.model,
        "method": cal.method,
        "image_size": [int(x) for x in cal.image_size],
        "camera_matrix": np.asarray(cal.K).tolist(),
        "distortion_coefficients": np.asarray(cal.dist_coeffs).tolist(),
        "distortion_order": ["k1", "k2", "p1", "p2", "k3"],
        "std": cal.std,
        "views": [
            {"name": n, "group": int(g), "rvec": np.asarray(r).tolist(), "tvec_mm": np.asarray(t).tolist(),
             "rms_px": _given(e)}
            for n, g, r, t, e in zip(cal.view_names, cal.view_groups, cal.rvecs, cal.tvecs, cal.per_view_rms_px)
        ],
        "rms_px": _given(cal.rms_px),
        "residual_sigma_px": _given(cal.residual_sigma_px),
        "parameter_names": list(cal.parameter_names),
        "covariance": np.asarray(cal.covariance).tolist(),
        "info": cal.info,
        "left_out_views": [{"name": v.name, "reason": v.reason} for v in cal.left_out],
    }


def save_json(cal: Calibration, path: str | Path) -> None:
    """Write the whole calibration as JSON (floats round-trip exactly)."""
    Path(path).write_text(json.dumps(_to_jsonable(cal), indent=1, default=_json_default))


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


class _Reader:
    """Names the file and the field in every error of a calibration file."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def fail(self, field: str, what: str) -> InvalidCalibInputError:
        return InvalidCalibInputError(f"{self.path}: {field}: {what}")

    def array(self, value, field: str, shape=None) -> np.ndarray:
        try:
            a = np.array(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise self.fail(field, f"must be numbers, got {value!r}"[:200]) from exc
        if shape is not None and (a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape))):
            raise self.fail(field, f"must have shape {tuple('n' if s is None else s for s in shape)}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise self.fail(field, "holds NaN or infinite values")
        return a

    def number(self, value, field: str, finite: bool = True) -> float:
        if value is None and not finite:  # a statistic the file does not give (written as null)
            return float("nan")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (finite and not np.isfinite(value)):
            raise self.fail(field, f"must be a {'finite ' if finite else ''}number, got {value!r}")
        return float(value)

    def unknown(self, keys, known, where: str = "") -> None:
        extra = sorted(set(keys) - set(known))
        if extra:
            raise self.fail(where or "keys", f"unknown {extra}; known: {sorted(known)}")


def _dist5(r: _Reader, d: np.ndarray, field: str) -> np.ndarray:
    d = d.ravel()
    if d.size < 4:
        raise r.fail(field, f"needs at least (k1, k2, p1, p2), got {d.size} values")
    if d.size > 5 and np.any(d[5:] != 0):
        raise r.fail(field, f"{d.size} coefficients with k4.. non-zero: only OpenCV's (k1, k2, p1, p2, k3) "
                            "model is supported")
    return np.concatenate([d[:5], np.zeros(5 - min(d.size, 5))])


def _image_size(r: _Reader, w, h) -> tuple[int, int]:
    size = []
    for v, name in ((w, "image_width"), (h, "image_height")):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not float(v).is_integer() or v < 1:
            raise r.fail(name, f"must be a positive whole number of pixels, got {v!r}")
        size.append(int(v))
    return tuple(size)


def _pose_name(name: str) -> bool:
    return len(name) >= 3 and name[0] in "rt" and name[-1] in "xyz" and name[1:-1].isdigit()


def validated_calibration(cal: Calibration, path: str | Path = "calibration") -> Calibration:
    """``cal`` after the checks of a calibration read from ``path``: a valid K
    (:class:`estimate.Camera`'s checks: finite, upper triangular, K[2, 2] = 1,
    fx, fy > 0), five finite distortion coefficients, a positive image size,
    (V, 3) poses, and a covariance (n, n) for its n known, distinct
    parameter names (camera parameters, ``r{g}x..t{g}z`` poses) that is
    finite, symmetric and positive semi-definite (to :data:`COVARIANCE_RTOL`),
    or empty with no names. Raises :class:`InvalidCalibInputError`."""
    r = _Reader(path)
    try:
        estimate.Camera(cal.K, cal.dist_coeffs, cal.image_size)
    except estimate.InvalidInputError as exc:
        raise r.fail("camera", str(exc)) from exc
    for name in ("rvecs", "tvecs"):
        r.array(getattr(cal, name), name, (None, 3))
    names = list(cal.parameter_names)
    cov = r.array(cal.covariance, "covariance")
    if cov.size == 0 and not names:
        return cal
    bad = [n for n in names if n not in CAMERA_PARAMETERS and not _pose_name(n)]
    if bad or len(set(names)) != len(names):
        raise r.fail("parameter names", f"unknown or repeated {bad or names}; known: {list(CAMERA_PARAMETERS)} and "
                                        "r{g}x..t{g}z")
    if cov.shape != (len(names), len(names)):
        raise r.fail("covariance", f"must be {len(names)} x {len(names)} for its {len(names)} parameters, got "
                                   f"{cov.shape}")
    scale = max(float(np.max(np.abs(np.diag(cov)))), np.finfo(float).tiny)
    if np.max(np.abs(cov - cov.T)) > COVARIANCE_RTOL * scale:
        raise r.fail("covariance", "is not symmetric")
    if np.linalg.eigvalsh(0.5 * (cov + cov.T))[0] < -COVARIANCE_RTOL * scale:
        raise r.fail("covariance", "is not positive semi-definite")
    return cal


def _read_json(r: _Reader) -> dict:
    try:
        d = json.loads(r.path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise r.fail("JSON", f"cannot be read: {exc}") from exc
    if not isinstance(d, dict):
        raise r.fail("JSON", f"must be an object, got {type(d).__name__}")
    return d


def _left_out(r: _Reader, views) -> list[LeftOutView]:
    if not isinstance(views, list) or not all(isinstance(v, dict) and set(v) == {"name", "reason"} for v in views):
        raise r.fail("left_out_views", "must be a list of {name, reason} objects")
    return [LeftOutView(str(v["name"]), str(v["reason"])) for v in views]


def load_json(path: str | Path) -> Calibration:
    """Read a calibration written by :func:`save_json`, validated
    (:func:`validated_calibration`; unknown keys refused; files without
    ``left_out_views``, written before it existed, read as none left out).

    Raises :class:`InvalidCalibInputError` for a file of another format, a
    missing or malformed field, or a bad value, naming it.
    """
    r = _Reader(path)
    d = _read_json(r)
    if d.get("format") != FORMAT:
        raise InvalidCalibInputError(f"{path}: not a {FORMAT} file (format = {d.get('format')!r})")
    r.unknown(d, JSON_KEYS)
    missing = [k for k in JSON_KEYS if k not in d and k not in ("std", "distortion_order", "info", "left_out_views")]
    if missing:
        raise r.fail("keys", f"missing {missing}")
    views = d["views"]
    if not isinstance(views, list) or not all(isinstance(v, dict) for v in views):
        raise r.fail("views", "must be a list of objects")
    for i, v in enumerate(views):
        r.unknown(v, JSON_VIEW_KEYS, f"views[{i}]")
        if set(JSON_VIEW_KEYS) - set(v):
            raise r.fail(f"views[{i}]", f"missing {sorted(set(JSON_VIEW_KEYS) - set(v))}")
    size = d["image_size"]
    if not isinstance(size, list) or len(size) != 2:
        raise r.fail("image_size", f"must be [width, height], got {size!r}")
    names = d["parameter_names"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise r.fail("parameter_names", "must be a list of names")
    cov = r.array(d["covariance"], "covariance")
    cal = Calibration(
        K=r.array(d["camera_matrix"], "camera_matrix", (3, 3)),
        dist_coeffs=_dist5(r, r.array(d["distortion_coefficients"], "distortion_coefficients"),
                           "distortion_coefficients"),
        image_size=_image_size(r, *size),
        rvecs=r.array([v["rvec"] for v in views], "views.rvec").reshape(-1, 3),
        tvecs=r.array([v["tvec_mm"] for v in views], "views.tvec_mm").reshape(-1, 3),
        model=str(d["model"]),
        method=str(d["method"]),
        parameter_names=list(names),
        covariance=cov.reshape(len(names), len(names)) if cov.size == len(names) ** 2 else cov,
        per_view_rms_px=np.array([r.number(v["rms_px"], "views.rms_px", finite=False) for v in views]),
        rms_px=r.number(d["rms_px"], "rms_px", finite=False),
        view_names=[str(v["name"]) for v in views],
        view_groups=[int(r.number(v["group"], "views.group")) for v in views],
        residual_sigma_px=r.number(d["residual_sigma_px"], "residual_sigma_px", finite=False),
        info=d.get("info", {}),
        left_out=_left_out(r, d.get("left_out_views", [])),
    )
    return validated_calibration(cal, path)


def save_opencv_yaml(cal: Calibration, path: str | Path) -> None:
    """Write an OpenCV FileStorage YAML with ``camera_matrix`` (3x3) and
    ``distortion_coefficients`` (5x1), image size, per-view extrinsics, the
    model, method and residual scale, and the covariance with its parameter
    names (module docstring)."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    if not fs.isOpened():
        raise InvalidCalibInputError(f"cannot open {path} for writing")
    try:
        fs.write("calibration_model", cal.model)
        fs.write("calibration_method", cal.method)
        fs.write("image_width", int(cal.image_size[0]))
        fs.write("image_height", int(cal.image_size[1]))
        fs.write("camera_matrix", np.asarray(cal.K, dtype=np.float64))
        fs.write("distortion_coefficients", np.asarray(cal.dist_coeffs, dtype=np.float64).reshape(5, 1))
        if len(cal.rvecs):
            fs.write("extrinsic_parameters", np.hstack([cal.rvecs, cal.tvecs]).astype(np.float64))
            fs.write("per_view_reprojection_errors", np.asarray(cal.per_view_rms_px, dtype=np.float64).reshape(-1, 1))
        fs.write("avg_reprojection_error", float(cal.rms_px))
        fs.write("residual_sigma_px", float(cal.residual_sigma_px))
        if cal.has_covariance:
            fs.write("covariance", np.asarray(cal.covariance, dtype=np.float64))
            fs.startWriteStruct("covariance_parameters", cv2.FILE_NODE_SEQ)
            for name in cal.parameter_names:
                fs.write("", str(name))
            fs.endWriteStruct()
    finally:
        fs.release()


def _yaml_node(fs, r: _Reader, key: str, kind: str):
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        return None
    if kind == "mat":
        m = node.mat()
        if m is None:
            raise r.fail(key, "must be an opencv-matrix")
        return r.array(m, key)
    if kind == "real":
        if not (node.isReal() or node.isInt()):
            raise r.fail(key, "must be a number")
        return float(node.real())
    if kind == "string":
        return node.string() if node.isString() else None
    if kind == "names":
        if not node.isSeq() or not all(node.at(i).isString() for i in range(node.size())):
            raise r.fail(key, "must be a sequence of parameter names")
        return [node.at(i).string() for i in range(node.size())]
    raise ValueError(kind)


def load_opencv_yaml(path: str | Path) -> Calibration:
    """Read an OpenCV FileStorage calibration (YAML or XML): ``camera_matrix``
    and ``distortion_coefficients`` (required), ``image_width`` and
    ``image_height``, ``extrinsic_parameters``, the reprojection errors and,
    when present, ``covariance`` (n, n) over ``covariance_parameters``
    (default: the first n of :data:`CAMERA_PARAMETERS`). Unknown top-level
    keys are refused; the result is :func:`validated_calibration`."""
    r = _Reader(path)
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # OpenCV's parser raises SystemError on some malformed files
        raise r.fail("OpenCV FileStorage", f"cannot be read: {str(exc).strip().splitlines()[-1]}") from exc
    if not fs.isOpened():
        raise r.fail("OpenCV FileStorage", "cannot be opened")
    try:
        r.unknown(fs.root().keys(), YAML_KEYS)
        K = _yaml_node(fs, r, "camera_matrix", "mat")
        dist = _yaml_node(fs, r, "distortion_coefficients", "mat")
        if K is None or dist is None:
            raise r.fail("keys", "an OpenCV calibration needs camera_matrix and distortion_coefficients")
        if K.shape != (3, 3):
            raise r.fail("camera_matrix", f"must be 3 x 3, got {K.shape}")
        w, h = _yaml_node(fs, r, "image_width", "real"), _yaml_node(fs, r, "image_height", "real")
        if (w is None) != (h is None):
            raise r.fail("image size", "give both image_width and image_height")
        ext = _yaml_node(fs, r, "extrinsic_parameters", "mat")
        ext = np.zeros((0, 6)) if ext is None else ext.reshape(-1, 6) if ext.size % 6 == 0 else None
        if ext is None:
            raise r.fail("extrinsic_parameters", "must be rows of (rvec, tvec)")
        per_view = _yaml_node(fs, r, "per_view_reprojection_errors", "mat")
        per_view = np.full(len(ext), np.nan) if per_view is None else per_view.ravel()
        if len(per_view) != len(ext):
            raise r.fail("per_view_reprojection_errors", f"{len(per_view)} values for {len(ext)} views")
        cov = _yaml_node(fs, r, "covariance", "mat")
        names = _yaml_node(fs, r, "covariance_parameters", "names")
        if cov is None:
            if names:
                raise r.fail("covariance_parameters", "given without a covariance")
            cov, names = np.zeros((0, 0)), []
        elif names is None:
            if cov.shape[0] > len(CAMERA_PARAMETERS):
                raise r.fail("covariance", f"{cov.shape[0]} parameters without covariance_parameters naming them")
            names = list(CAMERA_PARAMETERS[: cov.shape[0]])
        rms = _yaml_node(fs, r, "avg_reprojection_error", "real")
        sigma = _yaml_node(fs, r, "residual_sigma_px", "real")
        cal = Calibration(
            K=K, dist_coeffs=_dist5(r, dist, "distortion_coefficients"),
            image_size=None if w is None else _image_size(r, w, h),
            rvecs=ext[:, :3].copy(), tvecs=ext[:, 3:].copy(),
            model=_yaml_node(fs, r, "calibration_model", "string") or "opencv",
            method=_yaml_node(fs, r, "calibration_method", "string") or "opencv",
            parameter_names=list(names), covariance=cov, per_view_rms_px=per_view,
            rms_px=float("nan") if rms is None else rms,
            view_names=[f"view{i}" for i in range(len(ext))], view_groups=list(range(len(ext))),
            residual_sigma_px=float("nan") if sigma is None else sigma,
            info={"source": str(path)},
        )
    finally:
        fs.release()
    return validated_calibration(cal, path)


def load_calibration(path: str | Path) -> Calibration:
    """A calibration from its file (:meth:`Calibration.load`): the JSON of
    :func:`save_json` when the file starts with ``{``, else an OpenCV
    FileStorage file (:func:`load_opencv_yaml`). Raises
    :class:`InvalidCalibInputError` for a missing, unreadable or invalid file."""
    p = Path(path)
    if p.is_dir():
        raise InvalidCalibInputError(f"calibration file {p} is a folder, not a file")
    if not p.is_file():
        raise InvalidCalibInputError(f"calibration file {p} does not exist")
    try:
        with p.open("rb") as fh:
            head = fh.read(64).lstrip()
    except OSError as exc:
        raise InvalidCalibInputError(f"{p}: cannot be read: {exc}") from exc
    if head.startswith(b"{"):
        return load_json(p)
    if head.startswith((b"%YAML", b"<?xml", b"<opencv_storage")) or p.suffix.lower() in (".yaml", ".yml", ".xml"):
        return load_opencv_yaml(p)
    raise InvalidCalibInputError(f"{p}: neither a {FORMAT} JSON file nor an OpenCV FileStorage YAML/XML")


__all__ = ["Calibration", "LeftOutView", "save_json", "load_json", "save_opencv_yaml", "load_opencv_yaml", "load_calibration",
           "validated_calibration", "FORMAT", "CAMERA_PARAMETERS", "JSON_KEYS", "YAML_KEYS"]
