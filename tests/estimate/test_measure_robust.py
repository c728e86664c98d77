"""The plate-level choices against one bad hole, on a Mitsuba render against
its exact truth: a half-covered hole (a dirty or occluded hole: its blob is
convex, so detection keeps it) and a hole cut by the image border.

Frame: the paper's thin plate (5 x 6 holes of 25 mm at 37 mm pitch), the
default 640 x 480 camera (fx = 1900 px, k1 = -0.12) at 864 mm and 30 degrees
of tilt, 64 spp, the ccd_1990 sensor. On the clean frame every hole's normal
is within 0.08 deg of the truth (measured); the wrong branch lies ~60 deg
away. Hole (2, 3) is damaged in one of two ways: half covered by a dark
occluder (its blob is 2 px RMS from any ellipse: detection's shape test
leaves it out), or notched by a chord 25 px from its centre (1.4 px deep:
its blob passes detection's 0.2 px shape test, its subpixel fit residual is
~0.2 px against ~0.02 px: the plate's screen flags it). The image is also
cropped left of column 80, which cuts hole (0, 0) (the camera's cx moves
with the crop; hole (1, 0) keeps 4 px to the border).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import estimate
import render
from estimate.chain import consensus
from experiments.frame_cache import cached_render
from experiments.measure import measure_image

COVERED, CUT, CROP_U = (2, 3), (0, 0), 80


def _angle_deg(a, b):
    return float(np.rad2deg(np.arccos(np.clip(a @ b, -1, 1))))


@pytest.fixture(scope="module")
def frame(frame_cache_root):
    s = render.default_scene(tilt_deg=30, thickness_mm=0.0, distortion=(-0.12,))
    return s, cached_render(s, spp=64, seed=3, root=frame_cache_root)


def _covered(f, chord_px: float = 0.0):
    """The frame's image with hole COVERED dark beyond a chord ``chord_px``
    from its centre (0: half covered)."""
    img = f.image.copy()
    c = f.truth.hole(*COVERED).aperture_boundary_px.mean(0)
    vv, uu = np.mgrid[:img.shape[0], :img.shape[1]]
    dark = np.median(img[img < img.mean()])
    img[((uu - c[0]) * 0.8 + (vv - c[1]) * 0.6 > chord_px) & (np.hypot(uu - c[0], vv - c[1]) < 40)] = dark
    return img


def _damaged(s, f):
    img = _covered(f)
    cam = s.camera.intrinsics
    cropped = estimate.Camera.from_fx_fy_cx_cy(cam.fx, cam.fy, cam.cx - CROP_U, cam.cy, dist_coeffs=cam.dist_coeffs,
                                               image_size=(img.shape[1] - CROP_U, img.shape[0]))
    return img[:, CROP_U:], cropped


@pytest.mark.rendered
def test_one_bad_hole_changes_no_other_holes_branch(frame):
    s, f = frame
    img, cam = _damaged(s, f)
    res = measure_image(img, cam, s.plate)
    assert not [h.id for h in res.holes if h.rejected]
    for h in res.holes:
        assert h.branch is None and _angle_deg(h.normal, f.truth.hole(*h.id).front.normal) < 0.2, h.id
    # both left out at detection, each named by the other holes' map of the target
    cut = [b.id for b in res.rejected_blobs if "border" in b.reason]
    covered = [b.id for b in res.rejected_blobs if "partly covered" in b.reason]
    assert cut == [CUT] and covered == [COVERED]
    assert {CUT, COVERED}.isdisjoint(h.id for h in res.holes) and len(res.holes) == 28
    assert res.plate is not None and len(res.plate.holes) == 28
    assert _angle_deg(res.plate.normal, f.truth.hole(0, 0).front.normal) < 0.05


@pytest.mark.rendered
def test_the_chain_flags_the_covered_hole_and_leaves_it_out_of_the_plate_normal(frame):
    s, f = frame
    notched = _covered(f, chord_px=25.0)  # not cropped
    assert not [r for r in estimate.detect_holes(notched, expected_count=30).rejected if "partly covered" in r.reason]
    ms = estimate.measure(notched, s.camera.intrinsics, s.plate)
    flagged = [m for m in ms if m.rejected]
    assert [m.hole for m in flagged] == [COVERED] and "fit residual" in flagged[0].rejected
    assert len(ms) == 30 and estimate.plate_normal(ms).n_holes == 29
    n = f.truth.hole(0, 0).front.normal
    assert max(_angle_deg(m.selected.normal, n) for m in ms if m.hole != COVERED) < 0.2


@pytest.mark.rendered
def test_a_one_hole_target_on_a_plate_image_is_refused(frame):
    s, f = frame
    with pytest.raises(estimate.FeatureNotFoundError, match="right target"):
        estimate.measure(f.image, s.camera.intrinsics, dataclasses.replace(estimate.Target(), rows=1, cols=1))


def _circle(n, z=800.0):
    n = np.asarray(n, float) / np.linalg.norm(n)
    return estimate.Circle(np.array([0.0, 0.0, z]), n if n[2] < 0 else -n, 12.5)


def _tilted(deg, azimuth_deg=0.0):
    t, a = np.deg2rad(deg), np.deg2rad(azimuth_deg)
    return np.array([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), -np.cos(t)])


def test_a_hole_near_the_wrong_branches_cannot_carry_the_thin_choice():
    # Ten holes: right branches 0.05 deg apart about a 30-degree tilt, wrong
    # ones 2 deg apart about -30 deg; one bad hole (its screen missed) sits
    # 1 deg from the wrong mean and 28 deg from the right one. The plain sum
    # of squared angles picks the wrong side (10 x 4 + 1 < 28^2); the capped
    # vote does not, and the bad hole is dropped from the common normal.
    rng = np.random.default_rng(1)
    cands = []
    for _ in range(10):
        right = _tilted(30 + 0.05 * rng.normal(), 0.05 * rng.normal())
        wrong = _tilted(-30 + 2 * rng.normal(), 2 * rng.normal())
        cands.append((_circle(right), _circle(wrong)))
    cands.append((_circle(_tilted(-29, 1.0)), _circle(_tilted(2, 60))))
    ms = [dataclasses.replace(_fake_measurement(), candidates=c) for c in cands]
    plain = estimate.select_coplanar(cands)
    assert _angle_deg(plain.common_normal, _circle(_tilted(30)).normal) > 20
    chosen = consensus.choose_thin_branches(ms, [None] * len(ms))
    for m in chosen[:10]:
        assert _angle_deg(m.selected.normal, _circle(_tilted(30)).normal) < 0.5 and m.rejected is None
    assert chosen[10].rejected and "common normal" in chosen[10].rejected


def _fake_measurement():
    c = _circle(_tilted(30))
    return estimate.Measurement((0, 0), None, None, np.zeros((0, 2)), None, (c, c), None)
