"""The symmetric generalized eigenproblem by numpy alone (scipy.linalg's import costs
a fifth of a short run's process wall, and the build needs only this of it)."""
from __future__ import annotations

import numpy as np


def generalized_eigh(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """K v = w2 M v for symmetric K and SPD M: ascending w2 and M-orthonormal V
    (V^T M V = I, as scipy.linalg.eigh(K, M)), from the standard problem of
    L^-1 K L^-T with M = L L^T.  LinAlgError when M is not positive definite."""
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    A = Li @ K @ Li.T
    w2, Y = np.linalg.eigh(0.5 * (A + A.T))
    return w2, Li.T @ Y
