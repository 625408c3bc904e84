"""Catalogue (issue 9): the thermal lag derived from the wall's capacity (issue 14, eq. H1):
``density`` and ``specific_heat`` with the tube's physical properties give tau = rho c h / G.

Outcome classes: "a clear error naming file and key" (one problem at the key, with the fragment)
and "legal" (the model's state gains the three lagged-curvature states).
"""
from __future__ import annotations

import math

import pytest

from flexfmu.config import ConfigError, load_spacecraft
from flexfmu.config.toml_write import dumps
from flexfmu.dynamics.structure import build

BASE = {
    "name": "capcat",
    "central": {"mass": 200.0, "inertia": [100.0, 120.0, 140.0, 0.0, 0.0, 0.0]},
    "members": [
        {"name": "B", "parent": "Bc", "type": "beam", "length": 6.0, "mass_per_length": 1.0,
         "position": [0.5, 0.0, 0.0], "axis": [1.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0], "EI_y": 2000.0,
         "modes": {"y": 1}},
    ],
}
TUBE = {"kind": "thermal", "member": "B", "absorptivity": 0.5, "radius": 0.0127, "thickness": 5.08e-5,
        "conductivity": 16.6, "emissivity": 0.13, "temperature": 300.0, "expansion": 1.6e-5}
CAP = {"density": 7800.0, "specific_heat": 500.0}

BAD = [
    ("density-alone", {**TUBE, "density": 7800.0}, "environment[0].density", "needs 'specific_heat' too"),
    ("specific-heat-alone", {**TUBE, "specific_heat": 500.0}, "environment[0].specific_heat", "needs 'density' too"),
    ("density-zero", {**TUBE, **CAP, "density": 0.0}, "environment[0].density", "must be > 0 kg/m^3"),
    ("specific-heat-nan", {**TUBE, **CAP, "specific_heat": math.nan}, "environment[0].specific_heat",
     "must be a finite number"),
    ("specific-heat-text", {**TUBE, **CAP, "specific_heat": "steel"}, "environment[0].specific_heat",
     "must be a finite number"),
    ("with-lag", {**TUBE, **CAP, "lag": 20.0}, "environment[0].density", "not used with 'lag'"),
    ("with-curvature", {"kind": "thermal", "member": "B", "curvature": 1e-4, **CAP}, "environment[0].density",
     "needs the tube's physical properties"),
]


def _write(tmp_path, entry):
    p = tmp_path / "capcat.toml"
    p.write_text(dumps({**BASE, "environment": [entry]}), encoding="utf-8")
    return p


@pytest.mark.parametrize("entry,key,fragment", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_capacity_key_is_named(tmp_path, entry, key, fragment):
    p = _write(tmp_path, entry)
    with pytest.raises(ConfigError) as err:
        load_spacecraft(p)
    probs = err.value.problems
    assert all(q.file == str(p) for q in probs), [str(q) for q in probs]
    assert len(probs) == 1, [str(q) for q in probs]
    assert probs[0].key == key and fragment in probs[0].message, str(probs[0])


def test_capacity_gives_the_lagged_states(tmp_path):
    model = build(load_spacecraft(_write(tmp_path, {**TUBE, **CAP, "name": "boom"})))
    assert [a.name for a in model.layout.aux_states] == ["boom.kappa_x", "boom.kappa_y", "boom.kappa_z"]


def test_physical_properties_without_capacity_stay_quasi_static(tmp_path):
    model = build(load_spacecraft(_write(tmp_path, TUBE)))
    assert model.layout.n_aux == 0
