"""The sphere chain (Section IV on images) against exact outlines and small renders.

Renders: balls of 20 mm at 400-600 mm before a 160 x 120 camera (fx = 500 px:
outlines of 17-25 px radius), silhouetted against the back light or lit
by a uniform field (``render.sphere_scene``), 16 spp, the ccd_1990 sensor;
~0.2 s each.
"""

import numpy as np
import pytest

import estimate
import render
from estimate import (
    Camera,
    FeatureNotFoundError,
    InvalidInputError,
    Sphere,
    SphereTarget,
    fit_sphere_outline,
    measure_spheres,
    project_sphere,
)

SMALL = render.CameraSpec(width=160, height=120, fx=500.0, fy=500.0, cx=79.5, cy=59.5, distortion=(0.0,) * 5)


def _frame(center, radius=20.0, lighting="silhouette", distortion=(0.0,) * 5, seed=3, balls=None):
    cam = SMALL.__class__(**{**SMALL.__dict__, "distortion": tuple(distortion)})
    specs = balls or (render.SphereSpec(center, radius),)
    scene = render.sphere_scene(specs, lighting, camera=cam)
    return scene, render.render(scene, spp=16, seed=seed)


def test_outline_fit_recovers_an_exact_sphere():
    K = np.array([[900.0, 0.0, 320.0], [0.0, 880.0, 240.0], [0.0, 0.0, 1.0]])
    truth = Sphere(np.array([40.0, -25.0, 520.0]), 15.0)
    pts = project_sphere(truth, K).boundary_points(120)
    fit = fit_sphere_outline(pts, K, 15.0, truth.center + [2.0, -1.5, 30.0], sigma_px=0.05)
    np.testing.assert_allclose(fit.sphere.center, truth.center, atol=1e-7)
    assert fit.rms_px < 1e-9
    # the covariance is the bound for the stated noise: it scales as sigma^2
    fit2 = fit_sphere_outline(pts, K, 15.0, truth.center, sigma_px=0.1)
    np.testing.assert_allclose(fit2.covariance, 4 * fit.covariance, rtol=1e-6)


def test_outline_fit_covariance_matches_monte_carlo():
    K = np.array([[700.0, 0.0, 320.0], [0.0, 700.0, 240.0], [0.0, 0.0, 1.0]])
    truth = Sphere(np.array([-30.0, 20.0, 450.0]), 20.0)
    conic = project_sphere(truth, K)
    base = conic.boundary_points(90)
    e = conic.to_ellipse()
    normals = base - [e.cu, e.cv]
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    rng = np.random.default_rng(0)
    errs = []
    for _ in range(200):
        pts = base + rng.normal(0.0, 0.1, len(base))[:, None] * normals
        errs.append(fit_sphere_outline(pts, K, 20.0, truth.center, sigma_px=0.1).sphere.center - truth.center)
    cov = fit_sphere_outline(base, K, 20.0, truth.center, sigma_px=0.1).covariance
    # 200 draws: the depth variance to +-20 % (4 sd of its estimate)
    assert 0.8 < np.var(np.array(errs)[:, 2]) / cov[2, 2] < 1.25


@pytest.mark.rendered
@pytest.mark.parametrize("lighting", ["silhouette", "lit"])
def test_sphere_centre_within_its_noise(lighting):
    scene, frame = _frame((8.0, -5.0, 500.0), lighting=lighting)
    ms = measure_spheres(frame.image, scene.camera.intrinsics, 20.0)
    assert len(ms) == 1 and not ms.failures and ms[0].id == "sphere0"
    m = ms[0]
    truth = frame.truth.spheres[0].sphere
    err = m.center_mm - truth.center
    sd = m.sigma_center_mm
    # the depth sd is ~0.1 mm here (a 20 px outline): 4 sd per axis
    assert np.all(np.abs(err) < 4 * sd + 1e-3), (err, sd)
    assert 0.3 < m.outline_fit.chi2_per_dof < 3.0
    assert m.edges.method == "limb"


