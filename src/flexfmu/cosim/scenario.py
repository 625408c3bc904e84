"""Scenario files: which FMUs, their parameters, connections, stepping, recording
and stop conditions (TOML; schema in docs/scenarios.md).

Every problem (unknown key, wrong type, missing value, bad reference) is
collected and raised together as one :class:`~flexfmu.config.ConfigError`
naming the file and the key.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from ..config.errors import ConfigError, Problem
from .master import STOP_VERDICTS, Adaptive

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

ALGORITHM_NAMES = ("gauss-seidel", "jacobi")


@dataclass(frozen=True)
class FMUSpec:
    """An FMU instance: ``name``; ``fmu`` a built-in (a spacecraft name such as
    ``sfu``, or ``orbit``, ``controller``) or a path to an .fmu (relative to the
    scenario file); ``rate`` its step as a multiple of the base step;
    ``parameters`` start values by variable name; ``overrides`` (spacecraft
    FMUs only) description overrides applied when the FMU is built, by the
    names of ``flexfmu simulate --set`` (e.g. ``orientation``)."""

    name: str
    fmu: str
    rate: int = 1
    parameters: dict = field(default_factory=dict)
    overrides: dict = field(default_factory=dict)


@dataclass(frozen=True)
class StopSpec:
    variable: str
    limit: float
    verdict: str = "tumbled"


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    fmus: tuple
    connections: tuple            # (from, to) strings "instance.variable"
    step: float                   # base communication step [s]
    stop_time: Optional[float]
    stop_orbits: Optional[float]
    orbit_period: Optional[float]
    algorithm: str = "gauss-seidel"
    extrapolation: int = 0
    adaptive: Optional[Adaptive] = None
    record: tuple = ()            # "instance.variable"; empty = every output
    record_interval: Optional[float] = None
    stop: tuple = ()
    file: Optional[str] = None

    @property
    def directory(self) -> Path:
        return Path(self.file).parent if self.file else Path.cwd()


_TOP = ("name", "description", "experiment", "fmus", "connections", "record", "stop")
_EXP = ("stop_time", "stop_orbits", "orbit_period", "step", "algorithm", "extrapolation", "adaptive")
_FMU = ("name", "fmu", "rate", "parameters", "overrides")
_CONN = ("from", "to")
_REC = ("variables", "interval")
_STOP = ("variable", "limit", "verdict")
_ADA = ("rtol", "atol", "min_ticks", "max_ticks")


class _P:
    """Problem collector with key paths."""

    def __init__(self, file):
        self.file = file
        self.items: list[Problem] = []

    def add(self, key, msg):
        self.items.append(Problem(key, msg, self.file))

    def keys(self, table, allowed, path):
        if not isinstance(table, dict):
            self.add(path, f"must be a table, got {type(table).__name__}")
            return {}
        for k in table:
            if k not in allowed:
                self.add(f"{path}.{k}" if path else k, f"unknown key; allowed: {', '.join(allowed)}")
        return table

    def number(self, table, key, path, default=None, positive=False, required=False):
        if key not in table:
            if required:
                self.add(f"{path}.{key}", "is required")
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            self.add(f"{path}.{key}", f"must be a finite number, got {v!r}")
            return default
        if positive and not v > 0:
            self.add(f"{path}.{key}", f"must be > 0, got {v!r}")
            return default
        return float(v)

    def string(self, table, key, path, default=None, required=False):
        if key not in table:
            if required:
                self.add(f"{path}.{key}", "is required")
            return default
        v = table[key]
        if not isinstance(v, str) or not v:
            self.add(f"{path}.{key}", f"must be a non-empty string, got {v!r}")
            return default
        return v

    def integer(self, table, key, path, default, minimum=0):
        if key not in table:
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            self.add(f"{path}.{key}", f"must be an integer >= {minimum}, got {v!r}")
            return default
        return v


def load_scenario(path) -> Scenario:
    """Read and validate a scenario TOML file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(Problem("", f"no scenario file {str(path)!r}", str(path)))
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(Problem("", f"TOML syntax error: {e}", str(path))) from None
    return scenario_from_dict(data, file=str(path))


