r"""System modes of a stage for the dynamics core (the system-mode method).

The dynamics core represents a structure by point masses m_j at positions
rho0_j with first-order shapes Phi_j (N, 3, m).  To make that representation
*exact* for the FE model, the FE modes used by the core are computed with a
**lumped** mass matrix whose every 6 x 6 nodal block is the mass matrix of a
small rigid body (a "lump") attached to the node:

* each element gives half its mass m_e / 2 to each end node, with the
  section's rotary inertia (polar, rotary_y, rotary_z per length) x h / 2;
* each point mass is a lump at node + offset with its own inertia tensor.

A lump (mass m, inertia J about its centre c, attached to node n) is
replaced by points of equal mass m / (2k + 1) at c and at c +- a_i e_i
(k <= 3 principal directions of the second moment S = tr(J)/2 I - J, with
2 (m / (2k+1)) a_i^2 = s_i).  The points move rigidly with the node,
u = u_n + theta_n x (x - x_n), so their kinetic energy is exactly
1/2 [u; theta]^T M_lump [u; theta] (first moment zero, second moment S).
Hence sum_j m_j Phi_j^T Phi_j = Phi_FE^T M_lumped Phi_FE exactly: the FE
modes are orthogonal in the core's metric, orthogonal to the rigid-body
motions (zero libration coupling), and the core reproduces the FE
frequencies.  The lumped FE model converges to the same limit as the
consistent one (``docs/fem.md`` gives both spectra).

Massless DOFs (rotations of truss nodes whose section has no rotary
inertia) are allowed: the solution is shift-invert Lanczos
(:func:`flexfmu.fem.modal.modes_sparse`), valid for a positive
semi-definite M.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..problems import FEMError
from .assembly import AssembledSystem, _mesh, _scatter, assemble
from .elements import frame_rotation, offset_point_mass_matrix
from .modal import classify_rigid, modes_sparse
from .structure import Structure

__all__ = ["Lump", "lumps", "lumped_mass_matrix", "LumpedModes", "lumped_modes", "point_set"]


@dataclass(frozen=True)
class Lump:
    """A rigid lump: ``node`` index in the mesh, ``centre`` [m], ``mass`` [kg],
    ``J`` (3, 3) [kg m^2] about the centre, global axes; ``group`` component."""

    node: int
    centre: np.ndarray
    mass: float
    J: np.ndarray
    group: str


def lumps(structure: Structure, member_group=None, mass_group=None) -> tuple[list[Lump], list, np.ndarray]:
    """The lumps of ``structure`` and its mesh (node keys, positions)."""
    keys, positions, elements, index = _mesh(structure)
    out: list[Lump] = []
    for a, b, mi in elements:
        m = structure.members[mi]
        s = m.section
        h = float(np.linalg.norm(positions[b] - positions[a]))
        R = frame_rotation(positions[index[m.node_i]], positions[index[m.node_j]], m.orientation)
        Jl = np.diag([s.polar_inertia, s.rotary_inertia_y, s.rotary_inertia_z]) * (h / 2.0)
        Jg = R.T @ Jl @ R
        g = member_group[mi] if member_group else f"member{mi}"
        for n in (a, b):
            out.append(Lump(n, positions[n].copy(), s.mass_per_length * h / 2.0, Jg, g))
    for k, pm in enumerate(structure.point_masses):
        n = index[pm.node]
        g = mass_group[k] if mass_group else f"mass{k}"
        out.append(Lump(n, positions[n] + np.asarray(pm.offset), pm.mass, np.asarray(pm.inertia, float), g))
    return out, keys, positions


def lumped_mass_matrix(structure: Structure, lump_list=None) -> sp.csr_matrix:
    """Full (6 n_nodes) lumped mass matrix of the lumps (default: all of ``structure``)."""
    keys, pos, _, _ = _mesh(structure)
    if lump_list is None:
        lump_list = lumps(structure)[0]
    blocks = []
    for L in lump_list:
        blocks.append((np.arange(6 * L.node, 6 * L.node + 6),
                       offset_point_mass_matrix(L.mass, L.J, L.centre - pos[L.node])))
    return _scatter(blocks, 6 * len(keys))


@dataclass(frozen=True, eq=False)
class LumpedModes:
    """Lumped-mass modes: ``frequency_hz`` (all computed, ascending), ``rigid``
    mask, ``full_shapes`` (6 n_nodes, count) mass-normalised in the full DOFs,
    ``system`` the assembled (consistent) system for K, T and the mesh,
    ``lumps`` the lump list, ``M_full`` the lumped mass matrix."""

    frequency_hz: np.ndarray
    rigid: np.ndarray
    full_shapes: np.ndarray
    system: AssembledSystem
    lumps: list
    M_full: sp.csr_matrix

    @property
    def elastic(self) -> np.ndarray:
        return np.flatnonzero(~self.rigid)


def lumped_modes(structure: Structure, count: int, *, member_group=None, mass_group=None,
                 rigid_ratio: float = 1e-3) -> LumpedModes:
    """Lowest ``count`` modes (rigid-body modes included) with the lumped mass matrix."""
    asm = assemble(structure)
    L, keys, pos = lumps(structure, member_group, mass_group)
    Mf = lumped_mass_matrix(structure, L)
    T = asm.T
    M = (T.T @ Mf @ T).tocsr()
    M = 0.5 * (M + M.T)
    K = asm.K
    n_mass = int(np.count_nonzero(M.diagonal() > 0.0))
    if count + 1 > n_mass:
        raise FEMError("lumped_modes", [("count", f"must be < the number of mass-carrying DOFs ({n_mass}), got {count}")])
    # shift-invert Lanczos (M positive semi-definite: massless rotations are allowed)
    res = modes_sparse(K, M, count + 1, rigid_ratio=rigid_ratio)
    lam, q = np.asarray(res.eigenvalues), np.asarray(res.shapes)
    w = np.sqrt(np.abs(lam))
    rigid = classify_rigid(w, rigid_ratio)
    full = T @ q
    return LumpedModes(w[:count] / (2 * math.pi), rigid[:count], full[:, :count], asm, L, Mf)


def point_set(lm: LumpedModes, mode_indices) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """Points of the lumps: masses (N,), positions (N, 3) [m], shapes (N, 3, m)
    of the full-DOF modes ``mode_indices`` (same scaling as ``full_shapes``),
    and the group of every point."""
    sh = lm.full_shapes[:, list(mode_indices)]
    pos = lm.system.positions
    ms, xs, phis, groups = [], [], [], []
    for L in lm.lumps:
        if L.mass <= 0.0:
            continue
        S = 0.5 * np.trace(L.J) * np.eye(3) - L.J
        s, E = np.linalg.eigh(0.5 * (S + S.T))
        dirs = [(max(si, 0.0), E[:, i]) for i, si in enumerate(s) if si > 1e-12 * max(1.0, np.trace(L.J))]
        k = len(dirs)
        mp = L.mass / (2 * k + 1)
        offs = [np.zeros(3)]
        for si, e in dirs:
            a = math.sqrt(si / (2.0 * mp))
            offs += [a * e, -a * e]
        u = sh[6 * L.node:6 * L.node + 3]               # (3, m)
        th = sh[6 * L.node + 3:6 * L.node + 6]
        for o in offs:
            x = L.centre + o
            r = x - pos[L.node]
            ms.append(mp)
            xs.append(x)
            phis.append(u + np.cross(th.T, r).T)
            groups.append(L.group)
    return np.array(ms), np.array(xs), np.array(phis), groups
