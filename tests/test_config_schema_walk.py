"""Nothing in a spacecraft description is accepted and ignored (issue 14).

Walks every key of the schema, i.e. every tuple of allowed keys in
flexfmu.config.loader (TOP_KEYS, MEMBER_KEYS, ...), and changes it in a
description that uses it.  Each key is in exactly one class:

* ``model``: the changed description builds a different model: a different
  compiled data block (every table the right-hand side and the outputs read),
  initial state, orbit, coordinate or output names;
* ``check``: a validity bound or a fixed value; a value outside it is refused
  with a problem naming the key (or, for the body radius, the bound it sets) (so the key is read, and the values it allows
  all give the same model by design: ``boundary`` has one legal value,
  ``rigid_below`` and ``orbit.body_radius`` only bound other values);
* ``informational``: documented as such (``name``, ``description``: labels of
  the spacecraft, shown in reports, no physics);
* ``delegated``: [[loads]], [[environment]], [[actuators]], whose keys the
  flexfmu.loads modules read and test.

The coverage test fails if the loader gains a key that no case here covers.
"""
from __future__ import annotations

import copy

import pytest

from flexfmu import native
from flexfmu.config import ConfigError, spacecraft_from_dict
from flexfmu.config import loader as L
from flexfmu.dynamics.outputs import output_names
from flexfmu.dynamics.structure import build
from flexfmu.propagate import initial_state

DELETE = object()

BEAM = {      # a flexible central beam; members on it: a beam, a hinged plate, a rigid box on a slider
    "name": "walk", "description": "schema walk", "orientation": "in-plane",
    "central": {"mass": 500.0, "inertia": [100.0, 120.0, 80.0, 1.0, 0.5, 0.2], "cm": [0.0, 0.0, 0.1],
                "beam": {"length": 6.0, "mass_per_length": 20.0, "EI_y": 1e5, "EI_z": 2e5,
                         "modes": {"y": 2, "z": 1}, "damping_ratio": 0.01, "initial_tip": [0.001, 0.0]}},
    "members": [
        {"name": "B1", "parent": "Bc", "type": "beam", "length": 8.0,
         "mass_per_length": {"values": [6.0, 2.0], "stations": [0.0, 1.0]}, "position": [1.0, 0.0, 0.0],
         "axis": [0.0, 1.0, 0.0], "normal": [1.0, 0.0, 0.0], "EI_y": {"values": [9e3, 3e3], "stations": [0.0, 1.0]},
         "EI_z": 5e3, "GJ": 2e3, "EA": 1e7, "polar_inertia_per_length": 0.4,
         "modes": {"y": 2, "z": 1, "torsion": 1, "axial": 1}, "damping_ratio": 0.01, "rigid_below": 1.0,
         "initial_tip": [0.01, 0.0]},
        {"name": "P", "parent": "B1", "type": "plate", "length": 3.0, "mass": 6.0, "position": [6.0, 0.0, 0.2],
         "axis": [0.0, 0.0, 1.0], "normal": [1.0, 0.0, 0.0], "width": 1.0, "EI_y": 800.0, "EI_z": 600.0,
         "modes": {"y": 1, "z": 1}, "initial_modes": [0.001, 0.002], "shape_functions": "analytic",
         "joint": {"type": "hinge", "axis": [0.0, 1.0, 0.0], "stiffness": 50.0, "damping": 1.0,
                   "initial": 0.02, "initial_rate": 0.01}},
        {"name": "R", "parent": "Bc", "type": "rigid", "length": 2.0, "mass": 4.0, "position": [-1.0, 0.0, 0.2],
         "axis": [-1.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0], "width": 0.5, "thickness": 0.1,
         "joint": {"type": "slider", "axis": [1.0, 0.0, 0.0], "stiffness": 200.0, "damping": 3.0,
                   "initial": 0.01, "initial_rate": 0.0}},
    ],
    "wheels": [{"name": "w1", "axis": [0.0, 0.0, 1.0], "inertia": 0.2, "speed": 100.0, "mode": "torque"}],
    "points": [{"name": "lab", "member": "B1", "position": [2.0, 0.0, 0.0]}],     # also on the beam (|x| <= 3)
    "orbit": {"period": 5400.0, "eccentricity": 0.01, "true_anomaly": 0.1, "body_radius": 6378137.0},
    "initial": {"pitch": 0.01, "roll": 0.02, "yaw": 0.03, "pitch_rate": 1e-4, "roll_rate": 2e-4, "yaw_rate": 3e-4},
    "options": {"stiffening": True, "gravity": True, "quadrature": 8},
}

