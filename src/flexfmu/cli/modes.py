"""``flexfmu modes STAGE``: modal analysis of an FE stage (see docs/fem.md).

    flexfmu modes STAGE [--count 40] [--json] [--out DIR] [--element-length H]
                        [--mass consistent|lumped] [--plots K]
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..config.stages import load_stage_model
from ..problems import ConfigError, Problem


def register(sub) -> None:
    """The ``modes`` subcommand."""
    mp = sub.add_parser("modes", help="FE modal analysis of an assembly stage (mb1, mb2, mb3, pmc or a stage file)")
    mp.add_argument("stage", help="built-in stage name or stage TOML path")
    mp.add_argument("--count", type=int, default=40, help="number of modes incl. the rigid-body ones (default 40)")
    mp.add_argument("--json", action="store_true", help="print machine-readable results")
    mp.add_argument("--out", default="out", metavar="DIR", help="directory for spectrum.png and mode_NN.png")
    mp.add_argument("--element-length", type=float, default=None, metavar="M", help="override the stage mesh")
    mp.add_argument("--mass", choices=("consistent", "lumped"), default="consistent")
    mp.add_argument("--plots", type=int, default=6, metavar="K", help="mode-shape plots of the first K elastic modes")
    mp.set_defaults(func=cmd_modes)


def check_counts(count: int, plots: int) -> None:
    """``--count`` >= 1 (a count of 0 would leave nothing to plot, a negative one a solver's
    message about count + 1) and ``--plots`` >= 0 (a negative K would slice modes off the end)."""
    problems = []
    if count < 1:
        problems.append(Problem("--count", f"must be an integer >= 1 (modes incl. the rigid-body ones), got {count}"))
    if plots < 0:
        problems.append(Problem("--plots", f"must be an integer >= 0 (mode-shape plots), got {plots}"))
    if problems:
        raise ConfigError(problems)


def cmd_modes(args) -> int:
    from ..fem.analysis import analyse    # lazy: scipy.sparse (a fast --help)

    check_counts(args.count, args.plots)  # before the stage is read and the model assembled
    res = analyse(load_stage_model(args.stage, element_length=args.element_length), count=args.count, mass=args.mass)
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


def _plots(res: dict, out: Path, n_plots: int) -> list[str]:
    import matplotlib              # lazy: matplotlib is the plot extra (and slow to import)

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
