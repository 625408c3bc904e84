"""Catalogue (issue 9): broken spacecraft description files.

Each case starts from a built-in description (src/flexfmu/data/sfu.toml or
pmc.toml), breaks one thing, writes it to a file in tmp_path and loads it.  The
outcome class is "a clear error naming file and key": one ConfigError whose
problems all carry the file, with a problem at the expected key path whose
message holds the expected fragment, and no follow-up noise (the number of
problems is the number expected).  A few pathological-but-legal files must load.
"""
from __future__ import annotations

import copy
import sys
from pathlib import Path

import pytest

import flexfmu
from flexfmu.config import ConfigError, Spacecraft, load_spacecraft
from flexfmu.config.toml_write import dumps

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

DATA = Path(flexfmu.__file__).parent / "data"
_BASES: dict[str, dict] = {}
DELETE = object()


def base(name: str) -> dict:
    if name not in _BASES:
        _BASES[name] = tomllib.loads((DATA / f"{name}.toml").read_text(encoding="utf-8"))
    return copy.deepcopy(_BASES[name])


def edit(*path_value):
    """A mutation setting ``path`` (``members``/``points``/``wheels`` followed by an
    entry's name select that entry) to ``value`` (DELETE removes the key)."""
    *path, value = path_value

    def apply(d: dict) -> None:
        cur = d
        segs = list(path)
        while len(segs) > 1:
            s = segs.pop(0)
            if s in ("members", "points", "wheels") and isinstance(cur.get(s), list):
                name = segs.pop(0)
                cur = next(e for e in cur[s] if e.get("name") == name)
                if not segs:
                    raise AssertionError("path ends at an entry")
                continue
            cur = cur.setdefault(s, {})
        if value is DELETE:
            del cur[segs[0]]
        else:
            cur[segs[0]] = copy.deepcopy(value)
    return apply


def append(section: str, entry: dict):
    def apply(d: dict) -> None:
        d.setdefault(section, []).append(copy.deepcopy(entry))
    return apply


def both(*mutations):
    def apply(d: dict) -> None:
        for m in mutations:
            m(d)
    return apply


NAN, INF = float("nan"), float("inf")
POINT = {"name": "P", "member": "Bc", "position": [0.0, 0.0, 0.0]}
WHEEL = {"name": "W1", "axis": [1.0, 0.0, 0.0], "inertia": 0.1}
CHILD = {"name": "B10", "parent": "B1", "type": "rigid", "length": 1.0, "mass": 1.0}

M0, M1, M2 = "members[0] (B1)", "members[1] (B2)", "members[2] (B3)"

