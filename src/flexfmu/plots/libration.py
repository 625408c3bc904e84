"""``libration.png``: pitch, roll and yaw [deg] against time, one panel each."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from . import columns, style


def plot_libration(t: np.ndarray, names: Sequence[str], Y: np.ndarray, info: style.RunInfo):
    """The libration figure (a matplotlib Figure) of the recording ``Y`` (len(t) x
    len(names), angles in rad, ``t`` [s]); None when no angle is recorded.  One panel per
    angle recorded, one line per instance (a run with two spacecraft shows both)."""
    cols = columns.libration(names)
    if not cols or not np.size(t):
        return None
    angles = [a for a in columns.LIBRATION if any(c.var == a for c in cols)]
    insts = columns.instances(cols)
    t_end = float(t[-1])
    axis = style.time_axis(t_end, info.orbit_period)
    x = axis.x(t)
    fig = style.new_figure(7.6, 1.9 * len(angles) + 0.9)
    axes = fig.subplots(len(angles), 1, sharex=True, squeeze=False)[:, 0]
    for ax, a in zip(axes, angles):
        values = []
        for (colour, ls), inst in zip(style.styles(len(insts)), insts):
            for c in cols:
                if c.var == a and c.instance == inst:
                    y = np.degrees(Y[:, c.index])
                    ax.plot(x, y, lw=1.0, color=colour, ls=ls, label=inst or a)
                    values.append(y)
        style.floor_range(ax, np.concatenate(values), 1e-3)
        ax.set_ylabel(f"{a} [deg]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(axis.label)
    style.secondary_time(axes[0], axis)
    style.mark_event(axes, info, axis, t_end)
    if len(insts) > 1 or info.flagged:
        style.legend_outside(axes[0])
    style.title(fig, info, "libration", t_end)
    return fig
