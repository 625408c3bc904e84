"""Pack a :class:`~flexfmu.dynamics.structure.SystemModel` into flexcore's data block.

The block is two flat arrays, ``iv`` (int32) and ``dv`` (float64), described
by ``src/flexfmu/native/c/flexcore.h``: ``iv`` starts with the layout header
(counts and the offset of every table), then one row per point group and per
deploying member; ``dv`` holds the tables.  Python builds, C only computes.

Points are grouped by the coordinates their shapes involve (their "local"
coordinates: a member's own and its ancestors'), so the C loops run over k
local coordinates instead of all n:

* points rigid in B (no shape at all) are summed here into their first and
  second moments (``S_rigid``, ``P_rigid``);
* points with a second-order field (H != 0) form Gram groups: per point,
  rho, v, b and Psi are dot products of the point's features (r0, the
  nonzero entries of Phi and H) with coefficients that depend on (p, p_dot)
  only, so every sum over the points is a bilinear form of the group's Gram
  matrix sum m F F^T, computed here once (per-point groups when H is not
  symmetric, or on request: ``pack(model, gram=False)``);
* points with a linear field (rho = r0 + Phi p, e.g. system modes or
  stiffening off) form moment groups: every sum over their points is a
  polynomial in (p, p_dot) whose coefficients are computed here once;
* each deploying member's points form one group: a Gram group too, whose
  features are (r0, Phi, (1 - xi) Phi', (1 - xi)^2 Phi'', xi, G, ...) and
  whose coefficients depend on (l, l_dot, l_ddot, p, p_dot) (per-point
  extrusion kinematics with ``gram=False``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dynamics.outputs import core_output_specs
from ..dynamics.structure import SystemModel

MAGIC = 0x43584C46
VERSION = 4

HEADER_FIELDS = (
    "magic", "version", "header_ints", "n_ints", "n_doubles", "n", "n_wheels", "n_points", "n_groups", "n_dep",
    "gravity", "k_max", "off_groups_i", "off_deps_i", "off_wheel_mode_i", "off_mass", "off_Ic", "off_K", "off_D",
    "off_S_rigid", "off_P_rigid", "off_wheel_axes", "off_wheel_J", "n_outputs", "n_tips", "off_tips", "n_lens",
    "off_lens_i", "off_lens", "n_probes", "probes_H", "off_probes_i", "n_u", "n_joint", "off_joint_i", "n_aux",
)
GROUP_FIELDS = ("kind", "k", "N", "member", "off_loc_i", "off_m", "off_r0", "off_A", "off_H", "off_xi", "off_dA",
                "off_ddA", "off_G", "off_dG", "off_ddG", "off_mom", "nf", "n_psi", "n_beta", "n_pairs", "off_feat_i",
                "off_psi_i", "off_pairs_i")
DEP_FIELDS = ("k", "off_loc_i", "has_profile", "has_accel", "off_par", "off_Khat", "off_Dhat")
DEP_PAR = (("mu", 1), ("L", 1), ("fixed", 1), ("from", 1), ("to", 1), ("start", 1), ("duration", 1), ("accel", 1),
           ("root", 3), ("e1", 3), ("stow_c", 3), ("stow_P", 9), ("chan_len", 1), ("chan_u", 3), ("chan_c", 3),
           ("chan_P", 9))
DEP_NPAR = sum(s for _, s in DEP_PAR)

GROUP_POINTS, GROUP_LINEAR, GROUP_DEPLOY, GROUP_GRAM, GROUP_DGRAM = 0, 1, 2, 3, 4
# feature kinds (flexcore.h FC_FEAT_*)
FEAT_R0, FEAT_A, FEAT_H, FEAT_DA, FEAT_DDA, FEAT_ONE, FEAT_XI, FEAT_G, FEAT_DG, FEAT_DDG = range(10)


def layout_fields() -> str:
    """The field order this packer writes, in the form of flexcore.h's FC_LAYOUT_FIELDS."""
    return (f"header:{','.join(HEADER_FIELDS)};group:{','.join(GROUP_FIELDS)};dep:{','.join(DEP_FIELDS)};"
            f"dep_par:{','.join(n for n, _ in DEP_PAR)};npar={DEP_NPAR}")


