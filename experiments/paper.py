"""``circlepose paper``: regenerate the paper's results as a list of jobs.

Each job writes its own tables and figures under the output folder and
returns a :class:`JobResult`; :func:`run_paper` then writes
``report.md`` linking every file, with each job's set-up and the software
versions, and ``config.json`` / ``versions.json`` beside them. The jobs
(:data:`JOBS`): Section V-A (:mod:`experiments.section_va`) and Section V-B
(:mod:`experiments.section_vb`: rendered plate, calibration, Tables I and II),
and after it the rendered balls and two views beyond the paper's numerical
examples (:mod:`experiments.beyond`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import time
from typing import Callable

from .beyond import BeyondConfig, run_beyond, scaled_camera, summary_markdown as beyond_summary, write_beyond
from .errors import ExperimentError
from .section_va import recompute_section_va, write_section_va
from .section_vb import SectionVBConfig, SectionVBResult, run_section_vb, summary_markdown, write_section_vb
from .versions import software_versions
from .writers import versions_markdown, write_json, write_markdown


@dataclass(frozen=True)
class JobResult:
    """What a job produced: a title, a short Markdown summary, its set-up
    (a dict written into the report), and the files (relative to the output
    folder) it wrote, with a caption each."""

    title: str
    summary: str
    setup: dict
    files: list[tuple[str, str]] = field(default_factory=list)
    ok: bool = True


Job = Callable[[Path], JobResult]


def section_va_job(out: Path) -> JobResult:
    """Section V-A: the three simulated experiments beside the printed values."""
    rows = recompute_section_va()
    files = write_section_va(rows, out)
    counts = {s: sum(r.status == s for r in rows) for s in ("match", "typo", "MISMATCH")}
    summary = (f"{len(rows)} printed values recomputed: {counts['match']} match, {counts['typo']} are the paper's "
               f"typos (computed value = the consistent one), {counts['MISMATCH']} mismatch.")
    setup = {"V-A-1": "T_w of the paper, circle x^2 + y^2 = 16 at z_w = 0, e = 1",
             "V-A-2": "V-A-1's camera moved by +20 along its z axis, radius unknown",
             "V-A-3": "sphere (20, 25, 30), r = 5, e = 3"}
    return JobResult("Section V-A: simulated experiments", summary, setup,
                     [(f.name, caption) for f, caption in files], ok=counts["MISMATCH"] == 0)


def section_vb_job(out: Path, config: SectionVBConfig | None = None) -> JobResult:
    """Section V-B re-created in simulation: calibration, Tables I and II, figures."""
    cfg = config or SectionVBConfig()
    t0 = time.perf_counter()
    result = run_section_vb(out / "section_vb", cfg)
    files, data = write_section_vb(result, out)
    result.timings_s["total_s"] = time.perf_counter() - t0
    summary, ok = summary_markdown(result, data)
    return JobResult("Section V-B: calibration and Tables I, II on a rendered plate", summary,
                     setup_section_vb(result), files, ok=ok)


def setup_section_vb(result: SectionVBResult) -> dict:
    """The set-up of the Section V-B job, as the report lists it."""
    s, c = result.scene, result.config
    cam = s.camera
    return {
        "plate": f"{s.plate.cols} x {s.plate.rows} through-holes of {s.plate.hole_diameter_mm} mm at "
                 f"{s.plate.pitch_x_mm} mm pitch, {s.plate.thickness_mm} mm thick, back-lit",
        "inclination": f"plate normal at (alpha, beta, gamma) = {tuple(c.reference_deg)} deg to the camera axes, "
                       f"hole grid centre on the axis at 864 mm",
        "camera": f"{cam.width} x {cam.height} px, fx = {cam.fx:g}, fy = {cam.fy:g}, cx = {cam.cx:g}, cy = {cam.cy:g} px, "
                  f"distortion {tuple(cam.distortion)}, pinhole (f_number {cam.f_number:g})",
        "sensor": f"EMVA 1288 preset {s.sensor.preset}: {s.sensor.bits}-bit, QE {s.sensor.quantum_efficiency:g}, "
                  f"dark noise {s.sensor.dark_noise_e:g} e-, full well {s.sensor.saturation_capacity_e:g} e-, "
                  f"PRNU {s.sensor.prnu:g}, DSNU {s.sensor.dsnu_e:g} e-",
        "render": f"Mitsuba 3 ({result.frame.variant}), {c.spp} spp (tilt sweep {c.tilt_spp} spp), seed {c.seed}",
        "calibration": f"calib.calibrate, model {c.calib_model}, one plate pose at stage offsets {list(c.stage_offsets_mm)} mm",
        "measuring chain": f"estimate.measure, {c.detector} edges, two-rim thick-plate fit",
        "tilt sweep": f"{list(c.tilts_deg)} deg about the camera's x axis",
        "world frame": "plate frame at stage 0, shifted so the circle centres are at z = 10 mm",
    }


def rendered_beyond_job(out: Path, config: BeyondConfig | None = None) -> JobResult:
    """After Section V-B, on rendered images beyond the paper's numerical
    examples: balls from their outlines (IV) and holes of unknown radius from
    two views along the optical axis (III-B-2), against truth and bound."""
    cfg = config or BeyondConfig()
    t0 = time.perf_counter()
    result = run_beyond(out / "beyond", cfg)
    files, data = write_beyond(result, out)
    result.timings_s["total_s"] = time.perf_counter() - t0
    data["timings_s"] = result.timings_s
    summary, ok = beyond_summary(result, data)
    c = scaled_camera(cfg)
    cam = f"{c.width} x {c.height} px, fx = fy = {c.fx:g} px, distortion {tuple(c.distortion)}, pinhole"
    setup = {
        "balls": f"radii {list(cfg.sphere_radii_mm)} mm at {list(cfg.sphere_distances_mm)} mm, off-axis, "
                 f"{' and '.join(cfg.lightings)} (render.sphere_scene), {cfg.sphere_trials} sensor draws each",
        "two views": f"{cfg.plate_cols} x {cfg.plate_rows} holes of 25 mm, plates {list(cfg.thicknesses_mm)} mm, "
                     f"tilt {cfg.tilt_deg:g} deg at {cfg.distance_mm:g} mm, the camera moved by h = "
                     f"{[round(100 * f, 2) for f in cfg.h_fractions]} % of the distance along its axis, stage sd "
                     f"{cfg.sigma_h_mm:g} mm",
        "camera": cam, "sensor": f"EMVA 1288 preset {cfg.sensor}",
        "render": f"Mitsuba 3, {cfg.spp} spp, radiance rendered once per geometry, sensor noise drawn per trial",
        "chains": "estimate.measure_spheres (limb edges, 3-parameter outline fit); estimate.measure_two_views "
                  "(gradient edges, the acceptable-root rule, the two-frame fit; both rims on a thick plate)",
        "time": f"{result.timings_s['total_s']:.1f} s",
    }
    return JobResult("On rendered images, beyond the paper's numerical examples: balls and two views", summary,
                     setup, files, ok=ok)


#: The jobs of ``circlepose paper``, in order.
JOBS: list[tuple[str, Job]] = [("section_va", section_va_job), ("section_vb", section_vb_job),
                               ("rendered_beyond", rendered_beyond_job)]


def run_paper(out: Path | str = "out/paper", jobs: list[str] | None = None) -> list[JobResult]:
    """Run the paper's jobs (all, or those named) and write ``report.md``."""
    known = [name for name, _ in JOBS]
    unknown = [j for j in (jobs or []) if j not in known]
    if unknown:  # refused before any work
        raise ExperimentError(f"unknown job {', '.join(map(repr, unknown))}; the jobs are {', '.join(known)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    chosen = [(n, j) for n, j in JOBS if jobs is None or n in jobs]
    results = [(name, job(out)) for name, job in chosen]
    versions = software_versions()
    write_json(out / "versions.json", versions)
    write_json(out / "config.json", {"jobs": [n for n, _ in chosen], "setup": {n: r.setup for n, r in results}})
    write_markdown(out / "report.md", report_markdown(results, versions))
    return [r for _, r in results]


def report_markdown(results: list[tuple[str, JobResult]], versions: dict) -> str:
    """The paper report: one section per job with its summary, set-up and
    links to its files, then the software versions."""
    parts = ["# circlepose: the paper's results regenerated", "",
             "Safaee-Rad, Tchoukanov, Smith, Benhabib, \"Three-dimensional location estimation of circular "
             "features for machine vision\", IEEE T-RA 8(5), 1992.", ""]
    for name, r in results:
        parts += [f"## {r.title}", "", r.summary, "", "Set-up:", ""]
        parts += [f"- {k}: {v}" for k, v in r.setup.items()]
        parts += ["", "Files:", ""]
        parts += [f"- [{f}]({f}): {caption}" for f, caption in r.files]
        parts.append("")
    parts += ["## Software", "", versions_markdown(versions),
              "Configuration: [config.json](config.json); versions: [versions.json](versions.json).", ""]
    return "\n".join(parts)

