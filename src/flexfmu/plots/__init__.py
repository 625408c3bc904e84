"""Plots of a run, in one place: ``libration.png``, ``tips.png``, ``modes.png`` and the
HTML report, for ``flexfmu run``, ``flexfmu simulate``, batch members and ``flexfmu
plot RESULTS.csv``.

Every figure is a matplotlib Figure on an Agg canvas (no pyplot, no display): the
``plot_*`` functions return it (None when the recording has none of its columns) and
:func:`write_run_plots` saves each and returns (path, figure) pairs, so that a caller or
a test reads back the axes and lines that were drawn.  A run that did not complete says
so in every title, with a red dashed line at the time it failed, tumbled or stopped."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Optional, Sequence

import numpy as np

from .libration import plot_libration
from .modes import LinearMarks, plot_modes
from .report import write_report
from .style import RunInfo, save
from .tips import plot_tips

__all__ = ["RunInfo", "LinearMarks", "Written", "plot_libration", "plot_tips", "plot_modes", "write_run_plots"]

FILES = ("libration.png", "tips.png", "modes.png")


@dataclass(frozen=True)
class Written:
    """One plot file ``path`` and the ``figure`` saved there."""

    path: Path
    figure: object


def write_run_plots(t: np.ndarray, names: Sequence[str], Y: np.ndarray, out_dir, info: RunInfo, *,
                    groups: Optional[list] = None, linear: Iterable[LinearMarks] = (),
                    known: Optional[Iterable[str]] = None,
                    declare: Optional[Callable[[str], Path]] = None) -> list[Written]:
    """Write the figures the recording has columns for into ``out_dir`` (``declare``, an
    output folder's ``record``, names each file before it is written; a file whose
    writing fails is removed).  ``groups``: member groups of the description (tips
    panels); ``linear``: linear-model frequencies (modes); ``known``: the model's modal
    coordinate names.  Returns what was written, in FILES order."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = np.asarray(t, dtype=float)
    Y = np.asarray(Y, dtype=float).reshape(t.size, len(names))
    figures = {
        "libration.png": plot_libration(t, names, Y, info),
        "tips.png": plot_tips(t, names, Y, info, groups),
        "modes.png": plot_modes(t, names, Y, info, tuple(linear), known),
    }
    return [Written(save(fig, out_dir, name, declare), fig) for name, fig in figures.items() if fig is not None]


def write_all(t: np.ndarray, names: Sequence[str], Y: np.ndarray, out_dir, info: RunInfo, summary: dict, *,
              source: Optional[tuple] = None, groups: Optional[list] = None, linear: Iterable[LinearMarks] = (),
              known: Optional[Iterable[str]] = None, declare: Optional[Callable[[str], Path]] = None,
              report: bool = True) -> list[Path]:
    """:func:`write_run_plots`, then (``report``) ``report.html`` with them, the
    ``summary`` table and ``source`` (heading, text); returns the paths written."""
    written = write_run_plots(t, names, Y, out_dir, info, groups=groups, linear=linear, known=known,
                              declare=declare)
    paths = [w.path for w in written]
    if report:
        paths.append(write_report(out_dir, info.title, summary, paths, source, declare=declare))
    return paths


def event_time(verdict: str, t_reached: Optional[float]) -> Optional[float]:
    """The time [s] to mark for ``verdict``: where the run ended when it did not complete."""
    return None if verdict in ("completed", "running") or t_reached is None else float(t_reached)
