"""The ``[control]`` table of a spacecraft description (docs/spacecraft-toml.md): the
:class:`ControlSpec` dataclass and its reader :func:`control_from_mapping`.

A description, as the rest of :mod:`flexfmu.config`: the laws it names (PD, LQR), their
design on a model and the sampling are :mod:`flexfmu.control`, which imports this module
(the description layer imports no dynamics).
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Mapping, Optional

from ..problems import Collector, ConfigError, Problem

KINDS = ("pd", "lqr")
REFS = ("pitch_ref", "roll_ref", "yaw_ref")
PD_KEYS = ("kp", "kd")
LQR_WEIGHTS = ("q_angle", "q_rate", "q_modal", "q_modal_rate", "r_torque")   # the weights of flexfmu.control.LQRLaw


def finite_number(c: Collector, key: str, v, low: Optional[float] = None, strict: bool = False) -> bool:
    """``v`` is a finite number (>= ``low``, > with ``strict``); else a problem at ``key`` in ``c``."""
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if not ok:
        return c.check(False, key, f"must be a finite number, got {v!r}")
    if low is not None:
        bad = v <= low if strict else v < low
        return c.check(not bad, key, f"must be {'>' if strict else '>='} {low:g}, got {v!r}")
    return True


def three_numbers(c: Collector, key: str, v, unit: str, low: Optional[float] = 0.0) -> bool:
    """``v`` is 3 finite numbers [``unit``] about body x, y, z (each >= ``low``); else problems in ``c``."""
    if not (isinstance(v, (tuple, list)) and len(v) == 3):
        return c.check(False, key, f"must be 3 numbers [{unit}] about body x, y, z, got {v!r}")
    return all([finite_number(c, f"{key}[{i}]", x, low) for i, x in enumerate(v)])


CONTROL_KEYS = ("kind", "sample_period", "torque_max") + PD_KEYS + LQR_WEIGHTS + REFS


@dataclass(frozen=True)
class ControlSpec:
    """The ``[control]`` table: ``kind`` "pd" or "lqr", ``sample_period`` [s] > 0 (the torque
    is held between samples), ``torque_max`` [N.m] (0: no saturation), the set points
    ``pitch_ref``, ``roll_ref``, ``yaw_ref`` [rad]; for "pd" ``kp`` [N.m/rad] and ``kd``
    [N.m.s/rad] about body x, y, z (None: :func:`flexfmu.control.pd_defaults`), for "lqr" the
    weights of :class:`flexfmu.control.LQRLaw` (None: its defaults).  The law on a model:
    :func:`flexfmu.control.law_of`."""

    kind: str
    sample_period: float
    torque_max: float = 0.0
    kp: Optional[tuple] = None
    kd: Optional[tuple] = None
    q_angle: Optional[float] = None
    q_rate: Optional[float] = None
    q_modal: Optional[float] = None
    q_modal_rate: Optional[float] = None
    r_torque: Optional[float] = None
    pitch_ref: float = 0.0
    roll_ref: float = 0.0
    yaw_ref: float = 0.0

    def __post_init__(self):
        c = Collector(self)
        if c.check(self.kind in KINDS, "kind", f"must be one of {', '.join(map(repr, KINDS))}, got {self.kind!r}"):
            other = LQR_WEIGHTS if self.kind == "pd" else PD_KEYS
            for k in other:
                c.check(getattr(self, k) is None, k, f"not used by kind {self.kind!r}")
        finite_number(c, "sample_period", self.sample_period, 0.0, strict=True)
        finite_number(c, "torque_max", self.torque_max, 0.0)
        for k in REFS:
            finite_number(c, k, getattr(self, k))
        for k in PD_KEYS:
            v = getattr(self, k)
            if v is not None and three_numbers(c, k, v, "N.m/rad" if k == "kp" else "N.m.s/rad"):
                object.__setattr__(self, k, tuple(float(x) for x in v))
        for k in LQR_WEIGHTS:
            if getattr(self, k) is not None:
                finite_number(c, k, getattr(self, k), 0.0, strict=(k == "r_torque"))
        c.raise_if_any()

    @property
    def ref(self) -> tuple:
        return (self.pitch_ref, self.roll_ref, self.yaw_ref)


def _did_you_mean(name: str) -> str:
    close = difflib.get_close_matches(name, CONTROL_KEYS, n=2, cutoff=0.6)
    return f" (did you mean {' or '.join(map(repr, close))}?)" if close else ""


def control_from_mapping(d, where: str = "control") -> ControlSpec:
    """A :class:`ControlSpec` from a TOML table / dict; ConfigError with every problem, keys
    under ``where``."""
    if not isinstance(d, Mapping):
        raise ConfigError(Problem(where, f"must be a table, got {type(d).__name__}"))
    problems = [Problem(str(k), f"unknown key {k!r}{_did_you_mean(str(k))}; allowed keys: {', '.join(CONTROL_KEYS)}")
                for k in d if k not in CONTROL_KEYS]
    kw = {k: v for k, v in d.items() if k in CONTROL_KEYS}
    for k in ("kind", "sample_period"):
        if k not in kw:
            problems.append(Problem(k, "missing required value" + (" ('pd' or 'lqr')" if k == "kind" else " [s] > 0")))
    try:
        spec = ControlSpec(**{"kind": None, "sample_period": None, **kw})
    except ConfigError as e:
        raise ConfigError(problems + [p for p in e.problems if p.key not in ("kind", "sample_period")
                                      or p.key in kw]).located(where) from None
    if problems:
        raise ConfigError(problems).located(where)
    return spec
