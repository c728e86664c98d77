"""Section V-A of the paper, reproduced to its printed precision.

Each expected value below is the paper's printed number; the tolerance is
half a unit of its last printed digit unless the comment says why more. The
printed example has typos; the consistent values are tested and the typos
are listed in README.md ("Typos in the paper").
"""

import numpy as np
import pytest

import estimate as E
from tests.support.paper import (
    H_MOVE,
    K_SPHERE,
    PRINTED_ELLIPSE_1,
    PRINTED_ELLIPSE_2,
    PRINTED_SPHERE_ELLIPSE,
    RADIUS,
    SPHERE_CENTER,
    SPHERE_RADIUS,
    T_CW_1,
    T_CW_2,
    circle_in_camera,
)

K1 = np.eye(3)  # effective focal length e = 1: image frame = normalised coordinates


def _ellipse_prime(A, B, C, D, E_, F):
    """(a', h', b', g', f', d') of eq. 1 from A u^2 + B uv + C v^2 + D u + E v + F."""
    return (A, B / 2, C, D / 2, E_ / 2, F)


def _cone_matrix(c):
    return np.array([[c["a"], c["h"], c["g"]], [c["h"], c["b"], c["f"]], [c["g"], c["f"], c["c"]]])


@pytest.fixture(scope="module")
def cone1():
    return E.paper_cone_coefficients(_ellipse_prime(*PRINTED_ELLIPSE_1), (0, 0, -1))


def test_va1_cone_coefficients(cone1):
    printed = {"a": 204.024, "b": 225.000, "c": 66.976, "2f": -177.452, "2g": -127.567, "2h": -102.452,
               "2u": -127.567, "2v": -177.452, "2w": 133.952, "d": 66.976}
    # Typo: the paper prints 2v = +177.452; eq. 3 gives v = gamma^2 f' = f' < 0.
    for key, value in printed.items():
        got = 2 * cone1[key[1]] if key.startswith("2") else cone1[key]
        assert got == pytest.approx(value, abs=5e-4), key


def test_va1_lambdas_and_plane(cone1):
    lam, _ = E.cone_canonical_form(_cone_matrix(cone1))
    assert lam == pytest.approx([274.281, 225.000, -3.281], abs=5e-4)
    l, n, face_on = E.plane_coefficients(lam)
    assert not face_on
    assert float(l) == pytest.approx(0.421367, abs=5e-6)
    assert float(n) == pytest.approx(0.906890, abs=5e-6)


def test_va1_rotation_t1_up_to_column_signs(cone1):
    _, T1 = E.cone_canonical_form(_cone_matrix(cone1))
    printed = np.array([[-0.413957, 0.836516, -0.358998], [0.875989, 0.258819, -0.407009],
                        [-0.247554, -0.482963, -0.839919]])
    # Eigenvectors are defined up to sign: compare |dot| of matching columns.
    for j in range(3):
        assert abs(T1[:, j] @ printed[:, j]) == pytest.approx(1.0, abs=2e-6)


def test_va1_normals_and_position_from_printed_conic():
    conic = E.Conic.from_coefficients(*PRINTED_ELLIPSE_1)
    a, b = sorted(E.circle_pose(conic, K1, RADIUS), key=lambda c: abs(c.normal[1]))
    # the paper's l > 0 branch: the paper's V11 (it prints T1 [-0.421367 0 0.906890]^T, a sign
    # typo: that vector gives V12 below; +0.421367 gives V11).
    assert a.normal == pytest.approx([-0.5, 0.0, -0.866025], abs=2e-5)
    assert b.normal == pytest.approx([-0.1511, -0.7382, -0.6574], abs=1e-4)
    # 6-digit printed coefficients carry ~1e-5 relative error, so 1e-3 here.
    assert a.center == pytest.approx([11.830, 13.660, 27.811], abs=1e-3)


def test_va1_exact_setup_to_1e9():
    truth = circle_in_camera(T_CW_1)
    assert truth.center == pytest.approx([11.830, 13.660, 27.811], abs=5e-4)
    conic = E.project_circle(truth, K1)
    got = min(E.circle_pose(conic, K1, RADIUS), key=lambda c: np.linalg.norm(c.center - truth.center))
    assert np.linalg.norm(got.center - truth.center) < 1e-9 * np.linalg.norm(truth.center)
    assert np.linalg.norm(got.normal - truth.normal) < 1e-9


def test_va1_position_parameters_a_b_c_d(cone1):
    """Eq. 38 in the frame of eq. 36: A = lambda2, B = 0, C = -l n (lambda1 -
    lambda3), D = lambda1 l^2 + lambda3 n^2 (printed 225.0, 0, -106.066, 46.0)."""
    lam, _ = E.cone_canonical_form(_cone_matrix(cone1))
    l, n, _ = E.plane_coefficients(lam)
    A, C, D = lam[1], -l * n * (lam[0] - lam[2]), lam[0] * l**2 + lam[2] * n**2
    assert A == pytest.approx(225.0, abs=5e-3)
    assert C == pytest.approx(-106.066, abs=2e-3)
    assert D == pytest.approx(46.0, abs=5e-3)
    # eq. 40-41: Z'_o = A r / sqrt(B^2 + C^2 - A D) = 30.000, Y'_o = -C/A Z'_o = 14.142
    z = A * RADIUS / np.sqrt(C**2 - A * D)
    assert z == pytest.approx(30.000, abs=5e-3)
    assert -C / A * z == pytest.approx(14.142, abs=5e-3)


