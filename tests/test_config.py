"""Tests of the spacecraft description loader (flexfmu.config.loader)."""
from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from flexfmu import config
from flexfmu.config import (
    CENTRAL,
    ConfigError,
    Distribution,
    Joint,
    Modes,
    OrbitSpec,
    Problem,
    Profile,
    Spacecraft,
    builtin_names,
    builtin_path,
    load_spacecraft,
    loads_spacecraft,
    parse_value,
    spacecraft_from_dict,
)
from flexfmu.config import loader as loader_mod
from flexfmu.orbit import R_EARTH

DATA = Path(__file__).parent / "data"

CENTRAL_TOML = """
[central]
mass = 500.0
inertia = [100.0, 120.0, 80.0, 0.0, 0.0, 0.0]
"""

GOOD = """
description = "two members: a deploying boom and a hinged panel"
orientation = "out-of-plane"

[central]
mass = 500.0
inertia = [100.0, 120.0, 80.0, 1.0, 0.0, 0.0]
cm = [0.0, 0.0, 0.1]

[[members]]
name = "B1"
type = "beam"
length = 10.0
mass = 5.0                      # total kg -> 0.5 kg/m uniform
position = [0.5, 0.0, 0.0]
EI_y = 200.0
EI_z = 250.0
modes = { y = 2, z = 1 }
damping_ratio = 0.005
rigid_below = 1.0
initial_tip = [0.01, 0.0]

[members.deploy]
from = 2.0
to = 10.0
duration = 100.0
start = 5.0
acceleration = 0.01

[[members]]
name = "B2"
type = "plate"
length = 2.0
width = 0.5
axis = [0.0, 1.0, 0.0]
mass_per_length = { values = [1.0, 2.0, 3.0], stations = [0.0, 0.5, 1.0] }
EI_z = { values = [300.0, 100.0], stations = [0.0, 1.0] }
modes = { z = 1 }

[members.joint]
type = "hinge"
axis = [1.0, 0.0, 0.0]
stiffness = 10.0
damping = 0.5
initial = 0.1

[[wheels]]
name = "W1"
axis = [0.0, 1.0, 0.0]
inertia = 0.05
speed = 100.0

[[points]]
name = "tip"
member = "B2"
position = [2.0, 0.0, 0.0]

[orbit]
altitude = 500e3
eccentricity = 0.01

[initial]
pitch = 0.02
yaw_rate = 1e-4

[options]
stiffening = false
quadrature = 16
"""


