"""The catalogue of bad input to render's files: every case raises a typed
render error (never a bare ValueError / KeyError / JSONDecodeError /
UnicodeDecodeError / FileNotFoundError) whose message names the file and the
key."""

import json
import shutil

import cv2
import numpy as np
import OpenEXR
import pytest

import render

# --------------------------------------------------------------------------- scene files
BINARY = bytes(range(256)) * 4  # not UTF-8 from byte 128 on


def _scene_text(**changes):
    d = render.default_scene().to_dict()
    for dotted, value in changes.items():
        *parents, key = dotted.split(".")
        node = d
        for p in parents:
            node = node[p]
        node[key] = value
    return json.dumps(d)


SCENE_CASES = {
    # id: (file name, content (None: no file, "dir": a folder), error type, fragments of the message)
    "missing file": ("scene.toml", None, render.SceneFileError, ["scene.toml", "no such scene file"]),
    "a folder": ("scene.json", "dir", render.SceneFileError, ["scene.json", "cannot read"]),
    "binary toml": ("scene.toml", BINARY, render.SceneFileError, ["scene.toml", "not a text file"]),
    "binary json": ("scene.json", BINARY, render.SceneFileError, ["scene.json", "not a text file"]),
    "corrupt toml": ("scene.toml", b"[plate\nrows = 5", render.SceneFileError, ["scene.toml", "not valid TOML"]),
    "corrupt json": ("scene.json", b'{"plate": {', render.SceneFileError, ["scene.json", "not valid JSON"]),
    "not a table": ("scene.json", b"[1, 2]", render.SceneError, ["scene.json", "scene", "table"]),
    "unknown key": ("scene.json", _scene_text(lens={}), render.SceneError, ["scene.json", "lens", "unknown field"]),
    "unknown nested key": ("scene.json", _scene_text(**{"camera.zoom": 2}), render.SceneError,
                           ["scene.json", "camera.zoom", "unknown field"]),
    "sensor string not a preset": ("scene.json", _scene_text(sensor="webcam_2031"), render.UnknownPresetError,
                                   ["scene.json", "sensor.preset", "webcam_2031", "imx264_alvium"]),
    "sensor table, unknown preset": ("scene.json", _scene_text(sensor={"preset": "webcam_2031"}),
                                     render.UnknownPresetError, ["scene.json", "sensor.preset", "webcam_2031"]),
    "sensor unknown field": ("scene.json", _scene_text(**{"sensor.iso": 100}), render.SceneError,
                             ["scene.json", "sensor.iso", "unknown field"]),
    "sensor not a table": ("scene.json", _scene_text(sensor=12), render.SceneError, ["scene.json", "sensor", "table"]),
    "sensor bits a string": ("scene.json", _scene_text(**{"sensor.bits": "twelve"}), render.SceneError,
                             ["scene.json", "sensor.bits", "integer"]),
    "sensor black level out of range": ("scene.json", _scene_text(**{"sensor.black_level_dn": 300.0}),
                                        render.SceneError, ["scene.json", "sensor.black_level_dn", "below"]),
    "focal length a string": ("scene.json", _scene_text(**{"camera.fx": "wide"}), render.SceneError,
                              ["scene.json", "camera.fx", "number"]),
    "rows not whole": ("scene.json", _scene_text(**{"plate.rows": 2.5}), render.SceneError,
                       ["scene.json", "plate.rows", "integer"]),
    "distortion a string": ("scene.json", _scene_text(**{"camera.distortion": "barrel"}), render.SceneError,
                            ["scene.json", "camera.distortion", "numbers"]),
    "too many distortion terms": ("scene.json", _scene_text(**{"camera.distortion": [0.0] * 6}), render.SceneError,
                                  ["scene.json", "camera.distortion", "1 to 5"]),
    "spheres not a list": ("scene.json", _scene_text(spheres=5), render.SceneError, ["scene.json", "spheres", "list"]),
    "sphere centre of 2 numbers": ("scene.json", _scene_text(spheres=[{"center_mm": [1.0, 2.0]}]), render.SceneError,
                                   ["scene.json", "spheres[0].center_mm", "3 finite numbers"]),
    "pose not a table": ("scene.json", _scene_text(plate_pose=[0, 0, 0]), render.SceneError,
                         ["scene.json", "plate_pose", "table"]),
    "overlapping holes": ("scene.json", _scene_text(**{"plate.pitch_x_mm": 24.0}), render.SceneError,
                          ["scene.json", "plate.pitch_x_mm", "overlap"]),
}


@pytest.mark.parametrize("case", list(SCENE_CASES))
def test_load_scene_errors(tmp_path, case):
    name, content, error, fragments = SCENE_CASES[case]
    path = tmp_path / name
    if content == "dir":
        path.mkdir()
    elif content is not None:
        path.write_bytes(content.encode() if isinstance(content, str) else content)
    with pytest.raises(error) as info:
        render.load_scene(path)
    assert isinstance(info.value, render.RenderError)
    for fragment in fragments:
        assert fragment in str(info.value)


def test_save_scene_into_a_missing_folder(tmp_path):
    path = tmp_path / "no" / "such" / "scene.toml"
    with pytest.raises(render.SceneFileError) as info:
        render.save_scene(render.default_scene(), path)
    assert str(path) in str(info.value) and "does not exist" in str(info.value)
    assert not (tmp_path / "no").exists()


def test_save_scene_of_something_else(tmp_path):
    with pytest.raises(render.SceneError, match="scene: must be a render.Scene, got dict"):
        render.save_scene({"plate": {}}, tmp_path / "scene.toml")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- frame folders
