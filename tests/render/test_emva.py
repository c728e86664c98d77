"""The EMVA 1288 sensor model on synthetic flat fields (no Mitsuba): photon
transfer per preset, the black level's mean, DSNU/PRNU maps, row/column noise,
bit depth.

Tolerances come from the sample size: a variance estimated from n samples of
a Gaussian has a relative standard error sqrt(2 / n), a mean sigma / sqrt(n);
each check allows Z of these standard errors.
"""

import dataclasses
import math

import numpy as np
import pytest

import render

Z = 4.5  # standard errors allowed (the seeds are fixed: this bounds the chance of a flaky seed choice)
SHAPE = (400, 400)
N = SHAPE[0] * SHAPE[1]


def _frames(sensor, level, seeds, shape=SHAPE):
    return [render.apply_sensor(np.full(shape, level), sensor, seed=s).astype(np.float64) for s in seeds]


def _temporal_mean_var(sensor, level, seeds):
    """Mean and temporal variance (EMVA 1288: half the variance of the
    difference of two frames, free of the fixed patterns) of a flat field."""
    a, b = _frames(sensor, level, seeds)
    return 0.5 * (a.mean() + b.mean()), 0.5 * np.var(a - b)


@pytest.mark.parametrize("name", sorted(render.SENSOR_PRESETS))
def test_photon_transfer_recovers_each_presets_gain_and_dark_noise(name):
    sensor = render.sensor_preset(name)
    # radiance 1 is 75 % of saturation in every preset: 2/3 gives 50 %, well inside the linear range
    m0, v0 = _temporal_mean_var(sensor, 0.0, (1, 2))
    m1, v1 = _temporal_mean_var(sensor, 2.0 / 3.0, (3, 4))
    K = (v1 - v0) / (m1 - m0)  # eq. (6): sigma_y^2 = K^2 sigma_d^2 + 1/12 + K (mu_y - mu_y.dark)
    sigma_d = math.sqrt(v0 - 1.0 / 12.0) / K
    rel = math.sqrt(2.0 / N)  # relative standard error of each variance
    se_K = rel * math.hypot(v0, v1) / (m1 - m0) / K
    se_d = math.hypot(0.5 * rel * v0 / (v0 - 1.0 / 12.0), se_K)
    # (the 1/12 DN^2 of quantisation holds to < 1e-5 DN^2 for dark noise >= 0.8 DN, every preset)
    assert K / sensor.system_gain_dn_per_e - 1 == pytest.approx(0.0, abs=Z * se_K)
    assert sigma_d / sensor.temporal_dark_noise_e - 1 == pytest.approx(0.0, abs=Z * se_d)
    # the dark mean is the black level (the DSNU map has zero mean over the frame)
    assert m0 == pytest.approx(sensor.black_level_dn, abs=Z * math.sqrt(v0 / (2 * N) + (sensor.system_gain_dn_per_e
                                                                                        * sensor.dsnu_e) ** 2 / N))


def test_data_sheet_presets_have_sub_dn_dark_noise_and_fractional_black_levels():
    # what real cameras have and the chain must survive (the issue): dark noise below 1 DN,
    # black level anywhere within a DN
    for name in ("imx264_alvium", "imx421_alvium", "imx183_blackfly"):
        s = render.SENSOR_PRESETS[name]
        assert 0.5 < s.system_gain_dn_per_e * s.dark_noise_e < 1.0
        assert 0.1 < s.black_level_dn % 1.0 < 0.9 and abs(s.black_level_dn % 1.0 - 0.5) > 0.1
        # saturation at the top of the 12-bit range (the assumed 0 dB gain)
        assert s.black_level_dn + s.system_gain_dn_per_e * s.saturation_capacity_e == pytest.approx(4095.0)


@pytest.mark.parametrize("black_level", [8.0, 8.255, 8.5, 8.75])
def test_black_level_mean_is_right_to_a_fraction_of_a_dn(black_level):
    # 0.6 DN dark noise (K 0.3 DN/e-, 2 e-): the quantised dark mean is the black level
    # to sigma_y / sqrt(N) plus the rounding bias, |bias| <= exp(-2 pi^2 sigma^2) / pi = 2.6e-4 DN
    s = render.SensorModel(bits=12, system_gain_dn_per_e=0.3, dark_noise_e=2.0, dsnu_e=0.0, prnu=0.0,
                           black_level_dn=black_level)
    (dark,) = _frames(s, 0.0, (5,), shape=(512, 512))
    sigma_y = math.sqrt(0.6**2 + 1.0 / 12.0)
    bias = math.exp(-2 * math.pi**2 * 0.6**2) / math.pi
    assert dark.mean() == pytest.approx(black_level, abs=Z * sigma_y / 512 + bias)


