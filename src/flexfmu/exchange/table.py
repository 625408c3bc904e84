"""A recording with its metadata: the one thing every results format writes and reads."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

TIME = "time"
TIME_UNIT = "s"
TIME_DESCRIPTION = "simulation time"


@dataclass(frozen=True)
class Signal:
    """One recorded signal: ``name`` as in results.csv's header, ``unit`` (FMI unit
    string, "" unknown) and a one-line ``description``."""

    name: str
    unit: str = ""
    description: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or self.name == TIME:
            raise ValueError(f"signal name must be a non-empty string other than {TIME!r}, got {self.name!r}")
        for k in ("unit", "description"):
            if not isinstance(getattr(self, k), str):
                raise ValueError(f"signal {self.name!r}: {k} must be a string, got {getattr(self, k)!r}")


@dataclass(frozen=True)
class ResultTable:
    """``t`` [s] (n samples), ``y`` (n, len(signals)) float64, the ``signals``, and
    ``attrs``: run metadata (str -> str/number: source, verdict, ...)."""

    t: np.ndarray
    y: np.ndarray
    signals: tuple
    attrs: dict = field(default_factory=dict)

    def __post_init__(self):
        t = np.asarray(self.t, dtype=float).reshape(-1)
        y = np.asarray(self.y, dtype=float)
        if y.size == 0:
            y = y.reshape(t.size, len(self.signals))
        if y.shape != (t.size, len(self.signals)):
            raise ValueError(f"results: y has shape {y.shape}, expected ({t.size}, {len(self.signals)}) "
                             "(samples, signals)")
        names = [s.name for s in self.signals]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"results: signal names given twice: {', '.join(dup)}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "signals", tuple(self.signals))
        object.__setattr__(self, "attrs", dict(self.attrs))

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.signals]

    def column(self, name: str) -> np.ndarray:
        if name == TIME:
            return self.t
        try:
            return self.y[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no signal named {name!r}; known: {self.names}") from None
