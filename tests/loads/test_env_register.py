"""A load kind registered from this test module, without editing flexfmu (issue 15): read from
TOML, run on simulate's Python engine against a closed form, refused by the compiled core with
its name, and gone again after unregister."""
from __future__ import annotations

import math
import types
from dataclasses import dataclass

import numpy as np
import pytest

from flexfmu.config import ConfigError, loads_spacecraft
from flexfmu.dynamics.structure import build
from flexfmu.loads import registry
from flexfmu.loads.envbase import Resolved
from flexfmu.problems import Collector
from flexfmu.simulate import simulate

I_XX = 100.0
TAU = 0.2                                   # N m about body x


@dataclass(frozen=True)
class ConstantCouple:
    """A couple ``torque`` [N m] fixed in B."""

    torque: tuple = (0.0, 0.0, 0.0)
    name: str = ""

    def __post_init__(self):
        c = Collector()
        ok = isinstance(self.torque, (tuple, list)) and len(self.torque) == 3 and all(
            isinstance(v, (int, float)) and math.isfinite(v) for v in self.torque)
        c.check(ok, "torque", f"must be 3 finite numbers [N m], got {self.torque!r}")
        c.raise_if_any()

    def problems_in(self, sc, c) -> None:
        return None

    def requests(self, sc):
        return []


def _resolve(spec, model, probes, name):
    return Resolved("test_couple", name, None, np.zeros(0), (), np.zeros(0), spec)


def _apply(res, ctx, u, acc):
    acc.couple += np.asarray(res.spec.torque, float)


PHYSICS = types.SimpleNamespace(KIND="test_couple", PAR=(), INPUTS=(), resolve=_resolve, apply=_apply)

TOML = f"""
name = "couple"
[central]
mass = 500.0
inertia = [{I_XX}, 200.0, 300.0, 0.0, 0.0, 0.0]
[orbit]
type = "free"
[[environment]]
kind = "test_couple"
torque = [{TAU}, 0.0, 0.0]
"""


@pytest.fixture
def couple():
    registry.register("environment", ConstantCouple, PHYSICS)
    yield
    registry.unregister("test_couple")


def test_a_registered_kind_runs_on_the_python_engine(couple):
    sc = loads_spacecraft(TOML)
    model = build(sc)
    r = simulate(model, sc.orbit.to_orbit(), 10.0, output_interval=1.0, engine="python", rtol=1e-11)
    assert r.success, r.message
    # free flight from rest, torque on a principal axis: omega_x = tau t / I_xx, H_x = tau t
    np.testing.assert_allclose(r.column("omega_x"), TAU * r.t / I_XX, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.column("H_x"), TAU * r.t, rtol=0, atol=1e-9)


def test_the_compiled_core_refuses_it_by_name(couple):
    sc = loads_spacecraft(TOML)
    with pytest.raises(ValueError, match="load kind 'test_couple' has no compiled twin"):
        simulate(build(sc), sc.orbit.to_orbit(), 1.0, engine="c")


def test_its_description_checks_reach_the_reader(couple):
    with pytest.raises(ConfigError, match=r"environment\[0\]\.torque: must be 3 finite numbers"):
        loads_spacecraft(TOML.replace(f"torque = [{TAU}, 0.0, 0.0]", "torque = [1.0, 2.0]"))


def test_registration_rules(couple):
    with pytest.raises(ValueError, match="already registered"):
        registry.register("environment", ConstantCouple, PHYSICS)
    with pytest.raises(ValueError, match="table must be one of"):
        registry.register("sensors", ConstantCouple, types.SimpleNamespace(KIND="x"))
    with pytest.raises(ValueError, match="lacks PAR, INPUTS, resolve, apply"):
        registry.register("actuators", ConstantCouple, types.SimpleNamespace(KIND="bare"))
    with pytest.raises(KeyError, match="built-in load kind"):
        registry.unregister("srp")


def test_unregistered_it_is_an_unknown_kind():
    with pytest.raises(ConfigError, match="must be one of"):
        loads_spacecraft(TOML)
