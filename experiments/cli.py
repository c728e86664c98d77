"""The ``circlepose`` command line (typer). Each command imports its
implementation when it runs, so ``circlepose --help`` never loads Mitsuba,
the solver or Dask.

Errors: every error of the project's packages (their hierarchies
``ExperimentError``, ``EstimateError``, ``CalibError``, ``RenderError``,
``UncertaintyError``) and every ``OSError`` on a user's path ends the
command with one line on stderr, ``circlepose: error: <what>``, and exit
status 2; ``circlepose --debug <command>`` shows the traceback instead. Any
other exception is a bug of circlepose and keeps its traceback.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import List, Optional

import typer


app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="circlepose: 3-D pose of circles and spheres from their images (Safaee-Rad et al., 1992), "
                       "checked on synthetic renders with exact ground truth.")


#: The packages whose errors are the user's (a bad file, a bad value), not bugs.
PROJECT_PACKAGES = ("experiments", "estimate", "calib", "render", "uncertainty")
_DEBUG = {"on": False}


def is_user_error(exc: BaseException) -> bool:
    """True for an error the user can act on: one of the project's typed
    errors, or an ``OSError`` (a missing file, a read-only folder, a full disk)."""
    if isinstance(exc, OSError):
        return True
    return any(isinstance(exc, Exception) and cls.__module__.split(".")[0] in PROJECT_PACKAGES
               for cls in type(exc).__mro__ if cls.__name__.endswith("Error"))


def error_line(exc: BaseException) -> str:
    """The one line a user error prints: its message, and the file it names."""
    if isinstance(exc, OSError) and exc.filename is not None:
        what = f"{exc.strerror or exc} ({exc.filename})"
    else:
        what = str(exc) or type(exc).__name__
    return "circlepose: error: " + " ".join(what.split())


@app.callback()
def _root(debug: bool = typer.Option(False, "--debug", help="show the traceback of an error")) -> None:
    _DEBUG["on"] = debug


@app.command("paper")
def paper_command(out: Path = typer.Option(Path("out/paper"), "--out", help="output folder"),
          job: Optional[List[str]] = typer.Option(None, "--job", help="run only these jobs (default: all)")) -> None:
    """Regenerate the paper's results (what `make paper` runs): Section V-A (the simulated
    experiments), Section V-B (the rendered plate: calibration, Tables I and II, figures) and, after it,
    balls and two views on rendered images (job rendered_beyond)."""
    from .paper import run_paper  # lazy: keeps `circlepose --help` fast (solver, calib, Mitsuba)

    results = run_paper(out, job)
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

    run_budget(config, out, quick=quick, scheduler=scheduler, progress=True)
    typer.echo(f"budget: {out / 'budget.md'} and {out / 'budget.csv'}")


@app.command("render")
def render_command(scene: Optional[Path] = typer.Argument(None, help="scene file (default: the default scene)"),
           out: Path = typer.Option(..., "--out", help="output folder"),
           spp: int = typer.Option(64, "--spp", min=1, help="samples per pixel"),
           seed: int = typer.Option(0, "--seed")) -> None:
    """Render a scene to OUT (image, radiance, truth sidecar)."""
    import render  # lazy: keeps `circlepose --help` fast (Mitsuba)

    render.render_to_dir(scene, out, spp=spp, seed=seed, progress=True)
    typer.echo(f"rendered to {out}")


@app.command("calibrate")
def calibrate_command(images: List[Path] = typer.Argument(..., help="views of the plate: image files (8- or 16-bit "
                                                                   "PNG/TIFF, .npy), frame folders or their truth.json"),
              plate: Path = typer.Option(..., "--plate", help="plate description (a TOML or JSON \\[target] table)"),
              out: Path = typer.Option(Path("calib.json"), "--out", help="calibration file to write (and its .yaml)"),
              model: str = typer.Option("k1k2", "--model", help="distortion model: k1, k1k2, k1k2k3, k1k2p1p2, "
                                                               "full; +skew frees the skew"),
              x_axis: Optional[str] = typer.Option(None, "--x-axis", metavar="DU,DV",
                                                   help="rough image direction of the plate's +x in every view "
                                                        "(default: the labelling nearest +u)")) -> None:
    """Calibrate the camera from plate views and write the calibration."""
    from .calibrate_cmd import run_calibrate  # lazy: keeps `circlepose --help` fast (calib, solver)
    from .measure.command import parse_vector

    path = run_calibrate(images, plate, out, model=model, x_axis_px=parse_vector(x_axis, 2, "--x-axis"))
    typer.echo(f"calibration: {path}")


@app.command("measure")
def measure_command(
        images: List[Path] = typer.Argument(..., help="images to measure: 8- or 16-bit PNG/TIFF, float TIFF, .npy"),
        calib_file: Path = typer.Option(..., "--calib", help="calibration: the JSON of `circlepose calibrate` or an "
                                                             "OpenCV YAML (camera_matrix, distortion_coefficients, "
                                                             "optional covariance)"),
        target: Path = typer.Option(..., "--target", help="target file (TOML or JSON, a \\[target] table: kind = "
                                                          "\"grid\" or \"circles\")"),
        out: Path = typer.Option(Path("out/measure"), "--out", help="output folder"),
        overlay: bool = typer.Option(True, "--overlay/--no-overlay", help="write <stem>_overlay.png"),
        posterior: bool = typer.Option(False, "--posterior", help="also each pose's emcee posterior (thin plates)"),
        x_axis: Optional[str] = typer.Option(None, "--x-axis", metavar="DU,DV",
                                             help="rough image direction of the target's +x (default 1,0)"),
        prior_normal: Optional[str] = typer.Option(None, "--prior-normal", metavar="NX,NY,NZ",
                                                   help="prior plate normal (camera frame, towards the camera) "
                                                        "for --posterior's branch weights"),
        prior_sd_deg: Optional[float] = typer.Option(None, "--prior-sd-deg", help="its angular sd (deg)")) -> None:
    """Measure each hole's 3-D pose with its uncertainty (edge noise, calibration, edge offset) in your own
    images: OUT/<stem>.json, OUT/<stem>.csv and OUT/<stem>_overlay.png per image."""
    from .measure import run_measure  # lazy: keeps `circlepose --help` fast (solver, calib)

    paths = run_measure(images, calib_file, target, out, overlay=overlay, posterior=posterior, x_axis=x_axis,
                        prior_normal=prior_normal, prior_sd_deg=prior_sd_deg, echo=typer.echo)
    typer.echo(f"measure: {len(paths)} files in {out}")


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``circlepose`` console script: runs the command and
    turns a user error into one line on stderr and exit status 2."""
    try:
        app(args=argv, prog_name="circlepose", standalone_mode=False)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        typer.echo("circlepose: interrupted", err=True)
        sys.exit(130)
    except typer.TyperException as exc:  # a bad command, option or argument: its message and usage
        exc.show()
        sys.exit(getattr(exc, "exit_code", 2))
    except Exception as exc:
        if _DEBUG["on"] or not is_user_error(exc):
            raise
        typer.echo(error_line(exc), err=True)
        sys.exit(2)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