DEPLOY = {    # a rigid hub with a deploying plate, stowed 0.5 m from its root (at most 8.5 m deploy)
    "name": "walk_deploy",
    "central": {"mass": 600.0, "inertia": [300.0, 250.0, 280.0, 0.0, 0.0, 0.0]},
    "members": [{"name": "D", "type": "plate", "length": 9.0, "mass_per_length": 2.0, "position": [0.0, 1.0, 0.0],
                 "stowage": [0.0, 0.5, 0.0], "axis": [0.0, 1.0, 0.0], "normal": [0.0, 0.0, 1.0], "width": 1.0,
                 "EI_z": 2e3, "modes": {"z": 1}, "rigid_below": 1.0,
                 "deploy": {"from": 3.0, "to": 8.5, "duration": 200.0, "start": 10.0, "acceleration": 0.002,
                            "enabled": True}}],
    "orbit": {"altitude": 500e3},
}

SYSTEM = {"name": "walk_sm", "system_modes": {"stage": "mb1", "count": 3, "damping_ratio": 0.01,
                                              "element_length": 1.5, "axes": "structure",
                                              "initial_modes": [0.001, 0.0, 0.0]}}


def _set(d: dict, path: tuple, value):
    out = copy.deepcopy(d)
    node = out
    for k in path[:-1]:
        node = node[k]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


def _edit(*changes):
    """A mutation: (path, value) pairs applied in order."""
    def apply(d):
        for path, value in changes:
            d = _set(d, path, value)
        return d
    return apply


M0, M1, M2 = ("members", 0), ("members", 1), ("members", 2)
BM = ("central", "beam")

