"""Section V-B job: the tiny variant end to end, and its set-up against the truth."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from experiments import ExperimentError
from experiments import paper
from experiments import section_vb as vb
from experiments.section_vb.measuring import orient_ids
from experiments.section_vb.outputs import truth_vector


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_vb")
    jobs = [("section_vb", lambda o: paper.section_vb_job(o, vb.SectionVBConfig.quick()))]
    mp = pytest.MonkeyPatch()
    mp.setattr(paper, "JOBS", jobs)
    try:
        (result,) = paper.run_paper(out, ["section_vb"])
    finally:
        mp.undo()
    return out, result


def test_paper_pose_has_the_papers_reference_angles():
    scene = vb.scaled_scene(vb.SectionVBConfig())
    R = scene.plate_to_camera.R
    # the printed angles are rounded to 0.01 deg (their cosines are not exactly a unit vector):
    # normalising moves each by less than half a printed digit
    np.testing.assert_allclose(vb.paper_angles_deg(R[:, 2]), vb.PAPER_REFERENCE_DEG, atol=5e-3)
    # the centre of the hole grid lies on the optical axis at the focused distance
    centre = scene.plate_to_camera.apply(np.array([[92.5, 74.0, 0.0]]))[0]
    np.testing.assert_allclose(centre, [0.0, 0.0, 864.0], atol=1e-9)
    # a row of holes runs along +u: the plate's x axis is the camera's x axis projected onto the plate
    z = R[:, 2]
    x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    np.testing.assert_allclose(R[:, 0], x / np.linalg.norm(x), atol=1e-12)


def test_world_frame_puts_table2_centres_at_z10():
    scene = vb.scaled_scene(vb.SectionVBConfig())
    T = scene.plate_to_camera
    truth = truth_vector(scene, vb.table2_holes(scene))
    for i, (x, y) in enumerate(vb.TABLE2_XY_MM):
        cam = T.apply(np.array([[x, y, 0.0]]))[0]
        np.testing.assert_allclose(vb.to_world(cam, T.R, T.t), [x, y, 10.0], atol=1e-9)
        np.testing.assert_allclose(truth[3 + 6 * i + 3: 3 + 6 * i + 6], [x, y, 10.0])
    assert vb.table2_holes(scene) == [(0, 0), (0, 5), (1, 0), (1, 5), (2, 0), (4, 0)]


def test_bad_reference_angles_and_offsets_fail_typed():
    with pytest.raises(ExperimentError, match="unit vector"):
        vb.paper_plate_to_camera((80.0, 80.0, 13.0))
    with pytest.raises(ExperimentError, match="stage_offsets_mm"):
        vb.run_section_vb("unused", vb.SectionVBConfig(stage_offsets_mm=(-10.0, 0.0)))


def test_mirrored_grid_ids_are_renumbered():
    # a right-handed front view: col -> +u, row -> -v; ids given mirrored (row -> +v)
    ms = [SimpleNamespace(hole=(r, c), blob=SimpleNamespace(centroid=(100.0 + 40 * c, 300.0 - 40 * (4 - r))))
          for r in range(5) for c in range(6)]
    by_hole, flipped = orient_ids(ms, 5)
    assert flipped
    # renumbered right-handed: row 0 at the bottom of the image (v = 300), row 4 at the top
    assert by_hole[(0, 0)].blob.centroid == (100.0, 300.0) and by_hole[(4, 0)].blob.centroid == (100.0, 140.0)
    good = [SimpleNamespace(hole=(r, c), blob=SimpleNamespace(centroid=(100.0 + 40 * c, 300.0 - 40 * r)))
            for r in range(5) for c in range(6)]
    by_hole, flipped = orient_ids(good, 5)
    assert not flipped and by_hole[(0, 0)].blob.centroid == (100.0, 300.0)


@pytest.mark.rendered
def test_quick_job_writes_tables_figures_and_report(quick_run):
    out, result = quick_run
    d = out / "section_vb"
    for name in ("table1.md", "table1.json", "table1.csv", "table2.md", "table2.json", "table2.csv",
                 "image_fits.png", "error_vs_tilt.png", "tilt_sweep.csv", "claims.json", "calibration.json"):
        assert (d / name).is_file() and (d / name).stat().st_size > 0, name
    report = (out / "report.md").read_text()
    assert "Section V-B" in report and "section_vb/table1.md" in report and "section_vb/error_vs_tilt.png" in report
    assert "mitsuba" in report.lower()
    # frames, calibration and tilt points are cached by content hash for a resumed rerun
    assert list((d / "frames").iterdir()) and list(d.glob("calibration_*.json")) and list((d / "tilt").glob("*.json"))


@pytest.mark.rendered
def test_quick_job_deviations_small_against_truth(quick_run):
    out, _ = quick_run
    d = out / "section_vb"
    t1 = json.loads((d / "table1.json").read_text())
    t2 = json.loads((d / "table2.json").read_text())
    truth = np.array(t1["reference_truth_deg"])
    np.testing.assert_allclose(truth, vb.PAPER_REFERENCE_DEG, atol=5e-3)
    # the calibrated plate normal against the exact one
    ref = np.array(t1["reference_calibration"]["estimate_deg"])
    assert np.all(np.abs(ref - truth) < 0.3), ref - truth
    dev = np.array(t1["deviation"]["vs_truth_abs_deg"])
    assert np.all(np.isfinite(dev)) and np.all(dev < 1.0), dev
    u = np.array(t1["deviation"]["u_deg"])
    assert np.all(np.isfinite(u)) and np.all(u > 0)
    for c in t2["circles"]:
        err = np.array(c["estimate_mm"]) - np.array(c["reference_mm"])
        assert np.all(np.abs(err[:2]) < 1.5) and abs(err[2]) < 5.0, (c["hole"], err)
        assert np.all(np.array(c["u_mm"]) > 0)
    D = np.array(t2["deviation"]["mean_abs_mm"])
    assert np.all(np.isfinite(D)) and D[0] < 1.0 and D[1] < 1.0 and D[2] < 3.0, D


@pytest.mark.rendered
def test_quick_job_calibration_and_tilt_sweep_against_truth(quick_run):
    out, _ = quick_run
    d = out / "section_vb"
    cal = json.loads((d / "calibration.json").read_text())
    est, tru, std = cal["estimate"], cal["truth"], cal["std"]
    # a calibration, not its DLT start (k1 = 0 there): the k2 Jacobian bug returned the start as converged
    K0, d0 = np.array(cal["initial"]["camera_matrix"]), np.array(cal["initial"]["distortion_coefficients"])
    assert abs(est["fx"] - K0[0, 0]) > 1e-6 and abs(est["k1"] - d0[0]) > 0.05, (est, cal["initial"])
    assert cal["gauss_newton_promise"] < 1e-4, cal["solver"]
    # against the reported standard deviations: on these frames fx, fy, k1, k2 are within 0.7 sigma,
    # cx 3.2 sigma and cy 1.6 sigma (1.5 / 1.0 px; the sigmas cover the edge noise only, not the
    # detector's edge offset at 14 px holes): 4 sigma keeps a margin and rejects the bug (k1 off by 10 sigma)
    for name in ("fx", "fy", "cx", "cy", "k1", "k2"):
        assert 0 < std[name] and abs(est[name] - tru[name]) < 4 * std[name], (name, est[name], tru[name], std[name])
    # and the sigmas themselves are small: 0.3 % of f, 1.5 px of the principal point, 0.045 of k1 (the
    # views carry each hole's points_per_independent, ~2.2 for the gradient detector, so the sigmas are
    # ~sqrt(2.2) larger than when every subpixel point counted as independent: 0.2 %, 1 px, 0.03 then)
    assert std["fx"] < 0.003 * tru["fx"] and std["cx"] < 1.5 and std["cy"] < 1.5 and std["k1"] < 0.045, std
    assert cal["rms_px"] < 0.2, cal["rms_px"]
    sweep = json.loads((d / "tilt_sweep.json").read_text())["summary"]
    assert [s["tilt_deg"] for s in sweep] == [25.0, 40.0]
    for s in sweep:
        # at 320 x 240 (holes ~14 px in radius) a few two-rim fits keep the wrong branch: the median is the test
        assert s["n_holes"] >= 20 and s["normal_error_median_deg"] < 2.0 and s["n_gross"] <= s["n_holes"] // 2, s
        assert abs(s["depth_error_mean_mm"]) < 5.0, s


def test_tilt_scenes_have_their_tilt_and_distinct_cache_keys():
    import render
    from experiments.frame_cache import frame_key

    cfg = vb.SectionVBConfig.quick()
    keys = set()
    for tilt in (10.0, 25.0, 40.0):
        scene = vb.scaled_scene(cfg, vb.tilt_reference_deg(tilt))
        normal = scene.plate_to_camera.R[:, 2]  # faces the camera: -z in the camera frame
        assert np.rad2deg(np.arccos(-normal[2])) == pytest.approx(tilt, abs=1e-9)
        keys.add(frame_key(scene, cfg.tilt_spp, 0, render.DEFAULT_VARIANT))
    assert len(keys) == 3


@pytest.mark.rendered
def test_quick_job_tilt_points_are_distinct_measurements(quick_run):
    out, _ = quick_run
    points = json.loads((out / "section_vb" / "tilt_sweep.json").read_text())["points"]
    assert [p["tilt_deg"] for p in points] == [25.0, 40.0]
    assert points[0]["depth_error_mm"] != points[1]["depth_error_mm"]
    assert points[0]["normal_error_deg"] != points[1]["normal_error_deg"]


def test_signed_offsets_and_arc_labels_on_circles():
    t = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    circ = lambda r, c=(0.0, 0.0): np.column_stack([c[0] + r * np.cos(t), c[1] + r * np.sin(t)])  # noqa: E731
    pts = circ(10.1)[::7]
    np.testing.assert_allclose(vb.signed_offsets(pts, circ(10.0), np.zeros(2)), 0.1, atol=1e-3)
    np.testing.assert_allclose(vb.signed_offsets(circ(9.95)[::5], circ(10.0), np.zeros(2)), -0.05, atol=1e-3)
    front, back = circ(10.0), circ(10.0, (3.0, 0.0))
    lab = vb.arc_labels(np.array([[-10.0, 0.0], [13.0, 0.0]]), front, back)
    assert lab.tolist() == [0, 1]


@pytest.mark.rendered
def test_quick_job_reports_the_edge_offset_as_type_b_and_both_claims(quick_run):
    out, result = quick_run
    d = out / "section_vb"
    assert result.ok  # the job ran; the claims are reported, not fatal
    eo = json.loads((d / "edge_offset.json").read_text())
    assert eo["n_holes"] >= 20 and eo["tilts_deg"] == [8.0]
    for b, u, ub in zip(eo["offset_px"], eo["u_offset_px"], eo["u_type_b_px"]):
        assert abs(b) < 0.3 and 0 < u < 0.1 and ub == pytest.approx(np.hypot(b, u))
    t1 = json.loads((d / "table1.json").read_text())
    t2 = json.loads((d / "table2.json").read_text())
    assert all(u > 0 for u in t1["deviation"]["u_edge_offset_deg"] + t2["deviation"]["u_edge_offset_mm"])
    assert all(ub <= u for ub, u in zip(t1["deviation"]["u_edge_offset_deg"], t1["deviation"]["u_deg"]))
    cl = json.loads((d / "claims.json").read_text())
    assert len(cl["orientation_within_3u"]) == 3 and len(cl["position_smaller_than_paper"]) == 3
    report = (out / "report.md").read_text()
    assert "Claim 1 (smaller than the paper's)" in report and "Claim 2 (within 3 u of zero)" in report
    assert "Type B" in report


@pytest.mark.rendered
def test_quick_job_budgets_each_u_by_component_and_carries_the_offset_through_the_calibration(quick_run):
    out, _ = quick_run
    d = out / "section_vb"
    t1 = json.loads((d / "table1.json").read_text())
    t2 = json.loads((d / "table2.json").read_text())
    parts = ("edge", "calib", "offset", "method")
    for comp, total in [(t1["deviation"]["u_components_deg"], t1["deviation"]["u_deg"]),
                        (t1["average"]["u_components_deg"], t1["average"]["u_deg"]),
                        (t2["deviation"]["u_rms_components_mm"], t2["deviation"]["u_rms_mm"])]:
        np.testing.assert_allclose(np.sqrt(sum(np.square(comp[p]) for p in parts)), total, rtol=1e-9)
        np.testing.assert_allclose(comp["c"], total, rtol=1e-12)
    # the chain's bias is common to the six circles and absent from the reference
    assert all(u == 0.0 for u in t1["reference_calibration"]["u_components_deg"]["method"])
    assert all(u > 0.0 for u in t1["average"]["u_components_deg"]["method"])
    # the edge detector's offset moves the calibration: the re-calibrations at +-h differ
    cal = json.loads((d / "calibration.json").read_text())
    sh = cal["cache"]["offset_shifts"]
    assert sh["h_px"] > 0 and sh["names"][:4] == ["fx", "fy", "cx", "cy"]
    for arc in ("front", "back"):
        plus, minus = np.array(sh[arc + "+"]), np.array(sh[arc + "-"])
        assert np.all(np.isfinite(plus)) and np.max(np.abs(plus[:4] - minus[:4])) > 1e-3, arc
    cb = json.loads((d / "chain_bias.json").read_text())
    assert cb["n_holes"] >= 20 and len(cb["u_type_b"]) == 6 and all(u > 0 for u in cb["u_type_b"])
    assert "u_method" in (d / "table1.md").read_text() and "u_calib" in (d / "table2.md").read_text()