CASES = [
    # --- unknown keys anywhere, with the closest allowed key
    ("unknown-top-level-key", "sfu", edit("colour", "red"), "colour", "unknown key 'colour'"),
    ("unknown-key-central", "sfu", edit("central", "masss", 1.0), "central.masss", "did you mean 'mass'"),
    ("unknown-key-member", "sfu", edit("members", "B1", "lenght", 9.7), f"{M0}.lenght", "did you mean 'length'"),
    ("unknown-key-deploy", "sfu", edit("members", "B1", "deploy", "duraton", 5.0), f"{M0}.deploy.duraton",
     "did you mean 'duration'"),
    ("unknown-key-modes", "sfu", edit("members", "B1", "modes", "zz", 1), f"{M0}.modes.zz", "unknown key 'zz'"),
    ("unknown-key-joint", "pmc", edit("members", "B2", "joint", {"type": "hinge", "stifness": 1.0}),
     f"{M1}.joint.stifness", "did you mean 'stiffness'"),
    ("unknown-key-distribution", "sfu", edit("members", "B1", "EI_z", {"values": [5685.8], "step": 1}),
     f"{M0}.EI_z.step", "allowed keys: values, stations"),
    ("unknown-key-central-beam", "pmc", edit("central", "beam", "EI_x", 1.0), "central.beam.EI_x",
     "unknown key 'EI_x'"),
    ("torsion-on-central-beam", "pmc", edit("central", "beam", "modes", {"y": 1, "z": 1, "torsion": 1}),
     "central.beam.modes.torsion", "allowed keys: y, z"),
    ("unknown-key-orbit", "sfu", edit("orbit", "periode", 5400.0), "orbit.periode", "did you mean 'period'"),
    ("unknown-key-initial", "sfu", edit("initial", "pitch_rat", 0.1), "initial.pitch_rat",
     "did you mean 'pitch_rate'"),
    ("unknown-key-options", "sfu", edit("options", "gravty", True), "options.gravty", "did you mean 'gravity'"),
    ("unknown-key-wheel", "sfu", append("wheels", dict(WHEEL, speeed=1.0)), "wheels[0] (W1).speeed",
     "did you mean 'speed'"),
    ("unknown-key-point", "sfu", append("points", dict(POINT, positon=[0, 0, 0])), "points[0] (P).positon",
     "did you mean 'position'"),
    # --- orbits through the central body
    ("orbit-a-1000-m", "sfu", edit("orbit", {"a": 1000.0}), "orbit.a",
     "perigee radius a (1 - e) = 1000 m"),
    ("orbit-period-1000-s", "sfu", edit("orbit", {"period": 1000.0}), "orbit.period",
     "not above the central body's radius 6378137 m"),
    ("orbit-eccentric-perigee-inside", "sfu", edit("orbit", {"period": 5400.0, "eccentricity": 0.1}),
     "orbit.period", "= 5.9873e+06 m"),
    ("orbit-altitude-negative", "sfu", edit("orbit", {"altitude": -50e3}), "orbit.altitude", "must be > 0"),
    ("orbit-custom-body-radius", "sfu", edit("orbit", {"altitude": 300e3, "body_radius": 7e6}), "orbit.altitude",
     "central body's radius 7000000 m"),
    ("orbit-body-radius-negative", "sfu", edit("orbit", "body_radius", -1.0), "orbit.body_radius", ">= 0"),
    ("orbit-eccentricity-one", "sfu", edit("orbit", "eccentricity", 1.0), "orbit.eccentricity", "0 <= e < 1"),
    # --- beyond the small-deflection range
    ("tip-50-m-on-3-m-plate", "sfu", edit("members", "B1", "initial_tip", [0.0, 50.0]), f"{M0}.initial_tip",
     "|tip| <= 0.1 x initial length deploy.from = 0.3 m"),
    ("tip-along-direction-without-modes", "sfu", edit("members", "B1", "initial_tip", [0.1, 0.0]),
     f"{M0}.initial_tip", "there are no y modes"),
    ("initial-modes-beyond-bound", "sfu", edit("members", "B1", "initial_modes", [0.5]), f"{M0}.initial_modes",
     "exceeds the small-deflection bound"),
    ("initial-modes-sum-beyond-bound", "sfu",
     both(edit("members", "B1", "modes", {"z": 2}), edit("members", "B1", "initial_modes", [0.2, -0.2])),
     f"{M0}.initial_modes", "sum of |z modes|"),
    ("initial-tip-and-modes", "sfu",
     both(edit("members", "B1", "initial_modes", [0.01]), edit("members", "B1", "initial_tip", [0.0, 0.01])),
     f"{M0}.initial_tip", "not both"),
    ("central-beam-tip-beyond-bound", "pmc", edit("central", "beam", "initial_tip", [10.0, 0.0]),
     "central.beam.initial_tip", "0.1 x half-length = 5.75 m"),
    ("initial-twist-beyond-bound", "pmc",
     both(edit("members", "B2", "modes", {"z": 1, "torsion": 1}), edit("members", "B2", "GJ", 1e4),
          edit("members", "B2", "initial_modes", [0.0, 0.5])),
     f"{M1}.initial_modes", "small-rotation bound 0.1 rad"),
    ("hinge-angle-beyond-bound", "pmc", edit("members", "B2", "joint", {"type": "hinge", "initial": 0.5}),
     f"{M1}.joint.initial", "small-rotation bound 0.1 rad"),
    ("rigid-member-with-tip", "pmc",
     both(edit("members", "B2", "type", "rigid"), edit("members", "B2", "modes", DELETE),
          edit("members", "B2", "EI_z", DELETE), edit("members", "B2", "width", DELETE),
          edit("members", "B2", "initial_tip", [0.0, 0.1])),
     f"{M1}.initial_tip", "no elastic deflection"),
    # --- non-finite numbers
    ("length-nan", "sfu", edit("members", "B1", "length", NAN), f"{M0}.length", "finite"),
    ("inertia-inf", "sfu", edit("central", "inertia", [INF, 4410.0, 5764.0, 0.0, 0.0, 0.0]), "central.inertia",
     "6 finite numbers"),
    ("position-nan", "sfu", edit("members", "B1", "position", [0.0, NAN, 0.0]), f"{M0}.position",
     "3 finite numbers"),
    ("pitch-minus-inf", "sfu", edit("initial", "pitch", -INF), "initial.pitch", "finite"),
    ("initial-tip-nan", "sfu", edit("members", "B1", "initial_tip", [0.0, NAN]), f"{M0}.initial_tip", "finite"),
    ("deploy-duration-inf", "sfu", edit("members", "B1", "deploy", "duration", INF), f"{M0}.deploy.duration",
     "finite"),
    ("EI-nan", "sfu", edit("members", "B1", "EI_z", NAN), f"{M0}.EI_z", "finite"),
    ("orbit-period-inf", "sfu", edit("orbit", "period", INF), "orbit.period", "finite"),
    # --- negative or zero masses, lengths, stiffness
    ("central-mass-negative", "sfu", edit("central", "mass", -1.0), "central.mass", "must be > 0"),
    ("member-mass-negative", "sfu", edit("members", "B1", "mass", -57.0), f"{M0}.mass", "must be >= 0"),
    ("member-length-negative", "pmc", edit("members", "B1", "length", -26.7), f"{M0}.length", "must be > 0"),
    ("EI-negative", "sfu", edit("members", "B1", "EI_z", -5685.8), f"{M0}.EI_z", "must be >= 0"),
    ("EI-zero-with-modes", "sfu", edit("members", "B1", "EI_z", 0.0), f"{M0}.EI_z",
     "must be > 0 for a flexible direction"),
    ("flexible-member-without-mass", "pmc", edit("members", "B1", "mass", 0.0), f"{M0}.mass",
     "needs mass"),
    ("flexible-member-zero-mass-per-length", "pmc",
     both(edit("members", "B1", "mass", DELETE), edit("members", "B1", "mass_per_length", 0.0)),
     f"{M0}.mass_per_length", "its modal mass matrix would be singular"),
    ("duplicate-point-name-and-a-bad-member", "sfu",
     both(append("points", POINT), append("points", POINT), edit("members", "B1", "length", -1.0)),
     "points[1] (P).name", "duplicate point name 'P'", 3),
    ("hinge-stiffness-negative", "pmc", edit("members", "B2", "joint", {"type": "hinge", "stiffness": -1.0}),
     f"{M1}.joint.stiffness", ">= 0"),
    ("wheel-inertia-zero", "sfu", append("wheels", dict(WHEEL, inertia=0.0)), "wheels[0] (W1).inertia", "> 0"),
    ("central-inertia-not-psd", "sfu", edit("central", "inertia", [-7524.0, 4410.0, 5764.0, 0.0, 0.0, 0.0]),
     "central.inertia", "positive semi-definite"),
    ("plate-width-negative", "sfu", edit("members", "B1", "width", -2.4), f"{M0}.width", ">= 0"),
    # --- deployment lengths
    ("deploy-to-beyond-material", "sfu", edit("members", "B1", "deploy", "to", 12.0), f"{M0}.deploy.to",
     "at most 9.7 m can deploy"),
    ("deploy-from-beyond-material", "sfu", edit("members", "B1", "deploy", "from", 10.0), f"{M0}.deploy.from",
     "at most 9.7 m can deploy"),
    ("deploy-from-below-rigid-minimum", "sfu", edit("members", "B1", "deploy", "from", 2.0), f"{M0}.deploy.from",
     "below the rigid minimum rigid_below = 3.0 m"),
    ("deploy-acceleration-infeasible", "sfu", edit("members", "B1", "deploy", "acceleration", 1e-6),
     f"{M0}.deploy.acceleration", "cannot change the length by 6.7 m"),
    ("deploying-member-on-a-hinge", "sfu", edit("members", "B1", "joint", {"type": "hinge"}), f"{M0}.deploy",
     "must be fixed"),
    ("deploying-member-carries-a-member", "sfu", append("members", CHILD), f"{M0}.deploy",
     "cannot carry members"),
    ("rigid-below-beyond-length", "pmc", edit("members", "B1", "rigid_below", 30.0), f"{M0}.rigid_below",
     "exceeds the member's full length 26.7 m"),
    # --- values that would be ignored
    ("width-on-a-beam", "pmc", edit("members", "B1", "width", 1.0), f"{M0}.width", "plates only"),
    ("torsion-without-rotary-inertia", "pmc",
     both(edit("members", "B1", "modes", {"y": 1, "z": 1, "torsion": 1}), edit("members", "B1", "GJ", 1e5)),
     f"{M0}.modes.torsion", "no inertia"),
    ("stiffness-on-a-fixed-joint", "pmc", edit("members", "B2", "joint", {"stiffness": 5.0}),
     f"{M1}.joint.stiffness", "this joint is fixed"),
    ("axis-on-a-fixed-joint", "pmc", edit("members", "B2", "joint", {"axis": [1.0, 0.0, 0.0]}),
     f"{M1}.joint.axis", "this joint is fixed"),
    # --- the tree
    ("duplicate-member-name", "pmc", edit("members", "B3", "name", "B2"), f"{M2.replace('B3', 'B2')}.name",
     "duplicate member name 'B2'"),
    ("parent-does-not-exist", "pmc", edit("members", "B2", "parent", "B42"), f"{M1}.parent",
     "parent 'B42' of 'B2' does not exist"),
    ("member-is-its-own-parent", "pmc", edit("members", "B2", "parent", "B2"), f"{M1}.parent", "cycle"),
    ("cycle-of-parents", "pmc", both(edit("members", "B2", "parent", "B3"), edit("members", "B3", "parent", "B2")),
     f"{M1}.parent", "cycle", 2),
    ("deploying-member-on-a-deploying-member", "sfu", edit("members", "B2", "parent", "B1"),
     f"{M1}.deploy", "only members on the central body may deploy", 2),
    ("child-off-its-parent", "pmc", append("members", dict(CHILD, position=[40.0, 0.0, 0.0])),
     "members[9] (B10).position", "off member 'B1' (0 <= x <= its length 26.7 m)"),
    ("member-off-the-central-beam", "pmc", edit("members", "B2", "position", [70.0, 0.0, 0.0]),
     f"{M1}.position", "off the central beam (|x| <= length / 2 = 57.5 m)"),
    ("point-on-unknown-member", "sfu", append("points", dict(POINT, member="B7")), "points[0] (P).member",
     "member 'B7' does not exist"),
    ("point-on-a-deploying-member", "sfu", append("points", dict(POINT, member="B1")), "points[0] (P).member",
     "points on a deploying member are not supported"),
    ("point-off-its-member", "pmc", append("points", dict(POINT, member="B1", position=[30.0, 0.0, 0.0])),
     "points[2] (P).position", "off member 'B1'"),
    ("duplicate-point-name", "sfu", both(append("points", POINT), append("points", POINT)), "points[1] (P).name",
     "duplicate point name 'P'", 2),
    ("duplicate-wheel-name", "sfu", both(append("wheels", WHEEL), append("wheels", WHEEL)), "wheels[0] (W1).name",
     "duplicate wheel name 'W1'", 2),
    # --- types and ranges
    ("modes-13", "sfu", edit("members", "B1", "modes", {"z": 13}), f"{M0}.modes.z", "integer 0..12"),
    ("quadrature-3", "sfu", edit("options", "quadrature", 3), "options.quadrature", "integer 4..64"),
    ("damping-ratio-one", "sfu", edit("members", "B1", "damping_ratio", 1.0), f"{M0}.damping_ratio", "[0, 1)"),
    ("boolean-for-a-number", "sfu", edit("members", "B1", "length", True), f"{M0}.length",
     "must be a number, got boolean true"),
    ("string-for-a-boolean", "sfu", edit("options", "gravity", "yes"), "options.gravity",
     "must be true or false, got string 'yes'"),
    ("number-for-a-string", "sfu", edit("members", "B1", "type", 3), f"{M0}.type", "must be a string"),
    ("unknown-member-type", "sfu", edit("members", "B1", "type", "shell"), f"{M0}.type", "must be one of"),
    ("missing-central-mass", "sfu", edit("central", "mass", DELETE), "central.mass", "missing required value"),
    ("axis-not-perpendicular", "sfu", edit("members", "B1", "normal", [0.0, 1.0, 0.0]), f"{M0}.normal",
     "perpendicular"),
]