# key (as "<table>.<key>") -> (class, base, mutation)
CASES = {
    # top level
    "top.name": ("informational", BEAM, _edit((("name",), "other"))),
    "top.description": ("informational", BEAM, _edit((("description",), "other"))),
    "top.orientation": ("model", BEAM, _edit((("orientation",), "out-of-plane"))),
    "top.central": ("check", BEAM, _edit((("central",), DELETE)), "central"),
    "top.members": ("model", BEAM, _edit((("members",), DELETE), (("points",), DELETE))),
    "top.wheels": ("model", BEAM, _edit((("wheels",), DELETE))),
    "top.points": ("model", BEAM, _edit((("points",), DELETE))),
    "top.orbit": ("model", BEAM, _edit((("orbit",), DELETE))),
    "top.initial": ("model", BEAM, _edit((("initial",), DELETE))),
    "top.options": ("model", BEAM, _edit((("options",), DELETE))),
    "top.system_modes": ("model", SYSTEM, _edit((("system_modes",), DELETE),
                                                (("central",), {"mass": 1e5, "inertia": [1e6, 1e6, 1e6, 0, 0, 0]}))),
    "top.loads": ("delegated", None, None),
    "top.environment": ("delegated", None, None),
    "top.actuators": ("delegated", None, None),
    "top.control": ("delegated", None, None),      # flexfmu.control reads it: tests/catalogue/test_control_files.py
    # central body and beam
    "central.mass": ("model", BEAM, _edit((("central", "mass"), 510.0))),
    "central.inertia": ("model", BEAM, _edit((("central", "inertia"), [100.0, 121.0, 80.0, 1.0, 0.5, 0.2]))),
    "central.cm": ("model", BEAM, _edit((("central", "cm"), [0.0, 0.1, 0.1]))),
    "central.beam": ("model", BEAM, _edit((BM, DELETE))),
    "beam.length": ("model", BEAM, _edit((BM + ("length",), 6.5))),
    "beam.mass_per_length": ("model", BEAM, _edit((BM + ("mass_per_length",), 21.0))),
    "beam.EI_y": ("model", BEAM, _edit((BM + ("EI_y",), 1.1e5))),
    "beam.EI_z": ("model", BEAM, _edit((BM + ("EI_z",), 2.1e5))),
    "beam.modes": ("model", BEAM, _edit((BM + ("modes",), {"y": 1, "z": 1}))),
    "beam.damping_ratio": ("model", BEAM, _edit((BM + ("damping_ratio",), 0.02))),
    "beam.initial_modes": ("model", BEAM, _edit((BM + ("initial_tip",), DELETE),
                                                (BM + ("initial_modes",), [0.001, 0.0, 0.002]))),
    "beam.initial_tip": ("model", BEAM, _edit((BM + ("initial_tip",), [0.002, 0.0]))),
    "beam_modes.y": ("model", BEAM, _edit((BM + ("modes", "y"), 1))),
    "beam_modes.z": ("model", BEAM, _edit((BM + ("modes", "z"), 2))),
    # members
    "member.name": ("model", BEAM, _edit((M2 + ("name",), "R2"))),
    "member.parent": ("model", BEAM, _edit((M2 + ("parent",), "B1"), (M2 + ("position",), [3.0, 0.0, 0.0]))),
    "member.type": ("model", BEAM, _edit((M1 + ("type",), "rigid"), (M1 + ("EI_y",), DELETE),
                                         (M1 + ("EI_z",), DELETE), (M1 + ("modes",), DELETE),
                                         (M1 + ("initial_modes",), DELETE), (M1 + ("shape_functions",), DELETE))),
    "member.length": ("model", BEAM, _edit((M0 + ("length",), 8.5))),
    "member.mass_per_length": ("model", BEAM, _edit((M0 + ("mass_per_length",), 5.0))),
    "member.mass": ("model", BEAM, _edit((M1 + ("mass",), 6.5))),
    "member.position": ("model", BEAM, _edit((M2 + ("position",), [-1.0, 0.1, 0.2]))),
    "member.axis": ("model", BEAM, _edit((M2 + ("axis",), [-1.0, 0.1, 0.0]))),
    "member.normal": ("model", BEAM, _edit((M2 + ("normal",), [0.0, 1.0, 0.0]))),
    "member.width": ("model", BEAM, _edit((M2 + ("width",), 0.6))),
    "member.thickness": ("model", BEAM, _edit((M2 + ("thickness",), 0.2))),
    "member.EI_y": ("model", BEAM, _edit((M1 + ("EI_y",), 900.0))),
    "member.EI_z": ("model", BEAM, _edit((M1 + ("EI_z",), 700.0))),
    "member.GJ": ("model", BEAM, _edit((M0 + ("GJ",), 2.5e3))),
    "member.EA": ("model", BEAM, _edit((M0 + ("EA",), 2e7))),
    "member.polar_inertia_per_length": ("model", BEAM, _edit((M0 + ("polar_inertia_per_length",), 0.5))),
    "member.modes": ("model", BEAM, _edit((M1 + ("modes",), {"y": 1, "z": 2}), (M1 + ("initial_modes",), DELETE))),
    "member.damping_ratio": ("model", BEAM, _edit((M0 + ("damping_ratio",), 0.02))),
    "member.boundary": ("check", BEAM, _edit((M0 + ("boundary",), "free")), "boundary"),
    "member.joint": ("model", BEAM, _edit((M2 + ("joint",), DELETE))),
    "member.deploy": ("model", DEPLOY, _edit((M0 + ("deploy",), DELETE), (M0 + ("stowage",), DELETE),
                                             (M0 + ("length",), 3.0))),
    # the same channel length 0.5 m, another stowage point: only the stack's place changes
    "member.stowage": ("model", DEPLOY, _edit((M0 + ("stowage",), [0.3, 0.6, 0.0]))),
    "member.rigid_below": ("check", BEAM, _edit((M0 + ("rigid_below",), 9.0)), "rigid_below"),
    "member.initial_modes": ("model", BEAM, _edit((M1 + ("initial_modes",), [0.002, 0.002]))),
    "member.initial_tip": ("model", BEAM, _edit((M0 + ("initial_tip",), [0.02, 0.0]))),
    "member.shape_functions": ("model", BEAM, _edit((M1 + ("shape_functions",), "fe"))),
    "modes.y": ("model", BEAM, _edit((M0 + ("modes", "y"), 1))),
    "modes.z": ("model", BEAM, _edit((M0 + ("modes", "z"), 2))),
    "modes.torsion": ("model", BEAM, _edit((M0 + ("modes", "torsion"), 2))),
    "modes.axial": ("model", BEAM, _edit((M0 + ("modes", "axial"), 2))),
    "distribution.values": ("model", BEAM, _edit((M0 + ("EI_y", "values"), [9e3, 4e3]))),
    "distribution.stations": ("model", BEAM, _edit((M0 + ("EI_y", "values"), [9e3, 5e3, 3e3]),
                                                   (M0 + ("EI_y", "stations"), [0.0, 0.3, 1.0]))),
    # joints
    "joint.type": ("model", BEAM, _edit((M1 + ("joint", "type"), "slider"))),
    "joint.axis": ("model", BEAM, _edit((M1 + ("joint", "axis"), [0.0, 1.0, 0.2]))),
    "joint.stiffness": ("model", BEAM, _edit((M1 + ("joint", "stiffness"), 60.0))),
    "joint.damping": ("model", BEAM, _edit((M1 + ("joint", "damping"), 2.0))),
    "joint.initial": ("model", BEAM, _edit((M1 + ("joint", "initial"), 0.03))),
    "joint.initial_rate": ("model", BEAM, _edit((M1 + ("joint", "initial_rate"), 0.02))),
    # deployment
    "deploy.from": ("model", DEPLOY, _edit((M0 + ("deploy", "from"), 4.0))),
    "deploy.to": ("model", DEPLOY, _edit((M0 + ("deploy", "to"), 8.0))),
    "deploy.duration": ("model", DEPLOY, _edit((M0 + ("deploy", "duration"), 250.0))),
    "deploy.velocity": ("model", DEPLOY, _edit((M0 + ("deploy", "duration"), DELETE),
                                               (M0 + ("deploy", "acceleration"), DELETE),
                                               (M0 + ("deploy", "velocity"), 0.05))),
    "deploy.start": ("model", DEPLOY, _edit((M0 + ("deploy", "start"), 20.0))),
    "deploy.acceleration": ("model", DEPLOY, _edit((M0 + ("deploy", "acceleration"), 0.003))),
    "deploy.enabled": ("model", DEPLOY, _edit((M0 + ("deploy", "enabled"), False))),
    # wheels and points
    "wheel.name": ("model", BEAM, _edit((("wheels", 0, "name"), "w2"))),
    "wheel.axis": ("model", BEAM, _edit((("wheels", 0, "axis"), [0.0, 1.0, 1.0]))),
    "wheel.inertia": ("model", BEAM, _edit((("wheels", 0, "inertia"), 0.3))),
    "wheel.speed": ("model", BEAM, _edit((("wheels", 0, "speed"), 110.0))),
    "wheel.mode": ("model", BEAM, _edit((("wheels", 0, "mode"), "speed"))),
    "point.name": ("model", BEAM, _edit((("points", 0, "name"), "lab2"))),
    "point.member": ("model", BEAM, _edit((("points", 0, "member"), "Bc"))),
    "point.position": ("model", BEAM, _edit((("points", 0, "position"), [2.5, 0.0, 0.0]))),
    # orbit, initial, options
    "orbit.type": ("model", BEAM, _edit((("orbit",), {"type": "free"}))),
    "orbit.period": ("model", BEAM, _edit((("orbit", "period"), 5500.0))),
    "orbit.altitude": ("model", BEAM, _edit((("orbit", "period"), DELETE), (("orbit", "altitude"), 500e3))),
    "orbit.a": ("model", BEAM, _edit((("orbit", "period"), DELETE), (("orbit", "a"), 7.0e6))),
    "orbit.eccentricity": ("model", BEAM, _edit((("orbit", "eccentricity"), 0.02))),
    "orbit.true_anomaly": ("model", BEAM, _edit((("orbit", "true_anomaly"), 0.2))),
    "orbit.body_radius": ("check", BEAM, _edit((("orbit", "body_radius"), 7.0e6)),
                          "is not above the central body's radius 7000000 m"),
    "initial.pitch": ("model", BEAM, _edit((("initial", "pitch"), 0.02))),
    "initial.roll": ("model", BEAM, _edit((("initial", "roll"), 0.03))),
    "initial.yaw": ("model", BEAM, _edit((("initial", "yaw"), 0.04))),
    "initial.pitch_rate": ("model", BEAM, _edit((("initial", "pitch_rate"), 2e-4))),
    "initial.roll_rate": ("model", BEAM, _edit((("initial", "roll_rate"), 3e-4))),
    "initial.yaw_rate": ("model", BEAM, _edit((("initial", "yaw_rate"), 4e-4))),
    "options.stiffening": ("model", BEAM, _edit((("options", "stiffening"), False))),
    "options.gravity": ("model", BEAM, _edit((("options", "gravity"), False))),
    "options.quadrature": ("model", BEAM, _edit((("options", "quadrature"), 10))),
    # system modes
    "system_modes.stage": ("model", SYSTEM, _edit((("system_modes", "stage"), "mb2"))),
    "system_modes.count": ("model", SYSTEM, _edit((("system_modes", "count"), 4),
                                                  (("system_modes", "initial_modes"), [0.001, 0.0, 0.0, 0.0]))),
    "system_modes.damping_ratio": ("model", SYSTEM, _edit((("system_modes", "damping_ratio"), 0.02))),
    "system_modes.element_length": ("model", SYSTEM, _edit((("system_modes", "element_length"), 2.0))),
    "system_modes.axes": ("model", SYSTEM, _edit((("system_modes", "axes"), "principal"))),
    "system_modes.initial_modes": ("model", SYSTEM, _edit((("system_modes", "initial_modes"), [0.002, 0.0, 0.0]))),
}

