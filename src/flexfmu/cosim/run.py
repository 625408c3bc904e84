"""Run a scenario: check the experiment's times, prepare the output folder,
resolve (and build missing) FMUs, check every name and value before the first
step, drive the master, stream the results, write the summary and plots.

Outputs in ``out_dir`` (prepared by :func:`flexfmu.outdir.prepare_output`:
checked writable and locked before any work; a folder holding another run's
files is refused unless ``overwrite``, which clears it first):

* ``results.csv``: ``time`` [s] then ``instance.variable`` columns, streamed
  while the run goes (header first, then whole rows, each chunk one write, at
  least every 0.25 s of wall time), so it is a valid CSV of the rows so far
  even after a crash or Ctrl-C;
* ``summary.json``: the verdict (``completed``; ``tumbled at t``, by a stop
  condition or by the spacecraft FMU's own ``tumble_limit``; ``stopped`` by a
  stop condition with that verdict; ``failed at t`` with the message;
  ``interrupted at t`` on Ctrl-C), per recorded output min, max and final
  value, the time reached, step statistics, warnings, wall time;
* ``libration.png``, ``tips.png``, ``modes.png`` (each when recorded) and
  ``report.html`` unless ``plots=False``.

Time: the run is an integer number of communication steps of
``experiment.step``; a stop time that is not a whole number of them ends
with one shorter last step that ends exactly at the stop time (reported in
the summary's warnings), never rounded up.  With ``[experiment.adaptive]``,
steps are cut short to land exactly on every ``record.interval`` (no
interpolation: each row is a communication point).

:func:`run` (``flexfmu.run``) is the Python entry point: a scenario file or
:class:`Scenario` plus overrides (the names of ``flexfmu run --set``), run in
memory (nothing written but the FMUs' build cache) unless ``out`` is given;
it returns the recording as a numpy structured array (``time`` [s], then one
field per ``instance.variable``, as fmpy's ``simulate_fmu``) with the summary.
"""
from __future__ import annotations

import csv
import difflib
import hashlib
import io
import json
import math
import os
import sys
import time as _time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ..config import builtin_names, builtin_path, load_spacecraft, loads_spacecraft
from ..config.loader import variant_toml
from ..config.schema import is_real
from ..fmi import build as fb
from ..fmi.build import fmu_is_current, fmu_kind_of
from ..fmi.native_build import NativeBuildError, build_native_fmu, native_fmu_is_current
from ..fmi.native_small import build_native_controller_fmu, build_native_orbit_fmu, native_small_is_current
from ..outdir import prepare_output, replacing
from ..problems import ConfigError, Problem
from ..exchange.results import check_format, table_of_master, write as write_results
from ..plots.run import plot_run
from .connections import Connection, ConnectionError_, Port
from .master import ALGORITHMS, MAX_TICKS, StopCondition
from .scenario import Scenario, annotate, load_scenario, scenario_text, with_overrides
from .participants import FMUUnit, UnitError

BUILTIN_NON_SPACECRAFT = ("orbit", "controller")
VERDICTS = ("completed", "tumbled", "stopped", "failed", "interrupted")


@dataclass
class RunSummary:
    """The outcome of a run: ``verdict`` (one of VERDICTS) and its ``message``; ``path``
    of ``results.csv`` (None for a run in memory); ``summary`` as in summary.json;
    ``data`` the recording, a numpy structured array with ``time`` [s] first, then one
    float field per recorded ``instance.variable`` (the rows up to the verdict)."""

    verdict: str
    message: str
    path: Optional[Path]
    summary: dict
    data: Optional[np.ndarray] = None


def fmu_folder(fmu_dir, kind: str) -> Path:
    """Where the built-in FMUs of ``kind`` are kept under ``fmu_dir`` (``--fmus``): the native ones
    in ``fmu_dir/native/`` (as ``flexfmu build`` writes them), the pythonfmu ones in ``fmu_dir``
    (as ``flexfmu build --python``): the two kinds never replace each other's files."""
    return Path(fmu_dir) / "native" if kind == "native" else Path(fmu_dir)


