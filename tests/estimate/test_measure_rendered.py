"""The measuring chain on small Mitsuba renders against their exact truth.

Frames: a 2 x 3 plate of the paper's holes (25 mm, 37 mm pitch) at 864 mm,
20 degrees of tilt, seen at 160 x 120 px with fx = 1000 px (holes ~29 px
across) and the default k1 = -0.15; ~0.7 s each at 16 spp.
"""

import numpy as np
import pytest
from scipy.spatial import cKDTree

import render
from estimate import FeatureNotFoundError, ImageError, measure, plate_normal
from tests.support.measure import chain_models, small_plate_scene

pytestmark = pytest.mark.rendered

TILT = 20.0


def _scene(thickness_mm, tilt=TILT):
    return small_plate_scene(thickness_mm, tilt)


def _models(s):
    return chain_models(s)


@pytest.fixture(scope="module")
def thin_frame():
    return _scene(0.0), render.render(_scene(0.0), spp=16, seed=5)


def _distance_to_polyline(points, poly):
    """Distance (px) of each point to a dense closed polyline (its segments)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    _, idx = cKDTree(a).query(points, k=3)
    best = np.full(len(points), np.inf)
    for j in np.concatenate([idx, (idx - 1) % len(a)], axis=1).T:
        ab = b[j] - a[j]
        t = np.clip(np.einsum("ij,ij->i", points - a[j], ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
        best = np.minimum(best, np.linalg.norm(points - a[j] - t[:, None] * ab, axis=1))
    return best


def test_holes_get_the_renderers_ids(thin_frame):
    s, f = thin_frame
    ms = measure(f.image, *_models(s))
    assert [m.hole for m in ms] == sorted(h.id for h in f.truth.holes)
    for m in ms:  # each blob is the hole the renderer calls by that id (pitch ~ 43 px)
        assert np.linalg.norm(np.asarray(m.blob.centroid) - f.truth.hole(*m.hole).front_boundary_px.mean(0)) < 1.0


def test_thin_plate_pose_within_its_noise(thin_frame):
    s, f = thin_frame
    ms = measure(f.image, *_models(s))
    for m in ms:
        h = f.truth.hole(*m.hole)
        ang = np.rad2deg(np.arccos(np.clip(m.selected.normal @ h.front.normal, -1, 1)))
        dz = m.selected.center[2] - h.front.center[2]
        # sigma_normal_deg is an RMS over two axes (measured 0.17-0.24 deg here):
        # 4 sigma fails one hole in ~3000. The depth sd includes the grey
        # levels' common-mode noise, but a Monte Carlo over 30 sensor seeds on
        # this frame's radiance still measures the depth RMS at 2.2x it (2.8x
        # without the common-mode term; 1.05-1.4x on the 640 x 480 frames of
        # bench_chain): 6 sigma.
        assert ang < 4 * m.sigma_normal_deg, (m.hole, ang, m.sigma_normal_deg)
        assert abs(dz) < 6 * m.sigma_depth_mm, (m.hole, dz, m.sigma_depth_mm)
    pn = plate_normal(ms)
    err = np.rad2deg(np.arccos(np.clip(pn.normal @ f.truth.holes[0].front.normal, -1, 1)))
    assert err < 4 * pn.sigma_deg and pn.sigma_deg < min(m.sigma_normal_deg for m in ms)


def test_distortion_compensation_matters(thin_frame):
    # k1 = -0.15 shrinks the off-axis holes' images: without compensation their
    # depths come out larger (measured here +0.73 to +0.85 mm on the four
    # off-axis holes, +0.08 mm on the two central ones; 2.5-3 mm of RMS against
    # 0.25 mm on the paper's 640 x 480 frames, bench_chain). The mean shift
    # (+0.55 mm) is 3.5 standard errors of a mean over these 6 holes (depth
    # CRB ~0.38 mm each), the largest 2.2 CRBs; the compensated mean is
    # within 2 standard errors of the truth (measured +0.04 mm).
    s, f = thin_frame
    on = measure(f.image, *_models(s))
    off = measure(f.image, *_models(s), compensate_distortion=False)
    z = np.array([f.truth.hole(*m.hole).front.center[2] for m in on])
    err_on = np.array([m.selected.center[2] for m in on]) - z
    err_off = np.array([m.selected.center[2] for m in off]) - z
    se_mean = np.median([m.sigma_depth_mm for m in on]) / np.sqrt(len(on))
    assert np.mean(err_off - err_on) > 2.5 * se_mean
    assert np.max(err_off - err_on) > 1.5 * np.median([m.sigma_depth_mm for m in on])
    assert abs(np.mean(err_on)) < 2 * se_mean


# RMS tolerances (px): 0.02 is the bound, met by the moment detector on
# a thin plate (measured 0.006), on a thick one whose hole walls do not
# reflect (0.006: the detector follows each rim with its own curvature,
# estimate.RimPair) and on one whose walls do (0.008: the wall model of
# estimate.edges.moment.wall, with the face level outside the front rim and each
# window's own wall level; was 0.030 with the window's mixed wall-and-face
# pixels as the face level, 0.061 with one ellipse's geometry and one outside
# level). The gradient's are regression guards at their measured values plus
# ~25 %, NOT the bound: thin 0.020, thick 0.018 (dark wall) and 0.027
# (lit wall, the wall's step within its filter).
@pytest.mark.parametrize("thickness, wall, detector, tol", [
    (0.0, 0.2, "moment", 0.02), (0.0, 0.2, "gradient", 0.025),
    (6.0, 0.0, "moment", 0.02), (6.0, 0.0, "gradient", 0.023),
    (6.0, 0.2, "moment", 0.02), (6.0, 0.2, "gradient", 0.034)])
def test_noise_free_edges_on_the_truth_boundary(thickness, wall, detector, tol):
    # The radiance at 64 spp is the sensor-noise-free image (a box-filtered
    # area sample; its Monte Carlo coverage noise is ~0.01 px on an edge, see
    # test_render_frame). Thin: the rim; thick: the visible aperture, on the
    # points the pose fit used (those whose support clears the corners).
    s = _scene(thickness).with_plate(wall_reflectance=wall)
    radiance, _ = render.render_radiance(s, spp=64, seed=2)
    truth = render.frame_truth(s)
    ms = measure(radiance, *_models(s), detector=detector)
    d = np.concatenate([
        _distance_to_polyline(m.edges.xy[m.used], truth.hole(*m.hole).aperture_boundary_px) for m in ms
    ])
    assert len(d) > 6 * 40
    assert np.sqrt(np.mean(d**2)) < tol, np.sqrt(np.mean(d**2))


def test_thick_plate_two_rim_pose_beats_one_ellipse():
    # One ellipse through a 6 mm plate's aperture is wrong by degrees and tens
    # of mm (issue 4); the two-rim model must bring each hole within 1 deg and
    # 4 mm (measured: <= 0.9 deg, <= 3 mm with sensor noise at this scale).
    s = _scene(6.0)
    f = render.render(s, spp=16, seed=5)
    for m in measure(f.image, *_models(s), detector="gradient"):
        h = f.truth.hole(*m.hole)
        ang = np.rad2deg(np.arccos(np.clip(m.selected.normal @ h.front.normal, -1, 1)))
        one = min(np.linalg.norm(c.center - h.front.center) for c in m.candidates)
        assert ang < 1.0 and np.linalg.norm(m.selected.center - h.front.center) < 4.0 < one, (m.hole, ang, one)


def test_typed_errors_stay(thin_frame):
    s, f = thin_frame
    with pytest.raises(ImageError):
        measure(np.zeros((120, 160), np.uint8), *_models(s))
    with pytest.raises(ImageError):
        measure(np.full((120, 160), 255, np.uint8), *_models(s))
    with pytest.raises(FeatureNotFoundError, match="x_axis_px"):
        measure(f.image, *_models(s), x_axis_px=(1.0, 1.0))
