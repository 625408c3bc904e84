"""Scenario files: which FMUs, their parameters, connections, stepping, recording
and stop conditions (TOML; schema in docs/scenarios.md).

Every problem (unknown key, wrong type, missing value, bad reference) is
collected and raised together as one :class:`~flexfmu.config.ConfigError`
naming the file and the key.

Overrides (``flexfmu run SCENARIO --set NAME=VALUE``, batch members) use the
grammar of ``flexfmu simulate --set`` (values parsed by
:func:`flexfmu.config.loader.parse_value`; ``none`` removes the key) with
these names:

* ``INSTANCE.PARAMETER`` -- a start value of an FMU variable
  (``sc.pitch0=0.01``, ``sc.B1.deploy_duration=300``);
* ``INSTANCE.overrides.NAME`` -- a spacecraft description override applied
  when the FMU is built (``sc.overrides.orientation=out-of-plane``);
* ``experiment.KEY`` (``stop_time``, ``stop_orbits``, ``step``, ...; setting
  one of ``stop_time``/``stop_orbits`` removes the other) and
  ``experiment.adaptive.KEY``;
* ``record.interval``, ``record.variables``.

They are applied to the file's tables before validation, so a bad value is
reported at its key with ``(set by override NAME=VALUE)``; a problem of an
override itself (unknown or empty name, empty value, given twice) is keyed
``override NAME=VALUE``.
"""
from __future__ import annotations

import copy
import difflib
import math
from dataclasses import dataclass, field, replace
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
    notes: tuple = ()             # (key path, "set by override NAME=VALUE"): added to problems found there later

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


def load_scenario(path, overrides=None) -> Scenario:
    """Read and validate a scenario TOML file; ``overrides`` (a mapping or a sequence of
    (name, value) pairs, values as typed or Python values) are applied first."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(Problem("", f"no scenario file {str(path)!r}", str(path)))
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(Problem("", f"TOML syntax error: {e}", str(path))) from None
    return scenario_from_dict(data, file=str(path), overrides=overrides)


def scenario_from_dict(d: dict, file: Optional[str] = None, overrides=None, notes: tuple = (),
                       typed: bool = False) -> Scenario:
    """Validate a dict shaped like the TOML file (not modified); ``overrides`` as for
    :func:`load_scenario` (``typed``: values are taken as they are, strings not parsed);
    ``notes`` are earlier overrides' (key path, note) pairs."""
    if overrides:
        d = copy.deepcopy(d)
        problems, new_notes = apply_overrides(d, overrides, file, typed)
        again = {k for k, _ in new_notes}            # a key set again: only its latest note stays
        notes = tuple(n for n in notes if n[0] not in again) + tuple(new_notes)
        if problems:
            raise ConfigError(problems)
    try:
        sc = _scenario_from_dict(d, file)
    except ConfigError as e:
        raise annotate(e, notes) from None
    return replace(sc, notes=tuple(notes)) if notes else sc


def with_overrides(scenario: Scenario, overrides, typed: bool = False) -> Scenario:
    """``scenario`` with more ``overrides`` applied (the earlier ones are kept; a name
    given again is applied again, the last value wins).  ``typed``: the values are
    Python values as they are (a batch file's), not text to parse (a command line's)."""
    if not overrides:
        return scenario
    return scenario_from_dict(scenario_to_dict(scenario), file=scenario.file, overrides=overrides,
                              notes=scenario.notes, typed=typed)


def _scenario_from_dict(d: dict, file: Optional[str] = None) -> Scenario:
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


# ---------------------------------------------------------------------------------------------
# the scenario as a TOML-shaped dict (batch members are the base scenario's dict plus overrides)

