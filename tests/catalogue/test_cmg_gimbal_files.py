"""Catalogue (issue 9): a CMG's ``gimbal`` mode (issue 14: the gimbal angle as a state) and the keys
that act with it (``gimbal_angle`` the state's start, ``rate``/``on`` its rate command in simulate).

Each case adds one [[actuators]] table to a small description (hub Bc, beam B with a y mode),
writes it to tmp_path and loads it.  Outcome classes: "a clear error naming file and key" (one
ConfigError whose problems all carry the file, one problem at the key with the fragment),
"legal" (loads; the model's state and the loads' inputs are the named ones), "refused in an FMU"
(refuse_in_fmu as the FMU builders call it: a ConfigError naming the file, the key and the inputs
to drive instead) and "legal in an FMU".
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from flexfmu.config import ConfigError, load_spacecraft
from flexfmu.config.toml_write import dumps
from flexfmu.dynamics.structure import build
from flexfmu.loads import registry
from flexfmu.loads.registry import refuse_in_fmu

BASE = {
    "name": "cmgcat",
    "central": {"mass": 200.0, "inertia": [100.0, 120.0, 140.0, 0.0, 0.0, 0.0]},
    "members": [
        {"name": "B", "parent": "Bc", "type": "beam", "length": 6.0, "mass_per_length": 1.0,
         "position": [0.5, 0.0, 0.0], "axis": [1.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0], "EI_y": 2000.0,
         "modes": {"y": 1}},
    ],
}
CMG = {"kind": "cmg", "rotor_inertia": 0.05, "speed": 600.0}
ST = {**CMG, "gimbal": "state"}
THR = {"kind": "thruster", "thrust": 1.0, "direction": [0.0, 0.0, 1.0]}
MODES = "must be one of 'prescribed', 'state'"

BAD = [
    ("gimbal-unknown-mode", {**CMG, "gimbal": "free"}, "actuators[0].gimbal", f"{MODES}, got 'free'"),
    ("gimbal-capitalised", {**CMG, "gimbal": "State"}, "actuators[0].gimbal", f"{MODES}, got 'State'"),
    ("gimbal-empty", {**CMG, "gimbal": ""}, "actuators[0].gimbal", f"{MODES}, got ''"),
    ("gimbal-bool", {**CMG, "gimbal": True}, "actuators[0].gimbal", f"{MODES}, got True"),
    ("gimbal-number", {**CMG, "gimbal": 1}, "actuators[0].gimbal", f"{MODES}, got 1"),
    ("gimbal-list", {**CMG, "gimbal": ["state"]}, "actuators[0].gimbal", f"{MODES}, got ('state',)"),
    ("gimbal-misspelt-key", {**CMG, "gimbal_mode": "state"}, "actuators[0].gimbal_mode",
     "unknown key 'gimbal_mode'"),
    ("gimbal-on-thruster", {**THR, "gimbal": "state"}, "actuators[0].gimbal", "unknown key 'gimbal'"),
    ("state-angle-text", {**ST, "gimbal_angle": "up"}, "actuators[0].gimbal_angle",
     "must be a finite number rad, got 'up'"),
    ("state-angle-nan", {**ST, "gimbal_angle": math.nan}, "actuators[0].gimbal_angle", "must be a finite number rad"),
    ("state-angle-infinite", {**ST, "gimbal_angle": -math.inf}, "actuators[0].gimbal_angle",
     "must be a finite number rad"),
    ("state-rate-infinite", {**ST, "rate": math.inf}, "actuators[0].rate", "must be a finite number rad/s"),
    ("state-on-reversed", {**ST, "rate": 0.1, "on": [[3.0, 1.0]]}, "actuators[0].on[0]", "needs 0 <= start < end"),
    ("state-on-overlapping", {**ST, "rate": 0.1, "on": [[0.0, 2.0], [1.0, 3.0]]}, "actuators[0].on[1]",
     "before the previous interval ends"),
    ("state-on-member", {**ST, "member": "B"}, "actuators[0].member", "a CMG sits on the central body 'Bc'"),
]

LEGAL = [
    ("default-prescribed", CMG, [], ["cmg1.gimbal_angle", "cmg1.gimbal_rate", "cmg1.gimbal_epoch"]),
    ("explicit-prescribed", {**CMG, "gimbal": "prescribed"}, [],
     ["cmg1.gimbal_angle", "cmg1.gimbal_rate", "cmg1.gimbal_epoch"]),
    ("state", ST, ["cmg1.gimbal_angle"], ["cmg1.gimbal_rate"]),
    ("state-named-with-schedule", {**ST, "name": "g", "gimbal_angle": -1.0, "rate": 0.2, "on": [[1.0, 2.0]]},
     ["g.gimbal_angle"], ["g.gimbal_rate"]),
    ("state-zero-speed", {**ST, "speed": 0.0}, ["cmg1.gimbal_angle"], ["cmg1.gimbal_rate"]),
]

FMU = [
    ("fmu-state-schedule", {**ST, "rate": 0.1, "on": [[0.0, 10.0]]}, "actuators[0].on",
     "in an FMU drive its inputs cmg1.{gimbal_rate} from the master"),
    ("fmu-prescribed-schedule", {**CMG, "rate": 0.1, "on": [[0.0, 10.0]]}, "actuators[0].on",
     "cmg1.{gimbal_angle, gimbal_rate, gimbal_epoch}"),
]
FMU_LEGAL = [
    ("fmu-state", ST),
    ("fmu-state-constant-rate", {**ST, "rate": -0.05}),
]


def _write(tmp_path, entry) -> Path:
    d = dict(BASE)
    d["actuators"] = [entry]
    p = tmp_path / "cmgcat.toml"
    p.write_text(dumps(d), encoding="utf-8")
    return p


@pytest.mark.parametrize("entry,key,fragment", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_gimbal_key_is_named(tmp_path, entry, key, fragment):
    p = _write(tmp_path, entry)
    with pytest.raises(ConfigError) as err:
        load_spacecraft(p)
    probs = err.value.problems
    assert all(q.file == str(p) for q in probs), [str(q) for q in probs]
    assert len(probs) == 1, [str(q) for q in probs]
    assert probs[0].key == key and fragment in probs[0].message, str(probs[0])


@pytest.mark.parametrize("entry,states,inputs", [c[1:] for c in LEGAL], ids=[c[0] for c in LEGAL])
def test_legal_gimbal_modes_give_their_states_and_inputs(tmp_path, entry, states, inputs):
    model = build(load_spacecraft(_write(tmp_path, entry)))
    assert [a.name for a in model.layout.aux_states] == states
    assert model.layout.size == 7 + 2 * model.layout.n + len(states)
    assert list(registry.resolve(model).input_names) == inputs


@pytest.mark.parametrize("entry,key,fragment", [c[1:] for c in FMU], ids=[c[0] for c in FMU])
def test_what_fmu_builds_refuse(tmp_path, entry, key, fragment):
    p = _write(tmp_path, entry)
    sc = load_spacecraft(p)
    with pytest.raises(ConfigError) as err:
        refuse_in_fmu(sc, str(p))
    probs = err.value.problems
    assert len(probs) == 1 and probs[0].file == str(p) and probs[0].key == key, [str(q) for q in probs]
    assert fragment in probs[0].message, probs[0].message


@pytest.mark.parametrize("entry", [c[1] for c in FMU_LEGAL], ids=[c[0] for c in FMU_LEGAL])
def test_a_gimbal_state_is_legal_in_fmu_builds(tmp_path, entry):
    sc = load_spacecraft(_write(tmp_path, entry))
    assert refuse_in_fmu(sc, "cmgcat.toml") is None
    assert [a.name for a in build(sc).layout.aux_states] == ["cmg1.gimbal_angle"]