@pytest.mark.rendered
def test_distortion_is_compensated():
    scene, frame = _frame((25.0, 15.0, 450.0), distortion=(-0.3, 0.0, 0.0, 0.0, 0.0))
    truth = frame.truth.spheres[0].sphere
    m = measure_spheres(frame.image, scene.camera.intrinsics, 20.0)[0]
    raw = measure_spheres(frame.image, scene.camera.intrinsics, 20.0, compensate_distortion=False)[0]
    err, err_raw = np.linalg.norm(m.center_mm - truth.center), np.linalg.norm(raw.center_mm - truth.center)
    assert err < 4 * np.linalg.norm(m.sigma_center_mm) + 1e-3
    assert err_raw > 5 * err  # uncompensated, the barrel shrinks the outline: the ball moves back


@pytest.mark.rendered
def test_result_fields_and_calibration_share():
    scene, frame = _frame((0.0, 0.0, 400.0))
    m = measure_spheres(frame.image, scene.camera.intrinsics, 20.0)[0]
    names = ["fx", "fy", "cx", "cy", "k1", "r0x"]
    cov = np.diag([4.0, 4.0, 1.0, 1.0, 1e-4, 1e-6])
    d = m.to_dict(names, cov)
    assert set(d) >= {"id", "center_mm", "center_cov_mm2", "u_mm"}
    assert set(d["u_mm"]) == {"edge", "calibration", "total"}
    u = {k: np.asarray(v) for k, v in d["u_mm"].items()}
    np.testing.assert_allclose(u["total"] ** 2, u["edge"] ** 2 + u["calibration"] ** 2, rtol=1e-9)
    # fx and fy scale the outline: a relative sd of 2 / 500 moves the depth by about that share of 400 mm
    assert 0.5 * 1.6 < u["calibration"][2] < 2.0 * 1.6
    # centred on the axis, cx and cy move it sideways by z / f per px: ~0.8 mm
    assert 0.5 < u["calibration"][0] < 1.2
    assert np.allclose(m.calibration_cov_mm2(), 0.0)


@pytest.mark.rendered
def test_two_balls_matched_by_their_approximate_centres():
    balls = (render.SphereSpec((-40.0, 0.0, 600.0), 15.0), render.SphereSpec((45.0, 10.0, 450.0), 20.0))
    scene, frame = _frame(None, balls=balls)
    targets = [SphereTarget("right", 20.0, (40.0, 0.0, 460.0)), SphereTarget("left", 15.0, (-35.0, 0.0, 580.0))]
    ms = measure_spheres(frame.image, scene.camera.intrinsics, targets)
    assert [m.id for m in ms] == ["right", "left"]
    for m, truth in zip(ms, (frame.truth.spheres[1], frame.truth.spheres[0])):
        assert np.linalg.norm(m.center_mm - truth.sphere.center) < 4 * np.linalg.norm(m.sigma_center_mm) + 1e-3
    # without hints the target's balls are the blobs from left to right
    ms = measure_spheres(frame.image, scene.camera.intrinsics, [{"id": "a", "radius_mm": 15.0}, 20.0])
    assert [m.id for m in ms] == ["a", "sphere1"]


@pytest.mark.rendered
def test_bad_targets_and_images_raise_typed_errors():
    scene, frame = _frame((0.0, 0.0, 500.0))
    cam = scene.camera.intrinsics
    with pytest.raises(InvalidInputError, match="no sphere"):
        measure_spheres(frame.image, cam, [])
    with pytest.raises(InvalidInputError, match="unique"):
        measure_spheres(frame.image, cam, [SphereTarget("a", 5.0), SphereTarget("a", 6.0)])
    with pytest.raises(InvalidInputError, match="radius_mm"):
        measure_spheres(frame.image, cam, [{"id": "a"}])
    with pytest.raises(InvalidInputError, match="detector"):
        measure_spheres(frame.image, cam, 20.0, detector="canny")
    with pytest.raises(FeatureNotFoundError):
        measure_spheres(frame.image, cam, 20.0, polarity="bright")
    assert estimate.image_polarity(frame.image) == "dark"
    assert isinstance(cam, Camera)