def resolve_fmu(source: str, scenario_dir: Path, fmu_dir: Path, rebuild: bool = False,
                overrides: Optional[dict] = None, *, kind: Optional[str] = None,
                spacecraft: Optional[tuple] = None) -> Path:
    """Path of the FMU for a scenario's ``fmu`` entry, building a built-in one
    into ``fmu_folder(fmu_dir, kind)`` when it is missing, stale (other flexfmu sources or
    another description) or ``rebuild``; with ``overrides``, a spacecraft variant
    ``<source>_<hash>.fmu`` built from the overridden description.  ``kind``: ``"native"``
    (compiled C), ``"python"`` (pythonfmu) or None: native when a C compiler is present.
    ``spacecraft``: for ``controller``, the ``(fmu, overrides)`` of the spacecraft it measures
    (:func:`controlled_spacecraft`; default the built-in sfu)."""
    kind = fmu_kind_of(kind)
    if overrides:
        return _variant(source, scenario_dir, fmu_dir, rebuild, overrides, kind)
    if source.endswith(".fmu"):
        p = Path(source)
        p = p if p.is_absolute() else scenario_dir / p
        if not p.is_file():
            raise ConfigError(Problem("fmus", f"no FMU file {str(p)!r}"))
        return p
    out = fmu_folder(fmu_dir, kind)
    if source == "orbit":
        return _built_in_orbit(out, rebuild, kind)
    if source == "controller":
        return _controller(out, scenario_dir, fmu_dir, rebuild, kind, spacecraft or ("sfu", {}))
    if source in builtin_names():
        return _built_in_spacecraft(source, out, rebuild, kind)
    p = Path(source)
    p = p if p.is_absolute() else scenario_dir / p
    if p.suffix == ".toml" and p.is_file():
        return _build_spacecraft(p, out, kind)
    raise ConfigError(Problem("fmus", f"{source!r} is neither a built-in FMU ({builtin_names() + list(BUILTIN_NON_SPACECRAFT)}) "
                                      "nor an existing .fmu or spacecraft .toml file"))


def _build_spacecraft(source, out: Path, kind: str) -> Path:
    """A spacecraft FMU of ``kind`` from a built-in name or a TOML path into ``out``; a
    description the native build cannot take is a ConfigError that names ``--python``."""
    if kind == "python":
        return fb.build_spacecraft_fmu(source, out)
    return _native(build_native_fmu, source, out)


def _native(build, source, *args) -> Path:
    """``build(source, *args)``, a native FMU builder; its NativeBuildError (no compiler, a
    description the native FMU cannot take) as a ConfigError that names ``--python``."""
    try:
        return build(source, *args)
    except NativeBuildError as e:
        raise ConfigError(Problem("fmus", f"{source}: the native FMU cannot be built: {e} "
                                          "(flexfmu run --python runs the pythonfmu FMUs)")) from None


def _built_in_spacecraft(name: str, out: Path, rebuild: bool, kind: str) -> Path:
    text = builtin_path(name).read_text(encoding="utf-8")
    target = out / f"{_ident_of(name)}.fmu"
    return target if _reusable(target, rebuild, _is_current(kind, "spacecraft", text)) \
        else _build_spacecraft(name, out, kind)


def _built_in_orbit(out: Path, rebuild: bool, kind: str) -> Path:
    target = out / "orbit.fmu"
    if _reusable(target, rebuild, _is_current(kind, "orbit", None)):
        return target
    if kind == "python":
        return fb.build_orbit_fmu(out)
    return _native(lambda _, folder: build_native_orbit_fmu(folder), "orbit", out)


def _controller(out: Path, scenario_dir: Path, fmu_dir: Path, rebuild: bool, kind: str, spacecraft: tuple) -> Path:
    """The controller FMU for the spacecraft ``(fmu, overrides)`` it measures: ``controller.fmu``
    for the built-in sfu, else ``<spacecraft>_controller.fmu`` (a variant's name for overrides);
    its LQR gain is designed on that spacecraft's linear model."""
    source, overrides = spacecraft
    given = Path(source) if Path(source).is_absolute() else scenario_dir / source
    if overrides:
        path = _variant_toml(source, scenario_dir, fmu_dir, overrides)[1]
        text = path.read_text(encoding="utf-8")
    elif source in builtin_names():
        path = source
        text = builtin_path(source).read_text(encoding="utf-8")
    elif source.endswith(".toml") and given.is_file():
        path = given
        text = path.read_text(encoding="utf-8")
    else:
        raise ConfigError(Problem("fmus", f"the controller is built for the spacecraft it measures, {source!r}, "
                                          "which is no built-in spacecraft or .toml description: give the "
                                          "controller as an .fmu file too"))
    ident = fb._ident(loads_spacecraft(text, file=str(path)).name)
    target = out / ("controller.fmu" if str(path) == "sfu" else f"{ident}_controller.fmu")
    if _reusable(target, rebuild, _is_current(kind, "controller", text)):
        return target
    if kind == "python":
        return fb.build_controller_fmu(out, path)
    return _native(lambda craft, folder: build_native_controller_fmu(folder, craft), path, out)


def _ident_of(name: str) -> str:
    return fb._ident(name)


def _is_current(kind: str, what: str, toml_text: Optional[str]) -> Callable[[Path], bool]:
    """The check that an existing FMU of ``kind`` (native or python) and ``what`` (spacecraft,
    orbit, controller) was built by these flexfmu sources from ``toml_text``."""
    if kind == "python":
        return lambda target: fmu_is_current(target, toml_text)
    if what == "spacecraft":
        return lambda target: native_fmu_is_current(target, toml_text)
    return lambda target: native_small_is_current(target, what, toml_text)


