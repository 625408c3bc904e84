"""Catalogue (issue 9): bad ``--set NAME=VALUE`` overrides.

Overrides reach flexfmu.config.load_spacecraft as strings typed on a command
line (the CLI's --set, parsed by parse_value) or as Python values (FMU
parameters, scenario variants).  The outcome class is "a clear error naming the
override": one ConfigError whose problem either is keyed ``override NAME=VALUE``
(a bad name, an empty name or value, a name given twice) or sits at the key path
the override set, with ``(set by override NAME=VALUE)`` in its message; every
problem carries the description's file.  The last table runs the CLI itself.
"""
from __future__ import annotations

import pytest

from flexfmu.cli import main
from flexfmu.config import ConfigError, Spacecraft, builtin_path, load_spacecraft

M0 = "members[0] (B1)"

# (id, spacecraft, overrides, key of the problem, fragment of its message)
CASES = [
    # --- a value of the wrong type
    ("boolean-for-a-number", "sfu", {"pitch": "true"}, "initial.pitch",
     "must be a number, got boolean true (set by override pitch=true)"),
    ("python-boolean-for-a-number", "sfu", {"pitch": True}, "initial.pitch",
     "got boolean true (set by override pitch=True)"),
    ("string-for-a-number", "sfu", {"pitch": "abc"}, "initial.pitch", "must be a number, got string 'abc'"),
    ("number-for-a-boolean", "sfu", {"options.gravity": "1"}, "options.gravity",
     "must be true or false, got number 1"),
    ("string-for-a-boolean", "sfu", {"B1.deploy.enabled": "yes"}, f"{M0}.deploy.enabled",
     "must be true or false, got string 'yes'"),
    ("float-for-an-integer", "sfu", {"B1.modes.z": "12.0"}, f"{M0}.modes.z", "must be an integer, got number 12.0"),
    ("boolean-for-an-integer", "sfu", {"options.quadrature": "true"}, "options.quadrature",
     "must be an integer, got boolean true"),
    ("number-for-a-string", "sfu", {"orientation": "5"}, "orientation", "must be a string, got number 5"),
    ("unknown-orientation", "sfu", {"orientation": "sideways"}, "orientation", "must be one of"),
    ("comma-list-for-a-vector", "sfu", {"B1.axis": "0,1,0"}, f"{M0}.axis", "3 finite numbers"),
    ("vector-for-a-number", "sfu", {"B1.length": "[9.7]"}, f"{M0}.length", "must be a number, got array"),
    # --- unknown names, with the closest known names
    ("misspelt-name", "sfu", {"pich": "0.1"}, "override pich=0.1", "did you mean 'pitch'"),
    ("wrong-case", "sfu", {"Pitch": "0.1"}, "override Pitch=0.1", "did you mean 'pitch'"),
    ("unknown-member", "sfu", {"B3.length": "2"}, "override B3.length=2", "no member named 'B3'"),
    ("unknown-member-suggests", "sfu", {"B3.length": "2"}, "override B3.length=2", "'B2.length' or 'B1.length'"),
    ("table-without-key", "sfu", {"B1.modes": "3"}, "override B1.modes=3", "did you mean 'B1.modes.z'"),
    ("misspelt-deploy-key", "sfu", {"B1.deploy.duraton": "5"}, "override B1.deploy.duraton=5",
     "did you mean 'B1.deploy.duration'"),
    ("misspelt-orbit-key", "sfu", {"orbit.periode": "5000"}, "override orbit.periode=5000",
     "did you mean 'orbit.period'"),
    ("misspelt-central-key", "pmc", {"Bc.tip": "0.01"}, "override Bc.tip=0.01", "'Bc.tip_z' or 'Bc.tip_y'"),
    ("central-beam-missing", "sfu", {"Bc.tip_y": "0.01"}, "override Bc.tip_y=0.01", "no flexible beam"),
    ("name-is-not-a-string", "sfu", {1: "2"}, "override 1=2", "an override name must be a string"),
    # --- empty name or value, given twice
    ("empty-name", "sfu", {"": "1"}, "override =1", "empty name (expected NAME=VALUE)"),
    ("blank-name", "sfu", {"  ": "1"}, "override   =1", "empty name"),
    ("empty-value", "sfu", {"pitch": ""}, "override pitch=", "empty value for 'pitch'"),
    ("blank-value", "sfu", {"pitch": "  "}, "override pitch=  ", "give a value, or none"),
    ("given-twice", "sfu", [("pitch", "0.1"), ("pitch", "0.2")], "override pitch=0.2",
     "'pitch' is given twice (also pitch=0.1)"),
    ("not-a-pair", "sfu", [("pitch",)], "override", "must be a (name, value) pair"),
    # --- non-finite values
    ("inf", "sfu", {"pitch": "inf"}, "initial.pitch", "must be a finite number, got inf"),
    ("nan", "sfu", {"roll_rate": "nan"}, "initial.roll_rate", "must be a finite number, got nan"),
    ("minus-inf", "sfu", {"B1.EI_z": "-inf"}, f"{M0}.EI_z", "finite"),
    ("python-nan", "sfu", {"orbit.eccentricity": float("nan")}, "orbit.eccentricity", "finite"),
    ("nan-in-a-vector", "sfu", {"B1.position": "[0, nan, 0]"}, f"{M0}.position", "3 finite numbers"),
    # --- out of the domain, reported at the key with the override
    ("orbit-inside-the-earth", "sfu", {"orbit.a": "1000"}, "orbit.a",
     "not above the central body's radius 6378137 m: the orbit passes through the body"),
    ("orbit-inside-names-the-override", "sfu", {"orbit.a": "1000"}, "orbit.a", "(set by override orbit.a=1000)"),
    ("tip-beyond-small-deflections", "sfu", {"B1.tip_z": "50"}, f"{M0}.initial_tip", "0.3 m"),
    ("tip-without-modes", "sfu", {"B1.tip_y": "0.1"}, f"{M0}.initial_tip", "no y modes"),
    ("deploy-beyond-material", "sfu", {"B1.deploy.to": "12"}, f"{M0}.deploy.to",
     "12.0 m exceeds the member's full length 10.15 m less the 0.45 m of it in the channel from stowage to position (at most 9.7 m can deploy) (set by override B1.deploy.to=12)"),
    ("required-key-removed", "sfu", {"B1.length": "none"}, f"{M0}.length",
     "missing required value (set by override B1.length=none)"),
    ("negative-mass", "sfu", {"B1.mass": "-1"}, f"{M0}.mass", "must be >= 0"),
    ("axis-along-the-normal", "sfu", {"B1.axis": "[0, 0, 1]"}, f"{M0}.normal", "perpendicular"),
    ("modes-beyond-twelve", "sfu", {"B1.modes.z": "13"}, f"{M0}.modes.z", "integer 0..12"),
    ("hinge-angle-beyond-bound", "pmc", {"B2.joint.type": "hinge", "B2.joint.initial": "0.3"},
     "members[1] (B2).joint.initial", "small-rotation bound 0.1 rad"),
    ("stiffness-on-a-fixed-joint", "pmc", {"B2.joint.stiffness": "5"}, "members[1] (B2).joint.stiffness",
     "this joint is fixed"),
]