@dataclass(frozen=True)
class Block:
    """A packed model: ``iv`` (int32) and ``dv`` (float64) arrays and a summary of its groups."""

    iv: np.ndarray
    dv: np.ndarray
    groups: tuple          # (kind, k, N) per group, for reports and tests

    def header(self) -> dict:
        return {name: int(v) for name, v in zip(HEADER_FIELDS, self.iv[:len(HEADER_FIELDS)])}


class _Arrays:
    """Append-only int and double arrays; each append returns the table's offset."""

    def __init__(self, reserved_ints: int):
        self.ints: list[np.ndarray] = [np.zeros(reserved_ints, np.int32)]
        self.n_int = reserved_ints
        self.dbl: list[np.ndarray] = []
        self.n_dbl = 0

    def d(self, a) -> int:
        a = np.ascontiguousarray(a, float).ravel()
        off = self.n_dbl
        self.dbl.append(a)
        self.n_dbl += a.size
        return off

    def i(self, a) -> int:
        a = np.ascontiguousarray(a, np.int64).ravel()
        if a.size and (a.min() < np.iinfo(np.int32).min or a.max() > np.iinfo(np.int32).max):
            raise ValueError("flexcore block: an int table does not fit in int32")
        off = self.n_int
        self.ints.append(a.astype(np.int32))
        self.n_int += a.size
        return off


def _used(*tables) -> np.ndarray:
    """Coordinates (last axes) any of the tables (N, ..., n[, n]) is nonzero on, per point: (N, n) bool."""
    used = None
    for t in tables:
        if t is None:
            continue
        if t.ndim == 3:                                   # (N, 3, n)
            u = np.any(t != 0.0, axis=1)
        else:                                             # (N, a, n, n)
            nz = t != 0.0
            u = np.any(nz, axis=tuple(range(1, t.ndim - 1))) | np.any(nz, axis=tuple(range(1, t.ndim - 2)) + (t.ndim - 1,))
        used = u if used is None else used | u
    return used


def _linear_moments(m, r0, A) -> np.ndarray:
    """Sm, Pm0, SA, R, MAA, MApp of a linear group (flexcore.h fc_group.off_mom) from its
    masses (N,), positions (N, 3) and local shapes (N, 3, k)."""
    N, _, k = A.shape
    Sm = m @ r0
    Pm0 = np.einsum("j,ja,jb->ab", m, r0, r0)
    SA = np.einsum("j,jac->ac", m, A)
    R = np.einsum("j,ja,jbc->abc", m, r0, A)
    Af = A.reshape(N, 3 * k)
    MAA = Af.T @ (m[:, None] * Af)                       # [(a, c), (b, d)] = sum m A_ac A_bd
    MApp = np.einsum("j,jac,jad->cd", m, A, A)
    return np.concatenate([Sm, Pm0.ravel(), SA.ravel(), R.ravel(), MAA.ravel(), MApp.ravel()])


def _pair_value(X, c, d):
    """The pair feature of a table X (N, ..., k, k) symmetric in its last two indices: X_cd + X_dc (c < d), X_cc."""
    return X[..., c, d] + X[..., d, c] if c < d else X[..., c, c]


def _symmetric(X) -> bool:
    return X is None or np.abs(X - np.swapaxes(X, -1, -2)).max(initial=0.0) == 0.0


