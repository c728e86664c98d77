"""The catalogue of bad input to :mod:`experiments` (``circlepose measure``'s
Python entry): every case raises a typed ``experiments.ExperimentError`` with
its reason, or records the chain's fallbacks in the result's ``notes``."""

from __future__ import annotations

import importlib

import cv2
import numpy as np
import pytest

import estimate
import experiments
from experiments.measure import measure_image, run_measure
from tests.support.catalogue import check_case

CAMERA = estimate.Camera(np.array([[1000.0, 0.0, 79.5], [0.0, 1000.0, 59.5], [0.0, 0.0, 1.0]]))
TARGET = estimate.Target(rows=2, cols=3, thickness_mm=0.0)


def _plate_image() -> np.ndarray:
    """uint8 back-lit discs (anti-aliased, blurred, a little noise) on a dark plate, 160 x 120."""
    img = np.full((120, 160), 20.0)
    for c in ((40, 40), (80, 40), (120, 40), (40, 85), (80, 85), (120, 85)):
        mask = np.zeros(img.shape, np.uint8)
        cv2.ellipse(mask, (c[0] * 16, c[1] * 16), (12 * 16, 11 * 16), 0, 0, 360, 255, -1, cv2.LINE_AA, 4)
        img += 180.0 * (mask / 255.0)
    img = cv2.GaussianBlur(img, (0, 0), 0.8) + np.random.default_rng(0).normal(0, 1.0, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


IMG = _plate_image()


def _measure(img, camera=CAMERA):
    return measure_image(img, camera, TARGET, edge_offset=None)


class _Noted(list):
    notes = ["blur_px = 0 assumed: the edge blur could be measured on none of 5 holes"]


class _Hole:
    hole = (0, 1)
    notes = ("sigma_px 0.05 px is the fit's residual RMS: the edge detector measured no noise",
             "covariance undetermined: no selected pose (one thin hole cannot choose its branch)")


def _chain_notes():
    return importlib.import_module("experiments.measure.api").chain_notes(_Noted([_Hole()]))


CASES = {
    "bool image": (lambda p: _measure(IMG > 100), (experiments.ExperimentError, "bool")),
    "binary image": (lambda p: _measure(np.where(IMG > 100, 200, 20).astype(np.uint8)),
                     (experiments.ExperimentError, "binary")),
    "NaN pixels": (lambda p: _measure(np.where(IMG > 150, np.nan, IMG / 1.0)), (experiments.ExperimentError, "NaN")),
    "object image": (lambda p: _measure(np.full((120, 160), "x", object)),
                     (experiments.ExperimentError, "2-D array of numbers")),
    "image of another size than the calibration's": (
        lambda p: _measure(IMG, estimate.Camera(CAMERA.K, image_size=(320, 240))), (experiments.ExperimentError, "320")),
    "no image given": (lambda p: run_measure([], p / "c.json", p / "t.toml", p), (experiments.ExperimentError, "no image")),
    "two images of one name": (lambda p: run_measure([p / "a" / "x.png", p / "b" / "x.png"], p / "c.json",
                                                     p / "t.toml", p), (experiments.ExperimentError, "same name")),
    "missing calibration file": (lambda p: run_measure([p / "x.png"], p / "c.json", p / "t.toml", p),
                                 (experiments.ExperimentError, "c.json")),
    "the chain's fallbacks are the result's notes": (
        lambda p: _chain_notes(), lambda n: n[0].startswith("chain: blur_px = 0 assumed")
        and any("hole (0, 1): sigma_px" in x for x in n) and not any("no selected pose" in x for x in n)),
    "a measured image: finite poses and covariances": (
        lambda p: _measure(IMG), lambda r: len(r.holes) >= 2 and all(
            np.all(np.isfinite(h.center_mm)) and np.isfinite(h.sigma_px) and h.sigma_px > 0
            and all(np.all(np.isfinite(c)) for c in h.cov.values()) for h in r.holes)),
    "a hole the measurement does not hold": (lambda p: _measure(IMG).hole((7, 7)),
                                             (experiments.UnknownFeatureError, "no hole (7, 7)")),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_experiments_error_catalogue(tmp_path, case):
    call, expected = CASES[case]
    check_case(case, lambda: call(tmp_path), expected)
