"""Assembly of a :class:`Structure` into sparse stiffness and mass matrices.

``assemble(structure)`` returns an :class:`AssembledSystem` holding

* ``K_full``, ``M_full``: unconstrained global matrices (CSR), 6 DOFs per
  node (user nodes first, in the given order, then the interior nodes
  created by member subdivision), DOF order :data:`DOF_NAMES`;
* ``T``: sparse constraint transformation, ``u_full = T @ q``, which
  eliminates rigid-link slave DOFs (master-slave transformation) and
  restrained DOFs (columns removed);
* ``K = T^T K_full T`` and ``M = T^T M_full T``: the reduced matrices (CSR)
  to pass to :func:`flexfmu.fem.modal.modes`.  Without supports the
  structure is free-free and ``K`` has (at least) six zero eigenvalues.

Units: K in N/m, N/rad, N m/rad; M in kg, kg m, kg m^2; displacements in m,
rotations in rad.  Direct-stiffness assembly as in Przemieniecki (1968),
Ch. 6; elimination of constraints by transformation as in Cook et al.
(2002), Ch. 9.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Hashable

import numpy as np
import scipy.sparse as sp

from ..problems import FEMError
from .elements import frame_local_mass, frame_local_stiffness, frame_rotation, frame_transformation, \
    offset_point_mass_matrix, rigid_offset_transformation
from .structure import DOF_NAMES, Member, Node, PointMass, RigidLink, Structure, Support

__all__ = [
    "AssembledSystem", "assemble", "Structure", "Node", "Member", "PointMass", "RigidLink",
    "Support", "DOF_NAMES",
]


@dataclass(frozen=True, eq=False)
class AssembledSystem:
    """Result of :func:`assemble` (see module docstring for the fields).

    ``node_keys``: key of every node of the mesh, in DOF-block order; user
    nodes are keyed by their label, interior mesh nodes by
    ``("member", member_index, k)`` with k = 1 .. n_elements - 1.
    ``positions``: (n_nodes, 3) array [m].  ``free_dofs``: ``(node_key,
    dof_name)`` of every reduced DOF (column of ``T``).
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    T: sp.csr_matrix
    K_full: sp.csr_matrix
    M_full: sp.csr_matrix
    node_keys: tuple
    positions: np.ndarray
    free_dofs: tuple

    @property
    def n_dofs(self) -> int:
        """Number of reduced (independent, unrestrained) DOFs."""
        return self.K.shape[0]

    def node_index(self, key: Hashable) -> int:
        """Position of node ``key`` in :attr:`node_keys`."""
        try:
            return self._index[key]
        except KeyError:
            raise FEMError("AssembledSystem", [("key", f"unknown node {key!r}")]) from None

    @property
    def _index(self) -> dict:
        cache = self.__dict__.get("_index_cache")
        if cache is None:
            cache = {k: i for i, k in enumerate(self.node_keys)}
            object.__setattr__(self, "_index_cache", cache)
        return cache

    def expand(self, q: np.ndarray) -> np.ndarray:
        """Full DOF vector(s) ``T @ q`` (shape (6 n_nodes,) or (6 n_nodes, k))."""
        return self.T @ np.asarray(q)

    def nodal_values(self, q: np.ndarray, key: Hashable) -> np.ndarray:
        """The six DOFs ``[ux, uy, uz, rx, ry, rz]`` of node ``key`` for reduced ``q``.

        Returns shape (6,) or (6, k) for k column vectors.
        """
        i = self.node_index(key)
        return self.expand(q)[6 * i:6 * i + 6]

    def rigid_body_vectors(self, reference=(0.0, 0.0, 0.0)) -> np.ndarray:
        """(6 n_nodes, 6) full-DOF rigid-body motions about ``reference`` [m].

        Columns: unit translations along x, y, z [m] and unit small rotations
        about x, y, z [rad] (u = theta x (x - reference)).  Useful for mass
        properties (``R.T @ M_full @ R`` is the 6 x 6 rigid-body mass matrix)
        and for checking rigid-body modes.
        """
        x0 = np.asarray(reference, dtype=float)
        n = len(self.node_keys)
        out = np.zeros((6 * n, 6))
        for i in range(n):
            out[6 * i:6 * i + 6, :] = rigid_offset_transformation(self.positions[i] - x0)
        return out


def _mesh(structure: Structure):
    """Node keys, positions and element list (i_index, j_index, member_index)."""
    keys = [n.label for n in structure.nodes]
    positions = [np.asarray(n.position, dtype=float) for n in structure.nodes]
    index = {k: i for i, k in enumerate(keys)}
    elements = []
    for mi, m in enumerate(structure.members):
        xi, xj = positions[index[m.node_i]], positions[index[m.node_j]]
        chain = [index[m.node_i]]
        for k in range(1, m.n_elements):
            keys.append(("member", mi, k))
            positions.append(xi + (xj - xi) * (k / m.n_elements))
            chain.append(len(keys) - 1)
        chain.append(index[m.node_j])
        elements.extend((a, b, mi) for a, b in zip(chain[:-1], chain[1:]))
    return keys, np.array(positions), elements, index


