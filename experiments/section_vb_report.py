"""Tables I and II, the figures and the claims of Section V-B, written to disk.

Every number here is computed from a :class:`experiments.section_vb.SectionVBResult`
except the paper's printed values (``PAPER_TABLE1``, ``PAPER_TABLE2``), which
are quoted beside ours as such.

Standard uncertainties of the averages (GUM, JCGM 100:2008): the random part
(edge noise, render and sensor noise, which differ from hole to hole) is
evaluated both by propagation (the two-rim fits' covariances) and as Type A
from the scatter of the six circles (``s / sqrt(6)``); the larger is used. The
calibration is common to all six circles and to the reference, so its part is
propagated with the full covariance of the calibration (the correlations it
induces between reference and estimates are kept); the two parts add in
quadrature.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .report import markdown_table, new_figure, save_figure, write_csv, write_json, write_markdown
from .section_vb import PAPER_TABLE1, PAPER_TABLE2, SectionVBResult

ANGLES = ("alpha", "beta", "gamma")
#: A normal error above this (deg) is counted as gross (the two-rim fit kept the wrong branch).
GROSS_DEG = 5.0
AXES = ("x", "y", "z")


def _weighted(cov: np.ndarray | None, w: np.ndarray) -> float:
    if cov is None:
        return 0.0
    return float(math.sqrt(max(w @ cov @ w, 0.0)))


def _common(c, w: np.ndarray) -> float:
    """The common (fully correlated) part: calibration and the edge offset (Type B)."""
    return math.hypot(_weighted(c.cov_calib, w), _weighted(c.cov_bias, w))


def _weights(n_out: int, idx_plus, idx_minus, scale_minus: float) -> np.ndarray:
    w = np.zeros(n_out)
    for i in idx_plus:
        w[i] += 1.0
    for i in idx_minus:
        w[i] -= scale_minus
    return w


def table1(r: SectionVBResult) -> dict:
    """Table I: angles per circle, reference (calibration; exact), average, deviations, with u."""
    c = r.circles
    n = len(c.holes)
    u_tot = np.sqrt(np.diag(c.cov))
    rows = []
    circ = np.array([c.values[c.circle_slice(i)][:3] for i in range(n)])
    u_circ = np.array([u_tot[c.circle_slice(i)][:3] for i in range(n)])
    ref, u_ref = c.values[:3], u_tot[:3]
    truth = c.truth[:3]
    avg = circ.mean(axis=0)
    dev, u_dev, u_avg, type_a, dev_truth, u_bias = [], [], [], [], [], []
    for k in range(3):
        idx = [3 + 6 * i + k for i in range(n)]
        w_avg = _weights(len(c.values), [], idx, -1.0 / n)  # +1/n each
        w_dev = _weights(len(c.values), [k], idx, 1.0 / n)  # ref - mean
        s_a = float(np.std(circ[:, k], ddof=1) / math.sqrt(n))
        rand = max(s_a, _weighted(c.cov_edge, w_avg))
        type_a.append(s_a)
        u_avg.append(math.hypot(rand, _common(c, w_avg)))
        u_dev.append(math.hypot(rand, _common(c, w_dev)))
        u_bias.append(_weighted(c.cov_bias, w_dev))
        dev.append(float(ref[k] - avg[k]))
        dev_truth.append(float(truth[k] - avg[k]))
    for i in range(n):
        rows.append({"row": f"Circle {i + 1}", "hole": list(c.holes[i]), "estimate_deg": circ[i].tolist(),
                     "u_deg": u_circ[i].tolist(), "paper_deg": list(PAPER_TABLE1["circles"][i])})
    return {
        "reference_calibration": {"estimate_deg": ref.tolist(), "u_deg": u_ref.tolist(),
                                  "paper_deg": list(PAPER_TABLE1["reference"])},
        "reference_truth_deg": truth.tolist(),
        "circles": rows,
        "average": {"estimate_deg": avg.tolist(), "u_deg": u_avg, "type_a_u_deg": type_a,
                    "paper_deg": list(PAPER_TABLE1["average"])},
        "deviation": {"signed_deg": dev, "abs_deg": [abs(d) for d in dev], "u_deg": u_dev,
                      "u_edge_offset_deg": u_bias,
                      "paper_deg": list(PAPER_TABLE1["deviation"]),
                      "vs_truth_abs_deg": [abs(d) for d in dev_truth]},
        "angle_convention": "angles of the normal pointing into the plate (gamma near 0), as the paper's",
    }


def table2(r: SectionVBResult) -> dict:
    """Table II: world-frame centres, reference and estimated, with u; deviations."""
    c = r.circles
    n = len(c.holes)
    u_tot = np.sqrt(np.diag(c.cov))
    est = np.array([c.values[c.circle_slice(i)][3:] for i in range(n)])
    u_est = np.array([u_tot[c.circle_slice(i)][3:] for i in range(n)])
    ref = np.array([c.truth[c.circle_slice(i)][3:] for i in range(n)])
    err = est - ref
    D = np.abs(err).mean(axis=0)
    u_rms = np.sqrt(np.mean(u_est**2, axis=0))
    mean_err, u_mean, u_bias = [], [], []
    for k in range(3):
        idx = [3 + 6 * i + 3 + k for i in range(n)]
        w = _weights(len(c.values), [], idx, -1.0 / n)
        rand = max(float(np.std(err[:, k], ddof=1) / math.sqrt(n)), _weighted(c.cov_edge, w))
        mean_err.append(float(err[:, k].mean()))
        u_mean.append(math.hypot(rand, _common(c, w)))
        u_bias.append(_weighted(c.cov_bias, w))
    rows = [{"circle": i + 1, "hole": list(c.holes[i]), "reference_mm": ref[i].tolist(), "estimate_mm": est[i].tolist(),
             "u_mm": u_est[i].tolist(), "paper_estimate_mm": list(PAPER_TABLE2["estimated"][i])} for i in range(n)]
    return {"circles": rows,
            "deviation": {"mean_abs_mm": D.tolist(), "u_rms_mm": u_rms.tolist(), "paper_mm": list(PAPER_TABLE2["deviation"]),
                          "mean_signed_mm": mean_err, "u_mean_signed_mm": u_mean,
                          "u_edge_offset_mm": u_bias},
            "world_frame": "plate frame at stage position 0, shifted so that the front face (circle centres) is at z = 10 mm"}


def claims(t1: dict, t2: dict) -> dict:
    """The two facts the issue asks for, computed."""
    d1, u1, p1 = t1["deviation"]["abs_deg"], t1["deviation"]["u_deg"], t1["deviation"]["paper_deg"]
    d2, u2, p2 = t2["deviation"]["mean_abs_mm"], t2["deviation"]["u_rms_mm"], t2["deviation"]["paper_mm"]
    return {
        "orientation_smaller_than_paper": [bool(d < p) for d, p in zip(d1, p1)],
        "position_smaller_than_paper": [bool(d < p) for d, p in zip(d2, p2)],
        "orientation_within_3u": [bool(d <= 3 * u) for d, u in zip(d1, u1)],
        "position_within_3u": [bool(d <= 3 * u) for d, u in zip(d2, u2)],
        "orientation_z": [d / u if u > 0 else float("inf") for d, u in zip(d1, u1)],
        "position_z": [d / u if u > 0 else float("inf") for d, u in zip(d2, u2)],
    }


# --------------------------------------------------------------------------- Markdown and CSV
def _pm(v: float, u: float, d: int = 2) -> str:
    return f"{v:.{d}f} ± {u:.{d}f}"


def table1_markdown(t1: dict) -> str:
    hdr = ["Angles", "α (deg)", "β (deg)", "γ (deg)", "paper α", "paper β", "paper γ"]
    rc = t1["reference_calibration"]
    rows = [["Reference (calibration)"] + [_pm(v, u, 3) for v, u in zip(rc["estimate_deg"], rc["u_deg"])] + rc["paper_deg"],
            ["Reference (exact truth)"] + [f"{v:.3f}" for v in t1["reference_truth_deg"]] + ["", "", ""]]
    for c in t1["circles"]:
        rows.append([f"{c['row']} (hole {tuple(c['hole'])})"] + [_pm(v, u, 3) for v, u in zip(c["estimate_deg"], c["u_deg"])]
                    + c["paper_deg"])
    a = t1["average"]
    rows.append(["Average angles"] + [_pm(v, u, 3) for v, u in zip(a["estimate_deg"], a["u_deg"])] + a["paper_deg"])
    d = t1["deviation"]
    rows.append(["Average deviations |ref − avg|"] + [_pm(v, u, 3) for v, u in zip(d["abs_deg"], d["u_deg"])]
                + d["paper_deg"])
    rows.append(["Average deviations vs exact truth"] + [f"{v:.3f}" for v in d["vs_truth_abs_deg"]] + ["", "", ""])
    return markdown_table(hdr, rows)


def table2_markdown(t2: dict) -> str:
    hdr = ["Circle", "hole"] + [f"{a} {k}" for a in AXES for k in ("ref (mm)", "est (mm)", "paper est")]
    rows = []
    for c in t2["circles"]:
        cells = [c["circle"], str(tuple(c["hole"]))]
        for k in range(3):
            cells += [f"{c['reference_mm'][k]:.2f}", _pm(c["estimate_mm"][k], c["u_mm"][k]), c["paper_estimate_mm"][k]]
        rows.append(cells)
    d = t2["deviation"]
    cells = ["Average deviations mean|ref − est|", ""]
    for k in range(3):
        cells += ["", _pm(d["mean_abs_mm"][k], d["u_rms_mm"][k]), d["paper_mm"][k]]
    rows.append(cells)
    cells = ["Mean signed error (est − ref)", ""]
    for k in range(3):
        cells += ["", _pm(d["mean_signed_mm"][k], d["u_mean_signed_mm"][k], 3), ""]
    rows.append(cells)
    return markdown_table(hdr, rows)


def _table1_csv(t1: dict):
    hdr = ["row", "hole", "alpha_deg", "u_alpha_deg", "beta_deg", "u_beta_deg", "gamma_deg", "u_gamma_deg",
           "paper_alpha_deg", "paper_beta_deg", "paper_gamma_deg"]

    def line(name, hole, est, u, paper):
        out = [name, hole]
        for k in range(3):
            out += [float(est[k]), None if u is None else float(u[k])]
        return out + (list(paper) if paper else [None] * 3)

    rc = t1["reference_calibration"]
    rows = [line("reference_calibration", "", rc["estimate_deg"], rc["u_deg"], rc["paper_deg"]),
            line("reference_truth", "", t1["reference_truth_deg"], None, None)]
    rows += [line(c["row"], f"{c['hole'][0]};{c['hole'][1]}", c["estimate_deg"], c["u_deg"], c["paper_deg"])
             for c in t1["circles"]]
    rows.append(line("average", "", t1["average"]["estimate_deg"], t1["average"]["u_deg"], t1["average"]["paper_deg"]))
    rows.append(line("average_deviation", "", t1["deviation"]["abs_deg"], t1["deviation"]["u_deg"], t1["deviation"]["paper_deg"]))
    return hdr, rows


def _table2_csv(t2: dict):
    hdr = ["circle", "hole"] + [f"{a}_{k}" for a in AXES for k in ("ref_mm", "est_mm", "u_mm", "paper_est_mm")]
    rows = []
    for c in t2["circles"]:
        row = [c["circle"], f"{c['hole'][0]};{c['hole'][1]}"]
        for k in range(3):
            row += [float(c["reference_mm"][k]), float(c["estimate_mm"][k]), float(c["u_mm"][k]), c["paper_estimate_mm"][k]]
        rows.append(row)
    d = t2["deviation"]
    row = ["average_deviation", ""]
    for k in range(3):
        row += [None, float(d["mean_abs_mm"][k]), float(d["u_rms_mm"][k]), d["paper_mm"][k]]
    rows.append(row)
    return hdr, rows


# --------------------------------------------------------------------------- figures
def _rim_pixels(circle, K, dist, n: int = 240) -> np.ndarray:
    from estimate.distortion import distort_pixels
    from estimate.projection import project_points

    nrm = circle.normal
    helper = np.array([1.0, 0.0, 0.0]) if abs(nrm[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(helper, nrm)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(nrm, e1)
    t = np.linspace(0.0, 2 * np.pi, n)
    pts = circle.center + circle.radius * (np.cos(t)[:, None] * e1 + np.sin(t)[:, None] * e2)
    return distort_pixels(project_points(pts, K), K, dist)


def figure_image(r: SectionVBResult, path: Path) -> Path:
    """The stage-0 render with each Table II circle's fitted front rim (solid)
    and back rim (dashed), through the calibrated lens, and its label."""
    img = np.asarray(r.frame.image, float)
    h, w = img.shape
    fig, ax = new_figure(figsize=(8, 8 * h / w))
    ax.imshow(img, cmap="gray", interpolation="nearest", extent=(-0.5, w - 0.5, h - 0.5, -0.5))
    K, dist = np.asarray(r.calibration.K), np.asarray(r.calibration.dist_coeffs)
    for i, (hole, fit) in enumerate(zip(r.circles.holes, r.circles.fits)):
        f = _rim_pixels(fit.front, K, dist)
        b = _rim_pixels(fit.back, K, dist)
        ax.plot(f[:, 0], f[:, 1], "-", color="tab:red", lw=0.8)
        ax.plot(b[:, 0], b[:, 1], "--", color="tab:cyan", lw=0.8)
        u, v = f[:, 0].mean(), f[:, 1].min()
        ax.text(u, v - 3, f"{i + 1} {hole}", color="yellow", ha="center", va="bottom", fontsize=8)
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_title("Section V-B render: Table II circles, fitted front rim (red) and back rim (cyan, dashed)", fontsize=9)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    return save_figure(fig, path)


def tilt_rows(r: SectionVBResult) -> list[dict]:
    out = []
    for p in r.tilts:
        ne, de = np.asarray(p.normal_error_deg), np.asarray(p.depth_error_mm)
        out.append({"tilt_deg": p.tilt_deg, "n_holes": len(ne), "n_failed": p.n_failed,
                    "normal_error_mean_deg": float(ne.mean()), "normal_error_median_deg": float(np.median(ne)),
                    "n_gross": int(np.sum(ne > GROSS_DEG)), "normal_error_rms_deg": float(np.sqrt(np.mean(ne**2))),
                    "u_normal_mean_deg": float(np.mean(p.u_normal_deg)),
                    "depth_error_mean_mm": float(de.mean()), "depth_error_sd_mm": float(de.std(ddof=1)) if len(de) > 1 else 0.0,
                    "u_depth_mean_mm": float(np.mean(p.u_depth_mm))})
    return out


def figure_tilt(r: SectionVBResult, path: Path) -> Path:
    """Normal and depth error against tilt: each hole (dots), the mean over holes
    with the mean reported standard uncertainty as the bar."""
    rows = tilt_rows(r)
    fig, (a1, a2) = new_figure(1, 2, figsize=(11, 4.2))
    for i, p in enumerate(r.tilts):
        lab = "each hole" if i == 0 else None
        a1.plot(np.full(len(p.normal_error_deg), p.tilt_deg), np.maximum(p.normal_error_deg, 1e-4), ".",
                color="0.6", ms=3, label=lab)
        a2.plot(np.full(len(p.depth_error_mm), p.tilt_deg), p.depth_error_mm, ".", color="0.6", ms=3, label=lab)
    t = [x["tilt_deg"] for x in rows]
    a1.errorbar(t, [x["normal_error_median_deg"] for x in rows], yerr=[x["u_normal_mean_deg"] for x in rows],
                fmt="o-", capsize=3, label="median over holes ± mean u (edge noise)")
    a1.axhline(GROSS_DEG, color="tab:red", lw=0.6, ls=":", label=f"gross (> {GROSS_DEG:g} deg: wrong branch)")
    a1.set_yscale("log")
    a2.errorbar(t, [x["depth_error_mean_mm"] for x in rows], yerr=[x["u_depth_mean_mm"] for x in rows], fmt="o-",
                capsize=3, label="mean over holes ± mean u (edge noise)")
    a2.axhline(0.0, color="k", lw=0.5)
    a1.set_xlabel("tilt of the plate normal from the optical axis (deg)")
    a2.set_xlabel("tilt of the plate normal from the optical axis (deg)")
    a1.set_ylabel("normal error (deg, log scale)")
    a2.set_ylabel("depth error z_est − z_true (mm, camera frame)")
    a1.legend(fontsize=7, loc="upper left")
    a2.legend(fontsize=7, loc="upper left")
    fig.suptitle("Error against tilt (calibrated camera; the paper's small-angle discussion, Section V-C)", fontsize=9)
    return save_figure(fig, path)


# --------------------------------------------------------------------------- the job's files
def write_section_vb(r: SectionVBResult, out: Path) -> tuple[list[tuple[str, str]], dict]:
    """Write the tables (Markdown, JSON, CSV), the figures and the result JSON
    under ``out/section_vb``; return (files relative to ``out`` with captions, summary data)."""
    out = Path(out)
    d = out / "section_vb"
    d.mkdir(parents=True, exist_ok=True)
    t1, t2 = table1(r), table2(r)
    cl = claims(t1, t2)
    tr = tilt_rows(r)
    cal = r.calibration
    truth_cam = r.scene.camera
    calib_summary = {
        "method": f"calib.calibrate, model {cal.model}, method {cal.method}: one plate pose at stage offsets "
                  f"{list(r.config.stage_offsets_mm)} mm along its normal (Tsai's mono-view non-coplanar set-up)",
        "estimate": cal.camera_values, "std": cal.std, "rms_px": cal.rms_px,
        "residual_sigma_px": cal.residual_sigma_px,
        # the start value and the solver's report: a result equal to its start is a failed solve
        "initial": {k: (None if isinstance(v, float) and not np.isfinite(v) else v)  # the DLT has no rms: null, not NaN
                    for k, v in (cal.info.get("initial") or {}).items()},
        "solver": cal.info.get("solver"), "nfev": cal.info.get("nfev"),
        "gauss_newton_promise": cal.info.get("gauss_newton_promise"),
        "truth": {"fx": truth_cam.fx, "fy": truth_cam.fy, "cx": truth_cam.cx, "cy": truth_cam.cy,
                  "k1": truth_cam.distortion[0], "k2": truth_cam.distortion[1]},
        "cache": r.calib_info,
    }
    write_markdown(d / "table1.md", "# Table I: orientation angles of the circles' normals\n\n" + table1_markdown(t1))
    write_markdown(d / "table2.md", "# Table II: circle centres in the world frame\n\n" + table2_markdown(t2))
    write_json(d / "table1.json", t1)
    write_json(d / "table2.json", t2)
    write_csv(d / "table1.csv", *_table1_csv(t1))
    write_csv(d / "table2.csv", *_table2_csv(t2))
    write_csv(d / "tilt_sweep.csv", list(tr[0]), [list(x.values()) for x in tr])
    write_json(d / "tilt_sweep.json", {"points": [p.to_dict() for p in r.tilts], "summary": tr})
    write_json(d / "calibration.json", calib_summary)
    write_json(d / "claims.json", cl)
    write_json(d / "timings.json", r.timings_s)
    if r.edge_offset is not None:
        write_json(d / "edge_offset.json", r.edge_offset.to_dict())
    figure_image(r, d / "image_fits.png")
    figure_tilt(r, d / "error_vs_tilt.png")
    files = [("section_vb/table1.md", "Table I (Markdown); also [JSON](section_vb/table1.json), [CSV](section_vb/table1.csv)"),
             ("section_vb/table2.md", "Table II (Markdown); also [JSON](section_vb/table2.json), [CSV](section_vb/table2.csv)"),
             ("section_vb/image_fits.png", "the stage-0 render with the fitted rims and the circle labels"),
             ("section_vb/error_vs_tilt.png", "normal and depth error against tilt"),
             ("section_vb/tilt_sweep.csv", "the tilt sweep's numbers; also [JSON](section_vb/tilt_sweep.json)"),
             ("section_vb/calibration.json", "the calibration: estimate, standard deviations, truth"),
             ("section_vb/claims.json", "the two claims, computed"),
             ("section_vb/timings.json", "wall-clock time of each step (s)")]
    return files, {"table1": t1, "table2": t2, "claims": cl, "tilt": tr, "calibration": calib_summary}


def _yes(flags) -> str:
    return "yes" if all(flags) else "NO (" + ", ".join(n for n, f in zip(("1st", "2nd", "3rd"), flags) if not f) + ")"


def summary_markdown(r: SectionVBResult, data: dict) -> tuple[str, bool]:
    """The job's section of report.md (tables inline, the claims computed) and
    whether both claims hold."""
    t1, t2, cl, cal = data["table1"], data["table2"], data["claims"], data["calibration"]
    d1, u1 = t1["deviation"]["abs_deg"], t1["deviation"]["u_deg"]
    d2, u2 = t2["deviation"]["mean_abs_mm"], t2["deviation"]["u_rms_mm"]
    smaller = cl["orientation_smaller_than_paper"] + cl["position_smaller_than_paper"]
    within = cl["orientation_within_3u"] + cl["position_within_3u"]
    # ``ok`` (the exit status of ``circlepose paper``) says the job ran and wrote its tables; both
    # claims are computed and stated below (and in claims.json), a failed claim is reported, not fatal.
    ok = True
    eo = r.edge_offset
    est, std, tru = cal["estimate"], cal["std"], cal["truth"]
    cal_rows = [[k, f"{est[k]:.5g}", f"{std.get(k, float('nan')):.2g}", f"{tru[k]:.5g}"] for k in tru]
    tm = r.timings_s
    lines = [
        f"Orientation deviations |reference − average| = {d1[0]:.3f} / {d1[1]:.3f} / {d1[2]:.3f} deg "
        f"(paper 0.80 / 0.34 / 0.41); position deviations mean|ref − est| = {d2[0]:.3f} / {d2[1]:.3f} / {d2[2]:.3f} mm "
        f"(paper 0.32 / 0.38 / 1.28).",
        "",
        f"- Smaller than the paper's: orientation {_yes(cl['orientation_smaller_than_paper'])}, "
        f"position {_yes(cl['position_smaller_than_paper'])}.",
        f"- Within 3 reported standard uncertainties of zero: orientation {_yes(cl['orientation_within_3u'])} "
        f"(|d| / u = {', '.join(f'{z:.2f}' for z in cl['orientation_z'])}; u = "
        f"{', '.join(f'{u:.3f}' for u in u1)} deg, the standard uncertainty of reference − average); "
        f"position {_yes(cl['position_within_3u'])} (D / u = {', '.join(f'{z:.2f}' for z in cl['position_z'])}; "
        f"u = {', '.join(f'{u:.3f}' for u in u2)} mm, the RMS of the six circles' standard uncertainties).",
        f"- Claim 1 (smaller than the paper's): {'met' if all(smaller) else 'NOT met'}. "
        f"Claim 2 (within 3 u of zero): {'met' if all(within) else 'NOT met'}. "
        f"Both claims hold: {'yes' if all(smaller) and all(within) else 'NO'}.",
        "" if eo is None else
        f"- The reported u include, as a Type B component, the edge detector's systematic offset left "
        f"uncorrected: mean signed offset of the edge points from the exact rim images (> 0 outward), measured on "
        f"{eo.n_holes} holes of independent renders (tilts {', '.join(f'{t:g}' for t in eo.tilts_deg)} deg, other "
        f"seeds; never the measured frame): front arc {eo.offset_px[0]:+.4f} ± {eo.u_offset_px[0]:.4f} px, back arc "
        f"{eo.offset_px[1]:+.4f} ± {eo.u_offset_px[1]:.4f} px; u_B = sqrt(b² + u(b)²) = "
        f"{eo.u_type_b_px[0]:.4f} / {eo.u_type_b_px[1]:.4f} px per arc, propagated by central differences "
        f"(a common outward shift of each arc's points) and fully correlated across the circles. Its share of u: "
        f"orientation {', '.join(f'{x:.3f}' for x in t1['deviation']['u_edge_offset_deg'])} deg, position mean "
        f"{', '.join(f'{x:.3f}' for x in t2['deviation']['u_edge_offset_mm'])} mm. Not propagated: the same "
        f"offset's effect through the calibration (whose edge points it also moves).",
        "",
        "### Table I", "", table1_markdown(t1),
        "### Table II", "", table2_markdown(t2),
        "### Calibration", "",
        f"{cal['method']}; RMS residual {cal['rms_px']:.4f} px.", "",
        markdown_table(["parameter", "estimate", "standard deviation", "truth"], cal_rows),
        "### Error against tilt", "",
        markdown_table(["tilt (deg)", "holes", f"gross (> {GROSS_DEG:g} deg)", "normal error median (deg)",
                        "normal error mean (deg)", "u normal (deg)", "depth error mean (mm)",
                        "depth error sd (mm)", "u depth (mm)"],
                       [[x["tilt_deg"], x["n_holes"], x["n_gross"], f"{x['normal_error_median_deg']:.3f}",
                         f"{x['normal_error_mean_deg']:.3f}", f"{x['u_normal_mean_deg']:.3f}",
                         f"{x['depth_error_mean_mm']:.3f}", f"{x['depth_error_sd_mm']:.3f}", f"{x['u_depth_mean_mm']:.3f}"]
                        for x in data["tilt"]]),
        "### How the numbers are made", "",
        "- Uncertainties: the edge detector's systematic offset (Type B, above); edge noise through each hole's two-rim thick-plate fit (first order, its own "
        "covariance s²(JᵀJ)⁻¹) and the calibration's full covariance propagated by central differences through "
        "undistortion, fit and world mapping. `uncertainty.linear` / `uncertainty.posterior` model one elliptic rim; "
        "the 6 mm plate's aperture is bounded by two rims, so their model does not hold here and the two-rim "
        "fit's GUM first-order covariance is used instead. For averages the random part is the larger of the "
        "propagated value and the Type A scatter of the six circles (s/√6); the calibration part is common and added in quadrature.",
        "- Tilt sweep: bars are the edge-noise standard uncertainties only (the calibration is common to every tilt).",
        f"- Grid ids mirrored by `estimate.identify_grid` and renumbered here: {r.grid_ids_mirrored}.",
        f"- Wall-clock: render {tm.get('render_s', 0):.1f} s, calibrate {tm.get('calibrate_s', 0):.1f} s, "
        f"measure with uncertainties {tm.get('measure_s', 0):.1f} s, tilt sweep {tm.get('tilt_sweep_s', 0):.1f} s "
        "(frames and the calibration are cached in the output folder; a rerun reads them).",
    ]
    return "\n".join(lines), ok