def _param(case):
    cid, name, mutate, key, fragment, *count = case
    return pytest.param(name, mutate, key, fragment, count[0] if count else 1, id=cid)


@pytest.mark.parametrize("name, mutate, key, fragment, count", [_param(c) for c in CASES])
def test_broken_file_is_a_clear_error(tmp_path, name, mutate, key, fragment, count):
    raw = base(name)
    mutate(raw)
    path = tmp_path / f"{name}-broken.toml"
    path.write_text(dumps(raw), encoding="utf-8")
    with pytest.raises(ConfigError) as ei:
        load_spacecraft(path)
    err = ei.value
    assert all(p.file == str(path) for p in err.problems), str(err)
    hits = [p for p in err.problems if p.key == key]
    assert hits, f"no problem at {key!r}:\n{err}"
    assert fragment in hits[0].message, str(err)
    assert f"{path}: {key}: " in str(err)
    assert len(err.problems) == count, str(err)


TEXT_CASES = [
    ("toml-syntax-error", 'name = "x"\n[central]\nmass = \n', "line 3", "TOML syntax error"),
    ("members-as-a-table", '[central]\nmass = 1.0\ninertia = [1, 1, 1, 0, 0, 0]\n[members]\nname = "B1"\n',
     "members", "must be an array of tables ([[members]])"),
    ("dotted-key-typo", '[central]\nmass = 1.0\ninertia = [1, 1, 1, 0, 0, 0]\norbit.period = 5400\n',
     "central.orbit", "unknown key 'orbit'"),
]


