"""Every scenario of scenarios/, shortened, with the native FMUs and with the pythonfmu FMUs
(``flexfmu run --native`` / ``--python``): the same verdict, the same communication points and
the same recorded values.

Tolerance, per recorded variable: |native - python| <= 1e-8 x peak |python| + FLOOR[unit].
Both kinds step the same compiled DOP853 (rtol 1e-9 by default) with the same deployment
breakpoints and velocity jumps; they differ only in the round-off of what they hand it (the
parameters applied in C or in Python: initial state, tip shapes, schedule; the orbit's Kepler
solve in C or numpy).  A round-off change can move an accepted step, and each step admits a
local error of ~rtol |y| + atol, so the two integrator paths may part by a few times that:
10 rtol = 1e-8 of the peak.  Where a signal is zero in exact arithmetic (an in-plane run's
roll and yaw, peaks 1e-22 rad) only the absolute floor applies: 10 x the integrator's absolute
tolerance in that unit (1e-12 rad on the quaternion; 1e-10 m on the elastic coordinates, as
tests/fmi_native/test_native_fmu_cosim.py).  Measured worst: 1e-8 of peak on B7's tips (1.4e-13
m), <= 1e-10 of peak elsewhere; a wrong parameter or gain differs by 1e-3 or more.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from flexfmu.cosim.run import fmu_folder, run_in_memory, scenario_fmus
from flexfmu.cosim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
T_SFU = 60.0        # s, shortened runs (tests/test_scenarios.py)
T_PMC = 20.0
REL = 1e-8
FLOOR = {"rad": 1e-11, "rad/s": 1e-13, "m": 1e-9, "m/s": 1e-11, "N.m": 1e-12, "N.m.s": 1e-12, "ug": 1e-9,
         "ug/m": 1e-9}


def _units(paths: dict) -> dict:
    """instance.variable -> unit of every output of the scenario's FMUs."""
    out = {}
    for inst, p in paths.items():
        for v in read_model_description(str(p)).modelVariables:
            out[f"{inst}.{v.name}"] = v.unit or ""
    return out


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_native_and_pythonfmu_runs_agree(path, fmu_dir):
    sc = load_scenario(path)
    T = T_PMC if path.stem.startswith("A") else T_SFU
    native = run_in_memory(sc, fmu_dir, stop_time=T, fmu_kind="native")
    python = run_in_memory(sc, fmu_dir, stop_time=T, fmu_kind="python")
    assert native.verdict == python.verdict == "completed", (native.message, python.message)
    paths = scenario_fmus(sc, fmu_dir, kind="native")
    for inst, p in paths.items():          # the native run ran compiled FMUs, from their own folder
        assert p.parent == fmu_folder(fmu_dir, "native"), (inst, p)
        assert "native" in read_model_description(str(p)).generationTool, (inst, p)
    units = _units(paths)
    a, b = native.data, python.data
    assert a.dtype.names == b.dtype.names and a.shape == b.shape and a.shape[0] == round(T / sc.step) + 1
    assert np.array_equal(a["time"], b["time"])
    for name in a.dtype.names[1:]:
        err = float(np.max(np.abs(a[name] - b[name])))
        peak = float(np.max(np.abs(b[name])))
        assert err <= REL * peak + FLOOR[units[name]], (name, units[name], err, peak)