def _gram_finish(w, feats, cols, blocks, entries_of, k):
    """Gram tables (flexcore.h FC_GROUP_GRAM / DGRAM) from the features (a, kind, c, d), their
    values over the points ``cols``, the block starts and, per (a, c), the Psi terms
    [(feature, d, inv_l, scale)]."""
    F = np.column_stack(cols)                                  # (N, nf)
    nf = len(feats)
    entries, terms = [], []
    for (a, c), ts in entries_of:
        if ts:
            entries.append((a, c, len(terms), len(ts)))
            terms.extend(ts)
    pairs = []                      # M_pp terms (t1, t2, f1 nf + f2, c k + d) of entries (a, c), (a, d), c <= d
    for a1, c1, s1, n1 in entries:
        for a2, c2, s2, n2 in entries:
            if a1 == a2 and c1 <= c2:
                for t1 in range(s1, s1 + n1):
                    for t2 in range(s2, s2 + n2):
                        pairs.append((t1, t2, terms[t1][0] * nf + terms[t2][0], c1 * k + c2))
    return dict(blocks=blocks, feats=feats, f1=w @ F, gram=F.T @ (w[:, None] * F), entries=entries,
                terms=terms, pairs=pairs)


def _gram_tables(m, r0, A, H):
    """Gram tables of fixed-geometry points with a symmetric second-order field
    (FC_GROUP_GRAM), or None when H is not symmetric in its last two indices."""
    N, _, k = A.shape
    if not _symmetric(H):
        return None
    feats, cols, blocks = [], [], [0]
    for a in range(3):
        feats.append((a, FEAT_R0, -1, -1))
        cols.append(r0[:, a])
        for c in range(k):
            if np.any(A[:, a, c] != 0.0):
                feats.append((a, FEAT_A, c, -1))
                cols.append(A[:, a, c])
        for c in range(k):
            for d in range(c, k):
                val = _pair_value(H[:, a], c, d)
                if np.any(val != 0.0):
                    feats.append((a, FEAT_H, c, d))
                    cols.append(val)
        blocks.append(len(feats))
    blocks.append(len(feats))                                  # no shared block
    # Psi_ac = A_ac + sum_d H_acd p_d
    entries_of = []
    for a in range(3):
        for c in range(k):
            ts = []
            for i, (fa, kind, fc, fd) in enumerate(feats):
                if fa != a:
                    continue
                if kind == FEAT_A and fc == c:
                    ts.append((i, -1, 0, 1.0))
                elif kind == FEAT_H and fc == fd == c:
                    ts.append((i, c, 0, 1.0))
                elif kind == FEAT_H and fc == c:
                    ts.append((i, fd, 0, 0.5))
                elif kind == FEAT_H and fd == c:
                    ts.append((i, fc, 0, 0.5))
            entries_of.append(((a, c), ts))
    return _gram_finish(m, feats, cols, blocks, entries_of, k)


def _deploy_gram_tables(mw, r0, xi, e1, A, dA, ddA, G, dG, ddG):
    """Gram tables of a deploying member's points (FC_GROUP_DGRAM): weights mu w (N,), r0 = root +
    offset (N, 3), xi (N,), axis e1 (3,), local shapes (N, 3, k) and foreshortening tables
    (N, k, k) or None; None when G is not symmetric."""
    N, _, k = A.shape
    if not all(_symmetric(X) for X in (G, dG, ddG)):
        return None
    om = 1.0 - xi
    feats, cols, blocks = [], [], [0]
    for a in range(3):
        feats.append((a, FEAT_R0, -1, -1))
        cols.append(r0[:, a])
        for kind, X, fac in ((FEAT_A, A, 1.0), (FEAT_DA, dA, om), (FEAT_DDA, ddA, om * om)):
            for c in range(k):
                if np.any(X[:, a, c] != 0.0):
                    feats.append((a, kind, c, -1))
                    cols.append(fac * X[:, a, c])
        blocks.append(len(feats))
    feats += [(3, FEAT_ONE, -1, -1), (3, FEAT_XI, -1, -1)]
    cols += [np.ones(N), xi]
    if G is not None:
        for kind, X, fac in ((FEAT_G, G, 1.0), (FEAT_DG, dG, om), (FEAT_DDG, ddG, om * om)):
            for c in range(k):
                for d in range(c, k):
                    val = fac * _pair_value(X, c, d)
                    if np.any(val != 0.0):
                        feats.append((3, kind, c, d))
                        cols.append(val)
    blocks.append(len(feats))
    # Psi_ac = A_ac - e1_a (G p)_c / l
    entries_of = []
    for a in range(3):
        for c in range(k):
            ts = []
            for i, (fa, kind, fc, fd) in enumerate(feats):
                if fa == a and kind == FEAT_A and fc == c:
                    ts.append((i, -1, 0, 1.0))
                elif fa == 3 and kind == FEAT_G and e1[a] != 0.0:
                    if fc == fd == c:
                        ts.append((i, c, 1, -e1[a]))
                    elif fc == c:
                        ts.append((i, fd, 1, -0.5 * e1[a]))
                    elif fd == c:
                        ts.append((i, fc, 1, -0.5 * e1[a]))
            entries_of.append(((a, c), ts))
    return _gram_finish(mw, feats, cols, blocks, entries_of, k)


