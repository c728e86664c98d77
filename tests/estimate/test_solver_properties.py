"""Property tests of the closed-form solver on exact conics.

Exact conics come from our own forward model (circle -> homography -> conic,
``estimate.forward.projection``), which shares no code with the inverse solver.
One of the two returned circles must match the truth to 1e-9 relative: the
round-off of a 3x3 symmetric eigendecomposition is ~1e-15, amplified by the
conditioning of the cone (worst at 85 degree tilts and tiny, distant circles),
so 1e-9 leaves ~3 orders of margin while any formula error shows at 1e-3+.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import estimate as E
from tests.support.circles import best_branch_errors, random_circles, random_intrinsics, unit

REL = 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_random_circles_recovered(seed):
    rng = np.random.default_rng(seed)
    K = random_intrinsics(rng, skew=seed % 2 == 0)
    centers, normals, radii = random_circles(rng, 2000, fx=K[0, 0])
    Q = E.project_circles(centers, normals, radii, K)
    poses = E.circle_poses(Q, K, radii)
    dc, dn = best_branch_errors(poses.centers, poses.normals, centers, normals)
    assert dc.max() < REL and dn.max() < REL
    # conventions: unit normals facing the camera, centres in front
    assert np.allclose(np.linalg.norm(poses.normals, axis=-1), 1.0, atol=1e-14)
    assert np.all(np.einsum("nbi,nbi->nb", poses.normals, poses.centers) < 0)
    assert np.all(poses.centers[..., 2] > 0)


def test_both_branches_give_the_same_conic():
    rng = np.random.default_rng(11)
    K = random_intrinsics(rng)
    centers, normals, radii = random_circles(rng, 300, tilt_min_deg=5, fx=K[0, 0])
    poses = E.circle_poses(E.project_circles(centers, normals, radii, K), K, radii)
    Q0 = E.project_circles(centers, normals, radii, K)
    for b in range(2):
        Qb = E.project_circles(poses.centers[:, b], poses.normals[:, b], radii, K)
        assert np.abs(Qb - Q0).max() < 1e-9


def test_tilts_up_to_85_degrees():
    rng = np.random.default_rng(3)
    K = random_intrinsics(rng)
    centers, normals, radii = random_circles(rng, 2000, tilt_min_deg=80, tilt_max_deg=85, fx=K[0, 0])
    poses = E.circle_poses(E.project_circles(centers, normals, radii, K), K, radii)
    dc, dn = best_branch_errors(poses.centers, poses.normals, centers, normals)
    assert dc.max() < REL and dn.max() < REL


def test_line_of_sight_normal_is_face_on_case_iv():
    """Normal along the line of sight: a right circular cone (Case IV, eq. 33):
    both entries are the same circle."""
    rng = np.random.default_rng(5)
    K = random_intrinsics(rng)
    centers, _, radii = random_circles(rng, 500, fx=K[0, 0])
    normals = -unit(centers)
    poses = E.circle_poses(E.project_circles(centers, normals, radii, K), K, radii)
    assert poses.face_on.all()
    assert np.array_equal(poses.centers[:, 0], poses.centers[:, 1])
    dc, dn = best_branch_errors(poses.centers, poses.normals, centers, normals)
    assert dc.max() < REL and dn.max() < REL


@pytest.mark.parametrize("skew", [0.0, 1.5])
def test_centre_on_optical_axis_and_axis_aligned_ellipses(skew):
    """A circle centred on the optical axis, tilted about the camera's x or y axis:
    its ellipse is aligned with the image axes and centred near the principal point."""
    K = np.array([[1200.0, skew, 320.0], [0.0, 1180.0, 240.0], [0.0, 0.0, 1.0]])
    for axis in ("x", "y"):
        for tilt in np.deg2rad([0.0, 1.0, 10.0, 45.0, 85.0]):
            c, s = np.cos(tilt), np.sin(tilt)
            normal = [0.0, -s, -c] if axis == "x" else [-s, 0.0, -c]
            truth = E.Circle([0.0, 0.0, 800.0], normal, 20.0)
            got = E.circle_pose(E.project_circle(truth, K), K, 20.0)
            err = min(np.linalg.norm(g.center - truth.center) / 800 + np.linalg.norm(g.normal - truth.normal) for g in got)
            assert err < 2 * REL, (axis, tilt)


def test_image_plane_parallel_circle_off_axis():
    """Normal parallel to the optical axis, centre off axis: an oblique cone, not Case IV."""
    K = np.array([[1000.0, 0.0, 320.0], [0.0, 1000.0, 240.0], [0.0, 0.0, 1.0]])
    truth = E.Circle([150.0, -90.0, 700.0], [0.0, 0.0, -1.0], 25.0)
    got = E.circle_pose(E.project_circle(truth, K), K, 25.0)
    best = min(got, key=lambda g: np.linalg.norm(g.center - truth.center))
    assert np.linalg.norm(best.center - truth.center) < REL * 800
    assert np.linalg.norm(best.normal - truth.normal) < REL


def test_vectorised_matches_per_call():
    rng = np.random.default_rng(8)
    K = random_intrinsics(rng)
    centers, normals, radii = random_circles(rng, 50, fx=K[0, 0])
    Q = E.project_circles(centers, normals, radii, K)
    poses = E.circle_poses(Q, K, radii)
    for i in range(len(Q)):
        a, b = E.circle_pose(E.Conic(Q[i]), K, radii[i])
        # batched conics are not rescaled (scale-invariant math), per-call ones are:
        # round-off differs, well inside the solver's 1e-9 accuracy
        assert np.allclose(a.center, poses.centers[i, 0], rtol=1e-11, atol=0)
        assert np.allclose(b.normal, poses.normals[i, 1], rtol=0, atol=1e-11)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    x=st.floats(-400, 400), y=st.floats(-400, 400), z=st.floats(60, 3000),
    r=st.floats(1.0, 60.0), theta=st.floats(0.0, np.deg2rad(85)), phi=st.floats(0, 2 * np.pi),
)
def test_hypothesis_circles(x, y, z, r, theta, phi):
    K = np.array([[900.0, 0.7, 330.0], [0.0, 940.0, 250.0], [0.0, 0.0, 1.0]])
    center = np.array([x, y, z])
    if np.linalg.norm(center[:2]) > 0.8 * z or r > 0.3 * z:  # keep the whole circle well in front
        return
    # normal tilted by theta from the camera's -z axis (image-plane-parallel at theta = 0)
    normal = [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), -np.cos(theta)]
    truth = E.Circle(center, normal, r)
    try:
        conic = E.project_circle(truth, K)
    except E.DegenerateConicError:
        return  # plane (nearly) through the centre of projection: covered in test_solver_errors
    got = E.circle_pose(conic, K, r)
    err = min(np.linalg.norm(g.center - truth.center) / np.linalg.norm(center) for g in got)
    nerr = min(np.linalg.norm(g.normal - truth.normal) for g in got)
    # The documented error model (README, "Precision"): round-off grows as
    # eps (f / b)^2 with b the minor semi-axis in px; hypothesis also draws
    # sub-pixel-thin ellipses (1 mm circles at 3 m, 85 degrees), where a
    # pixel-frame conic holds only that much information about the depth.
    b = conic.to_ellipse().b
    tol = 1e-9 + 100 * np.finfo(float).eps * (K[0, 0] / b) ** 2
    # Within FACE_ON_L2 of the line of sight the two branches are snapped to one
    # (Case IV): the normal may then be off by up to sqrt(FACE_ON_L2) ~ 3.2e-7 rad.
    from estimate.solver.cone import FACE_ON_L2

    assert err < tol and nerr < tol + np.sqrt(FACE_ON_L2), (err, nerr, b)


def test_spheres_recovered():
    rng = np.random.default_rng(21)
    for _ in range(300):
        K = random_intrinsics(rng)
        d = unit([rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), 1.0])
        center = d * rng.uniform(50, 4000)
        radius = rng.uniform(0.5, 0.3 * center[2])
        truth = E.Sphere(center, radius)
        got = E.sphere_center(E.project_sphere(truth, K), K, radius)
        assert np.linalg.norm(got.center - center) < REL * np.linalg.norm(center)


def test_projected_center_is_not_the_ellipse_centre():
    K = np.array([[1000.0, 0.0, 320.0], [0.0, 1000.0, 240.0], [0.0, 0.0, 1.0]])
    truth = E.Circle([100.0, 50.0, 600.0], [0.5, 0.0, -0.866], 30.0)
    u, v = E.projected_center(truth, K)
    e = E.project_circle(truth, K).to_ellipse()
    assert (u, v) == pytest.approx(K[:2, :2] @ (truth.center[:2] / 600) + K[:2, 2], abs=1e-12)
    assert np.hypot(e.cu - u, e.cv - v) > 0.1  # perspective shifts the ellipse centre by tenths of a px


def test_select_coplanar_picks_the_common_normal():
    K = np.array([[1900.0, 0.0, 320.0], [0.0, 1900.0, 240.0], [0.0, 0.0, 1.0]])
    normal = unit([0.3, -0.2, -1.0])
    u, v = E.plane_basis(normal)
    origin = np.array([-90.0, -70.0, 864.0])
    cands = []
    for i in range(3):
        for j in range(3):
            c = origin + 80 * i * u + 70 * j * v
            cands.append(E.circle_pose(E.project_circle(E.Circle(c, normal, 12.5), K), K, 12.5))
    sel = E.select_coplanar(cands)
    assert np.linalg.norm(sel.common_normal - normal) < 1e-9
    assert sel.rms_deg < 1e-7
    assert sel.runner_up_rms_deg > 1.0  # the wrong branches disagree by degrees
    assert all(np.linalg.norm(c.normal - normal) < 1e-9 for c in sel.circles)