def _reusable(target: Path, rebuild: bool, current: Callable[[Path], bool]) -> bool:
    """An existing FMU is reused unless asked to rebuild or built from other flexfmu
    sources (or another description): a stale FMU would run old physics silently."""
    if rebuild or not target.is_file():
        return False
    if current(target):
        return True
    print(f"flexfmu: rebuilding {target} (built from other flexfmu sources or another description)",
          file=sys.stderr)
    return False


def _variant_toml(source: str, scenario_dir: Path, fmu_dir: Path, overrides: dict) -> tuple[str, Path]:
    """(name, path) of the overridden description of the spacecraft ``source``, written to
    ``fmu_dir/variants/<name>.toml``; ``name`` is ``<source>_<hash of the overrides>``."""
    base = source if source in builtin_names() else str(scenario_dir / source)
    if source not in builtin_names() and not Path(base).is_file():
        raise ConfigError(Problem("fmus", f"overrides need a spacecraft (built-in or .toml), got {source!r}"))
    digest = hashlib.sha1(repr(sorted((k, repr(v)) for k, v in overrides.items())).encode()).hexdigest()[:8]
    name = f"{Path(source).stem}_{digest}"
    try:
        text = variant_toml(base, overrides, name)
    except ConfigError as e:               # keyed under "overrides" (the caller adds the instance)
        raise ConfigError([Problem("overrides" + (f": {p.key}" if p.key else ""), p.message, p.file)
                           for p in e.problems]) from None
    vdir = Path(fmu_dir) / "variants"
    vdir.mkdir(parents=True, exist_ok=True)
    path = vdir / f"{name}.toml"
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")
    return name, path


def _variant(source: str, scenario_dir: Path, fmu_dir: Path, rebuild: bool, overrides: dict, kind: str) -> Path:
    name, path = _variant_toml(source, scenario_dir, fmu_dir, overrides)
    out = fmu_folder(fmu_dir, kind)
    target = out / f"{_ident_of(name)}.fmu"
    # checked against the variant's description as written now: a changed base description
    # (or flexfmu source) rebuilds it, although the name's digest covers only the overrides
    if _reusable(target, rebuild, _is_current(kind, "spacecraft", path.read_text(encoding="utf-8"))):
        return target
    return _build_spacecraft(path, out, kind)


def controlled_spacecraft(scenario: Scenario, index: int) -> Optional[tuple]:
    """The ``(fmu, overrides)`` of the spacecraft the controller ``scenario.fmus[index]``
    measures: the one instance (other than an orbit or controller) connected to it, either
    way; with none connected, the scenario's only spacecraft; None when there is no spacecraft
    (the controller's default, sfu).  ConfigError when it is connected to two different ones."""
    fmus = scenario.fmus
    me = fmus[index].name
    others = {f.name: f for f in fmus if f.fmu not in BUILTIN_NON_SPACECRAFT and f.name != me}
    linked = []
    for a, b in scenario.connections:
        # the instance before the first dot; a malformed connection is the master's to report
        ia, ib = str(a).partition(".")[0], str(b).partition(".")[0]
        for mine, other in ((ia, ib), (ib, ia)):
            if mine == me and other in others and other not in linked:
                linked.append(other)
    pool = linked or list(others)
    kinds = {(others[n].fmu, repr(sorted(others[n].overrides.items()))) for n in pool}
    if len(kinds) > 1 and linked:
        raise ConfigError(Problem("fmus", "the controller is built for one spacecraft, and it is connected to "
                                          + ", ".join(f"{n} ({others[n].fmu})" for n in linked)
                                          + ": give each spacecraft its own controller instance"))
    if len(kinds) != 1:
        return None
    f = others[pool[0]]
    return f.fmu, dict(f.overrides)


def orbit_period_of(scenario: Scenario) -> Optional[float]:
    """Orbit period [s] for stop_orbits and plots: the scenario's, else an orbit
    FMU's ``period`` parameter (when it is a number > 0; other values are reported
    by the parameter check), else the first built-in spacecraft's orbit."""
    if scenario.orbit_period:
        return scenario.orbit_period
    for f in scenario.fmus:
        p = f.parameters.get("period") if f.fmu == "orbit" else None
        if is_real(p, finite=True) and p > 0:
            return float(p)
    for i, f in enumerate(scenario.fmus):
        if f.fmu in builtin_names():
            try:
                return load_spacecraft(f.fmu, overrides=f.overrides or None).orbit.to_orbit().period
            except ConfigError as e:        # a bad override: say where it was given
                raise ConfigError([Problem(f"fmus[{i}] ({f.name}).overrides" + (f": {p.key}" if p.key else ""),
                                           p.message, scenario.file) for p in e.problems]) from None
    return None