@pytest.mark.parametrize("text, key, fragment", [pytest.param(*c[1:], id=c[0]) for c in TEXT_CASES])
def test_broken_text_is_a_clear_error(tmp_path, text, key, fragment):
    path = tmp_path / "broken.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as ei:
        load_spacecraft(path)
    (p,) = [p for p in ei.value.problems if p.key == key]
    assert fragment in p.message and p.file == str(path)


LEGAL = [
    ("tip-exactly-at-the-bound", "sfu", edit("members", "B1", "initial_tip", [0.0, 0.3])),
    ("perigee-just-above-the-earth", "sfu", edit("orbit", {"a": 6378137.0 / 0.9 + 1.0, "eccentricity": 0.1})),
    ("short-orbit-without-surface", "sfu", edit("orbit", {"period": 600.0, "body_radius": 0.0})),
    ("hinge-at-the-rotation-bound", "pmc", edit("members", "B2", "joint", {"type": "hinge", "initial": -0.1})),
    ("twelve-modes", "sfu", edit("members", "B1", "modes", {"z": 12})),
    ("point-at-a-member-tip", "pmc", append("points", dict(POINT, member="B1", position=[26.7, 0.0, 0.0]))),
]


@pytest.mark.parametrize("name, mutate", [pytest.param(*c[1:], id=c[0]) for c in LEGAL])
def test_pathological_but_legal_file_loads(tmp_path, name, mutate):
    raw = base(name)
    mutate(raw)
    path = tmp_path / f"{name}-legal.toml"
    path.write_text(dumps(raw), encoding="utf-8")
    sc = load_spacecraft(path)
    assert isinstance(sc, Spacecraft) and sc.name == name
