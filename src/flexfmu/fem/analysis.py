"""Modal analysis of an assembly stage, described for people: each mode's frequency [Hz],
the component that carries most of its kinetic energy and its dominant direction
(``flexfmu modes``; the stage file is read by :mod:`flexfmu.config.stages`)."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .assembly import _mesh, _scatter, assemble
from .elements import frame_local_mass, frame_rotation, frame_transformation, offset_point_mass_matrix
from .modal import modes_sparse
from .system import lumped_modes

AXIS = ("x", "y", "z")


def analyse(st, count: int = 40, mass: str = "consistent") -> dict:
    """Modes of a stage ``st`` (a :class:`flexfmu.config.stages.Stage`: structure, groups,
    member_group, name, description, file, element_length) with a description of each:
    frequencies [Hz], the dominant component by modal kinetic-energy share and the
    dominant direction (translation along x/y/z or rotation) of the kinetic energy."""
    s = st.structure
    keys, pos, elements, index = _mesh(s)
    n_full = 6 * len(keys)
    groups = list(st.groups)
    mg = st.member_group
    pg = [""] * len(s.point_masses)
    for g, (_, pi) in st.groups.items():
        for i in pi:
            pg[i] = g
    if mass == "lumped":
        lm = lumped_modes(s, count + 1, member_group=mg, mass_group=pg)
        freqs, rigid, full = lm.frequency_hz, lm.rigid, lm.full_shapes
        blocks = {g: [] for g in groups}
        for L in lm.lumps:
            blocks[L.group].append((np.arange(6 * L.node, 6 * L.node + 6),
                                    offset_point_mass_matrix(L.mass, L.J, L.centre - pos[L.node])))
        n_dofs = lm.system.n_dofs
    else:
        asm = assemble(s)
        res = modes_sparse(asm.K, asm.M, count + 1)
        freqs, rigid, full = res.frequency_hz, res.rigid, asm.T @ res.shapes
        blocks = {g: [] for g in groups}
        for a, b, mi in elements:
            m = s.members[mi]
            t = frame_transformation(frame_rotation(pos[index[m.node_i]], pos[index[m.node_j]], m.orientation))
            h = float(np.linalg.norm(pos[b] - pos[a]))
            blocks[mg[mi]].append((np.r_[6 * a:6 * a + 6, 6 * b:6 * b + 6], t.T @ frame_local_mass(h, m.section) @ t))
        for k, pm in enumerate(s.point_masses):
            i = index[pm.node]
            blocks[pg[k]].append((np.arange(6 * i, 6 * i + 6), offset_point_mass_matrix(pm.mass, pm.inertia, pm.offset)))
        n_dofs = asm.n_dofs
    Mg = {g: _scatter(b, n_full) for g, b in blocks.items()}
    Mtot = sum(Mg.values(), sp.csr_matrix((n_full, n_full)))
    sel = [np.arange(a, n_full, 6) for a in range(6)]
    out_modes = []
    for k in range(min(count, freqs.size)):
        u = full[:, k]
        e = {g: float(u @ (M @ u)) for g, M in Mg.items()}
        tot = sum(e.values()) or 1.0
        dom = max(e, key=e.get)
        Mu = Mtot @ u
        dirs = [float(u[idx] @ Mu[idx]) for idx in sel]          # per-DOF-type share (diagonal split)
        trans = dirs[:3]
        rot = sum(dirs[3:])
        if rot > max(trans):
            direction = "rotation about " + AXIS[int(np.argmax(dirs[3:]))]
        else:
            direction = AXIS[int(np.argmax(trans))]
        share = {g: round(v / tot, 4) for g, v in sorted(e.items(), key=lambda kv: -kv[1]) if v / tot > 0.01}
        out_modes.append(dict(index=k + 1, frequency_hz=float(freqs[k]), rigid=bool(rigid[k]),
                              dominant=dom, dominant_share=round(e[dom] / tot, 4), direction=direction,
                              energy_share=share))
    return dict(stage=st.name, description=st.description, file=st.file, element_length=st.element_length,
                mass=mass, n_dofs=int(n_dofs), n_nodes=len(keys), n_rigid=int(np.count_nonzero(rigid[:count])),
                modes=out_modes, _full=full, _pos=pos, _elements=elements)
