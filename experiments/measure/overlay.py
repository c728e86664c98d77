"""The picture of one measurement: the raw image with each fitted rim drawn
where the lens put it (the pose's rims projected, then distorted with the
calibration's coefficients), every hole's id, and the holes and blobs left
out marked with their reason; for balls, each fitted outline (the cone's
ellipse of the measured centre, distorted) and its id.

Colours (BGR): green the front rim of a used hole, cyan its back rim (thick
plate), orange a hole whose two branches are both reported, red a rejected
hole or an unmeasured blob (a cross at its centroid). The picture is scaled
up to at least :data:`MIN_WIDTH_PX` wide so that the labels stay readable.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

import estimate

from .result import MeasureResult

#: The overlay is at least this wide (px), by an integer zoom.
MIN_WIDTH_PX = 960
#: Points per drawn rim.
RIM_POINTS = 240
GREEN, CYAN, ORANGE, RED, WHITE = (60, 200, 60), (220, 200, 40), (0, 150, 255), (40, 40, 230), (255, 255, 255)
#: Sub-pixel bits of cv2's drawing.
SHIFT = 4


def display_image(image: np.ndarray) -> np.ndarray:
    """The image as 8-bit BGR, its own range stretched (0.1 and 99.9 percentiles)."""
    img = np.asarray(image, dtype=np.float64)
    lo, hi = np.percentile(img, [0.1, 99.9])
    g = np.clip((img - lo) / max(hi - lo, 1e-12) * 255.0, 0, 255).astype(np.uint8)
    return cv2.cvtColor(g, cv2.COLOR_GRAY2BGR)


def _short(reason: str) -> str:
    reason = reason.removeprefix("detection: ")
    head = reason.split(";")[0].split(":")[0].strip()
    for word, short in (("cut by the image border", "border"), ("partly covered", "covered"),
                        ("fit residual", "residual"), ("blob area", "area"),
                        ("shape", "shape"), ("normal", "normal"), ("not one ellipse", "not an ellipse"),
                        ("surplus", "surplus"), ("too small", "too small"), ("merged", "merged")):
        if word in reason[:60]:
            return short
    return head[:18]


def _id_text(i) -> str:
    return f"r{i[0]}c{i[1]}" if isinstance(i, tuple) else str(i)


def _poly(canvas, pts, zoom, colour, thickness):
    p = np.round(((pts + 0.5) * zoom - 0.5) * (1 << SHIFT)).astype(np.int32)
    cv2.polylines(canvas, [p.reshape(-1, 1, 2)], True, colour, thickness, cv2.LINE_AA, SHIFT)


def _text(canvas, text, at, zoom, colour, scale=0.45):
    x, y = int(round((at[0] + 0.5) * zoom)), int(round((at[1] + 0.5) * zoom))
    cv2.putText(canvas, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(canvas, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)


def rim_points(circle: estimate.Circle, K: np.ndarray, dist: np.ndarray, n: int = RIM_POINTS) -> np.ndarray:
    """``n`` points (px) of a camera-frame circle's image where the lens puts it."""
    pts = estimate.project_circle(circle, K).boundary_points(n)
    return estimate.distort_pixels(pts, K, dist) if np.any(dist != 0) else pts


def outline_points(sphere: estimate.Sphere, K: np.ndarray, dist: np.ndarray, n: int = RIM_POINTS) -> np.ndarray:
    """``n`` points (px) of a camera-frame ball's outline where the lens puts it."""
    pts = estimate.project_sphere(sphere, K).boundary_points(n)
    return estimate.distort_pixels(pts, K, dist) if np.any(dist != 0) else pts


def draw_overlay(image: np.ndarray, result: MeasureResult, target) -> np.ndarray:
    """The overlay (module docstring) as an 8-bit BGR array."""
    base = display_image(image)
    zoom = max(1, math.ceil(MIN_WIDTH_PX / base.shape[1]))
    canvas = cv2.resize(base, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_NEAREST)
    K, dist = result.camera.K, result.camera.dist_coeffs
    t = float(target.thickness_mm)
    for h in result.holes:
        if h.branch == 1:
            continue  # both branches image as the same rim
        r = target.radius_of(h.id) if target.contains(h.id) else None
        if r is None:
            continue
        colour = RED if h.rejected else ORANGE if h.branch is not None else GREEN
        front = estimate.Circle(h.center_mm, h.normal, r)
        pts = rim_points(front, K, dist)
        width = 2 if zoom >= 2 else 1
        _poly(canvas, pts, zoom, colour, width)
        if t > 0:
            back = estimate.Circle(h.center_mm - t * h.normal, h.normal, r)
            _poly(canvas, rim_points(back, K, dist), zoom, RED if h.rejected else CYAN, width)
        label = _id_text(h.id) + (f" X {_short(h.rejected)}" if h.rejected else "") + \
            (" (2 branches)" if h.branch is not None else "")
        _text(canvas, label, (pts[:, 0].min(), pts[:, 1].min() - 2), zoom, RED if h.rejected else WHITE)
    for ball in result.spheres:
        pts = outline_points(estimate.Sphere(ball.center_mm, ball.radius_mm), K, dist)
        _poly(canvas, pts, zoom, GREEN, 2 if zoom >= 2 else 1)
        _text(canvas, str(ball.id), (pts[:, 0].min(), pts[:, 1].min() - 2), zoom, WHITE)
    for b in result.rejected_blobs:
        u, v = b.centroid_px
        c = (int(round((u + 0.5) * zoom)), int(round((v + 0.5) * zoom)))
        cv2.drawMarker(canvas, c, RED, cv2.MARKER_TILTED_CROSS, 4 * zoom + 8, 2, cv2.LINE_AA)
        name = "" if b.id is None else _id_text(b.id) + " "
        _text(canvas, f"{name}{_short(b.reason)}", (u + 6, v + 10 / zoom), zoom, RED)
    legend = ("green: fitted outline" if result.spheres else "green: fitted front rim") + \
        (", cyan: back rim" if t > 0 else "") + ("" if result.spheres else ", orange: branch not chosen") + \
        ", red X: left out (reason)"
    h_px = canvas.shape[0]
    cv2.rectangle(canvas, (0, h_px - 22), (canvas.shape[1], h_px), (0, 0, 0), -1)
    cv2.putText(canvas, legend, (6, h_px - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.45, WHITE, 1, cv2.LINE_AA)
    return canvas


__all__ = ["draw_overlay", "display_image", "rim_points", "outline_points", "MIN_WIDTH_PX"]
