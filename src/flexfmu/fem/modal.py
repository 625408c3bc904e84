r"""Undamped modal analysis K phi = omega^2 M phi.

Two solution paths with the same result type:

* :func:`modes_dense` - ``scipy.linalg.eigh`` on dense copies with
  ``subset_by_index`` (LAPACK ?sygvx); for small models, requires M
  positive definite.
* :func:`modes_sparse` - ``scipy.sparse.linalg.eigsh`` in shift-invert mode
  (Lanczos on (K - sigma M)^{-1} M; Ericsson & Ruhe 1980; Bathe 2014,
  "Finite Element Procedures", Ch. 11) with a small *negative* shift
  sigma, so that K - sigma M = K + |sigma| M is positive definite even for
  free-free structures whose K is singular.  Since all eigenvalues are
  >= 0 > sigma, the eigenvalues nearest sigma are exactly the lowest ones.

:func:`modes` picks one by model size.  Both finish with a Rayleigh-Ritz
step on the computed subspace so that the returned shapes satisfy
Phi^T M Phi = I to round-off and degenerate (e.g. rigid-body) modes are
M-orthogonal.

Rigid-body modes
----------------
One mode beyond ``count`` is computed as a reference.  Sorting the circular
frequencies |omega_i| ascending, the rigid-body modes are the modes below
the last "gap" ``|omega_i| < rigid_ratio * |omega_{i+1}|`` (default
rigid_ratio = 1e-3): every mode below the gap has a frequency less than
rigid_ratio times that of the first elastic mode.  Numerical rigid-body
eigenvalues are ~eps ||K|| / ||M|| and scatter in sign; ``omega`` reports
sqrt(|lambda|).  The solvers compute at least ``REFERENCE_MODES`` = 7 modes
(six rigid-body modes of one free body and one elastic reference) whatever
``count``, so that a small ``count`` on a free body still finds the gap: its
modes are all classified rigid, not elastic.  A mechanism with more than six
zero-frequency modes needs ``count`` at least that number.

Units: eigenvalues lambda = omega^2 [rad^2/s^2], ``omega`` [rad/s],
``frequency_hz`` [Hz]; shapes in the units of the DOFs (m, rad) scaled by
kg^(-1/2) (mass normalisation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..problems import FEMError, Problems

__all__ = ["ModalResult", "modes", "modes_dense", "modes_sparse", "classify_rigid", "default_shift",
           "DENSE_LIMIT"]

#: Models with at most this many DOFs are solved densely by :func:`modes`.
DENSE_LIMIT = 600
#: The fewest modes computed for the rigid/elastic split (module docstring).
REFERENCE_MODES = 7


@dataclass(frozen=True, eq=False)
class ModalResult:
    """Modes sorted by ascending eigenvalue.

    ``eigenvalues``: lambda_i = omega_i^2 [rad^2/s^2], shape (count,);
    ``shapes``: (n_dofs, count) mass-normalised mode shapes (Phi^T M Phi = I),
    sign fixed by :func:`normalize_signs` (the first entry of at least half
    the largest magnitude is positive);
    ``rigid``: bool mask of rigid-body modes (always the leading ones).
    """

    eigenvalues: np.ndarray
    shapes: np.ndarray
    rigid: np.ndarray

    @property
    def omega(self) -> np.ndarray:
        """Circular frequencies sqrt(|lambda|) [rad/s]."""
        return np.sqrt(np.abs(self.eigenvalues))

    @property
    def frequency_hz(self) -> np.ndarray:
        """Natural frequencies omega / (2 pi) [Hz]."""
        return self.omega / (2.0 * math.pi)

    @property
    def n_rigid(self) -> int:
        return int(np.count_nonzero(self.rigid))

    @property
    def n_elastic(self) -> int:
        return int(self.rigid.size - self.n_rigid)

    @property
    def elastic_omega(self) -> np.ndarray:
        """Circular frequencies of the elastic modes [rad/s]."""
        return self.omega[~self.rigid]

    @property
    def elastic_frequency_hz(self) -> np.ndarray:
        """Natural frequencies of the elastic modes [Hz]."""
        return self.frequency_hz[~self.rigid]

    @property
    def elastic_shapes(self) -> np.ndarray:
        """(n_dofs, n_elastic) mass-normalised elastic mode shapes."""
        return self.shapes[:, ~self.rigid]

    @property
    def rigid_shapes(self) -> np.ndarray:
        """(n_dofs, n_rigid) mass-normalised rigid-body mode shapes."""
        return self.shapes[:, self.rigid]


def classify_rigid(omega: np.ndarray, rigid_ratio: float = 1e-3) -> np.ndarray:
    """Bool mask of rigid-body modes for ascending frequencies ``omega`` [rad/s].

    Modes up to and including index i are rigid for the largest i with
    |omega_i| < rigid_ratio |omega_{i+1}| (see module docstring).  The last
    entry is never classified rigid (it is the reference).
    """
    w = np.abs(np.asarray(omega, dtype=float))
    mask = np.zeros(w.size, dtype=bool)
    gaps = np.flatnonzero(w[:-1] < rigid_ratio * w[1:])
    if gaps.size:
        mask[:gaps[-1] + 1] = True
    return mask


def default_shift(K, M) -> float:
    """Default shift sigma [rad^2/s^2] of :func:`modes_sparse`.

    sigma = -1e-8 * max_i(K_ii / M_ii): negative, far below the
    largest eigenvalue so that K - sigma M stays well conditioned
    (condition ~1e8) and small enough that the lowest elastic eigenvalues
    are well separated after the spectral transformation.
    """
    kd = np.asarray(sp.csr_matrix(K).diagonal(), dtype=float)
    md = np.asarray(sp.csr_matrix(M).diagonal(), dtype=float)
    ok = (md > 0) & (kd > 0)
    if not np.any(ok):
        return -1.0
    return -1e-8 * float(np.max(kd[ok] / md[ok]))


def _check(K, M, count, rigid_ratio, owner: str) -> int:
    p = Problems(owner)
    n = None
    for name, A in (("K", K), ("M", M)):
        shape = getattr(A, "shape", None)
        if shape is None or len(shape) != 2 or shape[0] != shape[1] or shape[0] == 0:
            p.add(name, f"must be a non-empty square matrix, got shape {shape}")
            continue
        if n is None:
            n = shape[0]
        elif shape[0] != n:
            p.add(name, f"shape {shape} does not match K {(n, n)}")
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        p.add("count", f"must be an integer >= 1, got {count!r}")
    elif n is not None and count > n:
        p.add("count", f"must not exceed the number of DOFs ({n}), got {count}")
    r = p.number("rigid_ratio", rigid_ratio)
    if r is not None and not (0.0 < r < 1.0):
        p.add("rigid_ratio", f"must be in (0, 1), got {r!r}")
    p.raise_if_any()
    for name, A in (("K", K), ("M", M)):
        A = sp.csr_matrix(A)
        scale = abs(A).max()
        if scale == 0.0 and name == "M":
            p.add(name, "is zero")
        elif abs(A - A.T).max() > 1e-10 * scale:
            p.add(name, "must be symmetric")
        elif not np.all(np.isfinite(A.data)):
            p.add(name, "contains non-finite entries")
    p.raise_if_any()
    return int(n)


def normalize_signs(phi: np.ndarray, fraction: float = 0.5) -> np.ndarray:
    """Columns of ``phi`` with their sign fixed: the first entry (in DOF order)
    whose magnitude is at least ``fraction`` of the column's largest is made
    positive.

    Why not "the largest entry positive": symmetric structures have mode
    shapes with two entries of equal magnitude and opposite sign, and
    round-off (CPU, BLAS) then picks which one is largest, flipping the
    sign.  The first entry above half the maximum is decided by a margin of
    half the maximum, so round-off cannot flip it unless an entry sits
    within round-off of exactly ``fraction`` of the maximum.
    """
    phi = np.array(phi, dtype=float, copy=True)
    if phi.size == 0:
        return phi
    mag = np.abs(phi)
    big = mag >= fraction * mag.max(axis=0, keepdims=True)
    first = np.argmax(big, axis=0)                    # first True per column
    signs = np.sign(phi[first, np.arange(phi.shape[1])])
    signs[signs == 0] = 1.0                           # an all-zero column stays as it is
    return phi * signs


def _finish(K, M, vectors: np.ndarray, count: int, rigid_ratio: float) -> ModalResult:
    """Rayleigh-Ritz on span(vectors), classification, normalisation."""
    KV = K @ vectors
    MV = M @ vectors
    kr = vectors.T @ KV
    mr = vectors.T @ MV
    kr = 0.5 * (kr + kr.T)
    mr = 0.5 * (mr + mr.T)
    lam, q = sla.eigh(kr, mr)
    phi = vectors @ q
    phi = normalize_signs(phi)
    rigid = classify_rigid(np.sqrt(np.abs(lam)), rigid_ratio)
    lam, phi, rigid = lam[:count].copy(), phi[:, :count].copy(), rigid[:count].copy()
    for a in (lam, phi, rigid):
        a.setflags(write=False)
    return ModalResult(eigenvalues=lam, shapes=phi, rigid=rigid)


def modes_dense(K, M, count: int, *, rigid_ratio: float = 1e-3) -> ModalResult:
    """Lowest ``count`` modes by dense ``scipy.linalg.eigh`` (subset by index).

    ``K`` [N/m ...], ``M`` [kg ...] symmetric (dense or sparse), M positive
    definite.  O(n^3) cost; use for n up to a few thousand DOFs.
    """
    n = _check(K, M, count, rigid_ratio, "modes_dense")
    m = min(max(count + 1, REFERENCE_MODES), n)
    Kd = K.toarray() if sp.issparse(K) else np.asarray(K, dtype=float)
    Md = M.toarray() if sp.issparse(M) else np.asarray(M, dtype=float)
    try:
        _, vec = sla.eigh(Kd, Md, subset_by_index=[0, m - 1])
    except np.linalg.LinAlgError as exc:
        raise FEMError("modes_dense", [("M", f"must be positive definite for the dense solver ({exc})")]) from None
    return _finish(Kd, Md, vec, count, rigid_ratio)


def modes_sparse(K, M, count: int, *, sigma: float | None = None, rigid_ratio: float = 1e-3,
                 seed: int = 0) -> ModalResult:
    """Lowest ``count`` modes by shift-invert Lanczos (``scipy.sparse.linalg.eigsh``).

    ``sigma`` [rad^2/s^2] must be negative (default :func:`default_shift`);
    ``count`` < number of DOFs.  ``seed`` fixes the Lanczos start vector.
    Works for singular K (free-free) and positive semi-definite M.
    """
    n = _check(K, M, count, rigid_ratio, "modes_sparse")
    p = Problems("modes_sparse")
    if count >= n:
        p.add("count", f"must be < the number of DOFs ({n}) for the sparse solver, got {count}")
    if sigma is not None:
        s = p.number("sigma", sigma)
        if s is not None and not (s < 0.0 and math.isfinite(s)):
            p.add("sigma", f"must be a finite negative shift, got {sigma!r}")
    p.raise_if_any()
    Ks = sp.csc_matrix(K, dtype=float)
    Ms = sp.csc_matrix(M, dtype=float)
    shift = default_shift(Ks, Ms) if sigma is None else float(sigma)
    m = min(max(count + 1, REFERENCE_MODES), n - 1)
    v0 = np.random.default_rng(seed).standard_normal(n)
    _, vec = spla.eigsh(Ks, k=m, M=Ms, sigma=shift, which="LM", v0=v0)
    return _finish(Ks.tocsr(), Ms.tocsr(), vec, count, rigid_ratio)


def modes(K, M, count: int, *, rigid_ratio: float = 1e-3, dense_limit: int = DENSE_LIMIT,
          sigma: float | None = None) -> ModalResult:
    """Lowest ``count`` modes: dense path for n <= ``dense_limit`` DOFs, else sparse.

    See :func:`modes_dense` and :func:`modes_sparse`; ``sigma`` is used by
    the sparse path only.
    """
    n = _check(K, M, count, rigid_ratio, "modes")
    if n <= dense_limit or count >= n:
        return modes_dense(K, M, count, rigid_ratio=rigid_ratio)
    return modes_sparse(K, M, count, sigma=sigma, rigid_ratio=rigid_ratio)
