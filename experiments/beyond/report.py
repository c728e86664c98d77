"""The section's files: the balls' table, the two-view table, the figure of
the radius error against h, and the summary for the paper's report."""

from __future__ import annotations

from pathlib import Path

import matplotlib.ticker
import numpy as np

from ..writers import markdown_table, new_figure, save_figure, write_csv, write_json, write_markdown
from .job import BeyondResult

#: The floors of the issue, checked on the section's numbers (the benches check them on the full grid).
RATIO_FLOOR = 1.5
PAPER_SCALE_MEDIAN_MM = 0.1
#: A radius whose relative RMS error is above this is not usable.
USABLE_REL_ERROR = 0.01

SPHERE_COLUMNS = [("radius_mm", "r (mm)"), ("distance_mm", "distance (mm)"), ("lighting", "lighting"),
                  ("outline_radius_px", "outline (px)"), ("n", "n"), ("median_error_mm", "median error (mm)"),
                  ("rms_error_mm", "RMS error (mm)"), ("rms_crb_mm", "RMS CRB (mm)"), ("ratio", "RMS / CRB"),
                  ("closed_form_median_error_mm", "closed form median (mm)"),
                  ("gradient_median_error_mm", "step edges median (mm)"), ("opencv_median_error_mm", "OpenCV median (mm)")]
TWO_VIEW_COLUMNS = [("thickness_mm", "plate (mm)"), ("h_fraction", "h / d"), ("h_mm", "h (mm)"), ("n_holes", "holes"),
                    ("rms_error_mm", "RMS radius error (mm)"), ("rms_crb_mm", "RMS CRB (mm)"), ("ratio", "RMS / CRB"),
                    ("mean_error_mm", "mean error (mm)"), ("closed_form_rms_error_mm", "closed form RMS (mm)"),
                    ("closed_form_mean_radius_mm", "closed form mean radius (mm)"), ("weak", "weak"),
                    ("branches_agree", "branches agree"), ("no_root", "no root"), ("ambiguous", "ambiguous")]


def _two_view_cells(row: dict) -> dict:
    return {**row, "weak": row["flags"]["weak"], "branches_agree": row["flags"]["branches_agree"],
            "no_root": row["failures"]["NoAcceptableSolutionError"],
            "ambiguous": row["failures"]["AmbiguousSolutionError"]}


def usable_limit(rows: list[dict], thickness_mm: float) -> float | None:
    """The smallest ``h / d`` from which up every row of that plate has a
    relative RMS radius error under :data:`USABLE_REL_ERROR` and no failure
    (None when even the largest has not)."""
    mine = sorted((r for r in rows if r["thickness_mm"] == thickness_mm), key=lambda r: r["h_fraction"])
    limit = None
    for r in reversed(mine):
        ok = r.get("rel_rms_error", np.inf) <= USABLE_REL_ERROR and not any(r["failures"].values())
        if not ok:
            break
        limit = r["h_fraction"]
    return limit


def _table(rows, columns):
    return [[row.get(k) for k, _ in columns] for row in rows]


def figure_radius_vs_h(rows: list[dict], path: Path) -> Path:
    """The refined radius's RMS error (markers) and its RMS bound (lines), and
    the closed form's RMS error (dashed), against h / distance, per plate."""
    fig, ax = new_figure(figsize=(6.4, 4.4))
    for thickness, color in zip(sorted({r["thickness_mm"] for r in rows}), ("tab:blue", "tab:red", "tab:green")):
        mine = sorted((r for r in rows if r["thickness_mm"] == thickness and "rms_error_mm" in r),
                      key=lambda r: r["h_fraction"])
        if not mine:
            continue
        x = 100 * np.array([r["h_fraction"] for r in mine])
        label = "thin plate" if thickness == 0 else f"{thickness:g} mm plate"
        ax.loglog(x, [r["rms_error_mm"] for r in mine], "o", color=color, label=f"{label}: two-frame fit, RMS error")
        ax.loglog(x, [r["rms_crb_mm"] for r in mine], "-", color=color, lw=1, label=f"{label}: Cramer-Rao bound")
        ax.loglog(x, [r["closed_form_rms_error_mm"] for r in mine], "--", color=color, lw=1,
                  label=f"{label}: closed form (eq. 48), RMS error")
    ax.axhline(USABLE_REL_ERROR * 12.5, color="gray", lw=0.8, ls=":", label="1 % of the radius")
    ax.set_xlabel("h / distance (%)")
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))  # 2, 5, 20, not 2x10^0
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_ylabel("radius error (mm)")
    ax.set_title("Holes of unknown radius from two views along the optical axis (rendered)", fontsize=9)
    ax.legend(fontsize=6.5, loc="best")
    ax.grid(True, which="both", lw=0.3)
    return save_figure(fig, path)


