"""Scenario files: which FMUs, their parameters, connections, stepping, recording
and stop conditions (TOML; schema in docs/scenarios.md).

Every problem (unknown key, wrong type, missing value, bad reference) is
collected and raised together as one :class:`~flexfmu.config.ConfigError`
naming the file and the key.

Overrides (``flexfmu run SCENARIO --set NAME=VALUE``, batch members) use the
grammar of ``flexfmu simulate --set`` (values parsed by
:func:`flexfmu.config.schema.parse_value`; ``none`` removes the key) with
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
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Optional

from ..config.schema import (BadValue, Collector, ConfigError, Problem, Table, choice, did_you_mean,
                             dotted, integer, number, override_items, read_toml, string, table_keys)
from ..config.toml_write import dumps
from .master import ALGORITHMS, STOP_VERDICTS, Adaptive

ALGORITHM_NAMES = tuple(ALGORITHMS)      # the master's algorithms, by their scenario names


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
    """A ``[[stop]]`` condition: the run stops with ``verdict`` when |``variable``| exceeds ``limit``."""

    variable: str
    limit: float
    verdict: str = "tumbled"


@dataclass(frozen=True)
class ConnectionSpec:
    """A ``[[connections]]`` entry (the schema of the table; a Scenario holds (from, to) pairs)."""

    from_: str = field(metadata={"key": "from"})
    to: str


# TOML layout: metadata "table" puts a field in a sub-table, "key" renames it, "toml" False
# leaves it out of the file (the reader derives the allowed keys from these fields)
_EXPERIMENT = {"table": "experiment"}


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    fmus: tuple
    connections: tuple            # (from, to) strings "instance.variable"
    step: float = field(metadata=_EXPERIMENT)               # base communication step [s]
    stop_time: Optional[float] = field(default=None, metadata=_EXPERIMENT)
    stop_orbits: Optional[float] = field(default=None, metadata=_EXPERIMENT)
    orbit_period: Optional[float] = field(default=None, metadata=_EXPERIMENT)
    algorithm: str = field(default="gauss-seidel", metadata=_EXPERIMENT)
    extrapolation: int = field(default=0, metadata=_EXPERIMENT)
    adaptive: Optional[Adaptive] = field(default=None, metadata=_EXPERIMENT)
    record: tuple = field(default=(), metadata={"table": "record", "key": "variables"})  # "instance.variable"; empty = every output
    record_interval: Optional[float] = field(default=None, metadata={"table": "record", "key": "interval"})
    stop: tuple = ()
    file: Optional[str] = field(default=None, metadata={"toml": False})
    # (key path, "set by override NAME=VALUE"): added to problems found there later
    notes: tuple = field(default=(), metadata={"toml": False})

    @property
    def directory(self) -> Path:
        return Path(self.file).parent if self.file else Path.cwd()


_EXP = table_keys(Scenario, "experiment")
_REC = table_keys(Scenario, "record")
_ADA = table_keys(Adaptive, exclude=("order",))     # the coupling-error order is not a setting


def load_scenario(path, overrides=None) -> Scenario:
    """Read and validate a scenario TOML file; ``overrides`` (a mapping or a sequence of
    (name, value) pairs, values as typed or Python values) are applied first."""
    path = Path(path)
    return scenario_from_dict(read_toml(path, "scenario"), file=str(path), overrides=overrides)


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


def _extrapolation(v):
    if isinstance(v, bool) or not isinstance(v, int) or v not in (0, 1, 2):
        raise BadValue(f"must be 0, 1 or 2 (the order of the input extrapolation), got {v!r}")
    return v


def _record_variables(v):
    if v == "outputs":
        return ()
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise BadValue('must be a list of "instance.variable" strings or "outputs"')
    return tuple(v)


_POSITIVE = number(positive=True)
_NAME = string(nonempty=True)


def _scenario_from_dict(d: dict, file: Optional[str] = None) -> Scenario:
    pr = Collector(file=file)
    top = Table(pr, d, "", Scenario)
    name = top.get("name", _NAME, Path(file).stem if file else "scenario")
    desc = top.get("description", string(), "")
    has_exp = top.has("experiment")
    exp = Table(pr, top.data.get("experiment", {}), "experiment", Scenario, table="experiment")
    if not has_exp:
        pr.add("experiment", "is required (step and stop_time or stop_orbits)")
    step = exp.get("step", _POSITIVE, missing="is required") if has_exp else None
    stop_time, stop_orbits, orbit_period = (exp.get(k, _POSITIVE) for k in ("stop_time", "stop_orbits", "orbit_period"))
    if has_exp and exp.has("stop_time") == exp.has("stop_orbits"):
        pr.add("experiment", "give exactly one of stop_time [s] or stop_orbits")
    algo = exp.get("algorithm", choice(ALGORITHM_NAMES))
    extra = exp.get("extrapolation", _extrapolation)
    adaptive = _adaptive(pr, exp.data["adaptive"]) if exp.has("adaptive") else None
    fmus = []
    raw = top.data.get("fmus", [])
    if not isinstance(raw, list) or not raw:
        pr.add("fmus", "needs at least one [[fmus]] entry")
        raw = []
    names = set()
    for i, f in enumerate(raw):
        key = f"fmus[{i}]"
        t = Table(pr, f, key, FMUSpec)
        nm = t.get("name", _NAME, missing="is required")
        if nm and ("." in nm or not nm.replace("_", "").replace("-", "").isalnum()):
            pr.add(f"{key}.name", f"must be an identifier without dots, got {nm!r}")
        if nm in names:
            pr.add(f"{key}.name", f"duplicate instance name {nm!r}")
        names.add(nm)
        src = t.get("fmu", _NAME, missing="is required")
        rate = t.get("rate", integer(1))
        params = _flat_values(pr, t, "parameters", "must be a table of variable = value", arrays=False)
        ovr = _flat_values(pr, t, "overrides", "must be a table of override name = value", arrays=True)
        fmus.append(FMUSpec(nm or f"fmu{i}", src or "", rate, params, ovr))
    if adaptive is not None:
        for i, f in enumerate(fmus):
            if f.rate != 1:
                pr.add(f"fmus[{i}].rate", f"= {f.rate}: multi-rate cannot be combined with [experiment.adaptive] "
                                          "(the adaptive step is common to all FMUs)")

    def instance(key: str, v: Optional[str], extra: str = "") -> None:
        if v and v.split(".", 1)[0] not in names:
            pr.add(key, f"{v!r}: no FMU instance named {v.split('.', 1)[0]!r}{extra}")

    conns = []
    for i, c in enumerate(top.array("connections")):
        t = Table(pr, c, f"connections[{i}]", ConnectionSpec)
        a, b = (t.get(k, _NAME, missing="is required") for k in ("from", "to"))
        instance(t.key("from"), a, f" (instances: {sorted(names)})")
        instance(t.key("to"), b, f" (instances: {sorted(names)})")
        if a and b:
            conns.append((a, b))
    rec = Table(pr, top.data.get("record", {}), "record", Scenario, table="record")
    variables = rec.get("variables", _record_variables)
    for v in variables:
        instance("record.variables", v)
    interval = rec.get("interval", _POSITIVE)
    stops = []
    for i, s in enumerate(top.array("stop")):
        t = Table(pr, s, f"stop[{i}]", StopSpec)
        var = t.get("variable", _NAME, missing="is required")
        lim = t.get("limit", _POSITIVE, missing="is required")
        instance(t.key("variable"), var)
        verdict = t.get("verdict", choice(STOP_VERDICTS))
        if var and lim:
            stops.append(StopSpec(var, lim, verdict))
    if step and stop_time and step > stop_time * (1 + 1e-9):
        pr.add("experiment.step", f"= {step:g} s is longer than experiment.stop_time = {stop_time:g} s")
    if step and interval and abs(interval / step - round(interval / step)) > 1e-9:
        pr.add("record.interval", f"{interval} s is not a whole number of communication steps ({step} s)")
    pr.raise_if_any()
    return Scenario(name, desc, tuple(fmus), tuple(conns), step, stop_time, stop_orbits, orbit_period, algo, extra,
                    adaptive, variables, interval, tuple(stops), file)


def _adaptive(pr: Collector, table) -> Optional[Adaptive]:
    """The [experiment.adaptive] table; every invalid setting named by its key."""
    n0 = len(pr)
    a = Table(pr, table, "experiment.adaptive", Adaptive, exclude=("order",))
    if not a.ok:
        return None
    vals = dict(rtol=a.get("rtol", number()), atol=a.get("atol", number()),
                min_ticks=a.get("min_ticks", integer(1)), max_ticks=a.get("max_ticks", integer(1)))
    if len(pr) > n0:
        return None
    for name, msg in Adaptive.problems(**vals):
        pr.add(a.key(name), msg)
    return None if len(pr) > n0 else Adaptive(**vals)


def _flat_values(pr: Collector, t: Table, key: str, what: str, arrays: bool) -> dict:
    """Table ``key`` of ``t`` as ``{name: value}`` with dotted names (see :func:`_flat_items`)."""
    v = t.data.get(key, {})
    if not isinstance(v, dict):
        pr.add(t.key(key), what)
        return {}
    return _flat_items(pr, v, t.key(key), arrays)


def _flat_items(pr: Collector, table: dict, path: str, arrays: bool) -> dict:
    """``{name: value}`` with dotted names (:func:`~flexfmu.config.schema.dotted`); each value
    a single boolean, number or string (or, with ``arrays``, an array: override values such
    as vectors)."""
    flat, twice = dotted(table)
    for n in twice:
        pr.add(f"{path}.{n}", "is given twice (once quoted, once as a dotted key)")
    out: dict = {}
    for n, x in flat.items():
        if not (isinstance(x, (bool, int, float, str)) or (arrays and isinstance(x, list))):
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


def scenario_text(scenario: Scenario) -> tuple[str, str]:
    """(heading, text) of the scenario file, with its overrides as notes, else its TOML form
    (the source shown in report.html)."""
    notes = "".join(f"# {k}: {v}\n" for k, v in getattr(scenario, "notes", ()) or ())
    if scenario.file:
        try:
            return f"scenario ({Path(scenario.file).name})", Path(scenario.file).read_text(encoding="utf-8") + (
                "\n# overrides:\n" + notes if notes else "")
        except OSError:
            pass
    return "scenario", dumps(scenario_to_dict(scenario))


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


def apply_overrides(raw: dict, overrides, file: Optional[str] = None,
                    typed: bool = False) -> tuple[list[Problem], list[tuple]]:
    """Apply ``overrides`` (a mapping or a sequence of (name, value) pairs) to the
    TOML-shaped ``raw`` in place; string values are parsed as on a command line unless
    ``typed``.  Returns (problems of the overrides themselves, keyed
    ``override NAME=VALUE``; (key path, note) pairs for the keys they set)."""
    problems: list[Problem] = []
    notes: list[tuple] = []
    for name, value, shown in override_items(overrides, file, problems, typed):
        try:
            paths = _apply_one(raw, name, value)
        except _BadName as e:
            problems.append(Problem(f"override {shown}", str(e), file))
            continue
        notes += [(p, f"set by override {shown}") for p in paths]
    return problems, notes


def _instances(raw: dict) -> list:
    fmus = raw.get("fmus")
    return [f for f in fmus if isinstance(f, dict)] if isinstance(fmus, list) else []


def _choices(name: str, known) -> str:
    return did_you_mean(name, known)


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


def _flatten(t: dict) -> Optional[dict]:
    flat, twice = dotted(t)
    return None if twice else flat         # a name given twice: left for the reader to report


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
