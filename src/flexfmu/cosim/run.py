"""Run a scenario: resolve (and build missing) FMUs, check every name before
the first step, drive the master, write results, summary and plots.

Outputs in ``out_dir``: ``results.csv`` (``time`` then ``instance.variable``
columns), ``summary.json`` (per recorded output min, max and final value; the
verdict: completed, tumbled at t, failed at t with the message, stopped;
step statistics; wall time) and PNG plots.  Results are written whatever the
verdict, up to the last recorded time.
"""
from __future__ import annotations

import csv
import json
import math
import sys
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from ..config.errors import ConfigError, Problem
from .connections import Connection, Port
from .master import ALGORITHMS, StopCondition
from .plots import plot_run
from .scenario import Scenario
from .units import FMUUnit

BUILTIN_NON_SPACECRAFT = ("orbit", "controller")


@dataclass
class RunSummary:
    verdict: str                  # completed | tumbled | failed | stopped
    message: str
    path: Path
    summary: dict


def resolve_fmu(source: str, scenario_dir: Path, fmu_dir: Path, rebuild: bool = False,
                overrides: Optional[dict] = None) -> Path:
    """Path of the FMU for a scenario's ``fmu`` entry, building a built-in one
    into ``fmu_dir`` when it is missing (or ``rebuild``); with ``overrides``, a
    spacecraft variant ``<source>-<hash>.fmu`` built from the overridden description."""
    from ..config import builtin_names

    if overrides:
        return _variant(source, scenario_dir, fmu_dir, rebuild, overrides)

    if source.endswith(".fmu"):
        p = Path(source)
        p = p if p.is_absolute() else scenario_dir / p
        if not p.is_file():
            raise ConfigError(Problem("fmus", f"no FMU file {str(p)!r}"))
        return p
    from ..fmi import build as fb

    from ..config import builtin_path

    if source == "orbit":
        target = fmu_dir / "orbit.fmu"
        return target if _reusable(target, rebuild) else fb.build_orbit_fmu(fmu_dir)
    if source == "controller":
        target = fmu_dir / "controller.fmu"
        sfu_text = builtin_path("sfu").read_text(encoding="utf-8")
        return target if _reusable(target, rebuild, sfu_text) else fb.build_controller_fmu(fmu_dir)
    if source in builtin_names():
        target = fmu_dir / f"{source}.fmu"
        text = builtin_path(source).read_text(encoding="utf-8")
        return target if _reusable(target, rebuild, text) else fb.build_spacecraft_fmu(source, fmu_dir)
    p = Path(source)
    p = p if p.is_absolute() else scenario_dir / p
    if p.suffix == ".toml" and p.is_file():
        return fb.build_spacecraft_fmu(p, fmu_dir)
    raise ConfigError(Problem("fmus", f"{source!r} is neither a built-in FMU ({builtin_names() + list(BUILTIN_NON_SPACECRAFT)}) "
                                      "nor an existing .fmu or spacecraft .toml file"))


def _reusable(target: Path, rebuild: bool, toml_text: Optional[str] = None) -> bool:
    """An existing FMU is reused unless asked to rebuild or built from other flexfmu
    sources (or another description): a stale FMU would run old physics silently."""
    from ..fmi.build import fmu_is_current

    if rebuild or not target.is_file():
        return False
    if fmu_is_current(target, toml_text):
        return True
    print(f"flexfmu: rebuilding {target} (built from other flexfmu sources or another description)",
          file=sys.stderr)
    return False


def _variant(source: str, scenario_dir: Path, fmu_dir: Path, rebuild: bool, overrides: dict) -> Path:
    import hashlib

    from ..config import builtin_names
    from ..config.loader import variant_toml
    from ..fmi import build as fb

    base = source if source in builtin_names() else str(scenario_dir / source)
    if source not in builtin_names() and not Path(base).is_file():
        raise ConfigError(Problem("fmus", f"overrides need a spacecraft (built-in or .toml), got {source!r}"))
    digest = hashlib.sha1(repr(sorted((k, repr(v)) for k, v in overrides.items())).encode()).hexdigest()[:8]
    name = f"{Path(source).stem}_{digest}"
    target = fmu_dir / f"{name}.fmu"
    if _reusable(target, rebuild):           # the name's digest covers the overrides
        return target
    text = variant_toml(base, overrides, name)
    vdir = fmu_dir / "variants"
    vdir.mkdir(parents=True, exist_ok=True)
    (vdir / f"{name}.toml").write_text(text)
    return fb.build_spacecraft_fmu(vdir / f"{name}.toml", fmu_dir)


def orbit_period_of(scenario: Scenario) -> Optional[float]:
    """Orbit period [s] for stop_orbits and plots: the scenario's, else an orbit
    FMU's ``period`` parameter, else the first built-in spacecraft's orbit."""
    from ..config import builtin_names, load_spacecraft

    if scenario.orbit_period:
        return scenario.orbit_period
    for f in scenario.fmus:
        if f.fmu == "orbit" and "period" in f.parameters:
            return float(f.parameters["period"])
    for f in scenario.fmus:
        if f.fmu in builtin_names():
            return load_spacecraft(f.fmu, overrides=f.overrides or None).orbit.to_orbit().period
    return None