# ---------------------------------------------------------------------------------------------
# checks before any work

def experiment_time(scenario: Scenario, stop_time=None, period: Optional[float] = None) -> float:
    """The stop time [s] of the run: ``stop_time`` (the ``--stop-time`` override) or
    the scenario's; raises ConfigError for a stop time or step that is not finite,
    not > 0, absurd (a step longer than the run or than one orbit, more than
    MAX_TICKS steps) or a rate whose step is longer than the run."""
    file = scenario.file
    if stop_time is not None:
        if not (is_real(stop_time, finite=True) and stop_time > 0):
            raise ConfigError(Problem("--stop-time", f"must be a finite number of seconds > 0, got {stop_time!r}"))
        T, where = float(stop_time), "--stop-time"
    elif scenario.stop_time is not None:
        T, where = scenario.stop_time, "experiment.stop_time"
    elif period is None:
        raise ConfigError(Problem("experiment.stop_orbits", "no orbit period known: give experiment.orbit_period",
                                  file))
    else:
        T = scenario.stop_orbits * period
        where = f"experiment.stop_orbits = {scenario.stop_orbits:g} orbits of {period:g} s"
    h = scenario.step
    problems = []
    if not (is_real(h, finite=True) and h > 0):
        problems.append(Problem("experiment.step", f"must be a finite number of seconds > 0, got {h!r}", file))
    elif not (math.isfinite(T) and T > 0):
        problems.append(Problem("experiment", f"the stop time {T!r} s ({where}) is not a finite time > 0", file))
    elif h > T * (1 + 1e-9):
        problems.append(Problem("experiment.step", f"= {h:g} s is longer than the run: stop time {T:g} s ({where})",
                                file))
    elif period is not None and h > period:
        problems.append(Problem("experiment.step", f"= {h:g} s is longer than one orbit ({period:g} s): "
                                                   "at most one orbit per communication step", file))
    elif T / h > MAX_TICKS:
        problems.append(Problem("experiment.step", f"stop time {T:g} s ({where}) / step {h:g} s = {T / h:.3g} "
                                                   f"communication steps; at most {MAX_TICKS:.0e}", file))
    else:
        for i, f in enumerate(scenario.fmus):
            if f.rate * h > T * (1 + 1e-9):
                problems.append(Problem(f"fmus[{i}] ({f.name}).rate", f"= {f.rate}: its step {f.rate * h:g} s is "
                                                                      f"longer than the run ({T:g} s, {where})", file))
    if problems:
        raise ConfigError(problems)
    return T


_TYPE_WORDS = {"Real": "a number", "Integer": "an integer", "Enumeration": "an integer (the enumeration's value)",
               "Boolean": "true or false", "String": "a string"}


def _value_problem(var, value) -> Optional[str]:
    """Why ``value`` cannot be the start value of the FMU variable ``var`` (None: it can)."""
    t = var.type
    if t == "Real":
        ok = is_real(value, finite=True)
    elif t in ("Integer", "Enumeration"):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif t == "Boolean":
        ok = isinstance(value, bool)
    elif t == "String":
        ok = isinstance(value, str)
    else:
        return None
    if ok:
        return None
    kind = "a Boolean" if isinstance(value, bool) else f"a {type(value).__name__}"
    return (f"{var.name} is a {t} {var.causality}: give {_TYPE_WORDS[t]}"
            + (" (finite)" if t == "Real" and is_real(value) else "") + f", got {value!r} ({kind})")


#: causalities of the FMU variables that take a start value (a scenario's or a batch's parameters)
START_VALUE_CAUSALITIES = ("parameter", "input", "calculatedParameter")


def near_names(name: str, known, n: int = 3) -> str:
    """``; did you mean a, b?`` for the names of ``known`` close to ``name`` (FMU variables),
    ``''`` if none is close."""
    near = difflib.get_close_matches(name, list(known), n=n)
    return f"; did you mean {', '.join(near)}?" if near else ""


def start_value_problem(instance: str, fmu_file: str, name: str, causality,
                        allowed: tuple = START_VALUE_CAUSALITIES) -> Optional[str]:
    """Why the variable ``name`` of ``instance`` (whose FMU file is ``fmu_file``) cannot take a
    start value, ``causality`` mapping its FMU's variable names to their causalities; None:
    its causality is one of ``allowed``.  Used by the run, the batch and the SSP export."""
    c = causality.get(name)
    if c is None:
        return f"{instance} ({fmu_file}) has no variable {name!r}" + near_names(name, causality)
    if c not in allowed:
        article = "an" if c[:1].lower() in "aeiou" else "a"
        return f"{name!r} is {article} {c}; only parameters and inputs take start values"
    return None