def _gram_row(row: dict, ar: "_Arrays", gt: dict) -> None:
    """The Gram fields of a group row."""
    terms = gt["terms"]
    row.update(nf=len(gt["feats"]), n_psi=len(gt["entries"]), n_beta=len(terms), n_pairs=len(gt["pairs"]),
               off_feat_i=ar.i(np.concatenate([gt["blocks"], np.ravel(gt["feats"])])),
               off_psi_i=ar.i(np.concatenate([np.ravel(gt["entries"]), np.ravel([t[:3] for t in terms])])),
               off_pairs_i=ar.i(np.ravel(gt["pairs"])) if gt["pairs"] else -1,
               off_mom=ar.d(np.concatenate([gt["f1"], gt["gram"].ravel(), [t[3] for t in terms]])))


def _static_groups(model: SystemModel):
    """(rigid mask, [(kind, loc, point indices)]) of the fixed-geometry points."""
    ps = model.static
    used = _used(ps.Phi, ps.H)
    rigid = ~used.any(axis=1)
    has_H = np.zeros(ps.m.size, bool) if ps.H is None else np.any(ps.H != 0.0, axis=(1, 2, 3))
    keys: dict = {}
    for j in np.flatnonzero(~rigid):
        key = (GROUP_POINTS if has_H[j] else GROUP_LINEAR, tuple(np.flatnonzero(used[j])))
        keys.setdefault(key, []).append(j)
    return rigid, [(kind, np.array(loc, np.int64), np.array(idx)) for (kind, loc), idx in keys.items()]


def _pack_outputs(model: SystemModel, head: dict, ar: _Arrays) -> None:
    """The tables of fc_outputs: tip selection vectors, member lengths, probe points."""
    n = model.layout.n
    head["n_outputs"] = len(core_output_specs(model))
    tips = list(model.tips.values())
    head["n_tips"] = len(tips)
    head["off_tips"] = ar.d(np.array(tips, float).reshape(len(tips), n))
    dep_index = {d.name: i for i, d in enumerate(model.deploying)}
    lens = [(dep_index.get(name, -1), float(L)) for name, L in model.member_lengths.items() if name != "Bc"]
    head["n_lens"] = len(lens)
    head["off_lens_i"] = ar.i([d for d, _ in lens])
    head["off_lens"] = ar.d([L for _, L in lens])
    probes = list(model.probes.values())
    has_H = any(pr.H is not None for pr in probes)
    rows = []
    for pr in probes:                 # each on its local coordinates, as the point groups
        nu = pr.Phi.shape[2]                  # the field coordinates u (= n without hinges)
        H = pr.H if pr.H is not None else np.zeros((1, 3, nu, nu))
        loc = np.flatnonzero(_used(pr.Phi, H)[0])
        Hl = H[0][:, loc][:, :, loc]
        data = np.concatenate([pr.rho0[0], pr.Phi[0][:, loc].ravel()] + ([Hl.ravel()] if has_H else []))
        rows.append((loc.size, ar.i(loc), ar.d(data)))
    head["n_probes"] = len(probes)
    head["probes_H"] = int(has_H)
    head["off_probes_i"] = ar.i(np.ravel(rows) if rows else [])