def run_scenario(scenario: Scenario, out_dir, fmu_dir="fmus", progress: Optional[Callable[[float], None]] = None,
                 rebuild: bool = False, stop_time: Optional[float] = None, plots: bool = True) -> RunSummary:
    """Run ``scenario``; ``stop_time`` [s] overrides the scenario's (shortened runs);
    ``plots=False`` writes results and summary only (batches)."""
    out_dir = Path(out_dir)
    fmu_dir = Path(fmu_dir)
    problems: list[Problem] = []
    paths = {}
    for i, f in enumerate(scenario.fmus):
        try:
            paths[f.name] = resolve_fmu(f.fmu, scenario.directory, fmu_dir, rebuild, f.overrides)
        except ConfigError as e:
            problems += [Problem(f"fmus[{i}] ({f.name})", p.message, scenario.file) for p in e.problems]
    if problems:
        raise ConfigError(problems)
    units = {f.name: FMUUnit(f.name, str(paths[f.name])) for f in scenario.fmus}
    for i, f in enumerate(scenario.fmus):
        u = units[f.name]
        for k in f.parameters:
            v = u.variables.get(k)
            if v is None:
                problems.append(Problem(f"fmus[{i}] ({f.name}).parameters.{k}",
                                        f"{f.name} ({paths[f.name].name}) has no variable {k!r}", scenario.file))
            elif v.causality not in ("parameter", "input") and v.causality != "calculatedParameter":
                problems.append(Problem(f"fmus[{i}] ({f.name}).parameters.{k}",
                                        f"{k!r} is an {v.causality}; only parameters and inputs take start values",
                                        scenario.file))
    period = orbit_period_of(scenario)
    if stop_time is None:
        if scenario.stop_time is not None:
            stop_time = scenario.stop_time
        elif period is None:
            problems.append(Problem("experiment.stop_orbits", "no orbit period known: give experiment.orbit_period",
                                    scenario.file))
        else:
            stop_time = scenario.stop_orbits * period
    if problems:
        raise ConfigError(problems)
    steps = max(1, math.ceil(stop_time / scenario.step - 1e-9))    # whole communication steps
    stop_time = steps * scenario.step
    record = list(scenario.record) or [f"{n}.{o}" for n, u in units.items() for o in u.outputs()]
    every = 1 if scenario.record_interval is None else max(1, round(scenario.record_interval / scenario.step))
    master_cls = ALGORITHMS[scenario.algorithm]
    try:
        master = master_cls(
            units, [Connection.parse(a, b) for a, b in scenario.connections], base_step=scenario.step,
            stop_time=stop_time, rates={f.name: f.rate for f in scenario.fmus}, extrapolation=scenario.extrapolation,
            record=record, record_every=every, start_values={f.name: f.parameters for f in scenario.fmus},
            stop_conditions=[StopCondition(Port.parse(s.variable), s.limit, s.verdict) for s in scenario.stop],
            adaptive=scenario.adaptive)
    except ValueError as e:                     # connection problems, before any step
        raise ConfigError([Problem("connections", str(p), scenario.file) for p in getattr(e, "problems", [str(e)])])
    wall0 = _time.perf_counter()
    master.run(progress)
    wall = _time.perf_counter() - wall0
    master.terminate()
    return _write(scenario, master, out_dir, period, wall, plots)


def _write(scenario: Scenario, master, out_dir: Path, period: Optional[float], wall: float,
           plots: bool = True) -> RunSummary:
    out_dir.mkdir(parents=True, exist_ok=True)
    t, Y = master.recording.arrays()
    names = master.recording.names
    path = out_dir / "results.csv"
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time"] + names)
        for ti, row in zip(t, Y):
            w.writerow([repr(float(ti))] + [repr(float(v)) for v in row])
    status = master.status
    verdict = {"finished": "completed"}.get(status, status)
    outputs = {}
    for i, n in enumerate(names):
        col = Y[:, i] if Y.size else np.zeros(0)
        outputs[n] = ({"min": float(np.min(col)), "max": float(np.max(col)), "final": float(col[-1])}
                      if col.size else {"min": None, "max": None, "final": None})
    summary = {
        "scenario": scenario.name, "verdict": verdict, "message": master.message,
        "time_reached": float(t[-1]) if t.size else None,
        "steps": {"accepted": master.stats.accepted, "rejected": master.stats.rejected,
                  "per_unit": master.stats.steps_per_unit},
        "wall_time_s": round(wall, 3), "orbit_period_s": period, "outputs": outputs,
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    if t.size and plots:
        try:
            plot_run(t, names, Y, out_dir, scenario.name, period)
        except Exception as e:                 # plots never cost the results
            summary["plot_error"] = str(e)
            (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return RunSummary(verdict, master.message, path, summary)