def _parameter_problems(scenario: Scenario, units: dict, paths: dict) -> list[Problem]:
    """Every parameter that names no variable, a variable that takes no start value,
    or a value of the wrong type; keys ``fmus[i] (instance).parameters.<name>``."""
    out = []
    for i, f in enumerate(scenario.fmus):
        u = units[f.name]
        causality = {n: v.causality for n, v in u.variables.items()}
        for k, value in f.parameters.items():
            key = f"fmus[{i}] ({f.name}).parameters.{k}"
            why = start_value_problem(f.name, paths[f.name].name, k, causality)
            if why is None:
                why = _value_problem(u.variables[k], value)
                why = f"{f.name}.{why}" if why else None
            if why:
                out.append(Problem(key, why, scenario.file))
    return out


def _port_problems(scenario: Scenario, units: dict, record: list) -> list[Problem]:
    """Recorded and stop-condition variables that do not exist or are not numbers."""
    out = []

    def check(key, text):
        p = Port.parse(text)
        u = units.get(p.instance)
        v = u.variables.get(p.variable) if u is not None else None
        if v is None:
            near = near_names(p.variable, u.variables) if u is not None else ""
            out.append(Problem(key, f"no variable {text!r}{near}", scenario.file))
        elif v.type not in ("Real", "Integer", "Boolean", "Enumeration"):
            out.append(Problem(key, f"{text!r} is a {v.type}; only numbers can be recorded or limited", scenario.file))

    for text in scenario.record:
        check("record.variables", text)
    for i, s in enumerate(scenario.stop):
        check(f"stop[{i}].variable", s.variable)
    return out


# ---------------------------------------------------------------------------------------------
# the run

def run_scenario(scenario: Scenario, out_dir, fmu_dir="fmus", progress: Optional[Callable[[float], None]] = None,
                 rebuild: bool = False, stop_time: Optional[float] = None, plots: bool = True,
                 overwrite: bool = False, results_format: Optional[str] = None,
                 fmu_kind: Optional[str] = None) -> RunSummary:
    """Run ``scenario``; ``stop_time`` [s] overrides the scenario's (shortened runs);
    ``plots=False`` writes results and summary only (batches); ``overwrite`` lets
    the run replace another run's files in ``out_dir``.  Bad input raises
    ConfigError before any step (and, for times and the folder, before any FMU is
    built); a run that fails, tumbles or is interrupted returns its verdict.
    ``results_format`` (``--format``, :mod:`flexfmu.exchange.results`) adds that file.
    ``fmu_kind``: the built-in FMUs' kind, ``"native"``, ``"python"`` or None (native when a C
    compiler is present; :func:`resolve_fmu`)."""
    _times(scenario, stop_time)                  # before the folder is touched
    with prepare_output(out_dir, kind="run", overwrite=overwrite) as out:
        return run_in_folder(scenario, out, fmu_dir, progress, rebuild, stop_time, plots,
                             results_format=results_format, fmu_kind=fmu_kind)


def run_in_folder(scenario: Scenario, out, fmu_dir="fmus", progress: Optional[Callable[[float], None]] = None,
                  rebuild: bool = False, stop_time: Optional[float] = None, plots: bool = True,
                  fmu_paths: Optional[dict] = None, unzip_dirs: Optional[dict] = None,
                  results_format: Optional[str] = None, fmu_kind: Optional[str] = None) -> RunSummary:
    """:func:`run_scenario` into an already prepared and locked
    :class:`~flexfmu.outdir.OutputFolder` ``out`` (a batch member declares its own
    files beside the run's).  ``fmu_paths`` maps instance names to FMU files
    resolved beforehand (a batch builds them once): those are used as they are,
    neither looked up nor checked against the sources again; ``unzip_dirs`` maps
    instance names to folders where their FMU is already extracted (kept by the
    caller: a batch worker extracts each FMU once for all its members)."""
    period, T = _times(scenario, stop_time)
    master = _start(scenario, Path(fmu_dir), rebuild, T, fmu_paths, unzip_dirs, fmu_kind)
    stream = ResultsStream(out.record("results.csv"), master.recording.names)
    master.recording.sink = stream.append
    wall = _drive(master, progress, stream.close)
    return _finish(scenario, master, out, T, period, wall, plots, stream.error, results_format)


def run_in_memory(scenario: Scenario, fmu_dir="fmus", progress: Optional[Callable[[float], None]] = None,
                  rebuild: bool = False, stop_time: Optional[float] = None,
                  fmu_kind: Optional[str] = None) -> RunSummary:
    """:func:`run_scenario` without an output folder: the recording and the summary
    are returned (``path`` None); nothing is written but missing FMUs into ``fmu_dir``."""
    period, T = _times(scenario, stop_time)
    master = _start(scenario, Path(fmu_dir), rebuild, T, kind=fmu_kind)
    wall = _drive(master, progress)
    summary = _summary(scenario, master, T, period, wall)
    return RunSummary(summary["verdict"], master.message, None, summary, _structured(master.recording))


