"""Time-varying loads: a torque on the central body or a generalized force on a member coordinate.

A :class:`Load` is a target (a torque direction in B, or a coordinate name such as
``"B1.z1"``) and a scalar time history [N m for a torque, N or N m for a generalized
force, per the coordinate's kind].  The history is one of

- ``"table"``: ``times`` [s] strictly increasing, ``values``, ``interpolation``
  ``"constant"`` (value i held on [t_i, t_i+1)) or ``"linear"`` (straight lines between
  the rows).  Zero before the first time; the last value holds after the last time
  (end a table with a 0 row to switch the load off).
- ``"step"``: 0 before ``time`` [s], ``value`` from it on.
- ``"pulse"``: ``value`` on [``start``, ``start + duration``), 0 elsewhere.

Every description is validated at construction and raises one
:class:`~flexfmu.problems.ConfigError` whose problems name the key.
The simulation drivers restart their integrator at :meth:`Load.breaks` (every time
where the load or its slope changes), so a piecewise-constant load is exactly held
over each segment and a piecewise-linear one is smooth inside each segment.

These are descriptions (pure data read from ``[[loads]]``), so they live in ``config``, which the
dynamics build on; :mod:`flexfmu.loads` re-exports them (``flexfmu.loads.Load``) next to their
evaluation (:mod:`flexfmu.loads.schedule`).
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Optional, Union

import numpy as np

from ..problems import Collector, ConfigError, Problem

SHAPES = ("table", "step", "pulse")
INTERPOLATIONS = ("constant", "linear")
AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
TORQUE_TARGETS = {f"torque_{a}": a for a in AXES}      # CSV column names


def _finite(v) -> bool:
    return isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class Load:
    """One load (see the module docstring).  ``torque``: an axis ``"x"|"y"|"z"`` or a
    3-vector in B (the history multiplies it: a unit vector gives N m along it), or None;
    ``coordinate``: a generalized-coordinate name (``"B1.z1"``), or None; exactly one of the
    two.  ``shape`` and its parameters as in the module docstring."""

    torque: Optional[Union[str, tuple]] = None
    coordinate: Optional[str] = None
    shape: str = "table"
    times: tuple = ()
    values: tuple = ()
    interpolation: str = "linear"
    time: Optional[float] = None
    start: Optional[float] = None
    duration: Optional[float] = None
    value: Optional[float] = None

    def __post_init__(self):
        c = Collector()
        self._check_target(c)
        if c.check(self.shape in SHAPES, "shape", f"must be one of {', '.join(SHAPES)}, got {self.shape!r}"):
            {"table": self._check_table, "step": self._check_step, "pulse": self._check_pulse}[self.shape](c)
        c.raise_if_any()
        if isinstance(self.torque, (list, np.ndarray)):
            object.__setattr__(self, "torque", tuple(float(v) for v in self.torque))
        object.__setattr__(self, "times", tuple(float(v) for v in self.times))
        object.__setattr__(self, "values", tuple(float(v) for v in self.values))

    # ------------------------------------------------------------------ validation
    def _check_target(self, c: Collector) -> None:
        if (self.torque is None) == (self.coordinate is None):
            c.add("", "give exactly one of 'torque' (an axis x, y, z or a 3-vector in B) and 'coordinate' "
                  "(a generalized coordinate such as 'B1.z1')")
            return
        if self.torque is not None:
            t = self.torque
            if isinstance(t, str):
                c.check(t in AXES, "torque", f"axis must be one of x, y, z or a 3-vector, got {t!r}")
            elif not (isinstance(t, (tuple, list, np.ndarray)) and len(t) == 3 and all(_finite(v) for v in t)):
                c.add("torque", f"must be an axis x, y, z or a 3-vector of finite numbers, got {t!r}")
            elif not any(float(v) != 0.0 for v in t):
                c.add("torque", "the direction vector is zero")
        elif not (isinstance(self.coordinate, str) and self.coordinate):
            c.add("coordinate", f"must be a coordinate name such as 'B1.z1', got {self.coordinate!r}")

    def _check_unused(self, c: Collector, used: tuple) -> None:
        for k in ("times", "values", "time", "start", "duration", "value"):
            v = getattr(self, k)
            if k not in used and v not in (None, ()):
                c.add(k, f"not used by shape {self.shape!r} (it takes {', '.join(used)})")

    def _check_table(self, c: Collector) -> None:
        self._check_unused(c, ("times", "values", "interpolation"))
        c.check(self.interpolation in INTERPOLATIONS, "interpolation",
                f"must be one of {', '.join(INTERPOLATIONS)}, got {self.interpolation!r}")
        ts, vs = self.times, self.values
        if not c.check(isinstance(ts, (tuple, list, np.ndarray)) and len(ts) >= 1, "times",
                       f"must be a non-empty list of times [s], got {ts!r}"):
            return
        if not c.check(isinstance(vs, (tuple, list, np.ndarray)) and len(vs) == len(ts), "values",
                       f"must be a list of {len(ts)} numbers (one per time), got {vs!r}"):
            return
        bad_t = [i for i, v in enumerate(ts) if not _finite(v)]
        bad_v = [i for i, v in enumerate(vs) if not _finite(v)]
        c.check(not bad_t, "times", f"entries {bad_t} are not finite numbers")
        c.check(not bad_v, "values", f"entries {bad_v} are not finite numbers")
        if bad_t:
            return
        c.check(float(ts[0]) >= 0.0, "times", f"must start at t >= 0 s, got {ts[0]!r}")
        down = [i for i in range(1, len(ts)) if not float(ts[i]) > float(ts[i - 1])]
        c.check(not down, "times", f"must be strictly increasing: times[{down[0]}] = {ts[down[0]]!r} <= "
                f"times[{down[0] - 1}] = {ts[down[0] - 1]!r}" if down else "")

    def _check_step(self, c: Collector) -> None:
        self._check_unused(c, ("time", "value"))
        c.check(_finite(self.time) and self.time >= 0, "time", f"must be a finite time >= 0 s, got {self.time!r}")
        c.check(_finite(self.value), "value", f"must be a finite number, got {self.value!r}")

    def _check_pulse(self, c: Collector) -> None:
        self._check_unused(c, ("start", "duration", "value"))
        c.check(_finite(self.start) and self.start >= 0, "start",
                f"must be a finite time >= 0 s, got {self.start!r}")
        c.check(_finite(self.duration) and self.duration > 0, "duration",
                f"must be a finite duration > 0 s, got {self.duration!r}")
        c.check(_finite(self.value), "value", f"must be a finite number, got {self.value!r}")

    # ------------------------------------------------------------------ evaluation
    @property
    def target(self) -> str:
        """'torque_x' .. / 'torque [a, b, c]' or the coordinate name (for messages)."""
        if self.coordinate is not None:
            return self.coordinate
        return f"torque_{self.torque}" if isinstance(self.torque, str) else f"torque {list(self.torque)}"

    @property
    def direction_B(self) -> np.ndarray:
        """The torque direction in B (the value multiplies it); ValueError for a force."""
        if self.torque is None:
            raise ValueError(f"load on {self.coordinate!r} is a generalized force, not a torque")
        return np.array(AXES[self.torque] if isinstance(self.torque, str) else self.torque, float)

    @property
    def piecewise_constant(self) -> bool:
        """True when the history is constant between its break times."""
        return self.shape != "table" or self.interpolation == "constant" or len(self.times) == 1

    def value_at(self, t: float, left: bool = False) -> float:
        """The scalar history at ``t`` [s]: right-continuous at the break times, or the limit
        from the left with ``left`` (the value at the end of the segment ending at ``t``)."""
        if self.shape == "step":
            return self.value if (t > self.time if left else t >= self.time) else 0.0
        if self.shape == "pulse":
            end = self.start + self.duration
            inside = (self.start < t <= end) if left else (self.start <= t < end)
            return self.value if inside else 0.0
        ts, vs = self.times, self.values
        if (t <= ts[0]) if left else (t < ts[0]):
            return 0.0
        if (t > ts[-1]) if left else (t >= ts[-1]):
            return vs[-1]
        i = int(np.searchsorted(ts, t, side="left" if left else "right")) - 1
        if self.interpolation == "constant":
            return vs[i]
        s = (t - ts[i]) / (ts[i + 1] - ts[i])
        return vs[i] + s * (vs[i + 1] - vs[i])

    def slope_on(self, a: float, b: float) -> float:
        """d value / dt on a segment [a, b) [s] that none of :meth:`breaks` lies inside (0 for a
        piecewise-constant history, the table's slope between its rows for a linear one)."""
        if self.piecewise_constant:
            return 0.0
        ts, vs = self.times, self.values
        if a < ts[0] or a >= ts[-1]:
            return 0.0
        i = int(np.searchsorted(ts, a, side="right")) - 1
        return (vs[i + 1] - vs[i]) / (ts[i + 1] - ts[i])

    def breaks(self) -> tuple:
        """Times [s] where the history or its slope may change (the integrator restarts there)."""
        if self.shape == "step":
            return (float(self.time),)
        if self.shape == "pulse":
            return (float(self.start), float(self.start + self.duration))
        return self.times


def check_coordinates(loads, names: list, where: str = "loads") -> None:
    """ConfigError, one problem per load (key ``{where}[i].coordinate``), for a coordinate
    that is not one of ``names`` (the model's generalized coordinates), with a did-you-mean."""
    c = Collector()
    for i, ld in enumerate(loads):
        if ld.coordinate is not None and ld.coordinate not in names:
            close = difflib.get_close_matches(ld.coordinate, names, n=3, cutoff=0.6)
            hint = f" (did you mean {' or '.join(repr(n) for n in close)}?)" if close else ""
            known = ", ".join(names) if names else "none: the model is rigid"
            c.add(f"{where}[{i}].coordinate", f"unknown coordinate {ld.coordinate!r}{hint}; coordinates: {known}")
    c.raise_if_any()


def from_mapping(d, where: str = "") -> Load:
    """A Load from a TOML table / dict; ConfigError with keys under ``where`` (e.g. 'loads[0]')."""
    allowed = ("torque", "coordinate", "shape", "times", "values", "interpolation", "time", "start",
               "duration", "value")
    if not isinstance(d, dict):
        raise ConfigError(Problem(where, f"must be a table, got {type(d).__name__}"))
    unknown = [Problem(str(k), f"unknown key {k!r}; allowed keys: {', '.join(allowed)}") for k in d
               if k not in allowed]
    if "interpolation" in d and d.get("shape", "table") != "table":
        unknown.append(Problem("interpolation", f"not used by shape {d.get('shape')!r} (only by 'table')"))
    kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items() if k in allowed}
    try:
        load = Load(**kw)
    except ConfigError as e:
        raise ConfigError(unknown + e.problems).located(where) from None
    if unknown:                                    # every problem of the table together
        raise ConfigError(unknown).located(where)
    return load
