"""Rendered frames against their truth; save/load (full-range 16-bit PNG,
exact digital numbers, atomic writes); bit-for-bit re-render."""

import dataclasses
import errno
import json

import cv2
import numpy as np
import pytest

import render
from render.edge_check import edge_offsets_px


def _thin(tilt, dist=(0.0,)):
    return render.default_scene(tilt_deg=tilt, thickness_mm=0.0, distortion=dist).with_camera(
        width=160, height=120, cx=79.5, cy=59.5, fx=475.0, fy=475.0
    )


@pytest.mark.rendered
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


@pytest.mark.rendered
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


def synthetic_frame(sensor, seed=0, width=160, height=120):
    """A Frame of ``sensor`` without Mitsuba: random digital numbers over the
    whole range (0 and 2^bits - 1 included) and random radiance."""
    scene = dataclasses.replace(_thin(10.0), sensor=sensor).with_camera(width=width, height=height)
    rng = np.random.default_rng(seed)
    image = rng.integers(0, sensor.max_dn, size=(height, width), endpoint=True).astype(sensor.dtype)
    image[0, :2] = 0, sensor.max_dn
    radiance = rng.random((height, width), dtype=np.float32)
    return render.Frame(image, radiance, render.frame_truth(scene), scene, 4, seed, render.DEFAULT_VARIANT,
                        {"renderer": {"name": "synthetic"}})


@pytest.mark.parametrize("sensor", [render.CCD_1990, render.sensor_preset("imx264_alvium"),
                                    render.sensor_preset("cmos_modern", bits=16)], ids=["8bit", "12bit", "16bit"])
def test_saved_frame_holds_the_full_16bit_range_and_loads_bit_for_bit(tmp_path, sensor):
    f = synthetic_frame(sensor)
    d = f.save(tmp_path / "frame")
    side = json.loads((d / "truth.json").read_text())
    scale = side["files"]["sensor_16bit.png"]["scale"]
    assert scale == 2 ** (16 - sensor.bits)
    png = cv2.imread(str(d / "sensor_16bit.png"), cv2.IMREAD_UNCHANGED)
    assert png.dtype == np.uint16 and np.array_equal(png, f.image.astype(np.uint16) * scale)
    assert png.max() == sensor.max_dn * scale >= 65280  # the top of the sensor's range is near 65535
    assert (d / "sensor_8bit.png").exists() == (sensor.bits == 8)
    if sensor.bits == 8:
        assert np.array_equal(cv2.imread(str(d / "sensor_8bit.png"), cv2.IMREAD_UNCHANGED), f.image)
    g = render.Frame.load(d)
    assert g.image.dtype == f.image.dtype and np.array_equal(g.image, f.image)
    assert np.array_equal(g.radiance, f.radiance) and g.scene == f.scene


def test_version_1_sidecars_with_unscaled_pngs_still_load(tmp_path):
    # the layout of frames cached before the 16-bit PNG was scaled
    f = synthetic_frame(render.sensor_preset("cmos_modern"))
    d = f.save(tmp_path / "frame")
    cv2.imwrite(str(d / "sensor_16bit.png"), f.image.astype(np.uint16))
    side = json.loads((d / "truth.json").read_text())
    side["sidecar_version"] = 1
    del side["files"]
    (d / "truth.json").write_text(json.dumps(side))
    assert np.array_equal(render.Frame.load(d).image, f.image)


def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


def test_a_save_that_fails_midway_leaves_nothing_and_keeps_the_old_frame(tmp_path, monkeypatch):
    old = synthetic_frame(render.CCD_1990, seed=1)
    target = old.save(tmp_path / "frame")
    before = {name: (target / name).read_bytes() for name in _listing(target)}

    def disk_full(path, radiance):
        path.write_bytes(b"\x76\x2f\x31\x01 half an EXR")  # some of the file, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(render.frame, "write_exr", disk_full)
    new = synthetic_frame(render.CCD_1990, seed=2)
    with pytest.raises(OSError):
        new.save(target)
    with pytest.raises(OSError):
        new.save(tmp_path / "fresh")
    assert _listing(tmp_path) == ["frame"]  # no temporary folder, no partial "fresh"
    assert {name: (target / name).read_bytes() for name in _listing(target)} == before
    monkeypatch.undo()
    assert np.array_equal(render.Frame.load(target).image, old.image)
    new.save(target)  # replaces the complete old frame by a complete new one
    assert np.array_equal(render.Frame.load(target).image, new.image) and _listing(tmp_path) == ["frame"]


def test_save_refuses_a_folder_that_holds_other_files(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(render.FrameIOError, match="notes.txt"):
        synthetic_frame(render.CCD_1990).save(tmp_path)
    assert _listing(tmp_path) == ["notes.txt"]