def run(scenario, overrides=None, *, stop_time: Optional[float] = None, out=None, fmus=None,
        plots: bool = False, overwrite: bool = False, rebuild: bool = False,
        progress: Optional[Callable[[float], None]] = None, results_format: Optional[str] = None,
        fmu_kind: Optional[str] = None) -> RunSummary:
    """Run a scenario (a TOML path or a :class:`Scenario`) with ``overrides`` (a mapping,
    (name, value) pairs or ``"NAME=VALUE"`` strings; the names of ``flexfmu run --set``)
    and return a :class:`RunSummary` whose ``data`` is the recording (structured array,
    ``time`` [s] then ``instance.variable`` fields) and ``summary`` the summary dict.

    In memory unless ``out`` (a folder) is given: then results.csv, summary.json and,
    with ``plots``, the plots are written there as by ``flexfmu run``.  ``fmus`` is
    where FMUs are found and missing ones built (default: :func:`default_fmu_dir`).
    Bad input raises ConfigError naming file, key and override; a run that fails,
    tumbles or is interrupted returns its verdict.  ``results_format`` (with ``out``):
    csv, parquet, mat or h5, as ``--format`` (an ``.ssp`` file: :func:`flexfmu.run` or
    :func:`flexfmu.ssp.run.run_ssp`; docs/exchange.md).  ``fmu_kind``: ``"native"``
    (compiled C, no Python at run time), ``"python"`` (pythonfmu) or None: native when a C
    compiler is present."""
    if results_format is not None:
        check_format(results_format, "results_format")
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    sc = with_overrides(sc, override_pairs(overrides))
    fmu_dir = default_fmu_dir() if fmus is None else Path(fmus)
    if out is None:
        return run_in_memory(sc, fmu_dir, progress, rebuild, stop_time, fmu_kind)
    return run_scenario(sc, out, fmu_dir, progress, rebuild, stop_time, plots, overwrite, results_format, fmu_kind)


def override_pairs(overrides) -> list:
    """``overrides`` as (name, value) pairs: a mapping, pairs, or ``"NAME=VALUE"`` strings
    (as typed after ``--set``); ConfigError for a string without ``=``."""
    if not overrides:
        return []
    items = list(overrides.items()) if isinstance(overrides, dict) else list(overrides)
    out = []
    for item in items:
        if isinstance(item, str):
            if "=" not in item:
                raise ConfigError(Problem(f"override {item!r}", "expected NAME=VALUE"))
            k, v = item.split("=", 1)
            item = (k.strip(), v.strip())
        out.append(item)
    return out


