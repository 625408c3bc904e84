"""Catalogue (issue 9 format) of the description inputs issue 14 added: free flight,
a rigid member's width and thickness, and the overrides that reach them.

Each case is a description (a dict shaped like the TOML file) built from a small base, or
a built-in with overrides; the outcome class is either "a clear error naming the key" (one
ConfigError with a problem at that key path whose message holds the fragment) or "legal"
(it builds, and the stated property holds).
"""
from __future__ import annotations

import copy

import pytest

from flexfmu.config import ConfigError, load_spacecraft, spacecraft_from_dict
from flexfmu.dynamics.structure import build

BASE = {"name": "c14", "central": {"mass": 100.0, "inertia": [10.0, 20.0, 30.0, 0.0, 0.0, 0.0]},
        "members": [{"name": "R", "type": "rigid", "length": 2.0, "mass": 4.0, "axis": [0.0, 1.0, 0.0],
                     "normal": [1.0, 0.0, 0.0]}]}
M0 = "members[0] (R)"


def edit(**top):
    """BASE with top-level keys replaced; ``member`` updates the member table."""
    d = copy.deepcopy(BASE)
    d["members"][0].update(top.pop("member", {}))
    d.update(top)
    return d


# (id, description, key of the problem, fragment of its message)
ERRORS = [
    ("free-with-period", edit(orbit={"type": "free", "period": 5400.0}), "orbit.period",
     "does not apply in free flight"),
    ("free-with-altitude", edit(orbit={"type": "free", "altitude": 5e5}), "orbit.altitude",
     "does not apply in free flight"),
    ("free-with-zero-eccentricity", edit(orbit={"type": "free", "eccentricity": 0.0}), "orbit.eccentricity",
     "it would be ignored"),
    ("free-with-body-radius", edit(orbit={"type": "free", "body_radius": 0.0}), "orbit.body_radius",
     "does not apply in free flight"),
    ("orbit-type-typo", edit(orbit={"type": "frée", "period": 5400.0}), "orbit.type", "must be 'kepler'"),
    ("orbit-type-not-a-string", edit(orbit={"type": 1, "period": 5400.0}), "orbit.type", "must be a string"),
    ("orbit-string-not-none", edit(orbit="free"), "orbit", 'or the string "none" (free flight)'),
    ("orbit-number", edit(orbit=5400.0), "orbit", "must be a table"),
    ("thickness-on-a-plate", edit(member={"type": "plate", "width": 1.0, "thickness": 0.1, "EI_z": 100.0,
                                          "modes": {"z": 1}}), f"{M0}.thickness", "applies to rigid members only"),
    ("thickness-on-a-beam", edit(member={"type": "beam", "thickness": 0.1, "EI_z": 100.0, "modes": {"z": 1}}),
     f"{M0}.thickness", "applies to rigid members only"),
    ("width-on-a-beam", edit(member={"type": "beam", "width": 1.0, "EI_z": 100.0, "modes": {"z": 1}}),
     f"{M0}.width", "plates only and to rigid members"),
    ("negative-thickness", edit(member={"thickness": -0.1}), f"{M0}.thickness", "must be >= 0"),
    ("thickness-not-a-number", edit(member={"thickness": "thin"}), f"{M0}.thickness", "must be a number"),
    ("box-and-polar-inertia", edit(member={"width": 1.0, "polar_inertia_per_length": 0.2}),
     f"{M0}.polar_inertia_per_length", "not both"),
]


@pytest.mark.parametrize("case,desc,key,fragment", ERRORS, ids=[c[0] for c in ERRORS])
def test_bad_input_is_a_clear_error(case, desc, key, fragment):
    with pytest.raises(ConfigError) as e:
        spacecraft_from_dict(desc, file="c14.toml")
    hits = [p for p in e.value.problems if p.key == key and fragment in p.message]
    assert hits, str(e.value)
    assert all(p.file == "c14.toml" for p in e.value.problems)


def _free(sc):
    return sc.orbit.free and sc.orbit.to_orbit().state_scalar(10.0)[1] == 0.0


LEGAL = [
    ("orbit-none", lambda: spacecraft_from_dict(edit(orbit="none")), _free),
    ("orbit-type-free", lambda: spacecraft_from_dict(edit(orbit={"type": "free"})), _free),
    ("orbit-type-kepler", lambda: spacecraft_from_dict(edit(orbit={"type": "kepler", "period": 5400.0})),
     lambda sc: not sc.orbit.free and sc.orbit.to_orbit().period == pytest.approx(5400.0)),
    ("rigid-box", lambda: spacecraft_from_dict(edit(member={"width": 1.0, "thickness": 0.2})),
     lambda sc: build(sc).static.m.size == 1 + 4 * 12),        # hub + 12 stations x 4 cross-section points
    ("rigid-plate", lambda: spacecraft_from_dict(edit(member={"width": 1.0})),
     lambda sc: build(sc).static.m.size == 1 + 2 * 12),
    ("override-type-free-drops-the-elements", lambda: load_spacecraft("sfu", overrides={"orbit.type": "free"}),
     _free),
    ("override-on-orbit-none", lambda: spacecraft_from_dict(edit(orbit="none"), overrides={"orbit.type": "free"}),
     _free),
]


@pytest.mark.parametrize("case,make,check", LEGAL, ids=[c[0] for c in LEGAL])
def test_legal_input_builds(case, make, check):
    assert check(make())


def test_override_of_an_element_on_free_flight_is_refused():
    """``orbit = "none"`` with ``--set orbit.period=5400``: the period would be ignored."""
    with pytest.raises(ConfigError) as e:
        spacecraft_from_dict(edit(orbit="none"), overrides={"orbit.period": 5400.0})
    assert any(p.key == "orbit.period" and "does not apply in free flight" in p.message for p in e.value.problems)
