"""Loads resolved against a model: the inputs of the equations at any time."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dynamics.eom import Inputs
from ..dynamics.structure import SystemModel
from .table import Load, check_coordinates


@dataclass(frozen=True)
class Schedule:
    """``loads`` on ``model`` added to the constant ``base`` inputs.  ``torque_B`` (k, 3)
    directions of the torque loads, ``q_index`` the coordinate index of each force load
    (-1 for a torque).  Raises ConfigError (key ``{where}[i].coordinate``) for an unknown
    coordinate."""

    model: SystemModel
    loads: tuple
    base: Inputs
    where: str = "loads"

    def __post_init__(self):
        names = [c.name for c in self.model.layout.coordinates]
        check_coordinates(self.loads, names, self.where)
        object.__setattr__(self, "_q_index", tuple(names.index(ld.coordinate) if ld.coordinate else -1
                                                    for ld in self.loads))
        object.__setattr__(self, "_dir", tuple(ld.direction_B if ld.torque is not None else None
                                               for ld in self.loads))

    @property
    def piecewise_constant(self) -> bool:
        return all(ld.piecewise_constant for ld in self.loads)

    def breaks(self, stop_time: float) -> list:
        """Every break time of every load inside (0, stop_time) [s], sorted."""
        return sorted({float(t) for ld in self.loads for t in ld.breaks() if 0.0 < t < stop_time})

    def inputs_at(self, t: float, left: bool = False) -> Inputs:
        """The inputs at ``t`` [s]: base plus every load (right-continuous at a break, the
        limit from the left with ``left``)."""
        torque = np.array(self.base.torque, float)
        Q = np.array(self.base.Q, float)
        for ld, qi, d in zip(self.loads, self._q_index, self._dir):
            v = ld.value_at(t, left)
            if qi >= 0:
                Q[qi] += v
            else:
                torque += v * d
        return Inputs(torque, Q, np.asarray(self.base.wheel, float))

    def inputs_on(self, a: float, b: float) -> Inputs:
        """The inputs at the start of a segment [a, b) that no break lies inside (right value)."""
        return self.inputs_at(a)

    def rates_on(self, a: float, b: float) -> tuple:
        """(torque_rate (3,) [N m/s], Q_rate (n,) [N/s or N m/s]): the loads' slopes on a
        segment [a, b) that no break lies inside, so that inputs(t) = inputs_on(a, b) + rate (t - a)."""
        torque = np.zeros(3)
        Q = np.zeros(self.model.layout.n)
        for ld, qi, d in zip(self.loads, self._q_index, self._dir):
            k = ld.slope_on(a, b)
            if qi >= 0:
                Q[qi] += k
            else:
                torque += k * d
        return torque, Q


def schedule(model: SystemModel, loads, base: Inputs | None = None, where: str = "loads") -> Schedule:
    """A :class:`Schedule` of ``loads`` (Load objects) on ``model``; ``base`` default zero."""
    loads = tuple(loads)
    for i, ld in enumerate(loads):
        if not isinstance(ld, Load):
            raise TypeError(f"{where}[{i}] must be a flexfmu.loads.Load, got {type(ld).__name__}")
    return Schedule(model, loads, base if base is not None else Inputs.zero(model), where)
