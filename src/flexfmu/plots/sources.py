"""What the figures of a run learn from its spacecraft descriptions: member groups
(tips panels), the model's coordinate names and the linear model's frequencies
(modes), and the text of the scenario or description for the report."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from ..config import builtin_names, builtin_path, load_spacecraft
from ..dynamics.eom import lengths_at
from .groups import from_description
from .modes import LinearMarks


def linear_marks(model, orbit, stop_time: float) -> tuple[list[LinearMarks], list[str]]:
    """The linear model's oscillation frequencies [Hz] about the gravity-gradient
    equilibrium at t = 0 and, when a deployment changes the lengths by then, at
    ``stop_time`` [s]; with notes for what could not be computed (the plot goes on)."""
    from ..dynamics.linear import linearize  # lazy: scipy.linalg / scipy.optimize, only when plots are drawn

    marks, notes = [], []
    times = [0.0]
    try:
        if not np.allclose(lengths_at(model, 0.0)[0], lengths_at(model, stop_time)[0], rtol=1e-9, atol=1e-12):
            times.append(float(stop_time))
    except Exception as e:                         # noqa: BLE001 - a note, not a failed run
        notes.append(f"member lengths at t = {stop_time:g} s: {type(e).__name__}: {e}")
    for t in times:
        try:
            f = linearize(model, orbit, t).frequencies_hz()
        except Exception as e:                     # noqa: BLE001 - e.g. no equilibrium found
            notes.append(f"linear model at t = {t:g} s: {type(e).__name__}: {e}")
            continue
        marks.append(LinearMarks(f"linear model, t = {t:g} s", tuple(float(x) for x in f)))
    return marks, notes


def description_text(source, overrides=()) -> Optional[tuple]:
    """(heading, text) of a spacecraft description given as a built-in name or a path,
    with the ``--set`` overrides appended; None when it cannot be read."""
    try:
        p = builtin_path(source) if str(source) in builtin_names() else Path(source)
        text = p.read_text(encoding="utf-8")
    except (OSError, ValueError):
        return None
    if overrides:
        text += "\n# --set overrides:\n" + "".join(f"#   {k} = {v}\n" for k, v in overrides)
    return f"spacecraft description ({p.name})", text


def spacecraft_of(spec):
    """The Spacecraft description behind a scenario FMU instance ``spec`` of a built-in
    spacecraft FMU (sfu, pmc, ...) with its description overrides; None for other FMUs."""
    if spec.fmu not in builtin_names():
        return None
    return load_spacecraft(spec.fmu, overrides=dict(spec.overrides) or None)


def groups_of(sc) -> Optional[list]:
    return None if sc is None else from_description(sc)
