"""Catalogue (issue 9 format) of keys a member without elastic coordinates (type = "rigid")
would ignore (issue 14: nothing accepted and ignored): each is a clear error naming the file
and key; the same member without them, and a flexible member with them, are legal."""
from __future__ import annotations

import copy

import pytest

from flexfmu.config import ConfigError, spacecraft_from_dict
from flexfmu.dynamics.structure import build

BASE = {"name": "rgd", "central": {"mass": 500.0, "inertia": [300.0, 250.0, 280.0, 0.0, 0.0, 0.0]},
        "members": [{"name": "R", "type": "rigid", "length": 4.0, "mass": 20.0, "position": [0.0, 1.0, 0.0],
                     "axis": [0.0, 1.0, 0.0], "width": 1.0}]}
M0 = "members[0] (R)"
WHY = "applies to flexible members only"


def edit(**member):
    d = copy.deepcopy(BASE)
    d["members"][0].update(member)
    return d


ERRORS = [
    ("EI_y", edit(EI_y=1e3), "EI_y", WHY),
    ("EI_z", edit(EI_z=1e3), "EI_z", WHY),
    ("GJ", edit(GJ=5e2), "GJ", WHY),
    ("EA", edit(EA=1e6), "EA", WHY),
    ("damping", edit(damping_ratio=0.01), "damping_ratio", WHY),
    ("rigid_below", edit(rigid_below=1.0), "rigid_below", "rigid at every length"),
    ("fe-shapes", edit(shape_functions="fe"), "shape_functions", WHY),
]


@pytest.mark.parametrize("case,desc,key,fragment", ERRORS, ids=[c[0] for c in ERRORS])
def test_a_rigid_member_refuses_what_it_would_ignore(case, desc, key, fragment):
    with pytest.raises(ConfigError) as e:
        spacecraft_from_dict(desc, file="rgd.toml")
    hits = [p for p in e.value.problems if p.key == f"{M0}.{key}" and fragment in p.message]
    assert hits, str(e.value)
    assert "rgd.toml" in str(e.value)


def test_all_of_them_at_once_are_all_reported():
    desc = edit(EI_y=1e3, EI_z=1e3, GJ=5e2, EA=1e6, damping_ratio=0.01, rigid_below=1.0)
    with pytest.raises(ConfigError) as e:
        spacecraft_from_dict(desc, file="rgd.toml")
    keys = {p.key for p in e.value.problems}
    assert {f"{M0}.{k}" for k in ("EI_y", "EI_z", "GJ", "EA", "damping_ratio", "rigid_below")} <= keys


@pytest.mark.parametrize("case,desc", [
    ("rigid-plain", edit()),
    ("zero-damping-is-the-default", edit(damping_ratio=0.0)),
    ("flexible-with-them", edit(type="plate", EI_z=1e3, damping_ratio=0.01, modes={"z": 1}, mass=20.0)),
], ids=lambda v: v if isinstance(v, str) else "")
def test_legal(case, desc):
    model = build(spacecraft_from_dict(desc, file="rgd.toml"))
    n = 1 if desc["members"][0]["type"] == "plate" else 0
    assert model.layout.n == n
