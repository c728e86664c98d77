"""The catalogue of bad input to :mod:`estimate`: every case raises a typed
``estimate.EstimateError`` whose message says why (never a bare ValueError,
KeyError or a NaN), or returns a result that records its fallback or gap
(``notes``, ``sigma_source``, an undetermined covariance with its reason)."""

from __future__ import annotations

import importlib
import warnings

import cv2
import numpy as np
import pytest

import estimate as E
from tests.support.catalogue import check_case

K = np.array([[1000.0, 0.0, 79.5], [0.0, 1000.0, 59.5], [0.0, 0.0, 1.0]])
CAMERA = E.Camera(K)
PLATE = E.Target(rows=2, cols=3, thickness_mm=0.0)


def discs(shape=(120, 160), centres=((40, 40), (80, 40), (120, 40), (40, 85), (80, 85), (120, 85)),
          axes=(12, 11), lo=20, hi=200, seed=0) -> np.ndarray:
    """uint8 back-lit discs (anti-aliased, blurred, a little noise) on a dark plate."""
    img = np.full(shape, float(lo))
    for c in centres:
        mask = np.zeros(shape, np.uint8)
        cv2.ellipse(mask, (int(c[0] * 16), int(c[1] * 16)), (axes[0] * 16, axes[1] * 16), 0, 0, 360, 255, -1,
                    cv2.LINE_AA, shift=4)
        img += (hi - lo) * (mask / 255.0)
    img = cv2.GaussianBlur(img, (0, 0), 0.8) + np.random.default_rng(seed).normal(0, 1.0, shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


IMG = discs()


def _hyperbola(n=60, seed=0, both=True):
    rng = np.random.default_rng(seed)
    t = rng.uniform(-1.5, 1.5, n)
    br = np.where(rng.random(n) < 0.5, 1.0, -1.0) if both else np.ones(n)
    return np.column_stack([640 + 40 * br * np.cosh(t), 480 + 25 * np.sinh(t)]) + rng.normal(0, 0.2, (n, 2))


def _ellipse(n=40, seed=1):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([100 + 30 * np.cos(t), 80 + 20 * np.sin(t)]) + np.random.default_rng(seed).normal(0, .1, (n, 2))


def _measure(img, plate=PLATE, **kw):
    return E.measure(img, CAMERA, plate, **kw)


def _all_finite(ms) -> bool:
    return all(np.all(np.isfinite(m.selected.center)) and np.isfinite(m.sigma_px) and m.sigma_px > 0
               and np.all(np.isfinite(m.center_cov_mm2)) and np.all(np.isfinite(m.normal_cov)) for m in ms)


def _check_determined(cov):
    importlib.import_module("estimate.fit.ellipse")._check_determined(E.Ellipse(0, 0, 10, 5, 0), cov)


def _with_sigma(sigma, rms):
    m = E.measure(IMG, CAMERA, PLATE)[0]
    return importlib.import_module("estimate.chain.results").with_sigma(m, sigma, rms)


def _blur_on_no_hole():
    notes = []
    opts = E.image_edge_options(IMG, [], "moment", 0.0, notes=notes)
    return opts, notes


def _blur_on_no_hole_warns():
    with pytest.warns(E.EdgeOptionsWarning, match="blur_px = 0 assumed"):
        return E.image_edge_options(IMG, [], "moment", 0.0)


def _one_hole():
    img = discs(centres=((80, 60),))
    return E.measure(img, CAMERA, E.Target(rows=1, cols=1, thickness_mm=0.0))


def _undetermined_depth_sd():
    return _one_hole()[0].sigma_depth_mm


def _binary(img):
    return np.where(img > 100, 200, 20).astype(np.uint8)


# id: (call, expected): expected is (error type, message fragment) or a predicate on the result
CASES = {
    # the image path
    "measure bool image": (lambda: _measure(IMG > 100), (E.InvalidInputError, "boolean (a mask)")),
    "measure binary uint8 image": (lambda: _measure(_binary(IMG)), (E.ImageError, "binary")),
    "measure binary float image": (lambda: _measure(_binary(IMG) / 255.0), (E.ImageError, "binary")),
    "measure object array of strings": (lambda: _measure(np.full((120, 160), "x", object)),
                                        (E.InvalidInputError, "real grey levels")),
    "measure object array of numbers": (lambda: _measure(IMG.astype(object)), _all_finite),
    "measure text array": (lambda: _measure(np.full((120, 160), "x")), (E.InvalidInputError, "real grey levels")),
    "measure complex image": (lambda: _measure(IMG + 1j), (E.InvalidInputError, "real grey levels")),
    "measure ragged rows": (lambda: _measure([[1, 2, 3], [1, 2]]), (E.InvalidInputError, "2-D grey-level")),
    "measure RGB image": (lambda: _measure(np.dstack([IMG] * 3)), (E.InvalidInputError, "2-D grey-level")),
    "measure 1-D image": (lambda: _measure(IMG.ravel()), (E.InvalidInputError, "2-D grey-level")),
    "measure empty image": (lambda: _measure(np.zeros((0, 160))), (E.ImageError, "empty")),
    "measure NaN pixel": (lambda: _measure(np.where(np.arange(IMG.size).reshape(IMG.shape) == 7, np.nan, IMG)),
                          (E.ImageError, "NaN or infinite")),
    "measure inf pixel": (lambda: _measure(np.where(IMG > 150, np.inf, IMG)), (E.ImageError, "NaN or infinite")),
    "measure all black": (lambda: _measure(np.zeros((120, 160))), (E.ImageError, "all black")),
    "measure constant": (lambda: _measure(np.full((120, 160), 9.0)), (E.ImageError, "constant")),
    "measure saturated": (lambda: _measure(np.where(IMG > 10, 255, 0).astype(np.uint8) | 1),
                          (E.ImageError, "saturated")),
    "measure tiny image": (lambda: _measure(IMG[:3, :3].astype(float) + np.arange(3)), (E.FeatureNotFoundError, "no bright blob")),
    "measure bad polarity": (lambda: _measure(IMG, polarity="sideways"), (E.InvalidInputError, "polarity")),
    "measure: finite poses, covariances, sigmas": (lambda: _measure(IMG), _all_finite),
    "measure plate normal finite": (lambda: E.plate_normal(_measure(IMG)),
                                    lambda p: np.isfinite(p.sigma_deg) and p.sigma_deg > 0 and p.n_holes >= 2),
    "one thin hole: covariance undetermined, said": (
        _one_hole, lambda ms: ms[0].selected is None and ms[0].center_cov_mm2 is None
        and any("no selected pose" in n for n in ms[0].notes)),
    "one thin hole: its depth sd raises": (_undetermined_depth_sd, (E.InsufficientDataError, "undetermined")),
    "one thin hole: no plate normal": (lambda: E.plate_normal(_one_hole()),
                                       (E.InsufficientDataError, "selected, unrejected pose")),
    "plate normal of nothing": (lambda: E.plate_normal([]), (E.InsufficientDataError, "no measurement")),
    "detect_holes 1-D": (lambda: E.detect_holes(np.arange(10.0)), (E.InvalidInputError, "2-D")),
    "detect_holes bool": (lambda: E.detect_holes(IMG > 100), (E.InvalidInputError, "boolean")),
    # the noise and edge options' fallbacks
    "sigma from the residual, noted": (lambda: _with_sigma(None, 0.3),
                                       lambda m: m.sigma_px == 0.3 and m.sigma_source == "fit residual"
                                       and any("residual RMS" in n for n in m.notes)),
    "no sigma and an exact fit": (lambda: _with_sigma(None, 0.0), (E.InsufficientDataError, "undetermined")),
    "blur measured on no hole: noted": (_blur_on_no_hole,
                                        lambda r: r[0].blur_px == 0.0 and "blur_px = 0 assumed" in r[1][0]),
    "blur measured on no hole: warned": (_blur_on_no_hole_warns, lambda o: o.blur_px == 0.0),
    # the fits
    "algebraic fit of a hyperbola": (lambda: E.fit_ellipse(_hyperbola(), "algebraic"),
                                     (E.InsufficientDataError, "not an ellipse's")),
    "algebraic fit of one hyperbola branch": (lambda: E.fit_ellipse(_hyperbola(both=False), "algebraic"),
                                              (E.InsufficientDataError, "not an ellipse's")),
    "geometric fit of one hyperbola branch": (lambda: E.fit_ellipse(_hyperbola(both=False)),
                                              (E.InsufficientDataError, "variance")),
    "_check_determined negative variance": (lambda: _check_determined(-np.eye(5)),
                                            (E.InsufficientDataError, "not positive")),
    "_check_determined NaN variance": (lambda: _check_determined(np.full((5, 5), np.nan)),
                                       (E.InsufficientDataError, "nan")),
    "_check_determined inf (5 points)": (lambda: _check_determined(np.full((5, 5), np.inf)), lambda r: r is None),
    "algebraic fit of an ellipse": (lambda: E.fit_ellipse(_ellipse(), "algebraic"),
                                    lambda f: abs(f.ellipse.a - 30) < 0.2 and abs(f.ellipse.b - 20) < 0.2),
    "fit of text points": (lambda: E.fit_ellipse(np.full((10, 2), "a")), (E.InvalidInputError, "numeric")),
    # the models
    "Target rows='two'": (lambda: E.Target.from_spec({"rows": "two"}), (E.InvalidInputError, "rows")),
    "Target rows=0": (lambda: E.Target(rows=0), (E.InvalidInputError, "rows")),
    "Target unknown polarity": (lambda: E.Target(polarity="grey"), (E.InvalidInputError, "polarity")),
    "Camera 2x2 K": (lambda: E.Camera(np.eye(2)), (E.InvalidInputError, "K")),
    "Camera NaN K": (lambda: E.Camera(np.where(np.eye(3) > 0, np.nan, 0)), (E.InvalidInputError, "NaN")),
    "circle_pose of a hyperbola": (lambda: E.circle_pose(E.Conic.from_coefficients(1, 0, -1, 0, 0, -100), K, 5.0),
                                   (E.DegenerateConicError, "hyperbola")),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_estimate_error_catalogue(case):
    call, expected = CASES[case]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        check_case(case, call, expected, E.EstimateError)
