"""Small rendered set-ups shared by the measuring-chain tests."""

import render
from estimate import Camera, Target


def small_plate_scene(thickness_mm: float, tilt: float = 20.0):
    """A 2 x 3 plate at the paper's 864 mm seen by a 160 x 120 camera (fx 1000 px)."""
    s = render.default_scene(tilt_deg=tilt, thickness_mm=thickness_mm).with_plate(rows=2, cols=3)
    return s.with_tilt(tilt, 864.0).with_camera(width=160, height=120, cx=79.5, cy=59.5, fx=1000.0, fy=1000.0)


def chain_models(s):
    """``estimate.measure``'s Camera and Target of a render scene."""
    return Camera.from_spec(s.camera), Target.from_spec(s.plate)
