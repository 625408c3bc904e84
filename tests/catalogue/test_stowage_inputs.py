"""Catalogue (issue 9 format) of a deploying member's ``stowage`` (issue 14): the point on
the parent where the stowed stack sits, and the channel from there to the root.

Each case is a description (a dict shaped like the TOML file) built from a small base, or
the built-in ``sfu`` with overrides; the outcome class is either "a clear error naming the
file and key" (a ConfigError with a problem at that key path whose message holds the
fragment) or "legal" (it builds, and the stated property holds).
"""
from __future__ import annotations

import copy
import math

import pytest

from flexfmu.config import ConfigError, load_spacecraft, spacecraft_from_dict
from flexfmu.dynamics.structure import build

BASE = {"name": "cst", "central": {"mass": 600.0, "inertia": [300.0, 250.0, 280.0, 0.0, 0.0, 0.0]},
        "members": [{"name": "D", "type": "plate", "length": 9.0, "mass_per_length": 2.0, "position": [0.0, 1.0, 0.0],
                     "stowage": [0.0, -0.5, 0.0], "axis": [0.0, 1.0, 0.0], "normal": [0.0, 0.0, 1.0], "width": 1.0,
                     "EI_z": 2e3, "modes": {"z": 1}, "rigid_below": 1.0,
                     "deploy": {"from": 3.0, "to": 7.5, "duration": 200.0}}]}
M0 = "members[0] (D)"


def edit(member=None, deploy=None, drop=()):
    """BASE with the member's keys updated (``drop``: removed) and its deploy table updated."""
    d = copy.deepcopy(BASE)
    m = d["members"][0]
    m.update(member or {})
    m["deploy"].update(deploy or {})
    for k in drop:
        m.pop(k)
    return d


# (id, description, key of the problem, fragment of its message)
ERRORS = [
    ("on-a-fixed-member", edit(drop=("deploy", "rigid_below")), f"{M0}.stowage",
     "applies to deploying members only"),
    ("not-a-vector", edit(member={"stowage": 0.5}), f"{M0}.stowage", "3 finite numbers"),
    ("two-numbers", edit(member={"stowage": [0.0, 0.5]}), f"{M0}.stowage", "3 finite numbers"),
    ("not-finite", edit(member={"stowage": [0.0, float("nan"), 0.0]}), f"{M0}.stowage", "finite"),
    ("strings", edit(member={"stowage": ["0", "1", "2"]}), f"{M0}.stowage", "3 finite numbers"),
    # d = 1.5 m: at most 9 - 1.5 = 7.5 m can deploy
    ("to-beyond-L-minus-d", edit(deploy={"to": 7.6}), f"{M0}.deploy.to", "less the 1.5 m of it in the channel"),
    ("from-beyond-L-minus-d", edit(deploy={"from": 8.0, "to": 3.0}), f"{M0}.deploy.from",
     "at most 7.5 m can deploy"),
    ("channel-longer-than-the-member", edit(member={"stowage": [0.0, -9.0, 0.0]}), f"{M0}.stowage",
     "not less than the member's full length"),
]


@pytest.mark.parametrize("case,desc,key,fragment", ERRORS, ids=[c[0] for c in ERRORS])
def test_bad_input_is_a_clear_error(case, desc, key, fragment):
    with pytest.raises(ConfigError) as e:
        spacecraft_from_dict(desc, file="cst.toml")
    hits = [p for p in e.value.problems if p.key == key and fragment in p.message]
    assert hits, str(e.value)
    assert all(p.file == "cst.toml" for p in e.value.problems)


def test_bad_override_names_the_override_key():
    """``--set B1.stowage=...`` on the built-in sfu: a stowage so far from the root that 9.7 m
    no longer fits is refused at B1's deploy.to."""
    with pytest.raises(ConfigError) as e:
        load_spacecraft("sfu", overrides={"B1.stowage": "[0.0, 0.0, 0.0]"})
    assert any(p.key.endswith("(B1).deploy.to") and "in the channel" in p.message for p in e.value.problems), \
        str(e.value)


def _channel(sc, i=0):
    return build(sc).deploying[i].channel_length


LEGAL = [
    ("default-is-the-root", lambda: spacecraft_from_dict(edit(drop=("stowage",), deploy={"to": 9.0})),
     lambda sc: _channel(sc) == 0.0),
    ("at-the-root-explicitly", lambda: spacecraft_from_dict(edit(member={"stowage": [0.0, 1.0, 0.0]},
                                                                 deploy={"to": 9.0})),
     lambda sc: _channel(sc) == 0.0),
    ("exactly-L-minus-d", lambda: spacecraft_from_dict(edit()), lambda sc: _channel(sc) == pytest.approx(1.5)),
    ("oblique-channel", lambda: spacecraft_from_dict(edit(member={"stowage": [0.3, 0.6, 0.4]})),
     lambda sc: _channel(sc) == pytest.approx(math.sqrt(0.09 + 0.16 + 0.16))),
    ("override-none-is-the-default", lambda: load_spacecraft("sfu", overrides={"B1.stowage": "none"}),
     lambda sc: sc.member("B1").stowage is None and _channel(sc) == 0.0),
    ("sfu-override", lambda: load_spacecraft("sfu", overrides={"B2.stowage": "[0.0, -2.2, 0.0]"}),
     lambda sc: _channel(sc, 1) == pytest.approx(abs(sc.member("B2").position[1] + 2.2))),
]


@pytest.mark.parametrize("case,make,holds", LEGAL, ids=[c[0] for c in LEGAL])
def test_legal_input(case, make, holds):
    assert holds(make())
