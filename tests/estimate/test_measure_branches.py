"""Branch choice on a thick plate (coplanarity across holes) and the moment
detector's guards, on small Mitsuba renders against their exact truth.

Frame: a 2 x 3 plate of the paper's 25 mm holes, 6 mm thick, at 864 mm and
20 degrees of tilt, 160 x 120 px with fx = 1000 px (as test_measure_rendered).
The wrong branch of a hole lies about twice the tilt (~40 deg) from the truth;
the right one within ~1 deg at this scale (test_measure_rendered), so a
1 deg tolerance separates them with a wide margin either way.
"""

import warnings

import numpy as np
import pytest

import dataclasses

import render
from estimate import measure, plate_normal
from estimate.chain import measuring as measure_module
from estimate.chain.thick import thick_pose
from estimate.edges.moment.area import area_ratio as _area_ratio
from tests.support.measure import chain_models, small_plate_scene


def _scene():
    return small_plate_scene(6.0, 20.0)


def _models(s):
    return chain_models(s)


@pytest.fixture(scope="module")
def frame():
    s = _scene()
    return s, render.render(s, spp=16, seed=5)


def _angle_deg(a, b):
    return float(np.rad2deg(np.arccos(np.clip(a @ b, -1, 1))))


@pytest.mark.rendered
@pytest.mark.parametrize("source, detector", [("image", "moment"), ("radiance", "moment"), ("image", "gradient")])
def test_coplanarity_puts_holes_back_on_the_plates_branch(frame, source, detector):
    # On this frame some holes' own residuals prefer the wrong branch (measured:
    # 3 of 6 with the moment detector, by 0.0006-0.009 px rms; 2 with the
    # gradient one; also on the noise-free radiance): the plate's coplanarity
    # must put each back and say so in its branch_note.
    s, f = frame
    ms = measure(getattr(f, source), *_models(s), detector=detector)
    noted = [m for m in ms if m.branch_note]
    assert noted and all("coplanarity" in m.branch_note for m in noted)
    for m in ms:
        assert m.rejected is None
        assert _angle_deg(m.selected.normal, f.truth.hole(*m.hole).front.normal) < 1.0, m.hole


@pytest.mark.rendered
def test_outlier_refit_from_the_plates_branch(frame, monkeypatch):
    # One hole with only its wrong branch (the other failed to refine): the
    # coplanar choice has nothing to swap, so the outlier test must refit it
    # from the single ellipse's branch nearest the other holes' normal.
    s, f = frame
    real = measure_module.both_branches
    calls = []

    def wrong_only(und, K, r, t, sigma, radius_px, cands):
        calls.append(1)
        if len(calls) == 3:
            two, used = real(und, K, r, t, sigma, radius_px, cands)
            truth_normal = f.truth.holes[0].front.normal  # one plane: every hole's normal
            wrong = min((two.front, two.other_branch), key=lambda c: c.normal @ truth_normal)
            fit, used = thick_pose(und, K, r, t, sigma, radius_px, wrong)
            assert _angle_deg(fit.front.normal, truth_normal) > 20  # really the wrong branch
            return dataclasses.replace(fit, other_branch=None, other_branch_rms_px=None), used
        return real(und, K, r, t, sigma, radius_px, cands)

    monkeypatch.setattr(measure_module, "both_branches", wrong_only)
    ms = measure(f.image, *_models(s))
    assert sum("outlier" in (m.branch_note or "") for m in ms) == 1, [(m.hole, m.branch_note, _angle_deg(m.selected.normal, f.truth.hole(*m.hole).front.normal)) for m in ms]
    assert all(m.rejected is None for m in ms)
    for m in ms:
        assert _angle_deg(m.selected.normal, f.truth.hole(*m.hole).front.normal) < 1.0, m.hole
    pn = plate_normal(ms)
    assert pn.n_holes == 6


@pytest.mark.rendered
def test_common_mode_noise_widens_the_depth_bound(frame):
    # The grey levels' noise moves all points of a hole together (radius, so
    # depth): adding it can only widen the covariance, and on the moment
    # detector it must (measured here: the inside level's gain is ~0.5-1 px
    # per full contrast, its sd ~ 1e-3 of the contrast).
    s, f = frame
    ms = measure(f.image, *_models(s))
    for m in ms:
        assert m.edges.common_gain_px is not None and m.edges.common_gain_px.shape == (len(m.edges), 3)
        assert np.all(np.isfinite(m.edges.common_sigma)) and m.edges.common_sigma[0] > 0
        base = measure_module.pose_covariance(m.two_rim)[0][2, 2]
        assert m.center_cov_mm2[2, 2] > base


def test_zero_contrast_windows_give_nan_not_inf():
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        a = _area_ratio(np.array([3.0, 2.0, 1.0]), np.array([2.0, 0.0, 1e-9]))
    assert a[0] == 1.5 and np.isnan(a[1]) and np.isnan(a[2])


@pytest.mark.rendered
def test_half_scale_frame_measures_without_runtime_warnings():
    # The 320 x 240, half-focal-length frame of the default scene at 25 deg
    # (where a zero-contrast window once divided by zero): no warning, and
    # every reported number finite.
    s = render.default_scene(tilt_deg=25.0)
    c = s.camera
    s = s.with_camera(width=320, height=240, fx=c.K[0, 0] / 2, fy=c.K[1, 1] / 2,
                      cx=(c.width - 1) / 4, cy=(c.height - 1) / 4)
    f = render.render(s, spp=16, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ms = measure(f.image, *_models(s))
    assert len(ms) == 30
    for m in ms:
        assert np.all(np.isfinite(m.selected.center)) and np.isfinite(m.sigma_depth_mm)
        assert np.all(np.isfinite(m.edges.xy)) and np.all(np.isfinite(m.edges.sigma_px))
