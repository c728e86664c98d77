"""What ``circlepose measure IMAGE... --calib FILE --target FILE`` runs: every
image through :func:`experiments.measure_image` and into its files
(:func:`experiments.measure.write_outputs`). A user error (a missing or
corrupt file, an unknown key, an image of the wrong size, nothing found)
is a :class:`experiments.MeasureInputError`: the command prints it as one
line and exits 2."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

from ..errors import MeasureInputError
from .api import chain_notes, measure_image
from .files import write_outputs
from .inputs import camera_parameters, read_image, read_target
from .result import MeasureResult


def parse_vector(text: str | None, n: int, what: str) -> tuple[float, ...] | None:
    """``"a,b[,c]"`` as n floats (None stays None)."""
    if text is None:
        return None
    try:
        v = tuple(float(x) for x in str(text).split(","))
    except ValueError as exc:
        raise MeasureInputError(f"{what} must be {n} numbers separated by commas, got {text!r}") from exc
    if len(v) != n:
        raise MeasureInputError(f"{what} must be {n} numbers separated by commas, got {text!r}")
    return v


def summary_line(name: str, result: MeasureResult) -> str:
    """One line per image for the terminal."""
    if result.spheres:
        worst = max(float(b.u_center_mm().max()) for b in result.spheres)
        return f"{name}: {len(result.spheres)} ball(s), {len(result.rejected_blobs)} left out, centre +-{worst:.3f} mm"
    used = [h for h in result.holes if h.rejected is None]
    left = sum(1 for h in result.holes if h.rejected) + len(result.rejected_blobs)
    plate = "" if result.plate is None else (f", plate normal +-{result.plate.sigma_normal_deg:.3f} deg, "
                                             f"centre +-{result.plate.center_cov_mm2.diagonal().max() ** 0.5:.2f} mm")
    return f"{name}: {len(used)} pose(s), {left} left out{plate}"


def run_measure(images: Sequence[Path], calib_path: Path, target_path: Path, out: Path, *, overlay: bool = True,
                posterior: bool = False, x_axis: str | None = None, prior_normal: str | None = None,
                prior_sd_deg: float | None = None, echo: Callable[[str], None] = print) -> list[Path]:
    """Measure each image and write its files into ``out``; return the paths."""
    if not images:
        raise MeasureInputError("no image given")
    stems = [Path(p).stem for p in images]
    dup = sorted({s for s in stems if stems.count(s) > 1})
    if dup:
        raise MeasureInputError(f"images with the same name {dup} would write the same files: rename them")
    params = camera_parameters(Path(calib_path))
    target = read_target(Path(target_path))
    axis = parse_vector(x_axis, 2, "--x-axis") or (1.0, 0.0)
    normal = parse_vector(prior_normal, 3, "--prior-normal")
    arrays = [read_image(p) for p in images]  # every image read before any is measured: an error costs nothing
    paths = []
    for p, img in zip(images, arrays):
        try:
            result = measure_image(img, params, target, x_axis_px=axis,
                                   posterior=posterior, prior_normal=normal, prior_sd_deg=prior_sd_deg)
        except MeasureInputError as exc:
            raise MeasureInputError(f"{Path(p).name}: {exc}") from exc
        paths += write_outputs(result, img, target, out, Path(p).stem, overlay=overlay, image_path=Path(p),
                               calibration_path=Path(calib_path), target_path=Path(target_path))
        echo(summary_line(Path(p).name, result))
        for note in chain_notes(result.measurements):  # a fallback is shown, not only written
            echo(f"  note: {note}")
    return paths


__all__ = ["run_measure", "parse_vector", "summary_line"]
