"""Balls on rendered images: the sphere chain's centre error against the truth and its bound.

One trial digitises a ball's noise-free radiance (one of the geometry's
renders) with a fresh draw of the sensor's noise (:func:`render.apply_sensor`)
and measures it three ways: the sphere chain (:func:`estimate.measure_spheres`,
the limb detector and the three-parameter outline fit), the same chain with
the step detector of the holes (``gradient``: what the edge model of a
through-hole makes of a limb), and the peer a user would write with OpenCV
(Otsu, ``cv2.findContours``, ``cv2.fitEllipse`` on the undistorted contour,
then the paper's closed form, eq. 56). The bound is the Cramer-Rao bound of
the centre for the limb points' noise (each point's sd from the detector
and the noise common to them), evaluated at the true centre:
``(J^T Sigma^-1 J)^-1`` with ``J`` the points' distances' derivative in the
centre (:func:`estimate.outline_distances`). Where the geometry has more
than one render, the renderer's own sampling noise (the limb points of two
renders' noise-free radiance differ by it: :func:`render_noise_px`) joins
each point's variance in the bound (``crb_mm2``; the sensor's alone:
``crb_sensor_mm2``): Monte Carlo pixel noise sits on the outline's pixels,
where the detector's noise estimate cannot see it, and a real camera has
none.
"""

from __future__ import annotations

import time

import cv2
import numpy as np
from scipy.spatial import cKDTree

import estimate
import render

from ..errors import ExperimentError


def opencv_sphere(image: np.ndarray, camera: estimate.Camera, radius_mm: float, polarity: str) -> np.ndarray:
    """The OpenCV peer: Otsu threshold, the largest contour, undistorted,
    ``cv2.fitEllipse``, then :func:`estimate.sphere_center` (mm, camera frame)."""
    img = np.asarray(image)
    img8 = img if img.dtype == np.uint8 else np.clip(255.0 * img / max(img.max(), 1), 0, 255).astype(np.uint8)
    flag = cv2.THRESH_BINARY_INV if polarity == "dark" else cv2.THRESH_BINARY
    _, mask = cv2.threshold(img8, 0, 255, flag + cv2.THRESH_OTSU)
    contours, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise ExperimentError("OpenCV found no contour")
    c = max(contours, key=len)[:, 0, :].astype(np.float64)
    pts = estimate.undistort_pixels(c, camera.K, camera.dist_coeffs)
    (cu, cv), (w, h), ang = cv2.fitEllipse(pts.astype(np.float32))
    conic = estimate.Conic.from_ellipse(cu, cv, w / 2, h / 2, np.deg2rad(ang))
    return estimate.sphere_center(conic, camera.K, radius_mm).center


def render_noise_px(scene: render.Scene, radiances: list[np.ndarray], kernel: str = "gaussian") -> float:
    """The renderer's sampling noise in the limb points (px): the points of
    two renders' noise-free radiance of the same ball, matched by position,
    differ by the two renders' noise; their RMS distance over sqrt(2)."""
    truth = render.frame_truth(scene).spheres[0].sphere
    polarity = "dark" if render.lighting_of(scene) == "silhouette" else "bright"
    pts = [estimate.measure_spheres(np.asarray(r, dtype=np.float64), scene.camera.intrinsics, truth.radius,
                                    polarity=polarity, edge_options={"kernel": kernel}, camera_jacobian=False,
                                    strict=True)[0].edges.xy for r in radiances[:2]]
    gap, _ = cKDTree(pts[1]).query(pts[0])
    same = gap < 0.1  # the same profile bin in both renders
    return float(np.sqrt(np.mean(gap[same] ** 2) / 2))


def centre_bound(m: estimate.SphereMeasurement, camera: estimate.Camera, center_true: np.ndarray,
                 extra_sigma_px: float = 0.0) -> np.ndarray:
    """The Cramer-Rao bound (3, 3, mm^2) of the centre for ``m``'s edge points'
    noise, plus an independent ``extra_sigma_px`` per point (the renderer's),
    at the true centre (module docstring)."""
    sigma, gains = estimate.edge_noise(m.edges)
    W = estimate.noise_whitening(np.sqrt(np.asarray(sigma, dtype=np.float64) ** 2 + extra_sigma_px ** 2), gains)
    J = W @ estimate.outline_distances(m.edges_undistorted, camera.K, m.target.radius_mm, center_true)[1]
    return np.linalg.inv(J.T @ J)