def write(tmp_path: Path, text: str, name: str = "craft.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def minimal(members: str = "", extra: str = "") -> str:
    return CENTRAL_TOML + textwrap.dedent(members) + textwrap.dedent(extra)


def problems_of(excinfo) -> list[Problem]:
    return excinfo.value.problems


def find(err: ConfigError, key: str) -> Problem:
    hits = [p for p in err.problems if p.key == key]
    assert hits, f"no problem at {key!r} in:\n{err}"
    return hits[0]


# ---------------------------------------------------------------------------
# a valid description


def test_valid_two_member_file_values_land_in_the_right_fields(tmp_path):
    path = write(tmp_path, GOOD, "demo_craft.toml")
    sc = load_spacecraft(path)
    assert isinstance(sc, Spacecraft)
    assert sc.name == "demo_craft"  # defaults to the file stem
    assert sc.description.startswith("two members")
    assert sc.orientation == "out-of-plane"
    assert sc.central.mass == 500.0
    assert sc.central.inertia == (100.0, 120.0, 80.0, 1.0, 0.0, 0.0)
    assert sc.central.cm == (0.0, 0.0, 0.1)
    assert sc.central.beam is None

    b1, b2 = sc.members
    assert (b1.name, b1.parent, b1.type, b1.length) == ("B1", CENTRAL, "beam", 10.0)
    # mass = 5 kg over 10 m -> uniform 0.5 kg/m
    assert b1.mass_per_length == Distribution((0.5,))
    assert b1.mass() == pytest.approx(5.0)
    assert b1.position == (0.5, 0.0, 0.0)
    assert b1.axis == (1.0, 0.0, 0.0) and b1.normal == (0.0, 0.0, 1.0)  # defaults
    assert b1.EI_y == Distribution((200.0,)) and b1.EI_z == Distribution((250.0,))
    assert b1.modes == Modes(y=2, z=1, torsion=0, axial=0)
    assert b1.damping_ratio == 0.005 and b1.rigid_below == 1.0
    assert b1.initial_tip == (0.01, 0.0)
    assert b1.deploy == Profile(from_length=2.0, to_length=10.0, duration=100.0, start=5.0,
                                acceleration=0.01, enabled=True)
    assert b1.joint == Joint()  # default: fixed

    assert b2.parent == CENTRAL and b2.type == "plate" and b2.width == 0.5
    assert b2.axis == (0.0, 1.0, 0.0)
    assert b2.mass_per_length.values == (1.0, 2.0, 3.0)
    assert b2.mass_per_length.stations == (0.0, 0.5, 1.0)
    assert b2.EI_z.values == (300.0, 100.0) and b2.EI_z.stations == (0.0, 1.0)
    assert b2.EI_y is None and b2.GJ is None
    assert b2.modes == Modes(z=1)
    assert b2.deploy is None
    assert b2.joint == Joint(type="hinge", axis=(1.0, 0.0, 0.0), stiffness=10.0, damping=0.5, initial=0.1)
    assert b2.boundary == "clamped" and b2.damping_ratio == 0.0  # defaults

    (w,) = sc.wheels
    assert (w.name, w.axis, w.inertia, w.speed, w.mode) == ("W1", (0.0, 1.0, 0.0), 0.05, 100.0, "torque")
    (pt,) = sc.points
    assert (pt.name, pt.member, pt.position) == ("tip", "B2", (2.0, 0.0, 0.0))
    assert sc.orbit == OrbitSpec(altitude=500e3, eccentricity=0.01, body_radius=R_EARTH)
    assert sc.initial.pitch == 0.02 and sc.initial.yaw_rate == 1e-4 and sc.initial.roll == 0.0
    assert sc.options.stiffening is False and sc.options.gravity is True and sc.options.quadrature == 16


def test_defaults_of_a_minimal_file():
    sc = loads_spacecraft(minimal("""
        [[members]]
        name = "B1"
        type = "rigid"
        length = 2
        mass_per_length = 3
    """))
    assert sc.name == "spacecraft"  # no file stem for a string
    assert sc.orientation == "in-plane" and sc.description == ""
    assert sc.orbit == OrbitSpec(period=5400.0, body_radius=R_EARTH)  # [orbit] absent: the Earth's surface
    assert sc.initial == config.Initial() and sc.options == config.Options()
    (m,) = sc.members
    assert m.parent == CENTRAL and m.length == 2.0 and isinstance(m.length, float)
    assert m.mass_per_length == Distribution((3.0,))
    assert m.modes == Modes() and m.deploy is None and m.initial_tip == (0.0, 0.0)
    assert sc.wheels == () and sc.points == ()


def test_central_beam_is_read():
    sc = loads_spacecraft(CENTRAL_TOML + textwrap.dedent("""
        [central.beam]
        length = 20.0
        mass_per_length = 2.0
        EI_y = { values = [100.0, 100.0], stations = [0.0, 1.0] }
        EI_z = 150.0
        modes = { y = 1, z = 2 }
        damping_ratio = 0.01
        initial_tip = [0.0, 0.05]
    """))
    beam = sc.central.beam
    assert beam.length == 20.0 and beam.mass_per_length == Distribution((2.0,))
    assert beam.EI_y.stations == (0.0, 1.0) and beam.EI_z == Distribution((150.0,))
    assert beam.modes == Modes(y=1, z=2) and beam.damping_ratio == 0.01
    assert beam.initial_tip == (0.0, 0.05)


def test_name_key_and_dict_input_not_modified():
    tomllib = loader_mod.tomllib  # tomli on Python 3.10

    d = tomllib.loads(GOOD)
    d["name"] = "Demo"
    before = repr(d)
    sc = spacecraft_from_dict(d, overrides={"B1.deploy.enabled": False})
    assert sc.name == "Demo"
    assert sc.members[0].deploy.enabled is False
    assert repr(d) == before  # the caller's dict is untouched


# ---------------------------------------------------------------------------
# each error: one ConfigError naming file, key path and problem


def load_err(tmp_path, text, overrides=None, name="bad.toml") -> ConfigError:
    path = write(tmp_path, text, name)
    with pytest.raises(ConfigError) as ei:
        load_spacecraft(path, overrides=overrides)
    err = ei.value
    for p in err.problems:
        assert p.file == str(path), p  # every problem carries the file
    assert str(path) in str(err)
    return err


def test_unknown_top_level_key(tmp_path):
    err = load_err(tmp_path, 'colour = "red"\n' + minimal())
    p = find(err, "colour")
    assert "unknown key" in p.message and "orientation" in p.message and "members" in p.message
    assert "bad.toml: colour: unknown key 'colour'" in str(err)


def test_unknown_key_in_a_members_deploy_table(tmp_path):
    err = load_err(tmp_path, minimal("""
        [[members]]
        name = "B1"
        type = "beam"
        length = 10
        mass = 1
        [members.deploy]
        from = 2
        to = 10
        duration = 50
        duraton = 50
    """))
    p = find(err, "members[0] (B1).deploy.duraton")
    assert "unknown key 'duraton'" in p.message
    for k in ("from", "to", "duration", "start", "acceleration", "enabled"):
        assert k in p.message  # lists the allowed keys
    assert len(err.problems) == 1
    assert "members[0] (B1).deploy.duraton" in str(err)


def test_missing_length(tmp_path):
    err = load_err(tmp_path, minimal("""
        [[members]]
        name = "B1"
        type = "rigid"
        mass_per_length = 1
    """))
    p = find(err, "members[0] (B1).length")
    assert "missing" in p.message
    assert len(err.problems) == 1  # no follow-up noise from the missing value


def test_missing_mass_and_missing_central(tmp_path):
    err = load_err(tmp_path, """
        [[members]]
        name = "B1"
        type = "rigid"
        length = 1
    """)
    assert "missing" in find(err, "members[0] (B1).mass_per_length").message
    assert "missing" in find(err, "central").message


def test_negative_length(tmp_path):
    err = load_err(tmp_path, minimal("""
        [[members]]
        name = "B1"
        type = "rigid"
        length = -3.0
        mass_per_length = 1
    """))
    p = find(err, "members[0] (B1).length")
    assert "> 0" in p.message and "-3.0" in p.message
    assert "bad.toml: members[0] (B1).length: must be > 0" in str(err)


def test_negative_mass_central_and_member(tmp_path):
    text = """
        [central]
        mass = -500.0
        inertia = [100.0, 120.0, 80.0, 0.0, 0.0, 0.0]
        [[members]]
        name = "B1"
        type = "rigid"
        length = 2
        mass = -4
        [[members]]
        name = "B2"
        type = "rigid"
        length = 2
        mass_per_length = -1.5
    """
    err = load_err(tmp_path, text)
    assert "> 0" in find(err, "central.mass").message
    assert ">= 0" in find(err, "members[0] (B1).mass").message
    p = find(err, "members[1] (B2).mass_per_length")  # a plain number: no '.values'
    assert ">= 0" in p.message and "-1.5" in p.message
    assert len(err.problems) == 3


def test_parent_that_does_not_exist(tmp_path):
    err = load_err(tmp_path, minimal("""
        [[members]]
        name = "B1"
        type = "rigid"
        length = 1
        mass = 1
        [[members]]
        name = "B2"
        parent = "B7"
        type = "rigid"
        length = 1
        mass = 1
    """))
    p = find(err, "members[1] (B2).parent")  # re-labelled from Spacecraft's members[1].parent
    assert "'B7'" in p.message and "does not exist" in p.message and "B1" in p.message


def test_parent_that_does_not_exist_reported_with_other_problems(tmp_path):
    err = load_err(tmp_path, minimal("""
        [[members]]
        name = "B1"
        type = "rigid"
        length = -1
        mass = 1
        [[members]]
        name = "B2"
        parent = "B7"
        type = "rigid"
        length = 1
        mass = 1
    """))
    find(err, "members[0] (B1).length")
    assert "does not exist" in find(err, "members[1] (B2).parent").message


def test_deployment_below_the_rigid_minimum(tmp_path):
    err = load_err(tmp_path, minimal("""
        [[members]]
        name = "B1"
        type = "beam"
        length = 10
        mass = 1
        EI_y = 100
        modes = { y = 2 }
        rigid_below = 3.0
        [members.deploy]
        from = 1.5
        to = 10
        duration = 100
    """))
    p = find(err, "members[0] (B1).deploy.from")
    assert "rigid minimum" in p.message and "1.5" in p.message and "3.0" in p.message
    assert len(err.problems) == 1


def test_wrong_type(tmp_path):
    err = load_err(tmp_path, minimal("""
        [[members]]
        name = "B1"
        type = "beam"
        length = "ten"
        mass = 1
        EI_y = true
        modes = { y = 1.5 }
        position = [0, 0]
    """, extra="""
        [options]
        gravity = "yes"
    """))
    p = find(err, "members[0] (B1).length")
    assert "must be a number" in p.message and "'ten'" in p.message
    assert "number or a table" in find(err, "members[0] (B1).EI_y").message
    assert "integer" in find(err, "members[0] (B1).modes.y").message
    assert "3 finite numbers" in find(err, "members[0] (B1).position").message
    assert "true or false" in find(err, "options.gravity").message
    assert "bad.toml: members[0] (B1).length: must be a number, got string 'ten'" in str(err)


def test_non_finite_number(tmp_path):
    err = load_err(tmp_path, minimal("""
        [[members]]
        name = "B1"
        type = "rigid"
        length = nan
        mass = inf
    """))
    assert "finite" in find(err, "members[0] (B1).length").message
    assert "finite" in find(err, "members[0] (B1).mass").message


def test_duplicate_member_name(tmp_path):
    member = """
        [[members]]
        name = "B1"
        type = "rigid"
        length = 1
        mass = 1
    """
    err = load_err(tmp_path, minimal(member + member))
    p = find(err, "members[1] (B1).name")
    assert "duplicate member name 'B1'" in p.message
    assert len(err.problems) == 1


def test_both_mass_and_mass_per_length(tmp_path):
    err = load_err(tmp_path, minimal("""
        [[members]]
        name = "B1"
        type = "rigid"
        length = 2
        mass = 4
        mass_per_length = 2
    """))
    p = find(err, "members[0] (B1).mass")
    assert "mass_per_length" in p.message and "not both" in p.message
    assert len(err.problems) == 1


def test_bad_distribution_table(tmp_path):
    err = load_err(tmp_path, minimal("""
        [[members]]
        name = "B1"
        type = "rigid"
        length = 2
        mass_per_length = { values = [1.0, 2.0], stations = [0.0, 0.7, 1.0], step = 1 }
    """))
    assert "one station per value" in find(err, "members[0] (B1).mass_per_length.stations").message
    assert "unknown key" in find(err, "members[0] (B1).mass_per_length.step").message


def test_toml_syntax_error_names_file_and_line(tmp_path):
    text = 'name = "x"\n[central]\nmass = \ninertia = [1, 1, 1, 0, 0, 0]\n'
    path = tmp_path / "broken.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as ei:
        load_spacecraft(path)
    (p,) = ei.value.problems
    assert p.file == str(path)
    assert "line 3" in str(ei.value) and "TOML syntax error" in p.message
    assert str(path) in str(ei.value)


def test_missing_file_names_the_path(tmp_path):
    path = tmp_path / "nowhere" / "craft.toml"
    with pytest.raises(ConfigError) as ei:
        load_spacecraft(path)
    assert str(path) in str(ei.value) and "not found" in str(ei.value)
    with pytest.raises(ConfigError, match="not found"):
        load_spacecraft(str(tmp_path / "missing.toml"))  # a str that looks like a path


def test_unknown_builtin_lists_the_builtin_names(tmp_path, monkeypatch):
    d = tmp_path / "data"
    d.mkdir()
    write(d, GOOD, "alpha.toml")
    write(d, GOOD, "beta.toml")
    monkeypatch.setattr(loader_mod, "_data_dir", lambda: d)
    assert builtin_names() == ["alpha", "beta"]
    with pytest.raises(ConfigError) as ei:
        load_spacecraft("gamma")
    msg = str(ei.value)
    assert "'gamma'" in msg and "built-in" in msg and "alpha" in msg and "beta" in msg
    with pytest.raises(ConfigError, match="alpha, beta"):
        builtin_path("gamma")


def test_builtin_is_loaded_by_name(tmp_path, monkeypatch):
    d = tmp_path / "data"
    d.mkdir()
    write(d, GOOD, "alpha.toml")
    monkeypatch.setattr(loader_mod, "_data_dir", lambda: d)
    assert builtin_path("alpha") == d / "alpha.toml"
    sc = load_spacecraft("alpha", overrides={"pitch": "0.5"})
    assert sc.name == "alpha" and sc.initial.pitch == 0.5 and len(sc.members) == 2


def test_installed_builtins_are_valid():
    # whatever built-ins the package ships (sfu, pmc, ...) must load
    for name in builtin_names():
        assert builtin_path(name).name == f"{name}.toml"
        assert isinstance(load_spacecraft(name), Spacecraft)


def test_three_problems_in_different_sections_reported_together(tmp_path):
    err = load_err(tmp_path, """
        [central]
        mass = 500.0
        inertia = [100.0, 120.0, "eighty", 0.0, 0.0, 0.0]

        [[members]]
        name = "B1"
        type = "rigid"
        length = 1
        mass = 1

        [[members]]
        name = "B2"
        type = "beam"
        length = 10
        mass = 1
        EI_y = 100
        modes = { y = 1 }
        rigid_below = 3
        [members.deploy]
        from = 2
        to = 10
        duration = 100

        [orbit]
        period = 5400
        eccentricity = 1.2
    """)
    keys = {p.key for p in err.problems}
    assert keys == {"central.inertia", "members[1] (B2).deploy.from", "orbit.eccentricity"}, str(err)
    assert str(err).startswith("3 problems")


def test_file_fixture_with_problems_in_every_section():
    path = DATA / "bad_many.toml"
    with pytest.raises(ConfigError) as ei:
        load_spacecraft(path)
    err = ei.value
    keys = {p.key for p in err.problems}
    expected = {
        "colour",                               # unknown top-level key
        "central.beam.modes.torsion",           # central beam: bending only
        "members[0] (B1).deploy.duration",      # missing value
        "members[0] (B1).deploy.duraton",       # unknown key
        "members[1] (B2).EI_y",                 # wrong type
        "members[2] (B3).joint.type",           # Joint validation, relocated
        "members[3] (B1).name",                 # duplicate name
        "members[2] (B3).parent",               # parent does not exist
        "wheels[0] (W1).inertia",               # negative inertia
        "points[0] (P1).member",                # point on a member that does not exist
        "initial.pitch",                        # wrong type
        "options.quadrature",                   # out of range
    }
    assert expected <= keys, str(err)
    assert all(p.file == str(path) for p in err.problems)


# ---------------------------------------------------------------------------
# overrides


def test_parse_value():
    assert parse_value("true") is True and parse_value("False") is False
    assert parse_value("12") == 12 and isinstance(parse_value("12"), int)
    assert parse_value("1e-3") == pytest.approx(0.001) and isinstance(parse_value("1e-3"), float)
    assert parse_value("-2.5") == -2.5
    assert parse_value("in-plane") == "in-plane"
    assert parse_value("[1, 0, 0]") == [1, 0, 0]
    assert parse_value('"12"') == "12"
    assert parse_value("none") is None


def test_overrides_set_values(tmp_path):
    path = write(tmp_path, GOOD)
    sc = load_spacecraft(path, overrides={
        "B1.deploy.enabled": "false",
        "B1.deploy.duration": "200",
        "B1.tip_y": "0.15",
        "B1.damping_ratio": "1e-3",
        "B2.joint.stiffness": "42",
        "B2.tip_z": -0.1,
        "orbit.eccentricity": "0.05",
        "options.quadrature": "8",
        "options.gravity": "false",
        "pitch": "0.1",
        "roll_rate": 0.002,
        "orientation": "in-plane",
    })
    b1, b2 = sc.members
    assert b1.deploy.enabled is False and b1.deploy.duration == 200.0
    assert b1.deploy.from_length == 2.0  # untouched keys stay
    assert b1.initial_length() == b1.deploy.from_length  # a disabled profile stays at "from"
    assert b1.initial_tip == (0.15, 0.0)
    assert b1.damping_ratio == pytest.approx(1e-3)
    assert b2.joint.stiffness == 42.0 and b2.joint.type == "hinge"
    assert b2.initial_tip == (0.0, -0.1)
    assert sc.orbit.eccentricity == 0.05 and sc.orbit.altitude == 500e3
    assert sc.options.quadrature == 8 and sc.options.gravity is False
    assert sc.initial.pitch == 0.1 and sc.initial.roll_rate == 0.002
    assert sc.orientation == "in-plane"


def test_override_orbit_without_orbit_table_and_size_replacement():
    sc = loads_spacecraft(minimal(), overrides={"orbit.eccentricity": "0.01"})
    assert sc.orbit == OrbitSpec(period=5400.0, eccentricity=0.01, body_radius=R_EARTH)
    sc = loads_spacecraft(minimal(extra="[orbit]\nperiod = 6000\n"), overrides={"orbit.altitude": "7e5"})
    assert sc.orbit.altitude == 7e5 and sc.orbit.period is None


def test_override_mass_replaces_mass_per_length_and_rigid_below():
    text = minimal("""
        [[members]]
        name = "B1"
        type = "beam"
        length = 10
        mass_per_length = 2
        EI_y = 100
        modes = { y = 1 }
        [members.deploy]
        from = 2
        to = 10
        duration = 100
    """)
    sc = loads_spacecraft(text, overrides={"B1.mass": "30", "B1.rigid_below": "1.5"})
    assert sc.members[0].mass_per_length == Distribution((3.0,)) and sc.members[0].rigid_below == 1.5


def test_override_creates_deploy_table():
    text = minimal("""
        [[members]]
        name = "B1"
        type = "rigid"
        length = 10
        mass = 1
    """)
    sc = loads_spacecraft(text, overrides={"B1.deploy.from": "1", "B1.deploy.to": "10",
                                           "B1.deploy.duration": "60"})
    assert sc.members[0].deploy == Profile(1.0, 10.0, 60.0)
    with pytest.raises(ConfigError) as ei:
        loads_spacecraft(text, overrides={"B1.deploy.start": "5"})
    keys = {p.key for p in ei.value.problems}
    assert keys == {"members[0] (B1).deploy.from", "members[0] (B1).deploy.to",
                    "members[0] (B1).deploy.duration"}
    assert "B1.deploy.start" in str(ei.value)  # says where the table came from


def test_central_beam_overrides():
    text = CENTRAL_TOML + textwrap.dedent("""
        [central.beam]
        length = 20.0
        mass_per_length = 2.0
        EI_y = 100.0
        EI_z = 100.0
        modes = { y = 1, z = 1 }
    """)
    sc = loads_spacecraft(text, overrides={"Bc.tip_y": "0.3", "Bc.tip_z": "0.1", "Bc.damping_ratio": "0.02"})
    assert sc.central.beam.initial_tip == (0.3, 0.1) and sc.central.beam.damping_ratio == 0.02
    with pytest.raises(ConfigError, match="no flexible beam"):
        loads_spacecraft(minimal(), overrides={"Bc.tip_y": "0.3"})


def test_override_values_are_validated(tmp_path):
    path = write(tmp_path, GOOD)
    with pytest.raises(ConfigError) as ei:
        load_spacecraft(path, overrides={"B1.deploy.from": "0.5", "orbit.eccentricity": "abc"})
    err = ei.value
    p = find(err, "members[0] (B1).deploy.from")
    assert "rigid minimum" in p.message and "B1.deploy.from" in p.message
    assert "must be a number" in find(err, "orbit.eccentricity").message


def test_unknown_override_name_errors_naming_it(tmp_path):
    path = write(tmp_path, GOOD)
    with pytest.raises(ConfigError) as ei:
        load_spacecraft(path, overrides={"B1.colour": "red", "B9.length": "2", "wobble": "1",
                                         "pitch": "0.1"})
    err = ei.value
    msg = str(err)
    assert len(err.problems) == 3
    for name in ("B1.colour", "B9.length", "wobble"):
        assert f"unknown override name {name!r}" in msg
    assert "no member named 'B9'" in msg
    assert "pitch_rate" in msg and "orbit." in msg and "B1, B2" in msg  # lists what is possible
    assert str(path) in msg


def test_override_names_lists_forms():
    names = config.override_names(["B1"])
    for n in ("pitch", "yaw_rate", "orientation", "orbit.eccentricity", "options.quadrature",
              "B1.deploy.enabled", "B1.tip_y", "B1.rigid_below", "B1.joint.stiffness", "Bc.tip_z"):
        assert n in names


def test_public_api_reexported():
    for n in ("Spacecraft", "CentralBody", "CentralBeam", "Member", "Distribution", "Modes", "Profile",
              "Joint", "Wheel", "Point", "OrbitSpec", "Initial", "Options", "ConfigError", "Problem",
              "load_spacecraft", "loads_spacecraft", "spacecraft_from_dict", "builtin_names",
              "builtin_path"):
        assert hasattr(config, n), n
        assert n in config.__all__


def test_schema_doc_example_loads():
    doc = Path(__file__).parent.parent / "docs" / "spacecraft-toml.md"
    if not doc.exists():
        pytest.skip("docs not present")
    block = re.search(r"## Example\s+```toml\n(.*?)```", doc.read_text(encoding="utf-8"), re.S).group(1)
    sc = loads_spacecraft(block, file="example.toml")
    assert sc.name == "demo" and [m.name for m in sc.members] == ["B1", "B2"]
    assert sc.members[0].mass_per_length == Distribution((0.5,))


def test_deploy_velocity_gives_the_duration():
    from flexfmu.dynamics.deployment import cruise_velocity

    ov = {"B1.deploy.duration": "none", "B1.deploy.velocity": "0.01", "B1.deploy.acceleration": "0.001"}
    d = load_spacecraft("sfu", overrides=ov).member("B1").deploy
    assert d.duration == pytest.approx(6.7 / 0.01 + 0.01 / 0.001, rel=1e-12)      # |dl|/v + v/a
    assert cruise_velocity(d.to_length - d.from_length, d.duration, d.acceleration) == pytest.approx(0.01, rel=1e-9)
    d = load_spacecraft("sfu", overrides={"B1.deploy.duration": "none", "B1.deploy.velocity": "0.02"}).member("B1").deploy
    assert d.duration == pytest.approx(6.7 / 0.02, rel=1e-12) and d.acceleration is None


@pytest.mark.parametrize("ov, words", [
    ({"B1.deploy.velocity": "0.01"}, ["deploy.velocity", "not both"]),
    ({"B1.deploy.duration": "none", "B1.deploy.velocity": "0"}, ["deploy.velocity", "> 0"]),
    ({"B1.deploy.duration": "none", "B1.deploy.velocity": "1", "B1.deploy.acceleration": "0.001"},
     ["deploy.velocity", "cannot be reached"]),
])
def test_deploy_velocity_errors(ov, words):
    with pytest.raises(ConfigError) as ei:
        load_spacecraft("sfu", overrides=ov)
    for w in words:
        assert w in str(ei.value)
