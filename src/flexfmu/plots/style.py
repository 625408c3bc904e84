"""What every figure of a run shares: the figure itself (Agg, no pyplot state), the
time axis (seconds or orbits, with the other unit on top), the colours and line
styles, the verdict in the title with a marker at its time, and the saving."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

#: below this many orbits the time axis is in seconds (orbits on the secondary axis)
ORBITS_FROM = 0.05
#: line styles cycled within a panel, so that mirrored members differ by style, not only colour
LINE_STYLES = ("-", "--", ":", "-.")
#: verdicts that need no warning in the title
QUIET_VERDICTS = ("completed", "running")


@dataclass(frozen=True)
class RunInfo:
    """What a figure says about its run: ``title`` (scenario or spacecraft name),
    ``verdict`` (completed, tumbled, stopped, failed, interrupted, ...), ``message``,
    ``t_event`` [s] the time of the failure, tumble or interruption (None: the end of the
    data), ``orbit_period`` [s] (None: seconds only)."""

    title: str
    verdict: str = "completed"
    message: str = ""
    t_event: Optional[float] = None
    orbit_period: Optional[float] = None

    def __post_init__(self):
        if not isinstance(self.title, str):
            raise TypeError(f"RunInfo.title must be a string, got {self.title!r}")
        if self.orbit_period is not None and not (self.orbit_period > 0 and math.isfinite(self.orbit_period)):
            raise ValueError(f"RunInfo.orbit_period must be finite and > 0 [s], got {self.orbit_period!r}")
        if self.t_event is not None and not math.isfinite(self.t_event):
            raise ValueError(f"RunInfo.t_event must be finite [s], got {self.t_event!r}")

    @property
    def flagged(self) -> bool:
        """Whether the run did not simply complete (the title then says so)."""
        return self.verdict not in QUIET_VERDICTS

    def heading(self, what: str, t_end: Optional[float] = None) -> str:
        """``"<title>: <what>"``, with ``" - TUMBLED at t = 91.2 s"`` for a flagged run."""
        text = f"{self.title}: {what}"
        if self.flagged:
            t = self.t_event if self.t_event is not None else t_end
            text += f" \u2014 {self.verdict.upper()}" + (f" at t = {t:.6g} s" if t is not None else "")
        return text


def new_figure(width: float, height: float):
    """A Figure on an Agg canvas, outside pyplot: nothing global to close, no display needed."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def colours(n: int) -> list:
    """``n`` distinct colours for any ``n``: tab10 up to 10, tab20 up to 20, then evenly
    spaced samples of a perceptual map (never a repeat)."""
    from matplotlib import colormaps

    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    if n <= 20:
        return [colormaps["tab20"](i) for i in range(n)]
    cmap = colormaps["turbo"]
    return [cmap(0.05 + 0.9 * i / (n - 1)) for i in range(n)]


def styles(n: int) -> list[tuple]:
    """(colour, line style) for ``n`` lines of one panel: every pair distinct, and
    consecutive lines (a member and its mirror image) differ in style too."""
    return [(c, LINE_STYLES[i % len(LINE_STYLES)]) for i, c in enumerate(colours(n))]


@dataclass(frozen=True)
class TimeAxis:
    """The x of a time series: ``scale`` [s per unit] and its label; ``other`` the
    secondary unit's (scale, label), None when there is no orbit period."""

    scale: float
    label: str
    other: Optional[tuple] = None

    def x(self, t_s) -> np.ndarray:
        return np.asarray(t_s, dtype=float) / self.scale


def time_axis(t_end: float, orbit_period: Optional[float]) -> TimeAxis:
    """Seconds for runs shorter than ORBITS_FROM orbit (or without a period), orbits beyond;
    the other unit goes on a secondary axis."""
    if not orbit_period:
        return TimeAxis(1.0, "time [s]")
    if t_end < ORBITS_FROM * orbit_period:
        return TimeAxis(1.0, "time [s]", (orbit_period, "time [orbits]"))
    return TimeAxis(orbit_period, "time [orbits]", (1.0, "time [s]"))


def secondary_time(ax, axis: TimeAxis) -> None:
    """The other unit of ``axis`` on top of ``ax``."""
    if axis.other is None:
        return
    ratio = axis.scale / axis.other[0]          # x in the other unit per x in this one
    sec = ax.secondary_xaxis("top", functions=(lambda x: x * ratio, lambda x: x / ratio))
    sec.set_xlabel(axis.other[1], fontsize=8)
    sec.tick_params(labelsize=8)


def mark_event(axes: Sequence, info: RunInfo, axis: TimeAxis, t_end: Optional[float], label: bool = True) -> None:
    """For a flagged run: a red dashed vertical line at the event's time on every panel
    of ``axes``, labelled (for a legend) on the first when ``label``."""
    if not info.flagged:
        return
    t = info.t_event if info.t_event is not None else t_end
    if t is None:
        return
    for k, ax in enumerate(axes):
        ax.axvline(axis.x(t), color="tab:red", ls="--", lw=1.2,
                   label=f"{info.verdict} at t = {t:.6g} s" if k == 0 and label else "_nolegend_")


def title(fig, info: RunInfo, what: str, t_end: Optional[float]) -> None:
    fig.suptitle(info.heading(what, t_end), fontsize=10, color="tab:red" if info.flagged else "black")


def floor_range(ax, y: np.ndarray, floor: float) -> None:
    """At least +-floor around the data's centre on the y axis (round-off stays flat)."""
    y = np.asarray(y, dtype=float)
    y = y[np.isfinite(y)]
    if y.size:
        lo, hi = float(np.min(y)), float(np.max(y))
        if hi - lo < 2 * floor:
            c = 0.5 * (lo + hi)
            ax.set_ylim(c - floor, c + floor)


def legend_outside(ax, ncol: int = 1, right_axis: bool = False) -> None:
    """The legend to the right of the panel (beyond a twin axis' labels), never on the data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.13 if right_axis else 1.01, 1.0),
                  fontsize=7, ncol=ncol, frameon=False, borderaxespad=0.0)


def save(fig, out_dir: Path, name: str, declare: Optional[Callable[[str], Path]] = None, dpi: int = 110) -> Path:
    """Write ``fig`` as ``out_dir/name`` (``declare(name)``, an output folder's ``record``,
    gives the path when given); a file whose writing fails or is interrupted is removed."""
    p = declare(name) if declare is not None else Path(out_dir) / name
    fmt = Path(name).suffix.lstrip(".") or "png"
    try:
        fig.savefig(p, dpi=dpi, format=fmt)
    except BaseException:
        Path(p).unlink(missing_ok=True)            # no half-written plot beside the results
        raise
    return Path(p)
