"""``circlepose calibrate``: a thin wrapper over :mod:`calib`'s entry point."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import calib

from .errors import ExperimentError, MissingComponentError

#: Names tried, in order, for calib's command-line entry point.
ENTRY_POINTS = ("calibrate_files", "run_cli", "calibrate_cli")


def run_calibrate(images: Sequence[Path], plate: Path, out: Path, model: str = "k1k2",
                  x_axis_px: tuple[float, float] | None = None) -> Path:
    """Calibrate from ``images`` of ``plate`` and write ``out`` (calib prints
    per image its residual or why it was left out); raises
    :class:`MissingComponentError` while :mod:`calib` has no entry point, and
    :class:`ExperimentError` with calib's reason (e.g. each left-out image's)
    where the calibration fails."""
    for name in ENTRY_POINTS:
        fn = getattr(calib, name, None)
        if fn is not None:
            try:
                result = fn([Path(p) for p in images], Path(plate), Path(out), model=model, x_axis_px=x_axis_px)
            except calib.CalibError as exc:
                raise ExperimentError(f"calibration failed: {exc}") from exc
            return Path(result) if result is not None else Path(out)
    raise MissingComponentError(
        "calib has no command-line entry point yet (looked for calib."
        + ", calib.".join(ENTRY_POINTS) + "); calibrate through the Python API (calib.calibrate(views, plate))")
