"""Metrics of one member's recording: a number per :class:`~flexfmu.batch.spec.Metric`.

All in the variable's own unit, times in seconds, over the recorded rows
(``record.interval`` apart) restricted to the metric's window ``from``..``to``:

* ``min``, ``max``, ``final`` (the last row of the window), ``peak`` (max |x|);
* ``mean``, ``rms``: time averages by the trapezoidal rule (the value itself
  for a single row);
* ``slope``: the least-squares rate dx/dt [unit/s] (a drift rate);
* ``at``: the value at ``time``, interpolated linearly between rows;
* ``first_crossing``: the first time x (or |x| with ``abs``) crosses ``level``
  (``up``: from below to at-or-above; ``down``: from above to at-or-below;
  ``either``), interpolated linearly between the two rows around it.

A value that is not defined (no rows in the window, a time past the end of a
run that stopped early, a level never crossed) is NaN, never a guess.
"""
from __future__ import annotations

import math

import numpy as np


def evaluate(metric, t: np.ndarray, x: np.ndarray) -> float:
    """The value of ``metric`` for the samples ``x`` at times ``t`` [s]."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if metric.stat == "at":
        return _at(t, x, metric.time)
    lo = -math.inf if metric.start is None else metric.start
    hi = math.inf if metric.end is None else metric.end
    keep = (t >= lo) & (t <= hi)
    t, x = t[keep], x[keep]
    if t.size == 0:
        return math.nan
    if metric.stat == "first_crossing":
        return _first_crossing(t, np.abs(x) if metric.abs else x, metric.level, metric.direction)
    return float(_STATS[metric.stat](t, x))


_trapezoid = getattr(np, "trapezoid", None) or np.trapz      # numpy < 2 names it trapz


def _mean(t, x):
    if t.size < 2 or t[-1] == t[0]:
        return x.mean()
    return _trapezoid(x, t) / (t[-1] - t[0])


def _rms(t, x):
    return math.sqrt(_mean(t, x * x))


def _slope(t, x):
    if t.size < 2 or t[-1] == t[0]:
        return math.nan
    tc = t - t.mean()
    return float(np.dot(tc, x - x.mean()) / np.dot(tc, tc))


_STATS = {
    "min": lambda t, x: x.min(),
    "max": lambda t, x: x.max(),
    "peak": lambda t, x: np.abs(x).max(),
    "final": lambda t, x: x[-1],
    "mean": _mean,
    "rms": _rms,
    "slope": _slope,
}


def _at(t, x, time: float) -> float:
    if t.size == 0 or time < t[0] or time > t[-1]:
        return math.nan
    return float(np.interp(time, t, x))


def _first_crossing(t, y, level: float, direction: str) -> float:
    s = y - level
    before, after = s[:-1], s[1:]
    up = (before < 0) & (after >= 0)
    down = (before > 0) & (after <= 0)
    hit = {"up": up, "down": down}.get(direction, up | down)
    idx = np.flatnonzero(hit)
    if idx.size == 0:
        return math.nan
    k = idx[0]
    return float(t[k] + (t[k + 1] - t[k]) * s[k] / (s[k] - s[k + 1]))


def member_metrics(metrics, data) -> dict:
    """``{name: value}`` for a member's recording ``data`` (a structured array with
    ``time`` and ``instance.variable`` fields, or None for a member that did not run);
    a metric with a ``limit`` adds ``<name>_ok``: value <= limit (None when NaN)."""
    out: dict = {}
    names = set(data.dtype.names or ()) if data is not None else set()
    for m in metrics:
        v = evaluate(m, data["time"], data[m.variable]) if m.variable in names else math.nan
        out[m.name] = v
        if m.limit is not None:
            out[f"{m.name}_ok"] = None if math.isnan(v) else bool(v <= m.limit)
    return out


def columns(metrics) -> list[str]:
    """The table's metric columns, in order."""
    out = []
    for m in metrics:
        out.append(m.name)
        if m.limit is not None:
            out.append(f"{m.name}_ok")
    return out