def _param(case):
    cid, name, overrides, key, fragment = case
    return pytest.param(name, overrides, key, fragment, id=cid)


@pytest.mark.parametrize("name, overrides, key, fragment", [_param(c) for c in CASES])
def test_bad_override_is_a_clear_error(name, overrides, key, fragment):
    with pytest.raises(ConfigError) as ei:
        load_spacecraft(name, overrides=overrides)
    err = ei.value
    path = str(builtin_path(name))
    assert all(p.file == path for p in err.problems), str(err)
    hits = [p for p in err.problems if p.key == key]
    assert hits, f"no problem at {key!r}:\n{err}"
    assert fragment in hits[0].message, str(err)
    assert len(err.problems) == 1, str(err)


LEGAL = [
    ("small-pitch", "sfu", {"pitch": "0.01"}, lambda sc: sc.initial.pitch == 0.01),
    ("none-restores-the-default", "sfu", {"B1.deploy.acceleration": "none"},
     lambda sc: sc.member("B1").deploy.acceleration is None),
    ("twelve-modes", "sfu", {"B1.modes.z": "12"}, lambda sc: sc.member("B1").modes.z == 12),
    ("tip-at-the-bound", "sfu", {"B1.tip_z": "0.3"}, lambda sc: sc.member("B1").initial_tip == (0.0, 0.3)),
    ("surface-check-off", "sfu", {"orbit.period": "600", "orbit.body_radius": "0"},
     lambda sc: sc.orbit.period == 600.0 and sc.orbit.body_radius == 0.0),
    ("spaces-around-the-name", "sfu", {" pitch ": "0.02"}, lambda sc: sc.initial.pitch == 0.02),
]


@pytest.mark.parametrize("name, overrides, check", [pytest.param(*c[1:], id=c[0]) for c in LEGAL])
def test_legal_override_applies(name, overrides, check):
    sc = load_spacecraft(name, overrides=overrides)
    assert isinstance(sc, Spacecraft) and check(sc)


# the command line: exit code 2 and the message on stderr, no traceback
CLI = [
    ("no-equals-sign", ["pitch"], "--set 'pitch': expected NAME=VALUE"),
    ("empty-name", ["=5"], "override =5: empty name"),
    ("empty-value", ["pitch="], "override pitch=: empty value"),
    ("misspelt-name", ["pich=0.1"], "did you mean 'pitch'"),
    ("boolean-for-a-number", ["pitch=true"], "initial.pitch: must be a number, got boolean true"),
    ("number-for-a-boolean", ["options.stiffening=0"], "options.stiffening: must be true or false, got number 0"),
    ("non-finite", ["B1.deploy.duration=inf"], "deploy.duration: must be a finite number, got inf"),
    ("negative-altitude", ["orbit.altitude=-6000e3"], "orbit.altitude: must be > 0"),
    ("orbit-inside-the-earth", ["orbit.a=1000"], "orbit.a: the perigee radius a (1 - e) = 1000 m"),
]


@pytest.mark.parametrize("sets, fragment", [pytest.param(*c[1:], id=c[0]) for c in CLI])
def test_cli_set_error(capsys, sets, fragment):
    argv = ["describe", "sfu"]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err
