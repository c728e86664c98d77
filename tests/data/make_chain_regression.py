"""Writes tests/data/chain_regression.npz: small rendered frames and the poses
the measuring chain gave on them before its compiled kernels (commit
b19e7cf, the chain of scipy's least_squares and numpy detectors), for
tests/estimate/test_chain_regression.py.

Frames: ``tests.support.measure.small_plate_scene`` (2 x 3 holes, 160 x 120
px, fx 1000 px, k1 -0.15, ccd_1990) at 16 spp, seed 5: the thin plate at 20
deg and the 6 mm plate at 20 and 45 deg. The images are stored (not
re-rendered), so the test depends on the chain only.

Run, from the repository root (the packages from that tree, ``tests.support``
from this one):
PYTHONPATH=<tree of that commit>:. python tests/data/make_chain_regression.py OUT.npz
"""

import sys

import numpy as np

import render
from estimate import measure
from tests.support.measure import chain_models, small_plate_scene

FRAMES = [(0.0, 20.0), (6.0, 20.0), (6.0, 45.0)]
DETECTORS = ("moment", "gradient")


def main(out: str) -> None:
    data = {}
    for k, (t, tilt) in enumerate(FRAMES):
        scene = small_plate_scene(t, tilt)
        frame = render.render(scene, spp=16, seed=5)
        cam, plate = chain_models(scene)
        data[f"f{k}_image"] = frame.image
        data[f"f{k}_K"] = cam.K
        data[f"f{k}_dist"] = cam.dist_coeffs
        data[f"f{k}_size"] = np.array(cam.image_size)
        data[f"f{k}_plate"] = np.array([plate.rows, plate.cols, plate.pitch_x_mm, plate.pitch_y_mm,
                                        plate.hole_radius_mm, plate.thickness_mm])
        for det in DETECTORS:
            ms = measure(frame.image, cam, plate, detector=det)
            data[f"f{k}_{det}_holes"] = np.array([m.hole for m in ms])
            data[f"f{k}_{det}_center"] = np.array([m.selected.center for m in ms])
            data[f"f{k}_{det}_normal"] = np.array([m.selected.normal for m in ms])
            data[f"f{k}_{det}_center_sd"] = np.array([np.sqrt(np.diag(m.center_cov_mm2)) for m in ms])
            data[f"f{k}_{det}_normal_sd"] = np.array([m.sigma_normal_deg for m in ms])
            data[f"f{k}_{det}_flags"] = np.array([[m.branch_note is not None, m.rejected is not None] for m in ms])
    np.savez_compressed(out, **data)


if __name__ == "__main__":
    main(sys.argv[1])
