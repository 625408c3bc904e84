"""Batch files: a base scenario, overrides for every member, the parameters
that vary (grid, zip, random or Latin hypercube) and the metrics to collect.
Format in docs/batches.md.

Every problem (unknown key, wrong type, a range of no values, lists of unequal
length, a parameter name no override can have, a metric of a variable the
scenario does not record) is collected and raised together as one
:class:`~flexfmu.config.ConfigError` naming the batch file and the key.

The members are a product of blocks, in this order: the grid (cartesian
product, the first name varying slowest), the zip (lists side by side), the
random samples (drawn once from the seed in the parent process, so the same
seed gives the same members whatever the number of workers).  Each member is
identified by a hash of the base scenario (after ``[set]``) and its own
parameter values: its folder ``members/<id>/`` and the key of resume.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from ..config.schema import (BadValue, Collector, ConfigError, Problem, Table, choice, did_you_mean, dotted, integer,
                             is_real, number, read_toml, string, table_keys)
from ..cosim.scenario import Scenario, apply_overrides, load_scenario, scenario_to_dict, with_overrides

METHODS = ("random", "lhs")
DISTRIBUTIONS = {                          # dist -> (required keys, optional keys)
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ()),
    "truncnormal": (("mean", "std", "low", "high"), ()),
    "choice": (("values",), ()),
}
STATS = ("min", "max", "peak", "final", "mean", "rms", "slope", "at", "first_crossing")
DIRECTIONS = ("either", "up", "down")
# columns every member row has (a metric may not take these names)
RESERVED = ("index", "id", "verdict", "message", "time_reached", "wall_time_s")
MAX_MEMBERS = 100_000


@dataclass(frozen=True)
class Distribution:
    """A random parameter: ``kind`` one of DISTRIBUTIONS with its ``args``
    (uniform low, high; normal mean, std; truncnormal mean, std, low, high;
    choice values)."""

    kind: str
    args: tuple                       # ((key, value), ...)

    def ppf(self, u):
        """Values at the probabilities ``u`` (an array in [0, 1)): the inverse CDF, so
        plain random sampling and the Latin hypercube share one transform."""
        a = dict(self.args)
        u = np.asarray(u, dtype=float)
        if self.kind == "uniform":
            return a["low"] + u * (a["high"] - a["low"])
        if self.kind == "normal":
            from scipy.stats import norm

            return norm.ppf(u, loc=a["mean"], scale=a["std"])
        if self.kind == "truncnormal":
            from scipy.stats import truncnorm

            lo, hi = (a["low"] - a["mean"]) / a["std"], (a["high"] - a["mean"]) / a["std"]
            return truncnorm.ppf(u, lo, hi, loc=a["mean"], scale=a["std"])
        values = a["values"]
        idx = np.minimum((u * len(values)).astype(int), len(values) - 1)
        return [values[i] for i in idx]


@dataclass(frozen=True)
class RandomSpec:
    """``count`` samples of the distributions, from ``seed``; ``method`` random
    (independent draws) or lhs (a Latin hypercube, scipy.stats.qmc)."""

    seed: int
    count: int
    method: str = "random"
    distributions: tuple = field(default=(), metadata={"toml": False})   # ((name, Distribution), ...): the other keys

    def samples(self) -> list[tuple]:
        """``count`` rows of Python values, in the order of ``distributions``."""
        d = len(self.distributions)
        if self.method == "lhs":
            from scipy.stats import qmc

            try:
                u = qmc.LatinHypercube(d=d, rng=np.random.default_rng(self.seed)).random(self.count)
            except TypeError:                          # scipy < 1.15 names it seed
                u = qmc.LatinHypercube(d=d, seed=np.random.default_rng(self.seed)).random(self.count)
        else:
            u = np.random.default_rng(self.seed).random((self.count, d))
        cols = [dist.ppf(u[:, j]) for j, (_, dist) in enumerate(self.distributions)]
        return [tuple(_plain(c[i]) for c in cols) for i in range(self.count)]


@dataclass(frozen=True)
class Metric:
    """A number collected from each member's recording of ``variable``
    (``instance.variable``): ``stat`` one of STATS; ``time`` [s] for ``at``;
    ``level`` (and ``direction``, ``abs``) for ``first_crossing``; an optional
    window ``start``..``end`` [s] (TOML ``from``/``to``); an optional ``limit``
    adds a column ``<name>_ok`` (value <= limit)."""

    name: str = field(metadata={"toml": False})          # the key of its table in [metrics]
    variable: str
    stat: str
    time: Optional[float] = None
    level: Optional[float] = None
    direction: str = "either"
    abs: bool = False
    start: Optional[float] = field(default=None, metadata={"key": "from"})
    end: Optional[float] = field(default=None, metadata={"key": "to"})
    limit: Optional[float] = None

    def as_dict(self) -> dict:
        d = {"variable": self.variable, "stat": self.stat}
        for k, key in (("time", "time"), ("level", "level"), ("start", "from"), ("end", "to"),
                       ("limit", "limit")):
            if getattr(self, k) is not None:
                d[key] = getattr(self, k)
        if self.stat == "first_crossing":
            d.update(direction=self.direction, abs=self.abs)
        return d


@dataclass(frozen=True)
class Member:
    """One member: its position ``index`` in the batch, its ``id`` (hash) and its
    parameter values ``parameters`` ((name, value), ...)."""

    index: int
    id: str
    parameters: tuple

    @property
    def overrides(self) -> list:
        return list(self.parameters)

    def label(self) -> str:
        return ", ".join(f"{k}={v!r}" for k, v in self.parameters) or "(the base scenario)"


@dataclass(frozen=True)
class RangeSpec:
    """A grid axis given as a range (the schema of ``{start, stop, step | num}``): from
    ``start`` to ``stop`` by ``step``, or ``num`` values evenly spaced (both ends included)."""

    start: float
    stop: float
    step: Optional[float] = None
    num: Optional[int] = None


# TOML layout: grid, zip and random are blocks of the [parameters] table
_PARAMETERS = {"table": "parameters"}


@dataclass(frozen=True)
class BatchSpec:
    """A validated batch: ``scenario`` is the base with ``set`` applied."""

    name: str
    description: str
    scenario: Scenario
    set: tuple = ()                   # ((name, value), ...)
    grid: tuple = field(default=(), metadata=_PARAMETERS)    # ((name, (values...)), ...)
    zip: tuple = field(default=(), metadata=_PARAMETERS)     # groups, each ((name, (values...)), ...) of one length
    random: Optional[RandomSpec] = field(default=None, metadata=_PARAMETERS)
    metrics: tuple = ()               # Metric, ...
    file: Optional[str] = field(default=None, metadata={"toml": False})
    raw_parameters: dict = field(default_factory=dict, compare=False, metadata={"toml": False})  # as given, for batch.json

    @property
    def parameter_names(self) -> list[str]:
        names = [n for n, _ in self.grid] + [n for group in self.zip for n, _ in group]
        return names + ([n for n, _ in self.random.distributions] if self.random else [])

    def blocks(self) -> list[tuple[str, list]]:
        """(block key, names) of each block, for messages."""
        out = [("grid", [n for n, _ in self.grid])]
        out += [(self.zip_key(i), [n for n, _ in g]) for i, g in enumerate(self.zip)]
        return out + [("random", [n for n, _ in self.random.distributions] if self.random else [])]

    def zip_key(self, i: int) -> str:
        return f"zip[{i}]" if self.raw_zip_is_array else "zip"

    @property
    def raw_zip_is_array(self) -> bool:
        return isinstance(self.raw_parameters.get("zip"), list)

    @property
    def kind(self) -> str:
        return "+".join(b for b, present in (("grid", self.grid), ("zip", self.zip), ("random", self.random))
                        if present) or "single"

    def count(self) -> int:
        n = math.prod(len(v) for _, v in self.grid) if self.grid else 1
        for group in self.zip:
            n *= len(group[0][1])
        return n * (self.random.count if self.random else 1)

    def members(self) -> list[Member]:
        """Every member, in the order grid x zip groups x random (deterministic)."""
        blocks = []
        if self.grid:
            names = [n for n, _ in self.grid]
            blocks.append([tuple(zip(names, combo)) for combo in itertools.product(*(v for _, v in self.grid))])
        for group in self.zip:
            names = [n for n, _ in group]
            blocks.append([tuple(zip(names, row)) for row in zip(*(v for _, v in group))])
        if self.random:
            names = [n for n, _ in self.random.distributions]
            blocks.append([tuple(zip(names, row)) for row in self.random.samples()])
        base = json.dumps(base_key(self.scenario), sort_keys=True, separators=(",", ":"), default=repr)
        out = []
        for i, parts in enumerate(itertools.product(*blocks) if blocks else [()]):
            params = tuple(p for part in parts for p in part)
            out.append(Member(i, member_id(base, params), params))
        return out

    def metrics_key(self) -> str:
        """A hash of the metric definitions: a member's stored metrics are reused on
        resume only when they were computed by the same definitions."""
        text = json.dumps([[m.name, m.as_dict()] for m in self.metrics], sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(v):
    """numpy scalars as Python values (JSON, TOML, hashing and FMU types need them)."""
    item = getattr(v, "item", None)
    return item() if callable(item) else v


def base_key(scenario: Scenario) -> dict:
    """What of the base scenario identifies a member (its name and description do not)."""
    d = scenario_to_dict(scenario)
    d.pop("name", None)
    d.pop("description", None)
    return d


def member_id(base: str, parameters: tuple) -> str:
    """16 hex digits of sha256 over the base scenario (its canonical JSON, ``base``) and the
    member's parameters (sorted by name)."""
    params = json.dumps(sorted([n, v] for n, v in parameters), separators=(",", ":"), default=repr)
    return hashlib.sha256(f'{{"parameters":{params},"scenario":{base}}}'.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------------------------
# reading

TOP = table_keys(BatchSpec)
BLOCKS = table_keys(BatchSpec, "parameters")
RANDOM_KEYS = table_keys(RandomSpec)
RANGE_KEYS = table_keys(RangeSpec)
METRIC_KEYS = table_keys(Metric)


def _q(name: str) -> str:
    """A parameter name as a TOML key in messages (quoted: it has dots)."""
    return f'"{name}"' if "." in name else name


def _python_number(v):
    """A real (checked by ``is_real``) as a Python int or float: a member's value goes into
    the scenario, which takes Python numbers only (no numpy scalar or Fraction)."""
    return int(v) if isinstance(v, numbers.Integral) else float(v)


def load_batch(path) -> BatchSpec:
    """Read and validate a batch TOML file (its ``scenario`` path is relative to it)."""
    path = Path(path)
    return batch_from_dict(read_toml(path, "batch"), file=str(path), base_dir=path.resolve().parent)


def batch_from_dict(d: dict, file: Optional[str] = None, base_dir=None) -> BatchSpec:
    """Validate a dict shaped like the batch file; ``scenario`` may be a path (relative to
    ``base_dir``, default the working folder) or a :class:`Scenario`."""
    pr = Collector(file=file)
    if not isinstance(d, dict):
        raise ConfigError(Problem("", f"a batch must be a table, got {type(d).__name__}", file))
    top = Table(pr, d, "", BatchSpec)
    name = top.get("name", string(nonempty=True), Path(file).stem if file else "batch", sub="batch")
    desc = top.get("description", string(), "")
    base = _base_scenario(pr, d, base_dir)
    set_items = _set(pr, d.get("set", {}))
    params = Table(pr, d.get("parameters", {}), "parameters", BatchSpec, table="parameters", noun="block",
                   what="a table with grid, zip and/or random tables").data
    grid = _grid(pr, params.get("grid", {}))
    raw_zip = params.get("zip", {})
    keyed = [(f"zip[{i}]", g) for i, g in enumerate(raw_zip)] if isinstance(raw_zip, list) else [("zip", raw_zip)]
    keyed = [(k, _zip(pr, g, f"parameters.{k}")) for k, g in keyed]
    zipped = [g for _, g in keyed if g]
    rnd = _random(pr, params["random"]) if "random" in params else None
    scenario = None
    if base is not None:
        scenario = _apply_set(pr, base, set_items)
    blocks = [("grid", [n for n, _ in grid])] + [(k, [n for n, _ in g]) for k, g in keyed if g]
    blocks.append(("random", [n for n, _ in rnd.distributions] if rnd else []))
    _unique_names(pr, blocks, set_items)
    if scenario is not None:
        _check_names(pr, scenario, blocks)
    metrics = _metrics(pr, d.get("metrics", {}), scenario, [n for _, ns in blocks for n in ns])
    pr.raise_if_any()
    spec = BatchSpec(name.strip(), desc, scenario, tuple(set_items), tuple(grid), tuple(tuple(g) for g in zipped), rnd,
                     tuple(metrics), file, _jsonable(params))
    n = spec.count()
    if n > MAX_MEMBERS:
        raise ConfigError(Problem("parameters", f"{n} members; at most {MAX_MEMBERS} (a range step too fine?)", file))
    return spec


def _jsonable(v):
    return json.loads(json.dumps(v, default=str))


def _base_scenario(pr: Collector, d: dict, base_dir) -> Optional[Scenario]:
    src = d.get("scenario")
    if isinstance(src, Scenario):
        return src
    if not isinstance(src, str) or not src.strip():
        pr.add("scenario", "is required: the path of the base scenario TOML file (relative to the batch file)"
               if src is None else f"must be a path (string), got {src!r}")
        return None
    p = Path(src)
    if not p.is_absolute():
        p = Path(base_dir if base_dir is not None else Path.cwd()) / p
    p = p.resolve()                 # absolute: a Dask worker's working folder may be another
    if not p.is_file():
        pr.add("scenario", f"no scenario file {str(p)!r}")
        return None
    try:
        return load_scenario(p)
    except ConfigError as e:        # the scenario's own problems, at its file and keys
        pr.problems += [Problem(f"scenario ({q.key})" if q.key else "scenario", q.message, q.file or str(p))
                        for q in e.problems]
        return None


def _flat(pr: Collector, key: str, table: dict, leaf=None) -> dict:
    """Dotted names joined back (an unquoted ``sc.pitch0 = [...]`` is nested tables;
    :func:`~flexfmu.config.schema.dotted`); ``leaf(value)`` says whether a table is a value
    (a range, a distribution) itself; a name given twice is a problem under ``key``."""
    flat, twice = dotted(table, leaf)
    for n in twice:
        pr.add(f"{key}.{_q(n)}", "is given twice (once quoted, once as a dotted key)")
    return flat


def _set(pr: Collector, table) -> list:
    if not isinstance(table, dict):
        pr.add("set", "must be a table of NAME = value (the names of `flexfmu run --set`)")
        return []
    items = []
    for k, v in _flat(pr, "set", table).items():
        if isinstance(v, dict):
            pr.add(f"set.{_q(k)}", "is a table; give a single value")
        else:
            items.append((k, v))
    return items


def _apply_set(pr: Collector, base: Scenario, items: list) -> Optional[Scenario]:
    try:
        return with_overrides(base, items, typed=True)
    except ConfigError as e:
        pr.problems += [Problem(f"set: {q.key}" if q.key else "set", q.message, pr.file) for q in e.problems]
        return None


def _grid(pr: Collector, table) -> list:
    if not isinstance(table, dict):
        pr.add("parameters.grid", "must be a table of NAME = [values] or {start, stop, step | num}")
        return []
    out = []
    for name, v in _flat(pr, "parameters.grid", table, lambda v: "start" in v or "stop" in v).items():
        key = f"parameters.grid.{_q(name)}"
        values = _range(pr, key, v) if isinstance(v, dict) else _values(pr, key, v)
        if values:
            out.append((name, tuple(values)))
    return out


def _values(pr: Collector, key: str, v) -> list:
    if not isinstance(v, list):
        pr.add(key, f"must be a list of values or a range table {{start, stop, step | num}}, got {v!r}")
        return []
    if not v:
        pr.add(key, "is an empty list: a member needs a value")
        return []
    for i, x in enumerate(v):
        if isinstance(x, (dict, list)):
            pr.add(f"{key}[{i}]", f"must be a single boolean, number or string, got {x!r}")
            return []
        if is_real(x) and not is_real(x, finite=True):
            pr.add(f"{key}[{i}]", f"must be finite, got {x!r}")
            return []
    return [_python_number(x) if is_real(x) else x for x in v]


def _range(pr: Collector, key: str, r: dict) -> list:
    """Inclusive range: start, stop and step (stop included when a whole number of
    steps away, to 1e-9 of a step) or num (evenly spaced, both ends included)."""
    ok = not Table(pr, r, key, RangeSpec, context=" in a range").unknown()
    for k in ("start", "stop"):
        if k not in r:
            pr.add(f"{key}.{k}", "is required in a range")
            ok = False
        elif not is_real(r[k], finite=True):
            pr.add(f"{key}.{k}", f"must be a finite number, got {r[k]!r}")
            ok = False
    if ("step" in r) == ("num" in r):
        pr.add(key, "give exactly one of step or num")
        return []
    if not ok:
        return []
    start, stop = _python_number(r["start"]), _python_number(r["stop"])
    if "num" in r:
        num = r["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            pr.add(f"{key}.num", f"must be an integer >= 1, got {num!r}")
            return []
        if num > MAX_MEMBERS:
            pr.add(f"{key}.num", f"= {num}: at most {MAX_MEMBERS} values")
            return []
        if num == 1:
            return [start]
        return [float(start + (stop - start) * k / (num - 1)) for k in range(num)]
    step = r["step"]
    if not is_real(step, finite=True) or step == 0:
        pr.add(f"{key}.step", f"must be a finite non-zero number, got {step!r}")
        return []
    step = _python_number(step)
    if (stop - start) * step < 0:
        pr.add(f"{key}.step", f"= {step!r} goes away from stop = {stop!r} (start = {start!r}): no values")
        return []
    steps = (stop - start) / step
    n = math.floor(steps + 1e-9) if math.isfinite(steps) else math.inf    # inf: the span overflows a float
    if n + 1 > MAX_MEMBERS:
        pr.add(f"{key}.step", f"= {step!r} gives {n + 1} values; at most {MAX_MEMBERS}")
        return []
    ints = all(isinstance(x, int) for x in (start, stop, step))
    # start + k step, not a running sum: no accumulated round-off
    return [start + k * step if ints else float(start + k * step) for k in range(n + 1)]


def _zip(pr: Collector, table, key: str) -> list:
    """One zip group: lists side by side ([[parameters.zip]] gives several groups,
    multiplied like grid axes)."""
    if not isinstance(table, dict):
        pr.add(key, "must be a table of NAME = [values], all of one length (or an array of such tables)")
        return []
    out = []
    for name, v in _flat(pr, key, table).items():
        values = _values(pr, f"{key}.{_q(name)}", v)
        if values:
            out.append((name, tuple(values)))
    lengths = {len(v) for _, v in out}
    if len(lengths) > 1:
        shown = ", ".join(f"{_q(n)} {len(v)}" for n, v in out)
        pr.add(key, f"the lists must have one length (they go side by side), got {shown}")
        return []
    return out


def _random(pr: Collector, table) -> Optional[RandomSpec]:
    key = "parameters.random"
    if not isinstance(table, dict):
        pr.add(key, "must be a table: seed, count, method and NAME = {dist = ...}")
        return None
    n0 = len(pr)
    rest = {k: v for k, v in table.items() if k not in RANDOM_KEYS}
    t = Table(pr, table, key, RandomSpec, keys=RANDOM_KEYS + tuple(rest))    # the rest: distributions
    seed = t.get("seed", integer(0), missing="is required: the seed makes the members reproducible")
    count = t.get("count", integer(1, MAX_MEMBERS), missing="is required: the number of samples")
    method = t.get("method", choice(METHODS))
    dists = []
    for name, v in _flat(pr, key, rest, lambda v: "dist" in v).items():
        if "." not in name:
            pr.add(f"{key}.{name}", f"unknown key {name!r}{did_you_mean(name, RANDOM_KEYS)}; allowed keys: "
                                    f"{', '.join(RANDOM_KEYS)} and \"INSTANCE.PARAM\" = {{dist = ...}}")
            continue
        d = _distribution(pr, f"{key}.{_q(name)}", v)
        if d is not None:
            dists.append((name, d))
    if not dists and len(pr) == n0:
        pr.add(key, "has no distributions: give \"INSTANCE.PARAM\" = {dist = ...}")
    return None if len(pr) > n0 else RandomSpec(seed, count, method, tuple(dists))


def _distribution(pr: Collector, key: str, v) -> Optional[Distribution]:
    if not isinstance(v, dict) or "dist" not in v:
        pr.add(key, f"must be a table {{dist = {' | '.join(DISTRIBUTIONS)}, ...}}, got {v!r}")
        return None
    kind = v["dist"]
    if kind not in DISTRIBUTIONS:
        pr.add(f"{key}.dist", f"must be one of {', '.join(DISTRIBUTIONS)}, got {kind!r}")
        return None
    required, optional = DISTRIBUTIONS[kind]
    n0 = len(pr)
    Table(pr, v, key, keys=("dist",) + required + optional, context=f" for a {kind} distribution")
    for k in required:
        if k not in v:
            pr.add(f"{key}.{k}", f"is required for a {kind} distribution")
    if len(pr) > n0:
        return None
    if kind == "choice":
        values = _values(pr, f"{key}.values", v["values"])
        return Distribution(kind, (("values", tuple(values)),)) if values else None
    for k in required:
        if not is_real(v[k], finite=True):
            pr.add(f"{key}.{k}", f"must be a finite number, got {v[k]!r}")
    if len(pr) > n0:
        return None
    if "std" in v and not v["std"] > 0:
        pr.add(f"{key}.std", f"must be > 0, got {v['std']!r}")
    if "low" in v and not v["low"] < v["high"]:
        pr.add(f"{key}.high", f"must be > low = {v['low']!r}, got {v['high']!r}")
    if len(pr) > n0:
        return None
    return Distribution(kind, tuple((k, float(v[k])) for k in required))


def _unique_names(pr: Collector, blocks, set_items) -> None:
    seen: dict = {}
    for block, names in blocks:
        for n in names:
            if n in seen:
                pr.add(f"parameters.{block}.{_q(n)}", f"is also in parameters.{seen[n]}: vary a parameter in one block")
            seen.setdefault(n, block)
    for n, _ in set_items:
        if n in seen:
            pr.add(f"parameters.{seen[n]}.{_q(n)}", "is also in [set]: a member's value would replace it; "
                                                 "remove one")


def _check_names(pr: Collector, scenario: Scenario, blocks) -> None:
    """Every varied name must be one an override can have (instance, experiment key);
    FMU variable names are checked once the FMUs exist (before any member runs)."""
    for block, names in blocks:
        for n in names:
            problems, _ = apply_overrides(scenario_to_dict(scenario), [(n, 0)], pr.file, typed=True)
            for q in problems:
                pr.add(f"parameters.{block}.{_q(n)}", q.message)


def _metrics(pr: Collector, table, scenario: Optional[Scenario], param_names: list) -> list:
    if not isinstance(table, dict):
        pr.add("metrics", "must be a table of NAME = {variable = \"instance.variable\", stat = ...}")
        return []
    recorded = set(scenario.record) if scenario is not None else set()
    out = []
    for name, m in table.items():
        key = f"metrics.{name}"
        if not name.replace("_", "").isalnum() or name[0].isdigit():
            pr.add(key, "a metric name is a column name: letters, digits and _, not starting with a digit")
            continue
        if name in RESERVED or name in param_names:
            pr.add(key, f"{name!r} is already a column (reserved: {', '.join(RESERVED)}, and the parameters)")
            continue
        if not isinstance(m, dict):
            pr.add(key, f"must be a table {{variable = \"instance.variable\", stat = ...}}, got {m!r}")
            continue
        metric = _metric(pr, key, name, m)
        if metric is None:
            continue
        if recorded and metric.variable not in recorded:
            pr.add(f"{key}.variable", f"{metric.variable!r} is not recorded by the scenario"
                                      + did_you_mean(metric.variable, sorted(recorded))
                                      + f"; recorded: {', '.join(scenario.record)}")
            continue
        if scenario is not None and metric.variable.split(".", 1)[0] not in [f.name for f in scenario.fmus]:
            pr.add(f"{key}.variable", f"{metric.variable!r}: no FMU instance named "
                                      f"{metric.variable.split('.', 1)[0]!r}")
            continue
        out.append(metric)
    taken = {m.name for m in out}
    for m in out:
        if m.limit is not None and f"{m.name}_ok" in taken:
            pr.add(f"metrics.{m.name}.limit", f"adds the column {m.name}_ok, which is also a metric's name")
    return out


def _variable(v):
    if not isinstance(v, str) or "." not in v.strip("."):
        raise BadValue(f"must be \"instance.variable\", got {v!r}")
    return v


def _metric(pr: Collector, key: str, name: str, m: dict) -> Optional[Metric]:
    n0 = len(pr)
    t = Table(pr, m, key, Metric)
    var = t.get("variable", _variable, missing="is required: \"instance.variable\"")
    stat = t.get("stat", choice(STATS), missing="is required")
    nums = {k: t.get(k, number()) for k in ("time", "level", "from", "to", "limit") if t.has(k)}
    nums = {k: x for k, x in nums.items() if k not in t.bad}
    if stat == "at" and "time" not in m:
        pr.add(f"{key}.time", "is required for stat = \"at\" (the time [s] of the value)")
    if stat == "first_crossing" and "level" not in m:
        pr.add(f"{key}.level", "is required for stat = \"first_crossing\" (the level crossed)")
    for k, needs in (("time", "at"), ("level", "first_crossing"), ("direction", "first_crossing"),
                     ("abs", "first_crossing")):
        if k in m and stat in STATS and stat != needs:
            pr.add(f"{key}.{k}", f"applies to stat = {needs!r} only (this metric's stat is {stat!r})")
    if stat == "at" and ("from" in m or "to" in m):
        pr.add(key, "stat = \"at\" takes a time, not a window (from/to)")
    direction = t.get("direction", choice(DIRECTIONS))
    absolute = t.get("abs")
    if "from" in nums and "to" in nums and not nums["from"] < nums["to"]:
        pr.add(f"{key}.to", f"must be > from = {nums['from']:g}, got {nums['to']:g}")
    if len(pr) > n0:
        return None
    return Metric(name, var.strip(), stat, nums.get("time"), nums.get("level"), direction, absolute,
                  nums.get("from"), nums.get("to"), nums.get("limit"))
