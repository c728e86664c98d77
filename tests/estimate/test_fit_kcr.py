"""Kanatani's KCR bound and error measure (estimate.fit.kcr)."""

import numpy as np
import pytest

from estimate import Conic
from estimate import conic_vector, ellipse_residuals_and_jacobian, kanatani_error, kcr_bound, kcr_centre_bound, kcr_rms
from estimate.fit.kcr import centre_jacobian
from tests.support.ellipses import ECCENTRIC, GENERIC, ellipse_points


@pytest.mark.parametrize("e, arc", [(GENERIC, 360.0), (GENERIC, 120.0), (ECCENTRIC, 90.0)])
def test_kcr_centre_equals_cramer_rao_of_the_geometric_model(e, arc):
    """Two independent derivations of the same bound: Kanatani's conic-vector
    formula mapped to the centre, and sigma^2 (J^T J)^-1 of the orthogonal-
    distance model (cu, cv, a, b, theta). They agree to rounding (1e-6 relative:
    the 6x6 pseudo-inverse squares the design's conditioning)."""
    P = ellipse_points(e, 50, arc)
    C = Conic.from_ellipse(*e)
    sigma = 0.3
    _, J = ellipse_residuals_and_jacobian(P, np.array(e))
    crb = sigma**2 * np.linalg.inv(J.T @ J)[:2, :2]
    np.testing.assert_allclose(kcr_centre_bound(P, C, sigma), crb, rtol=1e-6, atol=1e-12 * np.abs(crb).max())


def test_kcr_structure_and_scaling():
    P = ellipse_points(GENERIC, 40, 200.0)
    C = Conic.from_ellipse(*GENERIC)
    V = kcr_bound(P, C, 0.1)
    theta = conic_vector(C)
    assert np.allclose(V, V.T, rtol=0, atol=1e-15 * np.abs(V).max())
    assert np.linalg.norm(V @ theta) < 1e-14 * np.linalg.norm(V)  # tangent space: theta is its null vector
    ev = np.linalg.eigvalsh(V)
    assert ev[0] > -1e-15 * ev[-1] and np.sum(ev > 1e-12 * ev[-1]) == 5  # rank 5, PSD
    np.testing.assert_allclose(kcr_bound(P, C, 0.3), 9 * V, rtol=1e-12)  # proportional to sigma^2
    # The centre bound does not depend on Kanatani's scale f0 (an arbitrary constant).
    np.testing.assert_allclose(kcr_centre_bound(P, C, 0.1, f0=1.0), kcr_centre_bound(P, C, 0.1, f0=600.0), rtol=1e-6)
    r_conic, r_centre = kcr_rms(P, C, 0.1)
    assert r_conic == pytest.approx(np.sqrt(np.trace(V)), rel=1e-12)
    assert r_centre == pytest.approx(np.sqrt(np.trace(kcr_centre_bound(P, C, 0.1))), rel=1e-12)


def test_centre_jacobian_against_finite_differences():
    theta = conic_vector(Conic.from_ellipse(*GENERIC), 600.0)

    def centre(t):
        A, B, Cc, D, E, _ = t
        return -600.0 * np.linalg.solve([[A, B], [B, Cc]], [D, E])

    h = 1e-7
    num = np.column_stack([(centre(theta + h * ei) - centre(theta - h * ei)) / (2 * h) for ei in np.eye(6)])
    np.testing.assert_allclose(centre_jacobian(theta, 600.0), num, rtol=1e-5, atol=1e-6 * np.abs(num).max())


def test_kanatani_error_is_sign_free_and_orthogonal():
    theta = conic_vector(Conic.from_ellipse(*GENERIC))
    rng = np.random.default_rng(0)
    d = rng.normal(size=6) * 1e-3
    d -= (d @ theta) * theta
    est = theta + d
    err = kanatani_error(est, theta)
    assert abs(err @ theta) < 1e-15
    np.testing.assert_allclose(err, d / np.linalg.norm(est), rtol=1e-9, atol=1e-18)  # rounding of 1e-3 differences
    np.testing.assert_allclose(kanatani_error(-3.0 * est, theta), err, rtol=1e-9, atol=1e-18)
    assert np.allclose(kanatani_error(theta, theta), 0.0, atol=1e-15)  # a few ulps of a unit vector