def _static_rows(model: SystemModel, groups, ar: _Arrays, gram: bool):
    """Group rows of the fixed-geometry points: (rows, summary)."""
    ps = model.static
    rows, summary = [], []
    for kind, loc, idx in groups:
        A = ps.Phi[idx][:, :, loc]
        row = dict.fromkeys(GROUP_FIELDS, -1)
        row.update(kind=kind, k=loc.size, N=idx.size, off_loc_i=ar.i(loc))
        if kind == GROUP_LINEAR:
            row["off_mom"] = ar.d(_linear_moments(ps.m[idx], ps.rho0[idx], A))
        else:
            H = ps.H[idx][:, :, loc][:, :, :, loc]
            gt = _gram_tables(ps.m[idx], ps.rho0[idx], A, H) if gram else None
            if gt is not None:
                row["kind"] = GROUP_GRAM
                _gram_row(row, ar, gt)
            else:
                row.update(off_m=ar.d(ps.m[idx]), off_r0=ar.d(ps.rho0[idx]), off_A=ar.d(A), off_H=ar.d(H))
        rows.append(row)
        summary.append((row["kind"], int(loc.size), int(idx.size)))
    return rows, summary


def _deploying_loc(ds, idx, dm) -> np.ndarray:
    """The coordinates a deploying member's points and stiffness involve."""
    used = _used(ds.Phi[idx], ds.dPhi[idx], ds.ddPhi[idx],
                 *(t[idx][:, None] for t in (ds.G, ds.dG, ds.ddG) if t is not None)).any(axis=0)
    for X in (dm.K_hat, dm.D_hat):
        used |= np.any(X != 0.0, axis=0) | np.any(X != 0.0, axis=1)
    return np.flatnonzero(used)


def _dep_parameters(dm) -> np.ndarray:
    """The FC_DEP_NPAR parameters of a deploying member (flexcore.h FC_DEP_*): the stowed
    stack's moments per kg at the stowage point, and the channel's (the same Gauss points
    as eom.kinematics; zeros when the stack sits at the root)."""
    pr = dm.profile
    rs = dm.stowage + dm.offsets
    prof = ([pr.from_length, pr.to_length, pr.start, pr.duration,
             pr.acceleration if pr.acceleration is not None else 0.0] if pr is not None else [0.0] * 5)
    cpos, cw = dm.channel_points()
    return np.concatenate([[dm.mu, dm.length, dm.fixed_length], prof, dm.root, dm.e1, dm.weights @ rs,
                           np.einsum("o,oa,ob->ab", dm.weights, rs, rs).ravel(), [dm.channel_length], dm.channel_u,
                           cw @ cpos if cw.size else np.zeros(3),
                           np.einsum("o,oa,ob->ab", cw, cpos, cpos).ravel()])


def _deploying_rows(model: SystemModel, ar: _Arrays, gram: bool):
    """Member rows and group rows of the deploying members: (deps, rows, summary)."""
    ds = model.deploy_points
    deps, rows, summary = [], [], []
    for d, dm in enumerate(model.deploying):
        idx = np.flatnonzero(ds.member == d)
        loc = _deploying_loc(ds, idx, dm)
        off_loc = ar.i(loc)
        sub = np.ix_(loc, loc)
        pr = dm.profile
        deps.append(dict(k=loc.size, off_loc_i=off_loc, has_profile=int(pr is not None),
                         has_accel=int(pr is not None and pr.acceleration is not None),
                         off_par=ar.d(_dep_parameters(dm)), off_Khat=ar.d(dm.K_hat[sub]), off_Dhat=ar.d(dm.D_hat[sub])))
        row = dict.fromkeys(GROUP_FIELDS, -1)
        row.update(kind=GROUP_DEPLOY, k=loc.size, N=idx.size, member=d, off_loc_i=off_loc)
        mw, r0, xi = dm.mu * ds.w[idx], dm.root + ds.off[idx], ds.xi[idx]
        A, dA, ddA = (X[idx][:, :, loc] for X in (ds.Phi, ds.dPhi, ds.ddPhi))
        Gs = [None if X is None else X[idx][:, loc][:, :, loc] for X in (ds.G, ds.dG, ds.ddG)]
        gt = _deploy_gram_tables(mw, r0, xi, dm.e1, A, dA, ddA, *Gs) if gram else None
        if gt is not None:
            row["kind"] = GROUP_DGRAM
            _gram_row(row, ar, gt)
        else:
            row.update(off_m=ar.d(mw), off_r0=ar.d(r0), off_xi=ar.d(xi), off_A=ar.d(A), off_dA=ar.d(dA),
                       off_ddA=ar.d(ddA))
            if Gs[0] is not None:
                row.update(off_G=ar.d(Gs[0]), off_dG=ar.d(Gs[1]), off_ddG=ar.d(Gs[2]))
        rows.append(row)
        summary.append((row["kind"], int(loc.size), int(idx.size)))
    return deps, rows, summary