SCHEMA = {"top": L.TOP_KEYS, "central": L.CENTRAL_KEYS, "beam": L.BEAM_KEYS, "beam_modes": L.BEAM_MODES_KEYS,
          "member": L.MEMBER_KEYS, "modes": L.MODES_KEYS, "distribution": L.DIST_KEYS, "joint": L.JOINT_KEYS,
          "deploy": L.DEPLOY_KEYS, "wheel": L.WHEEL_KEYS, "point": L.POINT_KEYS, "orbit": L.ORBIT_KEYS,
          "initial": L.INITIAL_KEYS, "options": L.OPTIONS_KEYS, "system_modes": L.SYSTEM_MODES_KEYS}


def fingerprint(sc) -> tuple:
    """Everything a run of ``sc`` depends on: the compiled data block (tables, K, D, masses,
    wheels, deployment profiles, probes, tips), the initial state, the orbit, the names."""
    model = build(sc)
    blk = native.pack(model)
    orbit = sc.orbit.to_orbit()
    return (blk.iv.tobytes(), blk.dv.tobytes(), initial_state(model, orbit).tobytes(),
            (orbit.a, orbit.e, orbit.nu0), tuple(model.layout.names), tuple(output_names(model)),
            tuple(w.name for w in sc.wheels))


_BASE_PRINTS: dict = {}


