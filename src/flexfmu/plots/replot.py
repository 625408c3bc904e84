"""``flexfmu plot RESULTS.csv [--vars NAME ...] [--out DIR]``: the figures of any results
file (``flexfmu simulate`` or ``flexfmu run``), read back from the CSV and the summary
beside it (``simulate.json`` or ``summary.json``: verdict, time reached, orbit period).

Without ``--vars``: libration.png, tips.png, modes.png (those the columns allow) and
report.html.  With ``--vars`` (names or shell patterns such as ``sc.B*.tip``): the same
figures of the matching columns, and ``variables.png`` with one panel per matching
column.  ``--out`` defaults to ``<folder>-plots`` beside the results' folder, so that a
run's own folder (whose files flexfmu keeps track of) is left as it is."""
from __future__ import annotations

import difflib
import fnmatch
import json
import warnings
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from ..config import builtin_names, load_spacecraft
from ..config.schema import is_real
from ..problems import ConfigError, Problem
from . import event_time, groups as _groups, style, write_all
from .report import write_report

#: most panels of variables.png
MAX_PANELS = 16


def read_results(path: Path) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(t [s], names, Y) of a results CSV: a header ``time,<name>...`` then numeric rows.
    ConfigError naming the file (and the line) when it is not such a file."""
    path = Path(path)
    try:
        with path.open(encoding="utf-8") as f:
            header = f.readline().strip()
    except OSError as e:
        raise ConfigError(Problem("", f"cannot read it: {e.strerror or e}", str(path))) from None
    names = [h.strip() for h in header.split(",")]
    if not names or names[0] != "time":
        raise ConfigError(Problem("header", f"the first column must be 'time', got {names[0]!r}", str(path)))
    if len(names) < 2:
        raise ConfigError(Problem("header", "no column besides 'time'", str(path)))
    try:
        with warnings.catch_warnings():            # an empty table is reported below, not warned about
            warnings.simplefilter("ignore", UserWarning)
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as e:
        raise ConfigError(Problem("rows", f"not a table of numbers: {e}", str(path))) from None
    if data.size == 0:
        raise ConfigError(Problem("rows", "no rows: nothing to plot", str(path)))
    if data.shape[1] != len(names):
        raise ConfigError(Problem("rows", f"{data.shape[1]} values per row for {len(names)} columns", str(path)))
    return data[:, 0], names[1:], data[:, 1:]


def read_summary(folder: Path) -> tuple[dict, Optional[str]]:
    """(summary dict, file name) of the run beside a results file: summary.json (run) or
    simulate.json (simulate); ({}, None) when there is neither."""
    for name in ("summary.json", "simulate.json"):
        p = Path(folder) / name
        if p.is_file():
            try:
                return json.loads(p.read_text(encoding="utf-8")), name
            except (OSError, ValueError) as e:
                raise ConfigError(Problem("", f"unreadable JSON: {e}", str(p))) from None
    return {}, None


def select(names: Sequence[str], patterns: Sequence[str], file: str) -> list[int]:
    """Indices of the columns matching any of ``patterns`` (exact names or shell patterns),
    in column order; ConfigError naming a pattern that matches nothing, with close names."""
    chosen, problems = set(), []
    for pat in patterns:
        hit = [i for i, n in enumerate(names) if n == pat or fnmatch.fnmatchcase(n, pat)]
        if not hit:
            close = difflib.get_close_matches(pat, names, n=4)
            problems.append(Problem("--vars", f"{pat!r} matches no column"
                                    + (f"; did you mean {', '.join(close)}?" if close else ""), file))
        chosen.update(hit)
    if problems:
        raise ConfigError(problems)
    return sorted(chosen)


def _period(summary: dict) -> Optional[float]:
    """The orbit period [s] the summary records, else the built-in spacecraft's."""
    p = summary.get("orbit_period_s")
    if is_real(p, finite=True) and p > 0:          # JSON may hold Infinity, or a boolean
        return float(p)
    name = summary.get("spacecraft")
    if name:
        if name in builtin_names():
            return float(load_spacecraft(name).orbit.to_orbit().period)
    return None


def info_of(summary: dict, fallback_title: str) -> style.RunInfo:
    verdict = str(summary.get("verdict") or "completed")
    reached = summary.get("time_reached", summary.get("t_reached"))
    return style.RunInfo(str(summary.get("scenario") or summary.get("spacecraft") or fallback_title), verdict,
                         str(summary.get("message") or ""), event_time(verdict, reached), _period(summary))


def plot_variables(t: np.ndarray, names: Sequence[str], Y: np.ndarray, info: style.RunInfo):
    """One panel per column (at most MAX_PANELS), against time: the figure."""
    n = min(len(names), MAX_PANELS)
    t_end = float(t[-1])
    axis = style.time_axis(t_end, info.orbit_period)
    fig = style.new_figure(7.6, 1.5 * n + 1.0)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for ax, k in zip(axes, range(n)):
        ax.plot(axis.x(t), Y[:, k], lw=1.0, color="tab:blue")
        style.floor_range(ax, Y[:, k], 1e-12 + 1e-9 * float(np.nanmax(np.abs(Y[:, k])) or 0.0))
        ax.set_ylabel(names[k], fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(axis.label)
    style.secondary_time(axes[0], axis)
    style.mark_event(axes, info, axis, t_end)
    more = f" (first {n} of {len(names)})" if len(names) > n else ""
    style.title(fig, info, f"variables{more}", t_end)
    return fig


def replot(results: Path, out: Optional[Path] = None, variables: Sequence[str] = ()) -> list[Path]:
    """Write the figures of ``results`` into ``out`` (default ``<folder>-plots``); the paths."""
    results = Path(results)
    t, names, Y = read_results(results)
    summary, _ = read_summary(results.parent)
    if variables:
        idx = select(names, variables, str(results))
        names, Y = [names[i] for i in idx], Y[:, idx]
    info = info_of(summary, results.parent.name or results.stem)
    out = Path(out) if out is not None else results.parent.parent / f"{results.parent.name or 'results'}-plots"
    described = None
    if summary.get("spacecraft"):
        if summary["spacecraft"] in builtin_names():
            described = _groups.from_description(load_spacecraft(summary["spacecraft"]))
    report_summary = dict(summary, verdict=info.verdict, samples=int(t.size))
    paths = write_all(t, names, Y, out, info, report_summary, groups=described, report=False)
    if variables:
        paths.append(style.save(plot_variables(t, names, Y, info), out, "variables.png"))
    paths.append(write_report(out, info.title, report_summary, paths, ("results file", str(results.resolve()))))
    return paths
