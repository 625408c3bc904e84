"""The plots of a co-simulation run (``flexfmu run``, called by :mod:`flexfmu.cosim.run`):
the same figures as ``flexfmu simulate``, with the member groups and linear-model marks of
the scenario's first spacecraft instance."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from ..dynamics.structure import build
from . import RunInfo, event_time, sources, write_all
from .columns import modal


def plot_run(t: np.ndarray, names: Sequence[str], Y: np.ndarray, out_dir: Path, title: str,
             orbit_period: Optional[float] = None, declare: Optional[Callable[[str], Path]] = None,
             summary: Optional[dict] = None, scenario=None, source: Optional[tuple] = None) -> list[Path]:
    """Write ``libration.png``, ``tips.png``, ``modes.png`` (each when its columns are
    recorded) and, with ``summary``, ``report.html`` into ``out_dir``; returns the paths.
    ``summary`` (summary.json's content) gives the verdict shown in the titles;
    ``scenario`` (a :class:`~flexfmu.cosim.scenario.Scenario`) the member groups, the
    linear model's frequencies; ``source`` the (heading, text) of the scenario shown in the
    report (:func:`flexfmu.cosim.scenario.scenario_text`).  ``declare(name)`` (an output
    folder's ``record``) is called before each file is written."""

    summary = summary or {}
    verdict = summary.get("verdict", "completed")
    info = RunInfo(title, verdict, summary.get("message", ""), event_time(verdict, summary.get("time_reached")),
                   orbit_period)
    groups, linear, known, notes = None, [], None, []
    if scenario is not None:
        groups, linear, known, notes = _from_scenario(scenario, names, float(t[-1]) if np.size(t) else 0.0)
    if notes:
        summary.setdefault("plot_notes", []).extend(notes)
    return write_all(t, names, Y, out_dir, info, summary, declare=declare, groups=groups, linear=linear,
                     known=known, source=source,
                     report=bool(summary))


#: FMU parameters that move the linear model (lengths, schedule, stiffness options): with any of
#: these set, the description's linear model no longer describes the FMU
_MODEL_PARAMETERS = ("deploy_", "stiffening", "linear", "damping_ratio")


def _from_scenario(scenario, names, t_end: float):
    """(groups, linear marks, modal coordinate names, notes) of the first spacecraft
    instance that has columns in the recording."""
    notes: list[str] = []
    for spec in scenario.fmus:
        if not any(n.startswith(spec.name + ".") for n in names):
            continue
        try:
            sc = sources.spacecraft_of(spec)
        except ValueError as e:                      # the run loaded it: should not happen, but say so
            notes.append(f"{spec.name}: description not loaded for the plots: {e}")
            continue
        if sc is None:
            continue
        model = build(sc)
        linear = []
        if modal(names, model.layout.names):
            moved = [k for k in spec.parameters if any(m in k for m in _MODEL_PARAMETERS)]
            if moved:
                notes.append(f"{spec.name}: linear-model frequencies not marked: FMU parameters "
                             f"{', '.join(sorted(moved))} change the model")
            else:
                linear, more = sources.linear_marks(model, sc.orbit.to_orbit(), t_end)
                notes += more
        return sources.groups_of(sc), linear, model.layout.names, notes
    return None, [], None, notes