def base_print(base: dict):
    key = base["name"]
    if key not in _BASE_PRINTS:
        _BASE_PRINTS[key] = fingerprint(spacecraft_from_dict(base))
    return _BASE_PRINTS[key]


def test_every_schema_key_has_a_case():
    keys = {f"{table}.{k}" for table, ks in SCHEMA.items() for k in ks}
    assert keys - set(CASES) == set(), "schema keys without a case (accepted and maybe ignored)"
    assert set(CASES) - keys == set(), "cases for keys the loader does not have"


def test_every_base_uses_the_keys_it_is_mutated_in():
    """The bases are valid and their mutated keys are present (so a mutation is a change)."""
    for base in (BEAM, DEPLOY, SYSTEM):
        base_print(base)


@pytest.mark.parametrize("key", [k for k, c in CASES.items() if c[0] in ("model", "informational")])
def test_key_changes_the_model_or_is_informational(key):
    kind, base, mutate = CASES[key][:3]
    changed = fingerprint(spacecraft_from_dict(mutate(base)))
    if kind == "model":
        assert changed != base_print(base), f"{key}: changing it leaves the model unchanged (accepted and ignored)"
    else:
        assert changed == base_print(base), f"{key}: documented as informational but changes the model"


@pytest.mark.parametrize("key", [k for k, c in CASES.items() if c[0] == "check"])
def test_check_keys_are_enforced(key):
    kind, base, mutate, fragment = CASES[key]
    spacecraft_from_dict(base)                         # legal before
    with pytest.raises(ConfigError) as e:
        spacecraft_from_dict(mutate(base))
    assert any(fragment in p.key or fragment in p.message for p in e.value.problems), str(e.value)


def test_informational_keys_are_documented():
    """docs/spacecraft-toml.md says that the informational keys carry no physics."""
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "spacecraft-toml.md").read_text(encoding="utf-8")
    assert "informational" in doc
    for key in [k for k, c in CASES.items() if c[0] == "informational"]:
        name = key.split(".", 1)[1]
        assert any(f"`{name}`" in line and "informational" in line for line in doc.splitlines()), key