def scenario_to_dict(sc: Scenario) -> dict:
    """A dict shaped like the TOML file that :func:`scenario_from_dict` reads back to ``sc``
    (``file`` and ``notes`` aside); parameter names stay flat (quoted dotted keys)."""
    exp: dict = {"step": sc.step, "algorithm": sc.algorithm, "extrapolation": sc.extrapolation}
    for k in ("stop_time", "stop_orbits", "orbit_period"):
        if getattr(sc, k) is not None:
            exp[k] = getattr(sc, k)
    if sc.adaptive is not None:
        exp["adaptive"] = {k: getattr(sc.adaptive, k) for k in _ADA}
    d: dict = {"name": sc.name, "description": sc.description, "experiment": exp, "fmus": []}
    for f in sc.fmus:
        entry = {"name": f.name, "fmu": f.fmu, "rate": f.rate, "parameters": dict(f.parameters)}
        if f.overrides:
            entry["overrides"] = copy.deepcopy(dict(f.overrides))
        d["fmus"].append(entry)
    d["connections"] = [{"from": a, "to": b} for a, b in sc.connections]
    rec: dict = {"variables": list(sc.record)}
    if sc.record_interval is not None:
        rec["interval"] = sc.record_interval
    d["record"] = rec
    d["stop"] = [{"variable": s.variable, "limit": s.limit, "verdict": s.verdict} for s in sc.stop]
    return d


# ---------------------------------------------------------------------------------------------
# overrides: `flexfmu run --set NAME=VALUE`, a batch's [set] and its members' parameters

_SET_EXP = tuple(k for k in _EXP if k != "adaptive")
_STOP_KEYS = ("stop_time", "stop_orbits")


def override_names(instances=("<instance>",)) -> list[str]:
    """The forms an override name takes (for messages and docs)."""
    out = [f"experiment.{k}" for k in _SET_EXP] + [f"experiment.adaptive.{k}" for k in _ADA]
    out += [f"record.{k}" for k in _REC]
    for i in instances:
        out += [f"{i}.<parameter>", f"{i}.overrides.<name>"]
    return out


class _BadName(Exception):
    pass


def _override_text(name, value, typed: bool = False) -> str:
    """An override as typed: ``NAME=VALUE`` (a string value verbatim unless ``typed``,
    others by repr)."""
    return f"{name}={value if isinstance(value, str) and not typed else repr(value)}"


def apply_overrides(raw: dict, overrides, file: Optional[str] = None,
                    typed: bool = False) -> tuple[list[Problem], list[tuple]]:
    """Apply ``overrides`` (a mapping or a sequence of (name, value) pairs) to the
    TOML-shaped ``raw`` in place; string values are parsed as on a command line unless
    ``typed``.  Returns (problems of the overrides themselves, keyed
    ``override NAME=VALUE``; (key path, note) pairs for the keys they set)."""
    from ..config.loader import parse_value

    items = list(overrides.items()) if isinstance(overrides, dict) else list(overrides)
    problems: list[Problem] = []
    notes: list[tuple] = []
    first: dict = {}
    for item in items:
        if not (isinstance(item, (tuple, list)) and len(item) == 2):
            problems.append(Problem("override", f"must be a (name, value) pair, got {item!r}", file))
            continue
        name, value = item
        shown = _override_text(name, value, typed)
        key = f"override {shown}"
        if not isinstance(name, str) or not name.strip():
            why = "empty name (expected NAME=VALUE)" if isinstance(name, str) else \
                f"an override name must be a string, got {name!r}"
            problems.append(Problem(key, why, file))
            continue
        name = name.strip()
        if isinstance(value, str) and not value.strip() and not typed:
            problems.append(Problem(key, f"empty value for {name!r} (give a value, or none for the default)", file))
            continue
        if name in first:
            problems.append(Problem(key, f"{name!r} is given twice (also {first[name]}); give each name once", file))
            continue
        first[name] = shown
        value = parse_value(value) if isinstance(value, str) and not typed else value
        try:
            paths = _apply_one(raw, name, value)
        except _BadName as e:
            problems.append(Problem(key, str(e), file))
            continue
        notes += [(p, f"set by override {shown}") for p in paths]
    return problems, notes


def _instances(raw: dict) -> list:
    fmus = raw.get("fmus")
    return [f for f in fmus if isinstance(f, dict)] if isinstance(fmus, list) else []


def _choices(name: str, known) -> str:
    near = difflib.get_close_matches(name, list(known), n=3, cutoff=0.6)
    return f" (did you mean {' or '.join(repr(n) for n in near)}?)" if near else ""


