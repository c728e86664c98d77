"""The example of ``docs/measure.md``, reproducible: render calibration views
and one measured frame of the paper's thin plate (posed so that one hole is
cut by the image border), damage the frame (one hole half covered by a dark
occluder), then run the two commands a user runs:

    circlepose calibrate views/v*/sensor_8bit.png --plate plate.toml --out calib.json
    circlepose measure frame.png --calib calib.json --target plate.toml --out out

and copy the overlay to ``docs/measure_overlay.png`` and the first hole's JSON
entry to ``docs/measure_sample.json``. Frames: the default camera (640 x 480,
fx = fy = 1900 px, k1 = -0.12, ccd_1990 sensor), 16 spp; the views at
12-40 degrees with the plate's +x near the image's +u (``circlepose
calibrate`` assumes it). Run: ``python docs/measure_example.py [WORKDIR]``.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import render  # noqa: E402

PLATE_TOML = """[target]
kind = "grid"
rows = 5
cols = 6
pitch_x_mm = 37.0
pitch_y_mm = 37.0
hole_radius_mm = 12.5
thickness_mm = 0.0
polarity = "bright"
"""
#: (tilt deg, distance mm, turn of the plate about its normal deg, camera roll deg)
VIEWS = ((12, 860, 5, -4), (20, 820, -8, 6), (27, 800, 6, -6), (34, 840, -4, 5), (40, 800, 8, 3), (16, 880, -6, -2))
MEASURED = (28, 860, 3, 12)
#: The camera moved along its x (mm) for the measured frame: hole (0, 0) then
#: crosses the image's left border, the others keep >= 18 px to it.
SHIFT_MM = 25.0
#: The hole half covered by a dark occluder in the measured frame.
COVERED = (2, 3)


def scene(tilt, dist, turn, roll) -> render.Scene:
    base = render.default_scene(thickness_mm=0.0, distortion=(-0.12,)).with_light(back_margin_mm=150.0)
    return render.turned_view(base, tilt, dist, turn, roll)


def measured_scene() -> render.Scene:
    s = scene(*MEASURED)
    return s.with_camera(pose=render.Pose.from_matrix(np.eye(3), np.array([-SHIFT_MM, 0, 0])).compose(s.camera.pose))


def circlepose(*args: str) -> None:
    cmd = [sys.executable, "-m", "experiments.cli", *args]
    print("$ circlepose " + " ".join(args), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


def main() -> None:
    work = Path(sys.argv[1] if len(sys.argv) > 1 else ROOT / "out" / "measure_example").resolve()
    if work.exists():
        shutil.rmtree(work)
    (work / "views").mkdir(parents=True)
    (work / "plate.toml").write_text(PLATE_TOML)
    views = []
    for i, v in enumerate(VIEWS):
        views.append(render.render(scene(*v), spp=16, seed=70 + i).save(work / "views" / f"v{i}") / "sensor_8bit.png")
    frame = render.render(measured_scene(), spp=16, seed=90)
    frame.save(work / "frame")
    img = frame.image.copy()
    c = frame.truth.hole(*COVERED).aperture_boundary_px.mean(0)
    vv, uu = np.mgrid[:img.shape[0], :img.shape[1]]
    img[((uu - c[0]) * 0.8 + (vv - c[1]) * 0.6 > 0) & (np.hypot(uu - c[0], vv - c[1]) < 40)] = \
        np.median(img[img < img.mean()])
    cv2.imwrite(str(work / "frame.png"), img)
    circlepose("calibrate", *[str(p) for p in views], "--plate", str(work / "plate.toml"),
               "--out", str(work / "calib.json"))
    circlepose("measure", str(work / "frame.png"), "--calib", str(work / "calib.json"),
               "--target", str(work / "plate.toml"), "--out", str(work / "out"))
    shutil.copy(work / "out" / "frame_overlay.png", ROOT / "docs" / "measure_overlay.png")
    doc = json.loads((work / "out" / "frame.json").read_text())
    sample = {k: doc[k] for k in ("format", "frames", "image", "calibration", "target", "software")}
    sample["holes"] = doc["holes"][:1] + [h for h in doc["holes"] if h["rejected"]][:1]
    sample.update({k: doc[k] for k in ("plate", "rejected_blobs", "notes", "settings")})
    (ROOT / "docs" / "measure_sample.json").write_text(json.dumps(sample, indent=1) + "\n")
    truth = {tuple(h.id): h.front for h in frame.truth.holes}
    errs = [math.degrees(math.acos(min(1.0, float(np.dot(h["normal"], truth[tuple(h["id"])].normal)))))
            for h in doc["holes"] if not h["rejected"]]
    print(f"{len(errs)} holes used: normal error max {max(errs):.3f} deg, median {np.median(errs):.3f} deg")


if __name__ == "__main__":
    main()
