"""Catalogue (issue 9): broken [[environment]] and [[actuators]] tables (flexfmu.loads.registry).

Each case adds one table to a small description (hub Bc; plate P with a z mode; beam B with a y
mode and no width; plate D that deploys), writes it to tmp_path and loads it.  Outcome class
"a clear error naming file and key": one ConfigError whose problems all carry the file, a
problem at the expected key whose message holds the fragment, and exactly the expected number
of problems.  One legal table of every kind must load and resolve on the model.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from flexfmu.config import ConfigError, load_spacecraft
from flexfmu.config.toml_write import dumps
from flexfmu.dynamics.structure import build
from flexfmu.loads import registry

BASE = {
    "name": "envcat",
    "central": {"mass": 200.0, "inertia": [100.0, 120.0, 140.0, 0.0, 0.0, 0.0]},
    "members": [
        {"name": "P", "parent": "Bc", "type": "plate", "length": 4.0, "width": 1.0, "mass_per_length": 2.0,
         "position": [0.0, 0.5, 0.0], "axis": [0.0, 1.0, 0.0], "normal": [0.0, 0.0, 1.0], "EI_z": 3000.0,
         "modes": {"z": 1}},
        {"name": "B", "parent": "Bc", "type": "beam", "length": 6.0, "mass_per_length": 1.0,
         "position": [0.5, 0.0, 0.0], "axis": [1.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0], "EI_y": 2000.0,
         "modes": {"y": 1}},
        {"name": "D", "parent": "Bc", "type": "plate", "length": 5.0, "width": 1.0, "mass_per_length": 1.0,
         "position": [0.0, -0.5, 0.0], "axis": [0.0, -1.0, 0.0], "normal": [0.0, 0.0, 1.0], "EI_z": 3000.0,
         "modes": {"z": 1}, "rigid_below": 2.0, "deploy": {"from": 2.0, "to": 5.0, "duration": 100.0, "start": 0.0}},
    ],
}
SRP = {"kind": "srp", "member": "P"}
THR = {"kind": "thruster", "thrust": 1.0, "position": [0.0, 1.0, 0.0], "direction": [0.0, 0.0, 1.0]}
TUBE = {"absorptivity": 0.5, "radius": 0.01, "thickness": 1e-4, "conductivity": 20.0, "emissivity": 0.1,
        "temperature": 300.0, "expansion": 1e-6}

E = "environment"
A = "actuators"
BAD = [
    ("no-kind", E, {"member": "P"}, "environment[0].kind",
     "missing: every [[environment]] table needs a kind, one of 'srp'", 1),
    ("unknown-kind", E, {"kind": "solar"}, "environment[0].kind", "got 'solar'", 1),
    ("thruster-in-environment", E, THR, "environment[0].kind", "belongs in [[actuators]]", 1),
    ("srp-in-actuators", A, SRP, "actuators[0].kind", "belongs in [[environment]]", 1),
    ("unknown-key", E, {**SRP, "albedo": 0.3}, "environment[0].albedo", "unknown key 'albedo'", 1),
    ("srp-unknown-member", E, {**SRP, "member": "Q"}, "environment[0].member", "member 'Q' does not exist", 1),
    ("thruster-deploying-member", A, {**THR, "member": "D"}, "actuators[0].member",
     "a thruster on a deploying member is not supported", 1),        # srp/drag/thermal there: legal (issue 14)
    ("srp-beam-without-area", E, {**SRP, "member": "B"}, "environment[0].area", "a beam without width", 1),
    ("srp-hub-without-area", E, {**SRP, "member": "Bc"}, "environment[0].area", "is required on 'Bc'", 1),
    ("srp-reflectivity-over-one", E, {**SRP, "specular": 0.7, "diffuse": 0.5}, "environment[0].diffuse",
     "specular + diffuse = 1.2 must be <= 1", 1),
    ("srp-zero-sun", E, {**SRP, "sun": [0.0, 0.0, 0.0]}, "environment[0].sun", "must not be the zero vector", 1),
    ("srp-short-normal", E, {**SRP, "normal": [0.0, 1.0]}, "environment[0].normal", "3 finite numbers", 1),
    ("srp-zero-facets", E, {**SRP, "facets": 0}, "environment[0].facets", ">= 1", 1),
    ("srp-fractional-facets", E, {**SRP, "facets": 2.5}, "environment[0].facets", "an integer", 1),
    ("srp-negative-pressure", E, {**SRP, "pressure": -1e-6}, "environment[0].pressure", ">= 0 N/m^2", 1),
    ("srp-nan-specular", E, {**SRP, "specular": math.nan}, "environment[0].specular", "finite number", 1),
    ("srp-eclipse-not-bool", E, {**SRP, "eclipse": 1}, "environment[0].eclipse", "true or false", 1),
    ("drag-zero-scale-height", E, {"kind": "drag", "member": "P", "density": 1e-12, "scale_height": 0.0},
     "environment[0].scale_height", "> 0 m", 1),
    ("drag-negative-density", E, {"kind": "drag", "member": "P", "density": -1.0, "scale_height": 5e4},
     "environment[0].density", ">= 0 kg/m^3", 1),
    ("magnetic-zero-axis", E, {"kind": "magnetic", "dipole": [0.0, 1.0, 0.0], "axis": [0.0, 0.0, 0.0]},
     "environment[0].axis", "must not be the zero vector", 1),
    ("magnetic-short-dipole", E, {"kind": "magnetic", "dipole": [1.0]}, "environment[0].dipole",
     "3 finite numbers", 1),
    ("magnetic-zero-radius", E, {"kind": "magnetic", "radius": 0.0}, "environment[0].radius", "> 0 m", 1),
    ("thermal-neither", E, {"kind": "thermal", "member": "B"}, "environment[0].curvature",
     "give 'curvature' [1/m] or all of", 1),
    ("thermal-both", E, {"kind": "thermal", "member": "B", "curvature": 1e-4, "radius": 0.01},
     "environment[0].radius", "not used with 'curvature'", 1),
    ("thermal-missing-one", E,
     {"kind": "thermal", "member": "B", **{k: v for k, v in TUBE.items() if k != "expansion"}},
     "environment[0].curvature", "missing: expansion", 1),
    ("thermal-on-hub", E, {"kind": "thermal", "member": "Bc", "curvature": 1e-4}, "environment[0].member",
     "not on 'Bc'", 1),
    ("thermal-absorptivity-over-one", E, {"kind": "thermal", "member": "B", **TUBE, "absorptivity": 1.5},
     "environment[0].absorptivity", "must be <= 1", 1),
    ("thruster-overlap", A, {**THR, "on": [[0.0, 2.0], [1.0, 3.0]]}, "actuators[0].on[1]",
     "before the previous interval ends", 1),
    ("thruster-reversed-interval", A, {**THR, "on": [[3.0, 1.0]]}, "actuators[0].on[0]", "0 <= start < end", 1),
    ("thruster-negative-thrust", A, {**THR, "thrust": -1.0}, "actuators[0].thrust", ">= 0 N", 1),
    ("thruster-throttle-over-one", A, {**THR, "throttle": 1.5}, "actuators[0].throttle", "<= 1", 1),
    ("thruster-zero-direction", A, {**THR, "direction": [0, 0, 0]}, "actuators[0].direction", "zero vector", 1),
    ("thruster-unknown-member", A, {**THR, "member": "X"}, "actuators[0].member", "member 'X' does not exist", 1),
    ("cmg-oblique-spin-axis", A, {"kind": "cmg", "rotor_inertia": 0.1, "speed": 100.0, "spin_axis": [1.0, 0.0, 1.0]},
     "actuators[0].spin_axis", "perpendicular to gimbal_axis", 1),
    ("cmg-on-member", A, {"kind": "cmg", "rotor_inertia": 0.1, "speed": 100.0, "member": "P"},
     "actuators[0].member", "sits on the central body", 1),
    ("cmg-negative-inertia", A, {"kind": "cmg", "rotor_inertia": -0.1, "speed": 100.0},
     "actuators[0].rotor_inertia", ">= 0 kg m^2", 1),
    ("cmg-in-environment", E, {"kind": "cmg", "rotor_inertia": 0.1}, "environment[0].kind",
     "belongs in [[actuators]]", 1),
]


def _write(tmp_path, table: str, tables) -> Path:
    d = dict(BASE)
    d[table] = tables
    p = tmp_path / "envcat.toml"
    p.write_text(dumps(d), encoding="utf-8")
    return p


def _assert_clear(e: ConfigError, file: Path, key: str, fragment: str, count: int) -> None:
    assert all(p.file == str(file) for p in e.problems), [str(p) for p in e.problems]
    assert len(e.problems) == count, [str(p) for p in e.problems]
    assert any(p.key == key and fragment in p.message for p in e.problems), [str(p) for p in e.problems]


@pytest.mark.parametrize("table,entry,key,fragment,count", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_environment_table_is_named(tmp_path, table, entry, key, fragment, count):
    p = _write(tmp_path, table, [entry])
    with pytest.raises(ConfigError) as err:
        load_spacecraft(p)
    _assert_clear(err.value, p, key, fragment, count)


def test_duplicate_names_are_named(tmp_path):
    p = _write(tmp_path, E, [{**SRP, "name": "sun"}, {"kind": "thermal", "member": "B", "curvature": 1e-4,
                                                      "name": "sun"}])
    with pytest.raises(ConfigError) as err:
        load_spacecraft(p)
    _assert_clear(err.value, p, "environment[1].name", "duplicate load name 'sun'", 1)


def test_not_an_array_of_tables(tmp_path):
    d = dict(BASE)
    d["actuators"] = 3
    p = tmp_path / "envcat.toml"
    p.write_text(dumps(d), encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        load_spacecraft(p)
    _assert_clear(err.value, p, "actuators", "array of tables ([[actuators]])", 1)


LEGAL = [
    ("srp-plate", E, SRP),
    ("srp-hub-facet", E, {"kind": "srp", "member": "Bc", "area": 2.0, "normal": [1.0, 0.0, 0.0],
                          "position": [0.5, 0.0, 0.0], "specular": 0.5, "diffuse": 0.5}),
    ("drag-beam-area", E, {"kind": "drag", "member": "B", "area": 0.6, "normal": [0.0, 1.0, 0.0],
                           "density": 1e-12, "scale_height": 5e4, "reference_altitude": 4e5}),
    ("magnetic", E, {"kind": "magnetic", "dipole": [0.1, 0.2, 0.3], "axis": [0.0, 1.0, 0.0]}),
    ("thermal-curvature", E, {"kind": "thermal", "member": "B", "curvature": 1e-4}),
    ("thermal-tube", E, {"kind": "thermal", "member": "P", **TUBE}),
    ("thruster-schedule", A, {**THR, "on": [[1.0, 2.0], [5.0, 6.0]], "throttle": 0.3}),
    ("thruster-on-member", A, {**THR, "member": "B", "position": [6.0, 0.0, 0.0]}),
    ("cmg-scheduled", A, {"kind": "cmg", "rotor_inertia": 0.1, "speed": 100.0, "gimbal_axis": [0.0, 1.0, 0.0],
                          "spin_axis": [0.0, 0.0, 1.0], "rate": 0.1, "on": [[1.0, 2.0]]}),
]


@pytest.mark.parametrize("table,entry", [c[1:] for c in LEGAL], ids=[c[0] for c in LEGAL])
def test_legal_environment_table_loads_and_resolves(tmp_path, table, entry):
    sc = load_spacecraft(_write(tmp_path, table, [entry]))
    specs = getattr(sc, table)
    assert len(specs) == 1
    env = registry.resolve(build(sc))
    assert env.loads[0].kind == entry["kind"]
    assert env.input_names[0].startswith(f"{entry['kind']}1.")


@pytest.mark.parametrize("builder", ["pythonfmu", "native"])
@pytest.mark.parametrize("table,entry,fragment", [
    (A, {**THR, "on": [[1.0, 2.0]]}, "thruster1.{throttle}"),
    (A, {"kind": "cmg", "rotor_inertia": 0.1, "speed": 100.0, "gimbal_axis": [0.0, 1.0, 0.0],
         "spin_axis": [0.0, 0.0, 1.0], "rate": 0.1, "on": [[1.0, 2.0]]}, "cmg1.{gimbal_angle, gimbal_rate"),
], ids=["thruster-schedule", "cmg-schedule"])
def test_fmu_build_refuses_load_schedules(tmp_path, builder, table, entry, fragment):
    # the loads are FMU inputs, a schedule is not: refused with the file, the key and the input that
    # replaces it, never dropped silently (the loads themselves build: tests/loads/test_env_fmu.py)
    from flexfmu.fmi import build as fmi_build
    from flexfmu.fmi import native_build

    p = _write(tmp_path, table, [entry])
    with pytest.raises(ConfigError) as err:
        if builder == "pythonfmu":
            fmi_build.build_spacecraft_fmu(p, tmp_path / "out")
        else:
            native_build.build_native_fmu(p, tmp_path / "out")
    _assert_clear(err.value, p, f"{table}[0].on", fragment, 1)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