def scenario_from_dict(d: dict, file: Optional[str] = None) -> Scenario:
    pr = _P(file)
    d = pr.keys(d, _TOP, "")
    name = pr.string(d, "name", "", default=Path(file).stem if file else "scenario")
    desc = d.get("description", "")
    exp = pr.keys(d.get("experiment", {}), _EXP, "experiment") if "experiment" in d else {}
    if "experiment" not in d:
        pr.add("experiment", "is required (step and stop_time or stop_orbits)")
    step = pr.number(exp, "step", "experiment", positive=True, required="experiment" in d)
    stop_time = pr.number(exp, "stop_time", "experiment", positive=True)
    stop_orbits = pr.number(exp, "stop_orbits", "experiment", positive=True)
    orbit_period = pr.number(exp, "orbit_period", "experiment", positive=True)
    if "experiment" in d and ("stop_time" in exp) == ("stop_orbits" in exp):
        pr.add("experiment", "give exactly one of stop_time [s] or stop_orbits")
    algo = pr.string(exp, "algorithm", "experiment", default="gauss-seidel")
    if algo not in ALGORITHM_NAMES:
        pr.add("experiment.algorithm", f"must be one of {ALGORITHM_NAMES}, got {algo!r}")
    extra = exp.get("extrapolation", 0)
    if isinstance(extra, bool) or extra not in (0, 1, 2) or not isinstance(extra, int):
        pr.add("experiment.extrapolation", f"must be 0, 1 or 2 (the order of the input extrapolation), got {extra!r}")
        extra = 0
    adaptive = None
    if "adaptive" in exp:
        adaptive = _adaptive(pr, exp["adaptive"])
    fmus = []
    raw = d.get("fmus", [])
    if not isinstance(raw, list) or not raw:
        pr.add("fmus", "needs at least one [[fmus]] entry")
        raw = []
    names = set()
    for i, f in enumerate(raw):
        key = f"fmus[{i}]"
        f = pr.keys(f, _FMU, key)
        nm = pr.string(f, "name", key, required=True)
        if nm and ("." in nm or not nm.replace("_", "").replace("-", "").isalnum()):
            pr.add(f"{key}.name", f"must be an identifier without dots, got {nm!r}")
        if nm in names:
            pr.add(f"{key}.name", f"duplicate instance name {nm!r}")
        names.add(nm)
        src = pr.string(f, "fmu", key, required=True)
        rate = pr.integer(f, "rate", key, 1, 1)
        params = f.get("parameters", {})
        if not isinstance(params, dict):
            pr.add(f"{key}.parameters", "must be a table of variable = value")
            params = {}
        params = _flat_values(pr, params, f"{key}.parameters", arrays=False)
        ovr = f.get("overrides", {})
        if not isinstance(ovr, dict):
            pr.add(f"{key}.overrides", "must be a table of override name = value")
            ovr = {}
        ovr = _flat_values(pr, ovr, f"{key}.overrides", arrays=True)
        fmus.append(FMUSpec(nm or f"fmu{i}", src or "", rate, dict(params), dict(ovr)))
    if adaptive is not None:
        for i, f in enumerate(fmus):
            if f.rate != 1:
                pr.add(f"fmus[{i}].rate", f"= {f.rate}: multi-rate cannot be combined with [experiment.adaptive] "
                                          "(the adaptive step is common to all FMUs)")
    conns = []
    for i, c in enumerate(d.get("connections", [])):
        key = f"connections[{i}]"
        c = pr.keys(c, _CONN, key)
        a, b = pr.string(c, "from", key, required=True), pr.string(c, "to", key, required=True)
        for end, v in (("from", a), ("to", b)):
            if v and v.split(".", 1)[0] not in names:
                pr.add(f"{key}.{end}", f"{v!r}: no FMU instance named {v.split('.', 1)[0]!r} (instances: {sorted(names)})")
        if a and b:
            conns.append((a, b))
    rec = pr.keys(d.get("record", {}), _REC, "record")
    variables = rec.get("variables", [])
    if variables == "outputs":
        variables = []
    if not isinstance(variables, list) or not all(isinstance(v, str) for v in variables):
        pr.add("record.variables", 'must be a list of "instance.variable" strings or "outputs"')
        variables = []
    for v in variables:
        if v.split(".", 1)[0] not in names:
            pr.add("record.variables", f"{v!r}: no FMU instance named {v.split('.', 1)[0]!r}")
    interval = pr.number(rec, "interval", "record", positive=True)
    stops = []
    for i, s in enumerate(d.get("stop", [])):
        key = f"stop[{i}]"
        s = pr.keys(s, _STOP, key)
        var = pr.string(s, "variable", key, required=True)
        lim = pr.number(s, "limit", key, positive=True, required=True)
        if var and var.split(".", 1)[0] not in names:
            pr.add(f"{key}.variable", f"{var!r}: no FMU instance named {var.split('.', 1)[0]!r}")
        verdict = pr.string(s, "verdict", key, default="tumbled")
        if verdict not in STOP_VERDICTS:
            pr.add(f"{key}.verdict", f"must be one of {', '.join(STOP_VERDICTS)}, got {verdict!r}")
        if var and lim:
            stops.append(StopSpec(var, lim, verdict))
    if step and stop_time and step > stop_time * (1 + 1e-9):
        pr.add("experiment.step", f"= {step:g} s is longer than experiment.stop_time = {stop_time:g} s")
    if step and interval and abs(interval / step - round(interval / step)) > 1e-9:
        pr.add("record.interval", f"{interval} s is not a whole number of communication steps ({step} s)")
    if pr.items:
        raise ConfigError(pr.items)
    return Scenario(name, desc, tuple(fmus), tuple(conns), step, stop_time, stop_orbits, orbit_period, algo, extra,
                    adaptive, tuple(variables), interval, tuple(stops), file)