def sphere_trial(scene: render.Scene, radiance: np.ndarray, seed: int, baselines: bool = True,
                 kernel: str = "gaussian", render_sigma_px: float = 0.0) -> dict:
    """One draw of the sensor's noise on a ball's radiance: each method's
    centre error (mm, camera frame), the bound, the chain's own sds and time;
    ``kernel`` is the limb detector's blur model (``"disc"`` for a thin lens)."""
    image = render.apply_sensor(radiance, scene.sensor, seed)
    truth = render.frame_truth(scene).spheres[0].sphere
    camera = scene.camera.intrinsics
    polarity = "dark" if render.lighting_of(scene) == "silhouette" else "bright"
    t0 = time.perf_counter()
    m = estimate.measure_spheres(image, camera, truth.radius, polarity=polarity, edge_options={"kernel": kernel},
                                 strict=True)[0]
    seconds = time.perf_counter() - t0
    crb = centre_bound(m, camera, truth.center, render_sigma_px)
    out = {
        "seed": int(seed), "error_mm": (m.center_mm - truth.center).tolist(),
        "closed_form_error_mm": (m.closed_form.center - truth.center).tolist(),
        "crb_mm2": crb.tolist(), "crb_sensor_mm2": centre_bound(m, camera, truth.center).tolist(),
        "render_sigma_px": float(render_sigma_px), "sd_mm": m.sigma_center_mm.tolist(), "chi2_per_dof": m.outline_fit.chi2_per_dof,
        "n_points": m.outline_fit.n_points, "blur_px": m.edges.profile_sigma_px, "seconds": seconds,
        "outline_radius_px": float(np.sqrt(m.fit.ellipse.a * m.fit.ellipse.b)),
    }
    if baselines:
        t0 = time.perf_counter()
        g = estimate.measure_spheres(image, camera, truth.radius, polarity=polarity, detector="gradient",
                                     camera_jacobian=False, strict=True)[0]
        out["gradient_error_mm"] = (g.center_mm - truth.center).tolist()
        out["gradient_seconds"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        out["opencv_error_mm"] = (opencv_sphere(image, camera, truth.radius, polarity) - truth.center).tolist()
        out["opencv_seconds"] = time.perf_counter() - t0
    return out


def sphere_cell(trials: list[dict]) -> dict:
    """Statistics of one geometry's trials: median and RMS of the centre
    error's length (mm), the RMS of the bound's ``sqrt(trace)``, their ratio,
    the depth's, and the baselines' medians."""
    def norms(key):
        return np.linalg.norm(np.array([t[key] for t in trials]), axis=1)

    err = np.array([t["error_mm"] for t in trials])
    crb = np.array([t["crb_mm2"] for t in trials])
    e = norms("error_mm")
    bound = np.sqrt(np.mean(np.trace(crb, axis1=1, axis2=2)))
    out = {
        "n": len(trials), "median_error_mm": float(np.median(e)), "rms_error_mm": float(np.sqrt(np.mean(e**2))),
        "rms_crb_mm": float(bound), "ratio": float(np.sqrt(np.mean(e**2)) / bound),
        "rms_crb_sensor_mm": float(np.sqrt(np.mean([np.trace(t.get("crb_sensor_mm2", t["crb_mm2"])) for t in trials]))),
        "render_sigma_px": float(trials[0].get("render_sigma_px", 0.0)),
        "depth_mean_error_mm": float(np.mean(err[:, 2])),
        "depth_ratio": float(np.sqrt(np.mean(err[:, 2] ** 2)) / np.sqrt(np.mean(crb[:, 2, 2]))),
        "closed_form_median_error_mm": float(np.median(norms("closed_form_error_mm"))),
        "chi2_per_dof": float(np.median([t["chi2_per_dof"] for t in trials])),
        "outline_radius_px": float(np.median([t["outline_radius_px"] for t in trials])),
        "seconds": float(np.median([t["seconds"] for t in trials])),
    }
    if "gradient_error_mm" in trials[0]:
        out["gradient_median_error_mm"] = float(np.median(norms("gradient_error_mm")))
        out["opencv_median_error_mm"] = float(np.median(norms("opencv_error_mm")))
        out["gradient_seconds"] = float(np.median([t["gradient_seconds"] for t in trials]))
        out["opencv_seconds"] = float(np.median([t["opencv_seconds"] for t in trials]))
    return out


__all__ = ["sphere_trial", "sphere_cell", "centre_bound", "render_noise_px", "opencv_sphere"]
