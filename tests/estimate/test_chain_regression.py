"""The measuring chain's poses on stored frames against those of the chain
before its compiled kernels (tests/data/make_chain_regression.py: scipy's
least_squares two-rim fit, numpy detectors and ellipse fit).

The compiled kernels solve the same models to the same tolerances, so each
hole's pose must stay within a small fraction of its own standard deviation
of the stored one: a change of the models (a window's pixels, a level, a
fit's optimum) moves poses by a sizeable fraction of sigma, rounding and a
solver's path to the same optimum by ~1e-4 sigma (measured: <= 7e-4 sigma
on the rendered 640 x 480 plates, bench/bench_speed.py). Frames: 2 x 3
holes at 160 x 120 px, the thin plate at 20 deg, the 6 mm plate at 20 and
45 deg (the branch re-assignment and the lit-wall models included).
"""

from pathlib import Path

import numpy as np
import pytest

from estimate import Camera, Target, measure

DATA = np.load(Path(__file__).parents[1] / "data" / "chain_regression.npz")
FRAMES = sorted({k.split("_")[0] for k in DATA.files})
#: Largest move of a pose allowed, in its own standard deviations.
MAX_SIGMAS = 0.02


def _frame(f):
    K, dist, size, plate = (DATA[f"{f}_{x}"] for x in ("K", "dist", "size", "plate"))
    rows, cols, px, py, r, t = plate
    return DATA[f"{f}_image"], Camera(K, dist, tuple(int(v) for v in size)), Target(int(rows), int(cols), px, py, r, t)


@pytest.mark.parametrize("detector", ["moment", "gradient"])
@pytest.mark.parametrize("frame", FRAMES)
def test_poses_as_before_the_compiled_kernels(frame, detector):
    image, cam, plate = _frame(frame)
    ms = measure(image, cam, plate, detector=detector)
    key = f"{frame}_{detector}"
    assert [m.hole for m in ms] == [tuple(h) for h in DATA[f"{key}_holes"]]
    flags = np.array([[m.branch_note is not None, m.rejected is not None] for m in ms])
    np.testing.assert_array_equal(flags, DATA[f"{key}_flags"])
    centre = np.array([m.selected.center for m in ms])
    normal = np.array([m.selected.normal for m in ms])
    d_centre = np.abs(centre - DATA[f"{key}_center"]) / DATA[f"{key}_center_sd"]
    d_normal = np.rad2deg(np.linalg.norm(normal - DATA[f"{key}_normal"], axis=1)) / DATA[f"{key}_normal_sd"]
    assert d_centre.max() < MAX_SIGMAS and d_normal.max() < MAX_SIGMAS, (d_centre.max(), d_normal.max())
    # The reported uncertainties are the same first-order ones; their edge
    # sigmas come from the last pass's residuals, which a solver's path to
    # the same optimum moves by a few parts in 1e3 (measured: <= 3.1e-3).
    sd = np.array([np.sqrt(np.diag(m.center_cov_mm2)) for m in ms])
    np.testing.assert_allclose(sd, DATA[f"{key}_center_sd"], rtol=1e-2)
