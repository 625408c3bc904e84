"""Nothing accepted and ignored: every key of every [[environment]] / [[actuators]] kind changes
the resolved load (its packed data, inputs or schedule).

For each kind a legal description and, per key of its description class, another legal value;
the test fails if a key is missing from the table (a new key needs its effect shown here) or
if changing it leaves the load's fingerprint unchanged.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexfmu.config.model import Member, Modes
from flexfmu.loads import registry

from envload_cases import U, aligned_state, built, plate_along_y, spacecraft

BEAM = Member("B1", "Bc", "beam", 6.0, U(1.0), position=(0.5, 0.0, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
              EI_y=U(2000.0), EI_z=U(2500.0), modes=Modes(y=1, z=1))
TUBE = dict(absorptivity=0.5, radius=0.01, thickness=1e-4, conductivity=20.0, emissivity=0.1, temperature=300.0,
            expansion=1e-6)

CASES = {
    "srp": ("environment", dict(member="P", specular=0.2, diffuse=0.1),
            dict(name="s", area=2.0, normal=(0.0, 1.0, 0.0), facets=3, specular=0.3, diffuse=0.2,
                 pressure=1e-5, sun=(0.0, 1.0, 0.0), eclipse=False, shadow_radius=1e6),
            {"member": (dict(area=2.0), "B1"), "position": (dict(member="Bc", area=1.0), (0.0, 0.0, 1.0))}),
    "drag": ("environment", dict(member="P", density=1e-12, scale_height=5e4),
             dict(name="d", area=2.0, normal=(0.0, 1.0, 0.0), facets=3, density=2e-12,
                  reference_altitude=1e5, scale_height=6e4, drag_coefficient=2.0, body_radius=6.0e6),
             {"member": (dict(area=2.0), "B1"), "position": (dict(member="Bc", area=1.0), (0.0, 0.0, 1.0))}),
    "magnetic": ("environment", dict(dipole=(0.1, 0.0, 0.0)),
                 dict(dipole=(0.0, 0.1, 0.0), name="m", field=3e-5, radius=6.0e6, axis=(0.0, 1.0, 0.0)), {}),
    "thermal": ("environment", dict(member="B1", curvature=1e-4),
                dict(member="P", name="t", curvature=2e-4, sun=(0.0, 1.0, 0.0), eclipse=False, shadow_radius=1e6,
                     lag=10.0),
                {**{k: (dict(curvature=None, **TUBE), v) for k, v in dict(
                    absorptivity=0.6, radius=0.02, thickness=2e-4, conductivity=30.0, emissivity=0.2, temperature=310.0,
                    expansion=2e-6, solar_flux=1300.0).items()},
                 "initial_curvature": (dict(lag=10.0), (1e-5, 0.0, 0.0)),
                 # the lag from the wall's capacity (eq. H1): a change of either changes tau
                 "density": (dict(curvature=None, **TUBE, density=7800.0, specific_heat=500.0), 2700.0),
                 "specific_heat": (dict(curvature=None, **TUBE, density=7800.0, specific_heat=500.0), 900.0)}),
    "thruster": ("actuators", dict(thrust=1.0, position=(0.0, 1.0, 0.0), direction=(0.0, 0.0, 1.0)),
                 dict(thrust=2.0, name="j", member="B1", position=(0.0, 0.5, 0.0), direction=(0.0, 1.0, 0.0),
                      throttle=0.5, on=((1.0, 2.0),), delta_v=True), {}),
    "cmg": ("actuators", dict(rotor_inertia=0.1, speed=100.0, rate=0.1),
            dict(rotor_inertia=0.2, speed=200.0, name="g", gimbal_axis=(0.0, 1.0, 0.0), spin_axis=(0.0, 1.0, 0.0),
                 gimbal_angle=0.3, rate=0.2, on=((1.0, 2.0),), gimbal="state"), {"member": None}),
}


def _fingerprint(table: str, spec):
    sc = spacecraft([plate_along_y(modes=Modes(z=1), EI=3e3), BEAM], **{table: [spec]})
    model, _ = built(sc)
    env = registry.resolve(model)
    iv, dv = env.packed(lambda k: list(registry.kinds()).index(k))
    # the loads' auxiliary states (a thermal lag, a thruster's delta-v): their names and initial values
    aux = (tuple(a.name for a in model.layout.aux_states),
           tuple(env.aux_initial(aligned_state(model), sc.orbit.to_orbit()).tolist()))
    return (env.input_names, tuple(iv.tolist()), tuple(dv.tolist()),
            tuple(tuple(env.inputs_at(t).tolist()) for t in (0.0, 0.5, 1.5, 3.0)), aux)


@pytest.mark.parametrize("kind", list(CASES))
def test_every_key_has_an_effect(kind):
    table, base, other, special = CASES[kind]
    cls = registry.kinds()[kind][1]
    fields = [f.name for f in dataclasses.fields(cls)]
    untested = [f for f in fields if f not in other and f not in special]
    assert not untested, f"{kind}: keys without an effect test: {untested}"
    ref = _fingerprint(table, cls(**base))
    for key in fields:
        if key in special:
            if special[key] is None:          # the only legal value (a CMG sits on Bc)
                continue
            extra, value = special[key]       # a key that acts only with others: (their values, its new value)
            a = _fingerprint(table, cls(**(base | extra)))
            b = _fingerprint(table, cls(**(base | extra | {key: value})))
            assert a != b, f"{kind}.{key} has no effect"
            continue
        changed = _fingerprint(table, cls(**(base | {key: other[key]})))
        assert changed != ref, f"{kind}.{key} has no effect"