def test_va2_two_views_printed():
    q1 = E.Conic.from_coefficients(*PRINTED_ELLIPSE_1)
    q2 = E.Conic.from_coefficients(*PRINTED_ELLIPSE_2)
    sol = E.solve_two_views(q1, q2, K1, H_MOVE)
    assert sol.circle.radius == pytest.approx(4.000, abs=1e-3)
    assert sol.circle.center == pytest.approx([11.830, 13.660, 27.810], abs=2e-3)
    assert abs(sol.circle.normal @ np.array([-0.5, 0.0, -0.866025])) == pytest.approx(1.0, abs=1e-6)
    # eq. 48's two magnitudes, as printed; the printed conics' 6 digits move them by ~3e-4
    radii = sorted({abs(r.radius) for r in sol.roots})
    assert radii == pytest.approx([1.623, 4.000], abs=1e-3)
    accepted = [r for r in sol.roots if r.acceptable]
    assert len(accepted) == 1 and accepted[0].s1 == accepted[0].s2 == -1  # z''_o1 = -30, z''_o2 = -12.680


def test_va2_lambdas_second_view():
    c = E.paper_cone_coefficients(_ellipse_prime(*PRINTED_ELLIPSE_2), (0, 0, -1))
    # Typos: printed 2g = +37.062 (eq. 3: g = g' = -18.531) and 2w = 535.801 (= 2 d' = 535.808).
    assert 2 * c["g"] == pytest.approx(-37.062, abs=5e-4)
    assert 2 * c["w"] == pytest.approx(535.808, abs=5e-4)
    lam, _ = E.cone_canonical_form(_cone_matrix(c))
    # The printed lambda3 = -6.799 is 8e-4 off the printed cone's -6.7982 (a rounding
    # slip in the paper), hence 1e-3.
    assert lam == pytest.approx([378.363, 160.770, -6.799], abs=1e-3)
    l, n, _ = E.plane_coefficients(lam)
    # 6-digit inputs: l and n move by ~1e-6
    assert float(l) == pytest.approx(0.751624, abs=2e-6)
    assert float(n) == pytest.approx(0.659592, abs=2e-6)


def test_va2_exact_setup():
    truth1, truth2 = circle_in_camera(T_CW_1), circle_in_camera(T_CW_2)
    assert truth2.center == pytest.approx(truth1.center - [0, 0, H_MOVE], abs=1e-12)
    sol = E.solve_two_views(E.project_circle(truth1, K1), E.project_circle(truth2, K1), K1, H_MOVE)
    assert sol.circle.radius == pytest.approx(RADIUS, rel=1e-9)
    assert np.linalg.norm(sol.circle.center - truth1.center) < 1e-9 * 40
    assert sol.residual_mm < 1e-9
    # K = 1 / N_z = -1.154701 (printed), and p1 r = 30.000, p2 r = 12.680 (printed z''_o)
    assert 1 / sol.circle.normal[2] == pytest.approx(-1.154701, abs=5e-7)
    n = sol.circle.normal
    assert abs(n @ truth1.center) == pytest.approx(30.000, abs=5e-4)
    assert abs(n @ truth2.center) == pytest.approx(12.680, abs=1e-3)  # exact 12.6795


def test_va3_sphere():
    conic = E.Conic.from_coefficients(*PRINTED_SPHERE_ELLIPSE)
    sphere = E.sphere_center(conic, K_SPHERE, SPHERE_RADIUS)
    assert sphere.center == pytest.approx(SPHERE_CENTER, abs=5e-4)
    # cone in the camera frame: K^T Q K, printed a=300, b=255 (typo: printed 225), c=200,
    # 2f=-300, 2g=-240, 2h=-200; eigenvalues 380, 380, -5; z'_o = 43.875.
    A, B, C, D, E_, F = PRINTED_SPHERE_ELLIPSE
    Q = np.array([[A, B / 2, D / 2], [B / 2, C, E_ / 2], [D / 2, E_ / 2, F]])
    cone = K_SPHERE.T @ Q @ K_SPHERE / 9.0  # the paper's scale (image plane z = 3)
    assert cone == pytest.approx(np.array([[300, -100, -120], [-100, 255, -150], [-120, -150, 200]]), abs=1e-9)
    lam, T1 = E.cone_canonical_form(cone)
    assert lam == pytest.approx([380, 380, -5], abs=1e-9)
    assert abs(T1[:, 2] @ [0.455842, 0.569803, 0.683763]) == pytest.approx(1.0, abs=1e-6)
    assert np.linalg.norm(sphere.center) == pytest.approx(43.875, abs=5e-4)


def test_va3_sphere_exact():
    truth = E.Sphere(SPHERE_CENTER, SPHERE_RADIUS)
    got = E.sphere_center(E.project_sphere(truth, K_SPHERE), K_SPHERE, SPHERE_RADIUS)
    assert np.linalg.norm(got.center - truth.center) < 1e-9 * np.linalg.norm(truth.center)
