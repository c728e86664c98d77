"""Holes of unknown radius from two frames along the optical axis (III-B-2 on images).

The acceptable-root rule on ellipse fits of exact conics (and on fits whose
covariance is set to make both roots, or none, acceptable); the whole chain
on small renders: a 2 x 3 plate of the paper's holes (25 mm) at 864 + 86 mm
and 864 mm (h = 10 % of the distance), 20 degrees of tilt, 160 x 120 px,
fx = 1000 px (holes ~29 px across), 16 spp.
"""

import dataclasses

import numpy as np
import pytest

import render
from estimate import (
    AmbiguousSolutionError,
    Circle,
    InvalidInputError,
    NoAcceptableSolutionError,
    acceptable_root,
    decide_roots,
    fit_ellipse,
    measure_two_views,
    project_circle,
)
from tests.support.measure import chain_models, small_plate_scene

K = np.array([[1200.0, 0.0, 320.0], [0.0, 1200.0, 240.0], [0.0, 0.0, 1.0]])
H = 60.0


def _fits(circle, h=H, sigma=0.02, K=K):
    """Ellipse fits (with their covariance for ``sigma``) of the exact images
    of ``circle`` before and after the camera moves by h along its axis."""
    moved = Circle(circle.center - [0.0, 0.0, h], circle.normal, circle.radius)
    return [fit_ellipse(project_circle(c, K).boundary_points(200), method="geometric", sigma_px=sigma)
            for c in (circle, moved)]


def _tilted(center, tilt_deg=25.0, radius=10.0):
    a = np.deg2rad(tilt_deg)
    return Circle(np.asarray(center, float), [0.0, np.sin(a), -np.cos(a)], radius)


def test_exact_conics_give_one_acceptable_root():
    circle = _tilted([60.0, -30.0, 600.0])
    f1, f2 = _fits(circle)
    d = acceptable_root(f1, f2, K, H)
    assert d.flag is None and len(d.alternatives) == 1
    assert abs(d.circle.radius - 10.0) < 1e-6
    np.testing.assert_allclose(d.circle.center, circle.center, atol=1e-4)
    assert abs(d.circle.normal @ circle.normal) > 1 - 1e-10
    # of the 16 candidates (4 pairs x 4 roots) the paper's rule keeps exactly one
    assert sum(c.acceptable for c in d.candidates) == 1
    assert any("opposite signs" in c.reason for c in d.candidates)


def test_a_circle_that_shrinks_as_the_camera_approaches_has_no_acceptable_root():
    f1, f2 = _fits(_tilted([60.0, -30.0, 600.0]))
    with pytest.raises(NoAcceptableSolutionError, match="not positive"):
        acceptable_root(f2, f1, K, H)  # the frames swapped: the same h now explains nothing
    with pytest.raises(InvalidInputError, match="non-zero"):
        acceptable_root(f1, f2, K, 0.0)


def test_both_branches_acceptable_is_flagged_and_different_radii_are_an_error():
    circle = _tilted([60.0, -30.0, 600.0], tilt_deg=8.0)
    f1, f2 = _fits(circle)
    # noisy angles: both frames' pairs of normals agree; their radii are the same (the two branches'
    # plane distances per unit radius are equal), so the root is one and the pose is flagged
    boost = np.diag([0.0, 0.0, 0.0, 0.0, 1e-1])
    f1, f2 = (dataclasses.replace(f, covariance=f.covariance + boost) for f in (f1, f2))
    d = acceptable_root(f1, f2, K, H)
    assert d.flag == "branches_agree" and len(d.alternatives) == 2
    assert abs(d.alternatives[0].radius - d.alternatives[1].radius) < 1e-3
    picked = d.choose(circle.normal, "test")
    assert abs(picked.circle.normal @ circle.normal) > 1 - 1e-6 and picked.chosen_by == "test"
    # two acceptable roots with different radii: no silent pick
    ok = [c for c in d.candidates if c.acceptable]
    apart = [ok[0], ok[1]._replace(radius_mm=ok[1].radius_mm * 1.2)]
    with pytest.raises(AmbiguousSolutionError, match="both roots"):
        decide_roots(apart)


def test_an_unresolved_root_is_flagged_weak():
    circle = _tilted([60.0, -30.0, 600.0])
    f1, f2 = _fits(circle, h=0.3)  # 0.05 % of the distance
    noisy = [dataclasses.replace(f, covariance=f.covariance * 400.0) for f in (f1, f2)]
    d = acceptable_root(noisy[0], noisy[1], K, 0.3)
    assert d.flag == "weak" and d.radius_rel_sd > 1 / 3


@pytest.fixture(scope="module", params=[0.0, 6.0], ids=["thin", "6mm"])
def two_frames(request):
    near = small_plate_scene(request.param, 20.0)
    h = 0.1 * 864.0
    scenes = render.axial_views(render.moved_along_axis(near, -h), h)
    frames = [render.render(s, spp=16, seed=11 + i) for i, s in enumerate(scenes)]
    return scenes, frames, h


@pytest.mark.rendered
def test_moved_camera_truth_follows_eq_43(two_frames):
    scenes, frames, h = two_frames
    for a, b in zip(frames[0].truth.holes, frames[1].truth.holes):
        np.testing.assert_allclose(b.front.center, a.front.center - [0.0, 0.0, h], atol=1e-9)
        np.testing.assert_allclose(b.front.normal, a.front.normal, atol=1e-12)


@pytest.mark.rendered
def test_radius_from_two_rendered_frames(two_frames):
    scenes, frames, h = two_frames
    cam, plate = chain_models(scenes[0])
    ms = measure_two_views(frames[0].image, frames[1].image, cam, plate, h, sigma_h_mm=0.5)
    assert len(ms) == 6 and not ms.failures
    closed = []
    for m in ms:
        hole = frames[0].truth.hole(*m.hole)
        sd = m.radius_sd_mm()
        # the refined radius is the rims' radius, thin or thick: 4 sd of the edge noise
        assert abs(m.radius_mm - 12.5) < 4 * sd["edge"], (m.hole, m.radius_mm, sd)
        assert abs(m.circle.normal @ hole.front.normal) > np.cos(np.deg2rad(1.0))
        # a stage sd of 0.5 mm moves r (proportional to h) by r * 0.5 / h
        assert abs(sd["stage"] - 12.5 * 0.5 / h) < 0.1 * 12.5 * 0.5 / h
        assert sd["total"] >= max(sd["edge"], sd["stage"])
        closed.append(m.root.circle.radius - 12.5)
    if plate.thickness_mm > 0:
        # the closed form on the aperture's ellipse sees a smaller hole than either rim
        assert np.mean(closed) < -0.05
    d = ms[0].to_dict(["fx", "fy"], np.diag([1.0, 1.0]))
    assert set(d["u_radius_mm"]) == {"edge", "stage", "calibration", "total"} and d["u_radius_mm"]["calibration"] > 0