def test_fixed_patterns_have_their_stated_std_and_are_the_same_every_time():
    s = render.SensorModel(dsnu_e=3.0, prnu=0.02, dsnu_row_e=1.5, dsnu_column_e=0.8)
    p, q = s.fixed_patterns(SHAPE), s.fixed_patterns(SHAPE)
    for a, b in ((p.dsnu_e, q.dsnu_e), (p.prnu, q.prnu), (p.row_e, q.row_e), (p.column_e, q.column_e)):
        assert np.array_equal(a, b)
    for values, stated in ((p.dsnu_e, 3.0), (p.prnu, 0.02), (p.row_e, 1.5), (p.column_e, 0.8)):
        assert np.std(values) / stated - 1 == pytest.approx(0.0, abs=Z * math.sqrt(1.0 / (2 * values.size)))
    other = dataclasses.replace(s, fixed_pattern_seed=7).fixed_patterns(SHAPE)
    assert abs(np.corrcoef(p.dsnu_e.ravel(), other.dsnu_e.ravel())[0, 1]) < Z / math.sqrt(N)  # another camera


def test_dsnu_is_a_fixed_pattern_identical_in_every_frame():
    # no light and no temporal noise: each frame is round(K (dsnu + row + column) + black)
    s = render.SensorModel(system_gain_dn_per_e=1.0, dark_noise_e=0.0, dsnu_e=20.0, prnu=0.0, black_level_dn=200.0,
                           dsnu_row_e=5.0, dsnu_column_e=3.0)
    a, b = _frames(s, 0.0, (1, 2))
    assert np.array_equal(a, b)
    p = s.fixed_patterns(SHAPE)
    expected = np.rint(1.0 * (p.dsnu_e + (p.row_e[:, None] + p.column_e[None, :])) + 200.0)  # apply_sensor's order
    assert np.array_equal(a, expected)
    # the pixel part, with the row and column means taken out (which removes (1 - 1/H)(1 - 1/W) of its variance)
    pixel = a - a.mean(axis=1, keepdims=True) - a.mean(axis=0) + a.mean()
    shrink = math.sqrt((1 - 1 / SHAPE[0]) * (1 - 1 / SHAPE[1]))
    assert np.std(pixel) / (shrink * math.sqrt(20.0**2 + 1.0 / 12.0)) - 1 == pytest.approx(
        0.0, abs=Z * math.sqrt(1.0 / (2 * N)))


def test_prnu_from_a_flat_field_pair_matches_its_map():
    # EMVA 1288 non-uniformity: spatial variance of the mean of two frames minus
    # the temporal part (a quarter of the difference's variance) is the PRNU's
    prnu = 0.01
    s = render.SensorModel(bits=16, system_gain_dn_per_e=0.5, dark_noise_e=0.0, dsnu_e=0.0, prnu=prnu,
                           saturation_capacity_e=100000.0, photons_per_radiance=50000.0 / 0.7, black_level_dn=0.0)
    a, b = _frames(s, 1.0, (1, 2))
    spatial = np.var(0.5 * (a + b)) - 0.25 * np.var(a - b)
    measured = math.sqrt(spatial) / (0.5 * (a.mean() + b.mean()))
    # the estimate's variance: spatial sqrt(2/N) relative, plus that of the subtracted temporal part
    temporal = 0.25 * np.var(a - b)
    se = 0.5 * math.sqrt(2.0 / N) * (spatial + 2 * temporal) / spatial
    assert measured / prnu - 1 == pytest.approx(0.0, abs=Z * se)
    gain_map = s.fixed_patterns(SHAPE).prnu
    assert np.corrcoef((a + b).ravel(), gain_map.ravel())[0, 1] > 0.9  # the frames carry that very map


