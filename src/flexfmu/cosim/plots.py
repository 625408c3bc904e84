"""PNG plots of a run, in the study's style: libration and tip deflections
against time in orbits."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_run(t: np.ndarray, names: Sequence[str], Y: np.ndarray, out_dir: Path, title: str,
             orbit_period: Optional[float] = None, declare: Optional[Callable[[str], Path]] = None) -> list[Path]:
    """Write ``libration.png`` (pitch, roll, yaw [deg]) and ``tips.png`` (tip
    deflections [mm]) for every instance that has them; returns the paths.
    ``declare(name)`` (an output folder's ``record``) is called before each file is
    written; a plot whose writing fails (or is interrupted) is removed."""
    plt = _plt()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    def save(fig, name):
        p = declare(name) if declare is not None else out_dir / name
        try:
            fig.savefig(p, dpi=110, format="png")
        except BaseException:
            p.unlink(missing_ok=True)          # no half-written plot beside the results
            raise
        finally:
            plt.close(fig)
        paths.append(p)

    x = t / orbit_period if orbit_period else t
    xlabel = "time [orbits]" if orbit_period else "time [s]"
    paths = []
    lib = [(i, n) for i, n in enumerate(names) if n.split(".", 1)[-1] in ("pitch", "roll", "yaw")]
    if lib:
        fig, axes = plt.subplots(len(lib), 1, sharex=True, figsize=(7, 1.9 * len(lib) + 0.6))
        for ax, (i, n) in zip(np.atleast_1d(axes), lib):
            y = np.degrees(Y[:, i])
            ax.plot(x, y, lw=1.0)
            _floor_range(ax, y, 1e-3)           # round-off stays flat, not magnified
            ax.set_ylabel(f"{n.split('.', 1)[-1]} [deg]")
            ax.grid(alpha=0.3)
        np.atleast_1d(axes)[-1].set_xlabel(xlabel)
        fig.suptitle(f"{title}: libration")
        fig.tight_layout()
        save(fig, "libration.png")
    tips = [(i, n) for i, n in enumerate(names) if ".tip" in n]
    if tips:
        fig, ax = plt.subplots(figsize=(7, 3.2))
        allv = []
        for i, n in tips:
            ax.plot(x, 1e3 * Y[:, i], lw=1.0, label=n)
            allv.append(1e3 * Y[:, i])
        _floor_range(ax, np.concatenate(allv), 1e-4)
        ax.set_ylabel("tip deflection [mm]")
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=max(1, math.ceil(len(tips) / 6)))
        fig.suptitle(f"{title}: tip deflections")
        fig.tight_layout()
        save(fig, "tips.png")
    return paths


def _floor_range(ax, y: np.ndarray, floor: float) -> None:
    """At least +-floor around the data's centre on the y axis."""
    if y.size and np.all(np.isfinite(y)):
        lo, hi = float(np.min(y)), float(np.max(y))
        if hi - lo < 2 * floor:
            c = 0.5 * (lo + hi)
            ax.set_ylim(c - floor, c + floor)