def _apply_one(raw: dict, name: str, value) -> list[str]:
    """Set one override in ``raw``; the key paths (as the checks name them) it set."""
    head, _, rest = name.partition(".")
    if head == "experiment":
        return _set_experiment(raw, name, rest, value)
    if head == "record":
        if rest not in _REC:
            raise _BadName(f"unknown override name {name!r}{_choices(name, [f'record.{k}' for k in _REC])}; "
                           f"record keys: {', '.join(_REC)}")
        _put(_table(raw, "record", name), rest, value)
        return [name]
    fmus = _instances(raw)
    names = [f.get("name") for f in fmus]
    if head not in names or not rest:
        forms = "experiment.<key>, record.<key>, <instance>.<parameter>, <instance>.overrides.<name>"
        why = ("expected INSTANCE.PARAMETER, INSTANCE.overrides.NAME, experiment.KEY or record.KEY"
               if not rest and head in names else
               f"no FMU instance named {head!r}{_choices(head, [n for n in names if isinstance(n, str)])}")
        raise _BadName(f"unknown override name {name!r}: {why}; names: {forms}; "
                       f"instances: {', '.join(str(n) for n in names) or '(none)'}")
    i = names.index(head)
    f = fmus[i]
    label = f"fmus[{i}] ({head})"
    if rest == "overrides" or rest.startswith("overrides."):
        sub = rest[len("overrides."):]
        if not sub:
            raise _BadName(f"unknown override name {name!r}: give {head}.overrides.NAME, NAME a spacecraft "
                           "override (the names of `flexfmu simulate --set`)")
        _put(_flat_table(f, "overrides", name), sub, value)
        return [f"{label}.overrides", f"fmus[{i}].overrides.{sub}"]
    _put(_flat_table(f, "parameters", name), rest, value)
    return [f"{label}.parameters.{rest}", f"fmus[{i}].parameters.{rest}"]


def _set_experiment(raw: dict, name: str, rest: str, value) -> list[str]:
    exp = _table(raw, "experiment", name)
    key, _, sub = rest.partition(".")
    if key == "adaptive" and sub in _ADA:
        _put(_table(exp, "adaptive", name), sub, value)
        return [name]
    if key not in _SET_EXP or sub:
        known = [f"experiment.{k}" for k in _SET_EXP] + [f"experiment.adaptive.{k}" for k in _ADA]
        raise _BadName(f"unknown override name {name!r}{_choices(name, known)}; experiment keys: "
                       f"{', '.join(_SET_EXP)}, adaptive.<{'|'.join(_ADA)}>")
    if key in _STOP_KEYS and value is not None:
        for k in _STOP_KEYS:               # the run's length is given one way only
            exp.pop(k, None)
    _put(exp, key, value)
    return [name]


def _table(parent: dict, key: str, name: str) -> dict:
    t = parent.setdefault(key, {})
    if not isinstance(t, dict):
        raise _BadName(f"cannot apply {name!r}: {key} is not a table")
    return t


def _flat_table(parent: dict, key: str, name: str) -> dict:
    """``parent[key]`` with dotted names joined (``B1 = {deploy_duration = 5}`` read from
    an unquoted dotted key becomes ``"B1.deploy_duration" = 5``), so an override
    replaces the file's value instead of being reported as given twice."""
    t = _table(parent, key, name)
    flat = _flatten(t)
    if flat is not None:
        t.clear()
        t.update(flat)
    return t


def _flatten(t: dict, prefix: str = "") -> Optional[dict]:
    out: dict = {}
    for k, v in t.items():
        items = _flatten(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v}
        if items is None or any(n in out for n in items):
            return None                    # a name given twice: left for the reader to report
        out.update(items)
    return out


def _put(table: dict, key: str, value) -> None:
    if value is None:
        table.pop(key, None)               # `none`: the key's default
    else:
        table[key] = list(value) if isinstance(value, tuple) else value


def annotate(err: ConfigError, notes) -> ConfigError:
    """``err`` with ``(set by override NAME=VALUE)`` added to each problem at (or under)
    a key an override set, or whose message names that key; a problem at a parent key
    gets it when it names that key's leaf."""
    if not notes:
        return err
    out = []
    for p in err.problems:
        extra = [n for path, n in notes
                 if p.key == path or p.key.startswith((path + ".", path + ":", path + "[")) or path in p.message
                 or (p.key and path.startswith(p.key + ".") and path.rsplit(".", 1)[-1] in p.message)]
        out.append(Problem(p.key, f"{p.message} ({'; '.join(dict.fromkeys(extra))})", p.file) if extra else p)
    return ConfigError(out)