@pytest.fixture(scope="module")
def saved_frame(tmp_path_factory):
    """A 160 x 120 frame of a 12-bit sensor, written by Frame.save (no Mitsuba)."""
    scene = render.default_scene(sensor="imx264_alvium").with_camera(width=160, height=120, cx=79.5, cy=59.5,
                                                                     fx=475.0, fy=475.0)
    image = (np.arange(120 * 160).reshape(120, 160) % 4096).astype(np.uint16)
    frame = render.Frame(image, np.ones((120, 160), np.float32), render.frame_truth(scene), scene, 1, 0,
                         render.DEFAULT_VARIANT, {})
    return frame.save(tmp_path_factory.mktemp("frame") / "frame")


def _edit_sidecar(d, edit):
    side = json.loads((d / "truth.json").read_text())
    edit(side)
    (d / "truth.json").write_text(json.dumps(side))


def _write_exr(path, array):
    with OpenEXR.File({"type": OpenEXR.scanlineimage}, {"Y": array}) as f:
        f.write(str(path))


FRAME_CASES = {
    # id: (what to break in a copy of the frame folder, fragments of the message)
    "missing folder": (lambda d: shutil.rmtree(d), ["frame", "no such frame folder"]),
    "missing sidecar": (lambda d: (d / "truth.json").unlink(), ["truth.json", "missing"]),
    "binary sidecar": (lambda d: (d / "truth.json").write_bytes(BINARY), ["truth.json", "not a text file"]),
    "corrupt sidecar": (lambda d: (d / "truth.json").write_text('{"scene": '), ["truth.json", "not valid JSON"]),
    "sidecar a list": (lambda d: (d / "truth.json").write_text("[]"), ["truth.json", "JSON object"]),
    "sidecar without spp": (lambda d: _edit_sidecar(d, lambda s: s["render"].pop("spp")),
                            ["truth.json", "render.spp", "missing"]),
    "unknown sidecar version": (lambda d: _edit_sidecar(d, lambda s: s.update(sidecar_version=99)),
                                ["truth.json", "sidecar_version", "99"]),
    "bad png scale": (lambda d: _edit_sidecar(d, lambda s: s["files"]["sensor_16bit.png"].update(scale=3)),
                      ["truth.json", "files.sensor_16bit.png.scale", "power of two"]),
    "png scale not the sensor's": (lambda d: _edit_sidecar(d, lambda s: s["files"]["sensor_16bit.png"].update(scale=1)),
                                   ["truth.json", "files.sensor_16bit.png.scale", "12-bit sensor needs 16"]),
    "invalid scene": (lambda d: _edit_sidecar(d, lambda s: s["scene"]["plate"].update(rows=0)),
                      ["truth.json", "scene", "plate.rows"]),
    "malformed truth": (lambda d: _edit_sidecar(d, lambda s: s["truth"].pop("holes")), ["truth.json", "truth"]),
    "truth of another size": (lambda d: _edit_sidecar(d, lambda s: s["truth"].update(width=640)),
                              ["truth.json", "truth", "640 x 120"]),
    "missing image": (lambda d: (d / "sensor_16bit.png").unlink(), ["sensor_16bit.png", "missing"]),
    "5 x 5 image": (lambda d: cv2.imwrite(str(d / "sensor_16bit.png"), np.zeros((5, 5), np.uint16)),
                    ["sensor_16bit.png", "5 x 5 px", "160 x 120"]),
    "8-bit image": (lambda d: cv2.imwrite(str(d / "sensor_16bit.png"), np.zeros((120, 160), np.uint8)),
                    ["sensor_16bit.png", "uint8", "uint16"]),
    "colour image": (lambda d: cv2.imwrite(str(d / "sensor_16bit.png"), np.zeros((120, 160, 3), np.uint16)),
                     ["sensor_16bit.png", "3 channels"]),
    "corrupt image": (lambda d: (d / "sensor_16bit.png").write_bytes(b"\x89PNG\r\n\x1a\n" + BINARY),
                      ["sensor_16bit.png", "not a readable PNG"]),
    "image not scaled": (lambda d: cv2.imwrite(str(d / "sensor_16bit.png"), np.full((120, 160), 7, np.uint16)),
                         ["sensor_16bit.png", "not digital numbers", "times 16"]),
    "missing radiance": (lambda d: (d / "radiance.exr").unlink(), ["radiance.exr", "missing"]),
    "corrupt radiance": (lambda d: (d / "radiance.exr").write_bytes(BINARY), ["radiance.exr", "not a readable"]),
    "radiance of another size": (lambda d: _write_exr(d / "radiance.exr", np.ones((5, 5), np.float32)),
                                 ["radiance.exr", "(5, 5)", "(120, 160)"]),
}


@pytest.mark.parametrize("case", list(FRAME_CASES))
def test_frame_load_errors(tmp_path, saved_frame, case):
    d = tmp_path / "frame"
    shutil.copytree(saved_frame, d)
    render.Frame.load(d)  # the copy is sound before it is broken
    breakage, fragments = FRAME_CASES[case]
    breakage(d)
    with pytest.raises(render.FrameIOError) as info:
        render.Frame.load(d)
    for fragment in fragments:
        assert fragment in str(info.value)


def test_render_from_a_missing_sidecar(tmp_path):
    with pytest.raises(render.FrameIOError, match="truth.json: missing"):
        render.render_from_sidecar(tmp_path)


def test_frame_save_on_a_full_disk_leaves_nothing(tmp_path, saved_frame, monkeypatch):
    # the disk fills while the sidecar (the last file) is written: the images are already there
    frame = render.Frame.load(saved_frame)

    def full(self, *a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(type(tmp_path), "write_text", full)
    with pytest.raises(render.FrameIOError, match="No space left on device"):
        frame.save(tmp_path / "new")
    assert list(tmp_path.iterdir()) == []  # neither the frame folder nor its partial temporary one
