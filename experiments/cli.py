"""The ``circlepose`` command line (typer). Each command imports its
implementation when it runs, so ``circlepose --help`` never loads Mitsuba,
the solver or Dask."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import List, Optional

import typer

from .errors import ExperimentError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="circlepose: 3-D pose of circles and spheres from their images (Safaee-Rad et al., 1992), "
                       "checked on synthetic renders with exact ground truth.")


def _fail(exc: Exception) -> None:
    typer.echo(f"circlepose: error: {exc}", err=True)
    raise typer.Exit(2)


@app.command("paper")
def paper_command(out: Path = typer.Option(Path("out/paper"), "--out", help="output folder"),
          job: Optional[List[str]] = typer.Option(None, "--job", help="run only these jobs (default: all)")) -> None:
    """Regenerate the paper's results (what `make paper` runs): Section V-A (the simulated
    experiments), Section V-B (the rendered plate: calibration, Tables I and II, figures) and, after it,
    balls and two views on rendered images (job rendered_beyond)."""
    from .paper import run_paper  # lazy: keeps `circlepose --help` fast (solver, calib, Mitsuba)

    try:
        results = run_paper(out, job)
    except ExperimentError as exc:
        _fail(exc)
    for r in results:
        typer.echo(f"{r.title}: {r.summary}")
    _print_section_va(out)
    typer.echo(f"report: {out / 'report.md'}")
    if not all(r.ok for r in results):
        raise typer.Exit(1)


def _print_section_va(out: Path) -> None:
    path = out / "section_va.json"
    if not path.exists():
        return
    rows = json.loads(path.read_text())["comparisons"]
    typer.echo(f"{'exp':6} {'quantity':44} {'paper':>14} {'from conic':>14} {'from set-up':>14}  status")
    for r in rows:
        d = r["decimals"]
        fp = "" if r["from_printed"] is None else f"{r['from_printed']:.{d}f}"
        fs = "" if r["from_setup"] is None else f"{r['from_setup']:.{d}f}"
        typer.echo(f"{r['experiment']:6} {r['quantity'][:44]:44} {r['printed']:>14.{d}f} {fp:>14} {fs:>14}  "
                   f"{r['status']}")


@app.command("budget")
def budget_command(config: Optional[Path] = typer.Argument(None, help="TOML configuration (default: embedded)"),
           quick: bool = typer.Option(False, "--quick", help="3 values per sweep, few trials"),
           out: Path = typer.Option(Path("out/budget"), "--out", help="output folder (and trial store)"),
           scheduler: str = typer.Option("local", "--scheduler",
                                         help="'local' (LocalCluster on all cores), 'sync' (in process), "
                                              "or the address of an existing Dask scheduler")) -> None:
    """A GUM-style error budget: one-factor sweeps and a combined run (resumable)."""
    from .budget import run_budget  # lazy: keeps `circlepose --help` fast (Dask, solver, Mitsuba)

    try:
        run_budget(config, out, quick=quick, scheduler=scheduler, progress=True)
    except ExperimentError as exc:
        _fail(exc)
    typer.echo(f"budget: {out / 'budget.md'} and {out / 'budget.csv'}")


@app.command("render")
def render_command(scene: Optional[Path] = typer.Argument(None, help="scene file (default: the default scene)"),
           out: Path = typer.Option(..., "--out", help="output folder"),
           spp: int = typer.Option(64, "--spp", min=1, help="samples per pixel"),
           seed: int = typer.Option(0, "--seed")) -> None:
    """Render a scene to OUT (image, radiance, truth sidecar)."""
    try:
        import render  # lazy: keeps `circlepose --help` fast (Mitsuba)

        fn = getattr(render, "render_to_dir")
    except (ImportError, AttributeError) as exc:
        _fail(ExperimentError(f"the renderer has no render_to_dir yet ({exc})"))
    fn(scene, out, spp=spp, seed=seed, progress=True)
    typer.echo(f"rendered to {out}")


@app.command("calibrate")
def calibrate_command(images: List[Path] = typer.Argument(..., help="rendered views (folders or sidecar JSON files)"),
              plate: Path = typer.Option(..., "--plate", help="plate description (JSON/TOML)"),
              out: Path = typer.Option(Path("calib.json"), "--out", help="calibration file to write")) -> None:
    """Calibrate the camera from plate views and write the calibration."""
    from .calibrate_cmd import run_calibrate  # lazy: keeps `circlepose --help` fast (calib, solver)

    try:
        path = run_calibrate(images, plate, out)
    except ExperimentError as exc:
        _fail(exc)
    typer.echo(f"calibration: {path}")


def main() -> None:
    """Entry point of the ``circlepose`` console script."""
    app(prog_name="circlepose")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
