"""The vectorised Jacobi eigensolver agrees with LAPACK's eigh."""

import numpy as np
import pytest

from estimate.solver import eigh3


def _check(A, atol):
    w, V = eigh3(A)
    w_ref = np.linalg.eigh(A)[0]
    assert np.abs(w - w_ref).max() <= atol
    assert np.all(np.diff(w, axis=-1) >= 0)
    recon = np.einsum("...ij,...j,...kj->...ik", V, w, V)
    assert np.abs(recon - A).max() <= atol
    assert np.abs(np.einsum("...ji,...jk->...ik", V, V) - np.eye(3)).max() <= 1e-14


def test_random_symmetric():
    A = np.random.default_rng(0).normal(size=(5000, 3, 3))
    _check(A + np.swapaxes(A, -1, -2), 1e-13)


@pytest.mark.parametrize(
    "A",
    [
        np.diag([1.0, 1.0, -0.5]),  # a double eigenvalue (the face-on cone)
        np.diag([2.0, -1.0, 2.0]),
        np.eye(3),
        np.zeros((3, 3)),
        np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),  # equal diagonal, 45 deg
        np.array([[1e-300, 0, 0], [0, 1.0, 1e-200], [0, 1e-200, 1.0]]),
    ],
)
def test_degenerate_and_special(A):
    _check(A[None], 1e-15)


def test_shape_preserved():
    A = np.broadcast_to(np.diag([3.0, 1.0, 2.0]), (2, 4, 3, 3))
    w, V = eigh3(A)
    assert w.shape == (2, 4, 3) and V.shape == (2, 4, 3, 3)
    assert np.array_equal(w[1, 2], [1.0, 2.0, 3.0])
