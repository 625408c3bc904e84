"""``flexfmu modes STAGE``: modal analysis of an FE stage (see docs/fem.md).

    flexfmu modes STAGE [--count 40] [--json] [--out DIR] [--element-length H]
                        [--mass consistent|lumped] [--plots K]
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

AXIS = ("x", "y", "z")


def analyse(stage_name: str, count: int = 40, element_length=None, mass: str = "consistent") -> dict:
    """Modes of a stage with a description of each: frequencies [Hz], the
    dominant component by modal kinetic-energy share and the dominant
    direction (translation along x/y/z or rotation) of the kinetic energy."""
    import scipy.sparse as sp

    from .assembly import _mesh, _scatter
    from .elements import frame_local_mass, frame_rotation, frame_transformation, offset_point_mass_matrix
    from .modal import modes_sparse
    from ..config.stages import load_stage_model   # the stage file reader (config: files, fem: numerics)
    from .system import lumped_modes

    st = load_stage_model(stage_name, element_length=element_length)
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
        from .assembly import assemble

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


def _plots(res: dict, out: Path, n_plots: int) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    modes = res["modes"]
    f = np.array([m["frequency_hz"] for m in modes])
    el = np.array([not m["rigid"] for m in modes])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.stem(np.flatnonzero(el) + 1, f[el])
    ax.set_xlabel("mode number")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(f"{res['stage']}: elastic spectrum ({res['mass']} mass, h = {res['element_length']:g} m)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "spectrum.png", dpi=100)
    plt.close(fig)
    written.append(str(out / "spectrum.png"))
    pos, full, elements = res["_pos"], res["_full"], res["_elements"]
    span = float(np.ptp(pos, axis=0).max()) or 1.0
    views = ((0, 1, "x-y"), (0, 2, "x-z"), (2, 1, "z-y"))
    for k in [i for i, m in enumerate(modes) if not m["rigid"]][:n_plots]:
        u = full[:, k].reshape(-1, 6)[:, :3]
        scale = 0.1 * span / (np.abs(u).max() or 1.0)
        d = pos + scale * u
        fig, axs = plt.subplots(1, 3, figsize=(12, 4))
        for axx, (i, j, name) in zip(axs, views):
            for a, b, _ in elements:
                axx.plot(pos[[a, b], i], pos[[a, b], j], color="0.8", lw=1)
                axx.plot(d[[a, b], i], d[[a, b], j], color="C0", lw=1.5)
            axx.set_title(name)
            axx.set_aspect("equal", adjustable="datalim")
        m = modes[k]
        fig.suptitle(f"{res['stage']} mode {m['index']}: {m['frequency_hz']:.5g} Hz, "
                     f"{m['dominant']} ({100 * m['dominant_share']:.0f} %), {m['direction']}")
        fig.tight_layout()
        p = out / f"mode_{m['index']:02d}.png"
        fig.savefig(p, dpi=80)
        plt.close(fig)
        written.append(str(p))
    return written


def cmd_modes(args) -> int:
    res = analyse(args.stage, count=args.count, element_length=args.element_length, mass=args.mass)
    files = _plots(res, Path(args.out), args.plots) if args.out else []
    public = {k: v for k, v in res.items() if not k.startswith("_")}
    public["files"] = files
    if args.json:
        print(json.dumps(public, indent=2))
        return 0
    print(f"{res['stage']}: {res['description']}")
    print(f"  {res['n_nodes']} nodes, {res['n_dofs']} DOFs, element length {res['element_length']:g} m, "
          f"{res['mass']} mass; {res['n_rigid']} rigid-body modes")
    print(f"  {'#':>3s} {'f [Hz]':>11s}  {'dominant (kinetic energy share)':<34s} direction")
    for m in res["modes"]:
        if m["rigid"]:
            print(f"  {m['index']:3d} {m['frequency_hz']:11.3e}  rigid body")
            continue
        dom = f"{m['dominant']} ({100 * m['dominant_share']:.0f} %)"
        print(f"  {m['index']:3d} {m['frequency_hz']:11.5f}  {dom:<34s} {m['direction']}")
    for f in files:
        print(f"wrote {f}")
    return 0


def add_modes_parser(sub) -> None:
    """Register ``flexfmu modes`` on the sub-parsers of ``flexfmu.cli.make_parser``."""
    mp = sub.add_parser("modes", help="FE modal analysis of an assembly stage (mb1, mb2, mb3, pmc or a stage file)")
    mp.add_argument("stage", help="built-in stage name or stage TOML path")
    mp.add_argument("--count", type=int, default=40, help="number of modes incl. the rigid-body ones (default 40)")
    mp.add_argument("--json", action="store_true", help="print machine-readable results")
    mp.add_argument("--out", default="out", metavar="DIR", help="directory for spectrum.png and mode_NN.png")
    mp.add_argument("--element-length", type=float, default=None, metavar="M", help="override the stage mesh")
    mp.add_argument("--mass", choices=("consistent", "lumped"), default="consistent")
    mp.add_argument("--plots", type=int, default=6, metavar="K", help="mode-shape plots of the first K elastic modes")
    mp.set_defaults(func=cmd_modes)