def default_fmu_dir() -> Path:
    """Where the Python API keeps the FMUs it builds: ``$XDG_CACHE_HOME/flexfmu/fmus``
    (default ``~/.cache/flexfmu/fmus``); an FMU built from other sources is rebuilt."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "flexfmu" / "fmus"


@contextmanager
def _noted(scenario: Scenario):
    """A ConfigError raised inside names the overrides that set the keys it is about."""
    try:
        yield
    except ConfigError as e:
        if not scenario.notes:
            raise
        raise annotate(e, scenario.notes) from None


def _times(scenario: Scenario, stop_time) -> tuple[Optional[float], float]:
    """(orbit period [s] or None, stop time [s]), checked (see :func:`experiment_time`)."""
    with _noted(scenario):
        period = orbit_period_of(scenario)
        return period, experiment_time(scenario, stop_time, period)


def _start(scenario: Scenario, fmu_dir: Path, rebuild: bool, T: float, fmu_paths: Optional[dict] = None,
           unzip_dirs: Optional[dict] = None, kind: Optional[str] = None):
    """The units loaded and checked, and a master over them (not yet initialized)."""
    with _noted(scenario):
        units = _load_units(scenario, fmu_dir, rebuild, fmu_paths, unzip_dirs, kind)
        try:
            return _make_master(scenario, units, T)
        except BaseException:
            _release(units)
            raise


def _drive(master, progress, close: Optional[Callable[[], None]] = None) -> float:
    """Run the master to its verdict and terminate its units; the wall time [s]."""
    wall0 = _time.perf_counter()
    try:
        master.run(progress)
    finally:
        master.terminate()
        if close is not None:
            close()
    return _time.perf_counter() - wall0


def _structured(recording) -> np.ndarray:
    """The recording as a structured array: ``time`` then one float64 field per name."""
    t, Y = recording.arrays()
    data = np.zeros(t.size, dtype=[("time", "f8")] + [(n, "f8") for n in recording.names])
    data["time"] = t
    for i, n in enumerate(recording.names):
        data[n] = Y[:, i]
    return data


def resolve_entry(scenario: Scenario, index: int, fmu_dir: Path, rebuild: bool = False,
                  kind: Optional[str] = None) -> Path:
    """:func:`resolve_fmu` of ``scenario.fmus[index]``, a controller built for the spacecraft it
    measures (:func:`controlled_spacecraft`)."""
    f = scenario.fmus[index]
    measured = controlled_spacecraft(scenario, index) if f.fmu == "controller" else None
    return resolve_fmu(f.fmu, scenario.directory, fmu_dir, rebuild, f.overrides, kind=kind, spacecraft=measured)


def scenario_fmus(scenario: Scenario, fmu_dir: Path, rebuild: bool = False, kind: Optional[str] = None,
                  fmu_paths: Optional[dict] = None) -> dict:
    """{instance: FMU path} of the scenario's FMUs (:func:`resolve_fmu`, each controller built for
    the spacecraft it measures); ``fmu_paths`` are taken as they are.  ConfigError naming
    ``fmus[i] (instance)`` for every entry that cannot be resolved."""
    problems: list[Problem] = []
    paths = {}
    for i, f in enumerate(scenario.fmus):
        if fmu_paths and f.name in fmu_paths:
            paths[f.name] = Path(fmu_paths[f.name])
            continue
        try:
            paths[f.name] = resolve_entry(scenario, i, fmu_dir, rebuild, kind)
        except ConfigError as e:          # an override's problem keeps its key ("overrides: NAME")
            problems += [Problem(f"fmus[{i}] ({f.name})" + (f".{p.key}" if p.key.startswith("overrides") else ""),
                                 p.message, scenario.file) for p in e.problems]
    if problems:
        raise ConfigError(problems)
    return paths


def _load_units(scenario: Scenario, fmu_dir: Path, rebuild: bool, fmu_paths: Optional[dict] = None,
                unzip_dirs: Optional[dict] = None, kind: Optional[str] = None) -> dict:
    """FMU units of the scenario, every name and value checked; ConfigError otherwise."""
    paths = scenario_fmus(scenario, fmu_dir, rebuild, kind, fmu_paths)
    problems: list[Problem] = []
    units = {}
    try:
        for i, f in enumerate(scenario.fmus):
            try:
                units[f.name] = FMUUnit(f.name, str(paths[f.name]), unzip_dir=(unzip_dirs or {}).get(f.name))
            except UnitError as e:
                problems.append(Problem(f"fmus[{i}] ({f.name}).fmu", f"{paths[f.name]}: {e.detail}", scenario.file))
        if problems:
            raise ConfigError(problems)
        record = list(scenario.record)
        problems += _parameter_problems(scenario, units, paths) + _port_problems(scenario, units, record)
        if problems:
            raise ConfigError(problems)
    except BaseException:
        _release(units)
        raise
    return units


def _make_master(scenario: Scenario, units: dict, T: float):
    record = list(scenario.record) or [f"{n}.{o}" for n, u in units.items() for o in u.outputs()]
    every = None if scenario.record_interval is None else max(1, round(scenario.record_interval / scenario.step))
    try:
        return ALGORITHMS[scenario.algorithm](
            units, [Connection.parse(a, b) for a, b in scenario.connections], base_step=scenario.step,
            stop_time=T, rates={f.name: f.rate for f in scenario.fmus}, extrapolation=scenario.extrapolation,
            record=record, record_every=every, start_values={f.name: f.parameters for f in scenario.fmus},
            stop_conditions=[StopCondition(Port.parse(s.variable), s.limit, s.verdict) for s in scenario.stop],
            adaptive=scenario.adaptive)
    except ConnectionError_ as e:               # connection problems, before any step
        raise ConfigError([Problem(_key_of(p), p, scenario.file) for p in e.problems]) from None
    except ValueError as e:
        raise ConfigError(Problem("", str(e), scenario.file)) from None


def _key_of(problem: str) -> str:
    for prefix, key in (("record", "record.variables"), ("stop condition", "stop"), ("rates", "fmus"),
                        ("adaptive", "experiment.adaptive"), ("extrapolation", "experiment.extrapolation")):
        if problem.startswith(prefix):
            return key
    return "experiment" if problem.startswith(("base_step", "stop_time", "the run")) else "connections"


def _release(units: dict) -> None:
    """Free units that never reached a master (no FMI instance exists yet)."""
    for u in units.values():
        close = getattr(u, "close", None)
        if callable(close):
            try:
                close()
            except Exception:        # cleaning up after an error already being reported
                pass


class ResultsStream:
    """``results.csv`` written as the run goes: the header at once, then whole rows,
    gathered and written with one ``os.write`` per chunk (at most ``seconds`` of wall
    time or ``rows`` rows apart), so the file is a valid CSV of the rows so far at
    any moment, even after a crash."""

    def __init__(self, path: Path, names, seconds: float = 0.25, rows: int = 5000):
        self.path = Path(path)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pending: list[str] = []
        self.error: Optional[str] = None
        self._seconds, self._rows = seconds, rows
        self._last = _time.perf_counter()
        self._write(self._line(["time"] + list(names)))

    @staticmethod
    def _line(cells) -> str:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(cells)
        return buf.getvalue()

    def append(self, t: float, row) -> None:
        self._pending.append(",".join([repr(float(t))] + [repr(float(v)) for v in row]) + "\n")
        if len(self._pending) >= self._rows or _time.perf_counter() - self._last >= self._seconds:
            self.flush()

    def flush(self) -> None:
        if self._pending and self._fd is not None:
            self._write("".join(self._pending))
            self._pending.clear()
        self._last = _time.perf_counter()

    def _write(self, text: str) -> None:
        data = memoryview(text.encode("utf-8"))
        while data:
            n = os.write(self._fd, data)
            data = data[n:]

    def close(self) -> None:
        """Write what is pending and close; a write error is kept in ``error`` (the run's
        verdict is decided, the rows written so far stay valid)."""
        if self._fd is not None:
            try:
                self.flush()
            except OSError as e:
                self.error = f"{self.path}: the last rows could not be written: {e}"
            finally:
                os.close(self._fd)
                self._fd = None


# ---------------------------------------------------------------------------------------------
# summary and plots

def _warnings(master, T: float) -> list[str]:
    out = []
    if master.tail:
        out.append(f"the stop time {T:.9g} s is not a whole number of {master.base_step:g} s steps: "
                   f"the last communication step is {master.tail:.9g} s")
    st = master.stats
    if st.unchecked:
        out.append(f"{st.unchecked} adaptive step(s) shorter than 2 x min_ticks (< {2 * master.adaptive.min_ticks} "
                   f"ticks) followed a rejection and could not be checked against the tolerance "
                   f"(worst rejected error {st.worst_rejected_error:.3g} x the tolerance): lower min_ticks "
                   "or the base step")
    return out


def _summary(scenario: Scenario, master, T: float, period: Optional[float], wall: float,
             write_error: Optional[str] = None) -> dict:
    """The summary of a finished master (summary.json's content)."""
    t, Y = master.recording.arrays()
    names = master.recording.names
    verdict = {"finished": "completed"}.get(master.status, master.status)
    if verdict not in VERDICTS:                       # a master stopped before it ran
        verdict = "failed"
    outputs = {}
    for i, n in enumerate(names):
        col = Y[:, i] if Y.size else np.zeros(0)
        outputs[n] = ({"min": float(np.min(col)), "max": float(np.max(col)), "final": float(col[-1])}
                      if col.size else {"min": None, "max": None, "final": None})
    st = master.stats
    summary = {
        "scenario": scenario.name, "verdict": verdict, "message": master.message,
        "stop_time": T, "time_reached": float(t[-1]) if t.size else None,
        "steps": {"accepted": st.accepted, "rejected": st.rejected, "clipped": st.clipped,
                  "unchecked": st.unchecked, "per_unit": st.steps_per_unit},
        "warnings": _warnings(master, T) + ([write_error] if write_error else []),
        "wall_time_s": round(wall, 3), "orbit_period_s": period, "outputs": outputs,
    }
    return summary


def _finish(scenario: Scenario, master, out, T: float, period: Optional[float], wall: float,
            plots: bool, write_error: Optional[str] = None, results_format: Optional[str] = None) -> RunSummary:
    summary = _summary(scenario, master, T, period, wall, write_error)
    verdict = summary["verdict"]
    t, Y = master.recording.arrays()
    names = master.recording.names
    spath = out.record("summary.json")
    write_json(spath, summary)
    if results_format:                 # --format: the recorded arrays with units and descriptions
        write_results(table_of_master(master, {"source": scenario.name, "kind": "run", "verdict": verdict}),
                      out.path, results_format, declare=out.record)
    message = master.message
    if t.size and plots:
        try:
            plot_run(t, names, Y, out.path, scenario.name, period, declare=out.record, summary=summary,
                     scenario=scenario, source=scenario_text(scenario))
            if summary.get("plot_notes"):          # what the plots could not show, said in the summary
                write_json(spath, summary)
        except KeyboardInterrupt:
            summary["plot_error"] = "interrupted while plotting"
            verdict, message = "interrupted", f"interrupted while plotting (results complete: {master.message})"
            summary["verdict"], summary["message"] = verdict, message
            write_json(spath, summary)
        except Exception as e:                 # plots never cost the results
            summary["plot_error"] = f"{type(e).__name__}: {e}"
            write_json(spath, summary)
    return RunSummary(verdict, message, out.path / "results.csv", summary, _structured(master.recording))


def write_json(path: Path, data: dict) -> None:
    """``data`` as indented JSON at ``path``, atomically (a temporary file renamed over it):
    a reader - a batch, a watcher - never sees half a summary."""
    with replacing(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2) + "\n")