def pack(model: SystemModel, gram: bool = True) -> Block:
    """The data block of ``model`` (see the module docstring and flexcore.h).
    ``gram=False``: per-point groups instead of Gram groups (for tests)."""
    lay = model.layout
    n, nw = lay.n, lay.n_wheels
    ps = model.static
    nh = len(HEADER_FIELDS)
    rigid, sgroups = _static_groups(model)
    dms = model.deploying
    n_groups = len(sgroups) + len(dms)
    ar = _Arrays(nh + n_groups * len(GROUP_FIELDS) + len(dms) * len(DEP_FIELDS))
    head = dict.fromkeys(HEADER_FIELDS, -1)
    head.update(magic=MAGIC, version=VERSION, header_ints=nh, n=n, n_wheels=nw, n_groups=n_groups, n_dep=len(dms),
                gravity=int(bool(model.gravity)), off_groups_i=nh, off_deps_i=nh + n_groups * len(GROUP_FIELDS))
    head["n_points"] = ps.m.size + (model.deploy_points.xi.size if dms else 0)
    head["off_mass"] = ar.d([model.mass])
    head["off_Ic"] = ar.d(model.I_c)
    head["off_K"] = ar.d(model.K)
    head["off_D"] = ar.d(model.D)
    m_r, r_r = ps.m[rigid], ps.rho0[rigid]
    head["off_S_rigid"] = ar.d(m_r @ r_r)
    head["off_P_rigid"] = ar.d(r_r.T @ (m_r[:, None] * r_r))
    head["off_wheel_axes"] = ar.d(np.asarray(model.wheel_axes, float).reshape(nw, 3))
    head["off_wheel_J"] = ar.d(np.asarray(model.wheel_J, float).reshape(nw))
    head["off_wheel_mode_i"] = ar.i(np.asarray(model.wheel_torque_mode, bool).reshape(nw).astype(np.int64))
    joints = np.asarray(getattr(model, "joints", ()), np.int64)      # hinges: tables over u (flexcore.h)
    head.update(n_u=n + joints.size, n_joint=joints.size, off_joint_i=ar.i(joints))
    head["n_aux"] = lay.n_aux        # the loads' auxiliary states, last in x (their outputs last too)
    rows, summary = _static_rows(model, sgroups, ar, gram)
    deps = []
    if dms:
        deps, drows, dsummary = _deploying_rows(model, ar, gram)
        rows += drows
        summary += dsummary
    _pack_outputs(model, head, ar)
    head["k_max"] = max([r["k"] for r in rows] + [d["k"] for d in deps] + [0])
    iv = np.concatenate(ar.ints)
    dv = np.concatenate(ar.dbl) if ar.dbl else np.zeros(0)
    head["n_ints"] = iv.size
    head["n_doubles"] = dv.size
    iv[:nh] = [head[f] for f in HEADER_FIELDS]
    o = nh
    for row in rows:
        iv[o:o + len(GROUP_FIELDS)] = [row[f] for f in GROUP_FIELDS]
        o += len(GROUP_FIELDS)
    for dep in deps:
        iv[o:o + len(DEP_FIELDS)] = [dep[f] for f in DEP_FIELDS]
        o += len(DEP_FIELDS)
    return Block(iv, dv, tuple(summary))