def _scatter(blocks: list[tuple[np.ndarray, np.ndarray]], n: int) -> sp.csr_matrix:
    """Sum dense blocks (dofs, matrix) into an n x n CSR matrix."""
    if not blocks:
        return sp.csr_matrix((n, n))
    rows, cols, vals = [], [], []
    for dofs, mat in blocks:
        rows.append(np.repeat(dofs, dofs.size))
        cols.append(np.tile(dofs, dofs.size))
        vals.append(mat.ravel())
    coo = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    return coo.tocsr()


def _constraint_matrix(structure: Structure, index: dict, positions: np.ndarray, n_full: int):
    """Sparse T (n_full x n_free) and the list of free full-DOF indices."""
    fixed = np.zeros(n_full, dtype=bool)
    for s in structure.supports:
        base = 6 * index[s.node]
        for d in s.dofs:
            fixed[base + DOF_NAMES.index(d)] = True
    slave = np.zeros(n_full, dtype=bool)
    for link in structure.rigid_links:
        slave[6 * index[link.slave]:6 * index[link.slave] + 6] = True
    free = np.flatnonzero(~fixed & ~slave)
    column = -np.ones(n_full, dtype=int)
    column[free] = np.arange(free.size)
    rows, cols, vals = list(free), list(range(free.size)), [1.0] * free.size
    for link in structure.rigid_links:
        im, is_ = index[link.master], index[link.slave]
        t = rigid_offset_transformation(positions[is_] - positions[im])
        for a in range(6):
            for b in range(6):
                c = column[6 * im + b]
                if t[a, b] != 0.0 and c >= 0:
                    rows.append(6 * is_ + a)
                    cols.append(c)
                    vals.append(t[a, b])
    T = sp.csr_matrix((vals, (rows, cols)), shape=(n_full, free.size))
    return T, free


def assemble(structure: Structure) -> AssembledSystem:
    """Assemble consistent K and M of ``structure`` and apply its constraints.

    Each member is meshed into ``n_elements`` equal 3-D Timoshenko frame
    elements (:func:`flexfmu.fem.elements.frame_local_stiffness`,
    :func:`~flexfmu.fem.elements.frame_local_mass`, transformed with
    :func:`~flexfmu.fem.elements.frame_rotation`); point masses are added
    with their offset (:func:`~flexfmu.fem.elements.offset_point_mass_matrix`).
    Rigid-link slaves and supported DOFs are eliminated through ``T``.
    """
    if not isinstance(structure, Structure):
        raise FEMError("assemble", [("structure", f"must be a Structure, got {type(structure).__name__}")])
    keys, positions, elements, index = _mesh(structure)
    n_full = 6 * len(keys)

    # Element matrices are identical for all elements of one member.
    member_mats = []
    for m in structure.members:
        xi, xj = positions[index[m.node_i]], positions[index[m.node_j]]
        r = frame_rotation(xi, xj, m.orientation)
        t = frame_transformation(r)
        h = float(np.linalg.norm(xj - xi)) / m.n_elements
        member_mats.append((t.T @ frame_local_stiffness(h, m.section) @ t,
                            t.T @ frame_local_mass(h, m.section) @ t))
    k_blocks, m_blocks = [], []
    for a, b, mi in elements:
        dofs = np.r_[6 * a:6 * a + 6, 6 * b:6 * b + 6]
        k_blocks.append((dofs, member_mats[mi][0]))
        m_blocks.append((dofs, member_mats[mi][1]))
    for pm in structure.point_masses:
        i = index[pm.node]
        m_blocks.append((np.arange(6 * i, 6 * i + 6),
                         offset_point_mass_matrix(pm.mass, pm.inertia, pm.offset)))
    K_full = _scatter(k_blocks, n_full)
    M_full = _scatter(m_blocks, n_full)

    T, free = _constraint_matrix(structure, index, positions, n_full)
    Tt = T.T.tocsr()
    K = Tt @ K_full @ T
    M = Tt @ M_full @ T
    K = ((K + K.T) * 0.5).tocsr()
    M = ((M + M.T) * 0.5).tocsr()
    free_dofs = tuple((keys[d // 6], DOF_NAMES[d % 6]) for d in free)
    pos = positions.copy()
    pos.setflags(write=False)
    return AssembledSystem(K=K, M=M, T=T, K_full=K_full, M_full=M_full, node_keys=tuple(keys),
                           positions=pos, free_dofs=free_dofs)