def _adaptive(pr: _P, table) -> Optional[Adaptive]:
    """The [experiment.adaptive] table; every invalid setting named by its key."""
    path = "experiment.adaptive"
    a = pr.keys(table, _ADA, path)
    if not isinstance(table, dict):
        return None
    n0 = len(pr.items)
    vals = dict(rtol=pr.number(a, "rtol", path, 1e-4), atol=pr.number(a, "atol", path, 1e-8),
                min_ticks=pr.integer(a, "min_ticks", path, 1, 1), max_ticks=pr.integer(a, "max_ticks", path, 1024, 1))
    if len(pr.items) > n0:
        return None
    for name, msg in Adaptive.problems(**vals):
        pr.add(f"{path}.{name}", msg)
    return None if len(pr.items) > n0 else Adaptive(**vals)


def _flat_values(pr: _P, table: dict, path: str, arrays: bool, prefix: str = "") -> dict:
    """``{name: value}`` with dotted names: TOML reads an unquoted dotted key
    (``B1.deploy_duration = 5``) as nested tables, which are joined back into
    ``"B1.deploy_duration"``; each value a single boolean, number or string (or,
    with ``arrays``, an array: override values such as vectors)."""
    out: dict = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        items = _flat_values(pr, v, path, arrays, name + ".").items() if isinstance(v, dict) else [(name, v)]
        for n, x in items:
            if n in out:
                pr.add(f"{path}.{n}", "is given twice (once quoted, once as a dotted key)")
            elif not (isinstance(x, (bool, int, float, str)) or (arrays and isinstance(x, list))):
                what = "an array" if isinstance(x, list) else f"a {type(x).__name__}"
                pr.add(f"{path}.{n}", f"is {what}; give a single boolean, number or string")
            else:
                out[n] = x
    return out
