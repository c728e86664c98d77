"""Rendered frames against their truth; save/load; bit-for-bit re-render; EMVA."""

import dataclasses

import numpy as np
import pytest

import render
from render.edge_check import edge_offsets_px


def _thin(tilt, dist=(0.0,)):
    return render.default_scene(tilt_deg=tilt, thickness_mm=0.0, distortion=dist).with_camera(
        width=160, height=120, cx=79.5, cy=59.5, fx=475.0, fy=475.0
    )


@pytest.mark.parametrize("tilt,dist", [(0.0, (0.0,)), (45.0, (-0.15,))])
def test_thin_hole_boundary_matches_truth(tilt, dist):
    s = _thin(tilt, dist)
    radiance, info = render.render_radiance(s, spp=64, seed=3)
    truth = render.frame_truth(s)
    offs = np.concatenate([edge_offsets_px(radiance, h.front_boundary_px) for h in truth.holes])
    offs = offs[np.isfinite(offs)]
    assert len(offs) > 200
    # bench_render measured rms 0.011-0.012 px at 64 spp on these scenes; 0.02
    # leaves margin for the seed, and a 0.5 px convention error would fail it
    assert np.sqrt(np.mean(offs**2)) < 0.02
    assert abs(np.mean(offs)) < 0.005  # no systematic offset (0.5 px pixel-centre slip shows here)
    assert info["polygon_error_px"] < 1e-3


def test_save_load_and_rerender_bit_for_bit(tmp_path):
    s = _thin(20.0, (-0.1,))
    s = dataclasses.replace(s, spheres=(render.SphereSpec((92.5, 74.0, 60.0), 10.0),))
    f = render.render(s, spp=4, seed=11)
    d = f.save(tmp_path / "frame")
    assert (d / "sensor_8bit.png").exists()  # ccd_1990 is 8-bit
    g = render.Frame.load(d)
    assert np.array_equal(g.image, f.image) and np.array_equal(g.radiance, f.radiance)
    assert g.scene == s and np.allclose(g.truth.hole(2, 3).front_conic, f.truth.hole(2, 3).front_conic, atol=0)
    again = render.render_from_sidecar(d)
    assert np.array_equal(again.radiance, f.radiance) and np.array_equal(again.image, f.image)
    sph = g.truth.spheres[0]
    assert np.allclose(sph.sphere.center, s.camera.pose.apply([[92.5, 74.0, 60.0]])[0])


def test_sensor_preset_gain_and_dark_noise_from_flat_fields():
    # photon transfer on two pairs of flat fields (EMVA 1288 eq. 6)
    sensor = render.sensor_preset("cmos_modern", dsnu_e=0.0)
    shape = (200, 200)
    levels = [0.0, 0.5]
    mean, var = [], []
    for L in levels:
        a = render.apply_sensor(np.full(shape, L), sensor, seed=1).astype(float)
        b = render.apply_sensor(np.full(shape, L), sensor, seed=2).astype(float)
        mean.append(0.5 * (a.mean() + b.mean()))
        var.append(0.5 * np.var(a - b))
    K = (var[1] - var[0]) / (mean[1] - mean[0])
    sigma_d = np.sqrt(var[0] - 1 / 12) / K
    # 40 000 px give the variances to ~1 %: recover within 5 % (the bound)
    assert K == pytest.approx(sensor.system_gain_dn_per_e, rel=0.05)
    assert sigma_d == pytest.approx(sensor.dark_noise_e, rel=0.05)
    with pytest.raises(render.SceneError):
        render.apply_sensor(np.full(shape, np.nan), sensor, seed=1)
