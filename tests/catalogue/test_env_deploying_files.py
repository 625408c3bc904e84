"""Catalogue (issue 9): environment loads on a deploying member (issue 14), from spacecraft files.

The small description of test_env_load_files (plate D deploys from 2 m to 5 m, full length 5 m).
Outcome classes: "legal" (srp, drag and thermal on D load, resolve on the model with facets or
coordinates that follow D's current length, and C accepts them), and "a clear error naming file
and key" for what is still refused on a deploying member: a thruster (its position is fixed in the
member frame) and a point output (unchanged).
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import ConfigError, load_spacecraft
from flexfmu.config.toml_write import dumps
from flexfmu.dynamics.structure import build
from flexfmu.loads import registry
from flexfmu.loads.native import NativeLoads

from test_env_load_files import BASE, THR, TUBE, _assert_clear, _write

E, A = "environment", "actuators"
LEGAL = [
    ("srp-on-deploying-plate", {"kind": "srp", "member": "D", "facets": 4}),
    ("srp-on-deploying-plate-area", {"kind": "srp", "member": "D", "area": 2.5, "normal": [0.0, 1.0, 1.0]}),
    ("drag-on-deploying-plate", {"kind": "drag", "member": "D", "density": 1e-12, "scale_height": 5e4}),
    ("thermal-on-deploying-plate", {"kind": "thermal", "member": "D", "curvature": 1e-4}),
    ("thermal-lag-on-deploying-plate", {"kind": "thermal", "member": "D", **TUBE, "lag": 20.0}),
]


@pytest.mark.parametrize("entry", [c[1] for c in LEGAL], ids=[c[0] for c in LEGAL])
def test_loads_on_a_deploying_member_are_legal(tmp_path, entry):
    sc = load_spacecraft(_write(tmp_path, E, [entry]))
    model = build(sc)
    env = registry.resolve(model)
    ld = env.loads[0]
    assert ld.dep == [d.name for d in model.deploying].index("D")
    if ld.facets is not None:                    # the facets at fractions of the current length
        assert ld.facets.deploying and np.all((ld.facets.xi > 0) & (ld.facets.xi < 1))
        # area per metre of deployed length: the full area over the full material length (5 m)
        full = entry.get("area", 5.0 * 1.0)
        np.testing.assert_allclose(ld.facets.area.sum(), full / 5.0, rtol=1e-15)
    if native.available():
        NativeLoads(env, sc.orbit.to_orbit())    # fl_init accepts the deploying rows


def test_a_thruster_on_a_deploying_member_is_refused_with_file_and_key(tmp_path):
    p = _write(tmp_path, A, [{**THR, "member": "D"}])
    with pytest.raises(ConfigError) as err:
        load_spacecraft(p)
    _assert_clear(err.value, p, "actuators[0].member", "'D' deploys: a thruster on a deploying member is not "
                  "supported (its 'position' is fixed in the member frame", 1)


def test_a_point_on_a_deploying_member_is_still_refused(tmp_path):
    d = dict(BASE)
    d["points"] = [{"name": "Q", "member": "D", "position": [1.0, 0.0, 0.0]}]
    p = tmp_path / "points.toml"
    p.write_text(dumps(d), encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        load_spacecraft(p)
    _assert_clear(err.value, p, "points[0] (Q).member", "points on a deploying member are not supported", 1)
