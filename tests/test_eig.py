"""dynamics.eig.generalized_eigh: the eigenpairs of K v = w2 M v by numpy alone."""
import numpy as np
import pytest
from scipy.linalg import eigh

from flexfmu.dynamics.eig import generalized_eigh


def test_eigenpairs_satisfy_the_problem_and_equal_scipys_eigenvalues():
    rng = np.random.default_rng(3)
    B = rng.standard_normal((7, 7))
    M = B @ B.T + 7 * np.eye(7)
    C = rng.standard_normal((7, 7))
    K = C + C.T
    w2, V = generalized_eigh(K, M)
    assert np.all(np.diff(w2) >= 0)
    np.testing.assert_allclose(V.T @ M @ V, np.eye(7), atol=1e-12)
    np.testing.assert_allclose(K @ V, M @ V * w2, atol=1e-11 * np.abs(K).max())
    np.testing.assert_allclose(w2, eigh(K, M, eigvals_only=True), rtol=1e-11, atol=1e-13)


def test_a_mass_matrix_that_is_not_positive_definite_is_refused():
    with pytest.raises(np.linalg.LinAlgError):
        generalized_eigh(np.eye(2), np.diag([1.0, -1.0]))