def write_beyond(result: BeyondResult, out: Path) -> tuple[list[tuple[str, str]], dict]:
    """Tables (Markdown, CSV), the JSON of every row and the figure; the files
    (relative to ``out``) with captions, and the data."""
    out = Path(out)
    files = []
    sph = _table(result.spheres, SPHERE_COLUMNS)
    tv_rows = [_two_view_cells(r) for r in result.two_views]
    tv = _table(tv_rows, TWO_VIEW_COLUMNS)
    md = ["# Beyond the paper's numerical examples, on rendered images", "",
          "## Balls from their outlines (Section IV)", "",
          markdown_table([c for _, c in SPHERE_COLUMNS], sph, digits=4),
          "## Holes of unknown radius from two views along the optical axis (Section III-B-2)", "",
          markdown_table([c for _, c in TWO_VIEW_COLUMNS], tv, digits=4)]
    limits = {t: usable_limit(result.two_views, t) for t in sorted({r["thickness_mm"] for r in result.two_views})}
    md += [f"- usable from h / d = {v:g} on the {t:g} mm plate (relative RMS radius error under "
           f"{100 * USABLE_REL_ERROR:g} %, no failure)" if v is not None else
           f"- not usable on the {t:g} mm plate at any h / d of the grid" for t, v in limits.items()]
    write_markdown(out / "beyond.md", "\n".join(md) + "\n")
    files.append(("beyond.md", "balls and two-view tables (Markdown)"))
    write_csv(out / "beyond_spheres.csv", [k for k, _ in SPHERE_COLUMNS], sph)
    files.append(("beyond_spheres.csv", "ball centre error against the truth and the Cramer-Rao bound, per radius, "
                                        "distance and lighting"))
    write_csv(out / "beyond_two_views.csv", [k for k, _ in TWO_VIEW_COLUMNS], tv)
    files.append(("beyond_two_views.csv", "two-view radius error against the truth and the bound, per plate and h"))
    data = {"config": result.config.to_dict(), "spheres": result.spheres, "two_views": result.two_views,
            "usable_h_fraction": {str(k): v for k, v in limits.items()}, "timings_s": result.timings_s}
    write_json(out / "beyond.json", data)
    files.append(("beyond.json", "every row, the configuration and the timings"))
    figure_radius_vs_h(result.two_views, out / "beyond_radius_vs_h.png")
    files.append(("beyond_radius_vs_h.png", "two-view radius error against h / distance, with the bound"))
    return files, data


def summary_markdown(result: BeyondResult, data: dict) -> tuple[str, bool]:
    """The report's summary of the section and whether it ran through (every
    geometry measured)."""
    sph = result.spheres
    worst = max((r["ratio"] for r in sph), default=float("nan"))
    paper = [r for r in sph if r["radius_mm"] == 20.0 and r["distance_mm"] == 500.0]
    tv = [r for r in result.two_views if "ratio" in r]
    worst_tv = max((r["ratio"] for r in tv), default=float("nan"))
    thick = [r for r in tv if r["thickness_mm"] > 0]
    parts = [f"Balls: {len(sph)} geometries, centre RMS / CRB at most {worst:.2f}"]
    if paper:
        parts.append("median centre error at r = 20 mm, 500 mm: "
                     + ", ".join(f"{r['median_error_mm']:.3f} mm ({r['lighting']})" for r in paper))
    parts.append(f"two views: {len(tv)} geometries, radius RMS / CRB at most {worst_tv:.2f}")
    if thick:
        parts.append("the thick plate's two-frame fit returns the rims' radius; the closed form on the aperture "
                     f"returns {np.mean([r['closed_form_mean_radius_mm'] for r in thick]):.3f} mm for 12.5 mm")
    lim = data["usable_h_fraction"]
    parts.append("usable from h / d = " + ", ".join(f"{v} ({k} mm plate)" for k, v in lim.items()))
    ok = all(np.isfinite(r["ratio"]) for r in sph) and len(tv) == len(result.two_views)
    return "; ".join(parts) + ".", ok


__all__ = ["write_beyond", "summary_markdown", "usable_limit", "figure_radius_vs_h", "RATIO_FLOOR",
           "PAPER_SCALE_MEDIAN_MM", "USABLE_REL_ERROR"]
