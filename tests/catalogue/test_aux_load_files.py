"""Catalogue (issue 9): the keys of the loads' auxiliary states (issue 14): a thermal ``lag`` and
its ``initial_curvature``, a thruster's ``delta_v``, and what FMU builds still refuse of them.

Each case adds one table to a small description (hub Bc, beam B with a y mode), writes it to
tmp_path and loads it.  Outcome classes: "a clear error naming file and key" (one ConfigError
whose problems all carry the file, one problem at the key with the fragment), "legal" (loads,
and the model's state gains the named states), "refused in an FMU" (refuse_in_fmu as both FMU
builders call it: a ConfigError naming the file, the key and the load; only a
schedule ``on`` is left) and "legal in an FMU" (the auxiliary states are FMU states).
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from flexfmu.config import ConfigError, load_spacecraft
from flexfmu.config.toml_write import dumps
from flexfmu.dynamics.structure import build
from flexfmu.loads.registry import refuse_in_fmu

BASE = {
    "name": "auxcat",
    "central": {"mass": 200.0, "inertia": [100.0, 120.0, 140.0, 0.0, 0.0, 0.0]},
    "members": [
        {"name": "B", "parent": "Bc", "type": "beam", "length": 6.0, "mass_per_length": 1.0,
         "position": [0.5, 0.0, 0.0], "axis": [1.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0], "EI_y": 2000.0,
         "modes": {"y": 1}},
    ],
}
E, A = "environment", "actuators"
TH = {"kind": "thermal", "member": "B", "curvature": 1e-4}
THR = {"kind": "thruster", "thrust": 1.0, "direction": [0.0, 0.0, 1.0]}

BAD = [
    ("lag-zero", E, {**TH, "lag": 0.0}, "environment[0].lag", "must be > 0 s"),
    ("lag-negative", E, {**TH, "lag": -5.0}, "environment[0].lag", "must be > 0 s"),
    ("lag-text", E, {**TH, "lag": "slow"}, "environment[0].lag", "must be a finite number s, got 'slow'"),
    ("lag-nan", E, {**TH, "lag": math.nan}, "environment[0].lag", "must be a finite number"),
    ("lag-infinite", E, {**TH, "lag": math.inf}, "environment[0].lag", "must be a finite number"),
    ("lag-bool", E, {**TH, "lag": True}, "environment[0].lag", "must be a finite number"),
    ("initial-curvature-without-lag", E, {**TH, "initial_curvature": [0.0, 1e-4, 0.0]},
     "environment[0].initial_curvature", "needs 'lag'"),
    ("initial-curvature-short", E, {**TH, "lag": 10.0, "initial_curvature": [0.0, 1e-4]},
     "environment[0].initial_curvature", "must be 3 finite numbers"),
    ("initial-curvature-nan", E, {**TH, "lag": 10.0, "initial_curvature": [0.0, math.nan, 0.0]},
     "environment[0].initial_curvature", "must be 3 finite numbers"),
    ("delta-v-number", A, {**THR, "delta_v": 1}, "actuators[0].delta_v", "must be true or false, got 1"),
    ("delta-v-text", A, {**THR, "delta_v": "yes"}, "actuators[0].delta_v", "must be true or false, got 'yes'"),
    ("delta-v-misspelt", A, {**THR, "deltav": True}, "actuators[0].deltav", "unknown key 'deltav'"),
    ("lag-on-thruster", A, {**THR, "lag": 1.0}, "actuators[0].lag", "unknown key 'lag'"),
]

LEGAL = [
    ("lag", E, {**TH, "lag": 30.0}, ["thermal1.kappa_x", "thermal1.kappa_y", "thermal1.kappa_z"]),
    ("lag-with-initial", E, {**TH, "lag": 30.0, "initial_curvature": [0.0, 0.0, 0.0], "name": "boom"},
     ["boom.kappa_x", "boom.kappa_y", "boom.kappa_z"]),
    ("quasi-static", E, TH, []),
    ("delta-v", A, {**THR, "delta_v": True, "name": "main"}, ["main.dv_x", "main.dv_y", "main.dv_z"]),
    ("no-delta-v", A, {**THR, "delta_v": False}, []),
]

SCHEDULE = "the schedule of thruster 'thruster1' is applied by flexfmu simulate only"
FMU = [
    ("fmu-schedule", A, {**THR, "on": [[0.0, 10.0]]}, "actuators[0].on", SCHEDULE),
    ("fmu-schedule-with-delta-v", A, {**THR, "delta_v": True, "on": [[0.0, 10.0]]}, "actuators[0].on", SCHEDULE),
]
FMU_LEGAL = [
    ("fmu-lag", E, {**TH, "lag": 30.0}),
    ("fmu-delta-v", A, {**THR, "delta_v": True}),
]


def _write(tmp_path, table: str, entry) -> Path:
    d = dict(BASE)
    d[table] = [entry]
    p = tmp_path / "auxcat.toml"
    p.write_text(dumps(d), encoding="utf-8")
    return p


@pytest.mark.parametrize("table,entry,key,fragment", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_aux_key_is_named(tmp_path, table, entry, key, fragment):
    p = _write(tmp_path, table, entry)
    with pytest.raises(ConfigError) as err:
        load_spacecraft(p)
    probs = err.value.problems
    assert all(q.file == str(p) for q in probs), [str(q) for q in probs]
    assert len(probs) == 1, [str(q) for q in probs]
    assert probs[0].key == key and fragment in probs[0].message, str(probs[0])


@pytest.mark.parametrize("table,entry,states", [c[1:] for c in LEGAL], ids=[c[0] for c in LEGAL])
def test_legal_aux_keys_give_their_states(tmp_path, table, entry, states):
    model = build(load_spacecraft(_write(tmp_path, table, entry)))
    assert [a.name for a in model.layout.aux_states] == states
    assert model.layout.size == 7 + 2 * model.layout.n + len(states)


@pytest.mark.parametrize("table,entry,key,fragment", [c[1:] for c in FMU], ids=[c[0] for c in FMU])
def test_schedules_are_refused_in_fmu_builds(tmp_path, table, entry, key, fragment):
    """A schedule is all an FMU build refuses (its auxiliary states are FMU states): one problem."""
    p = _write(tmp_path, table, entry)
    sc = load_spacecraft(p)
    with pytest.raises(ConfigError) as err:
        refuse_in_fmu(sc, str(p))
    probs = err.value.problems
    assert len(probs) == 1 and probs[0].file == str(p) and probs[0].key == key, [str(q) for q in probs]
    assert fragment in probs[0].message and "thruster1.{throttle}" in probs[0].message, probs[0].message


@pytest.mark.parametrize("table,entry", [c[1:] for c in FMU_LEGAL], ids=[c[0] for c in FMU_LEGAL])
def test_aux_states_are_legal_in_fmu_builds(tmp_path, table, entry):
    sc = load_spacecraft(_write(tmp_path, table, entry))
    assert refuse_in_fmu(sc, "auxcat.toml") is None
    assert build(sc).layout.n_aux == 3


def test_native_fmu_build_takes_a_thermal_lag_and_refuses_a_schedule(tmp_path):
    """The native FMU builder's source check: a lag passes, a schedule stops it before compiling
    anything, naming the file and the key."""
    from flexfmu.fmi import native_build

    p = _write(tmp_path, E, {**TH, "lag": 30.0})
    _, _, sc = native_build._source_text(p, None, None)
    assert [a.name for a in build(sc).layout.aux_states] == ["thermal1.kappa_x", "thermal1.kappa_y", "thermal1.kappa_z"]
    p = _write(tmp_path, A, {**THR, "delta_v": True, "on": [[0.0, 10.0]]})
    with pytest.raises(ConfigError) as err:
        native_build._source_text(p, None, None)
    assert [(q.key, q.file) for q in err.value.problems] == [("actuators[0].on", str(p))]
