"""``tips.png``: tip deflections [mm], one panel per member group, with the member
lengths [m] on a twin axis when they change (a deployment or retrieval) and in the
panel's title when they do not."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from . import columns, groups, style


def _length_note(L: np.ndarray) -> str:
    return f"{L[0]:.4g} m"


def plot_tips(t: np.ndarray, names: Sequence[str], Y: np.ndarray, info: style.RunInfo,
              described_groups: Optional[list] = None):
    """The tips figure of the recording (tips in m, plotted in mm; lengths in m); None
    when no tip is recorded.  ``described_groups`` are the member groups of the
    spacecraft description (:func:`flexfmu.plots.groups.from_description`), else the
    panels come from the names alone."""
    tip_cols = columns.tips(names)
    if not tip_cols or not np.size(t):
        return None
    len_cols = {(c.instance, c.member): c for c in columns.lengths(names)}
    t_end = float(t[-1])
    axis = style.time_axis(t_end, info.orbit_period)
    x = axis.x(t)
    panels = []                                   # (instance, member group)
    for inst in columns.instances(tip_cols):
        mine = [c for c in tip_cols if c.instance == inst]
        members = list(dict.fromkeys(c.member for c in mine))
        comps = {m: sum(1 for c in mine if c.member == m) for m in members}
        panels += [(inst, g) for g in groups.arrange(members, comps, described_groups)]
    fig = style.new_figure(8.4, 1.9 * len(panels) + 1.0)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for k, (ax, (inst, group)) in enumerate(zip(axes, panels)):
        lines = [c for m in group for c in tip_cols if c.instance == inst and c.member == m]
        values = []
        for (colour, ls), c in zip(style.styles(len(lines)), lines):
            y = 1e3 * Y[:, c.index]
            ax.plot(x, y, lw=1.0, color=colour, ls=ls, label=c.name)
            values.append(y)
        style.floor_range(ax, np.concatenate(values), 1e-4)
        style.mark_event([ax], info, axis, t_end, label=k == 0)       # before the legend, which lists it
        ax.grid(alpha=0.3)
        lens = [(m, Y[:, len_cols[(inst, m)].index]) for m in group if (inst, m) in len_cols]
        moving = [(m, L) for m, L in lens if np.ptp(L) > 1e-9 * max(1.0, float(np.max(np.abs(L))))]
        head = ", ".join(group) if not inst else f"{inst}: {', '.join(group)}"
        if moving:
            tw = ax.twinx()
            for (m, L), (colour, ls) in zip(moving, style.styles(len(moving))):
                tw.plot(x, L, lw=0.9, color="0.45", ls=ls, alpha=0.9, label=f"{m} length")
            tw.set_ylabel("length [m]", color="0.35", fontsize=8)
            tw.tick_params(axis="y", labelsize=8, colors="0.35")
            h1, l1 = ax.get_legend_handles_labels()
            h2, l2 = tw.get_legend_handles_labels()
            ax.legend(h1 + h2, l1 + l2, loc="upper left", bbox_to_anchor=(1.13, 1.0), fontsize=7,
                      frameon=False, borderaxespad=0.0)
        else:
            if lens:
                same = {round(float(L[0]), 6) for _, L in lens}
                head += f" ({_length_note(lens[0][1])} each)" if len(same) == 1 else \
                    " (" + ", ".join(f"{m} {_length_note(L)}" for m, L in lens) + ")"
            style.legend_outside(ax)
        ax.set_ylabel(f"{head}\ntip [mm]", fontsize=8)        # the group, not a title: the top one has the time axis
    axes[-1].set_xlabel(axis.label)
    style.secondary_time(axes[0], axis)
    style.title(fig, info, "tip deflections", t_end)
    return fig

