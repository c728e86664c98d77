"""Fuzzing the image path: on any image (dtype, shape, NaN/inf pixels, blobs
painted in or out), ``estimate.detect_holes`` and ``estimate.measure`` either
return finite results (every pose, covariance and sigma) or raise an
``estimate.EstimateError``; nothing else, no NaN."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import estimate as E

CAMERA = E.Camera(np.array([[1000.0, 0.0, 79.5], [0.0, 1000.0, 59.5], [0.0, 0.0, 1.0]]))
TARGET = E.Target(rows=2, cols=3, thickness_mm=0.0)
DTYPES = ["uint8", "uint16", "int32", "float32", "float64", "bool", "object"]


@st.composite
def images(draw):
    kind = draw(st.sampled_from(["grid", "grid", "grid", "plate", "plate", "noise", "shape"]))
    dtype = draw(st.sampled_from(DTYPES))
    if kind == "shape":  # the odd shapes: 0-size, 1-D, 3-D RGB, tiny
        shape = draw(st.sampled_from([(0,), (0, 5), (7,), (1, 1), (2, 3), (3, 3, 3), (40, 50, 3), (1, 60), (5, 5)]))
        img = np.random.default_rng(draw(st.integers(0, 99))).uniform(0, 200, shape)
    else:
        h, w = draw(st.integers(8 if kind != "grid" else 60, 120)), draw(st.integers(8 if kind != "grid" else 80, 160))
        rng = np.random.default_rng(draw(st.integers(0, 2**16)))
        lo, hi = draw(st.floats(0, 100)), draw(st.floats(100, 250))
        img = np.full((h, w), lo)
        if kind == "noise":
            img = rng.uniform(0, hi, (h, w))
        if kind == "grid":  # a 2 x 3 plate's holes, jittered, some painted over below
            pitch = rng.uniform(12, max(13.0, min(45.0, (w - 10) / 3)))
            r = rng.uniform(2, max(3.0, 0.45 * pitch))
            o = rng.uniform(r + 3, np.maximum(r + 4, [w - 2 * pitch - r - 3, h - pitch - r - 3]))
            for i in range(2):
                for j in range(3):
                    c = o + pitch * np.array([j, i]) + rng.normal(0, 1.5, 2)
                    ax = r * rng.uniform(0.6, 1.0, 2)
                    mask = np.zeros((h, w), np.uint8)
                    cv2.ellipse(mask, tuple(int(x * 16) for x in c), tuple(int(x * 16) for x in ax),
                                float(rng.uniform(0, 180)), 0, 360, 255, -1, cv2.LINE_AA, 4)
                    img = img + (mask / 255.0) * (hi - img)
        for _ in range(draw(st.integers(0, 8 if kind != "grid" else 2))):  # blobs painted in (bright) or out (dark)
            c = (int(rng.uniform(0, w) * 16), int(rng.uniform(0, h) * 16))
            ax = (int(rng.uniform(1, 25) * 16), int(rng.uniform(1, 25) * 16))
            mask = np.zeros((h, w), np.uint8)
            cv2.ellipse(mask, c, ax, float(rng.uniform(0, 180)), 0, 360, 255, -1, cv2.LINE_AA, 4)
            level = hi if draw(st.booleans()) or kind == "noise" else lo
            img = img + (mask / 255.0) * (level - img)
        if draw(st.booleans()):
            img = cv2.GaussianBlur(img, (0, 0), draw(st.floats(0.3, 2.0)))
        img = img + rng.normal(0, draw(st.floats(0, 5)), img.shape)
        if draw(st.integers(0, 5)) == 0:  # NaN / inf pixels
            img[rng.integers(0, h), rng.integers(0, w)] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
    with np.errstate(invalid="ignore"):
        if dtype == "bool":
            return img > np.nanmean(img) if img.size else img.astype(bool)
        if dtype == "object":
            return img.astype(object)
        if np.dtype(dtype).kind in "ui":
            info = np.iinfo(dtype)
            return np.clip(np.nan_to_num(img, nan=0.0, posinf=info.max, neginf=0), 0, min(info.max, 1e6)).astype(dtype)
        return img.astype(dtype)


def _finite(x) -> bool:
    return x is None or bool(np.all(np.isfinite(np.asarray(x, dtype=np.float64))))


def _check_measurements(ms) -> None:
    for m in ms:
        assert np.isfinite(m.sigma_px) and m.sigma_px > 0, m.sigma_px
        for c in m.candidates:
            assert _finite(c.center) and _finite(c.normal)
        if m.selected is not None:
            assert _finite(m.selected.center) and _finite(m.selected.normal)
            assert (m.center_cov_mm2 is None) == (m.normal_cov is None)
            if m.center_cov_mm2 is None:
                assert m.notes, "an undetermined covariance says why"
        assert _finite(m.center_cov_mm2) and _finite(m.normal_cov)
    try:
        p = E.plate_normal(ms)
    except E.EstimateError:
        return
    assert _finite(p.normal) and np.isfinite(p.sigma_deg)


@settings(max_examples=200, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
@given(images())
def test_image_path_is_finite_or_an_estimate_error(img):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            det = E.detect_holes(img)
        except E.EstimateError:
            pass
        else:
            for b in det.blobs:
                assert _finite(b.centroid) and np.isfinite(b.area_px) and _finite(tuple(b.ellipse))
        try:
            ms = E.measure(img, CAMERA, TARGET)
        except E.EstimateError as exc:
            event(f"measure: {type(exc).__name__}")
            return
        event(f"measure: {len(ms)} hole(s)")
        _check_measurements(ms)