@pytest.mark.parametrize("axis", ["row", "column"])
def test_temporal_row_and_column_noise_have_their_stated_std(axis):
    stated = 3.0
    shape = (2000, 400) if axis == "row" else (400, 2000)
    s = render.SensorModel(system_gain_dn_per_e=1.0, dark_noise_e=2.0, dsnu_e=1.0, prnu=0.0, black_level_dn=100.0,
                           **{f"{axis}_noise_e": stated})
    a, b = _frames(s, 0.0, (1, 2), shape=shape)
    d = a - b if axis == "row" else (a - b).T  # lines of the noise along axis 0
    line_means = d.mean(axis=1)
    pixel_var = np.var(d - line_means[:, None]) / 2 * d.shape[1] / (d.shape[1] - 1)
    measured = math.sqrt(np.var(line_means) / 2 - pixel_var / d.shape[1])
    assert measured / stated - 1 == pytest.approx(0.0, abs=Z * math.sqrt(1.0 / (2 * d.shape[0])))
    assert s.temporal_dark_noise_e == pytest.approx(math.hypot(2.0, stated))
    # temporal: another frame has other line offsets, a fixed pattern would cancel in a - b
    assert np.std(line_means) > 0.5 * stated * math.sqrt(2)


@pytest.mark.parametrize("bits", [8, 10, 12, 16])
def test_bit_depth_clips_at_two_to_the_bits_minus_one(bits):
    top = (1 << bits) - 1
    K = 2.0 * top / 1e6  # the ramp's top maps to twice the range
    s = render.SensorModel(bits=bits, black_level_dn=0.5, dark_noise_e=2.0 / K, dsnu_e=0.0, prnu=0.0,
                           saturation_capacity_e=1e6, system_gain_dn_per_e=K, photons_per_radiance=1e6 / 0.7)
    ramp = np.tile(np.linspace(0.0, 1.0, 256), (64, 1))  # up to twice the range
    img = render.apply_sensor(ramp, s, seed=3)
    assert img.dtype == (np.uint8 if bits == 8 else np.uint16)
    assert img.max() == top and np.count_nonzero(img == top) > 0.4 * img.size
    assert np.count_nonzero(img[:, 0] == 0) > 0.3 * img.shape[0]  # 2 DN of dark noise at 0.5 DN clips at 0 too
    assert np.all(np.diff(img.astype(int).mean(axis=0))[:100] > 0)  # linear, not clipped, below the top


def test_new_fields_at_their_neutral_values_leave_the_scene_dictionary_unchanged():
    # scene dictionaries, sidecars and frame-cache keys of existing scenes keep their keys
    old_fields = {"preset", "bits", "quantum_efficiency", "photons_per_radiance", "saturation_capacity_e",
                  "system_gain_dn_per_e", "dark_noise_e", "dsnu_e", "prnu", "black_level_dn", "fixed_pattern_seed",
                  "analog_lowpass_px", "line_jitter_px"}
    for s in (render.CCD_1990, render.CMOS_MODERN):
        assert set(s.to_dict()) == old_fields
    with_rows = dataclasses.replace(render.CMOS_MODERN, row_noise_e=1.0)
    assert with_rows.to_dict()["row_noise_e"] == 1.0
    scene = render.default_scene().with_sensor(row_noise_e=1.0)
    assert render.scene_from_dict(scene.to_dict()) == scene
    assert render.CMOS_MODERN.noiseless() == dataclasses.replace(with_rows, dark_noise_e=0.0, dsnu_e=0.0, prnu=0.0,
                                                                 row_noise_e=0.0)


@pytest.mark.parametrize("name", sorted(render.SENSOR_PRESETS))
def test_presets_round_trip_through_scene_files(tmp_path, name):
    scene = render.default_scene(sensor=name)
    assert render.load_scene(render.save_scene(scene, tmp_path / "s.toml")) == scene
    d = render.default_scene().to_dict()
    d["sensor"] = name  # a preset's name alone
    assert render.scene_from_dict(d).sensor == render.SENSOR_PRESETS[name]


def test_bad_sensor_fields_name_the_field():
    for kw, fieldname in (({"black_level_dn": 4095.0}, "sensor.black_level_dn"), ({"row_noise_e": -1.0},
                          "sensor.row_noise_e"), ({"bits": 7}, "sensor.bits"), ({"dsnu_column_e": float("nan")},
                          "sensor.dsnu_column_e"), ({"fixed_pattern_seed": -1}, "sensor.fixed_pattern_seed")):
        with pytest.raises(render.SceneError) as info:
            render.SensorModel(**kw)
        assert info.value.field == fieldname and fieldname in str(info.value)
    with pytest.raises(render.SceneError):
        render.apply_sensor(np.full((4, 4), np.nan), render.CMOS_MODERN, seed=1)
