"""Outputs declared once as groups: the order and flags follow the groups, and a group added
from this test module (without editing flexfmu) appears in both engines' results."""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.config import loads_spacecraft
from flexfmu.dynamics import outputs as O
from flexfmu.dynamics.structure import build
from flexfmu.orbit import KeplerOrbit
from flexfmu.simulate import simulate

TOML = """
name = "groups"
[central]
mass = 1000.0
inertia = [800.0, 600.0, 500.0, 0.0, 0.0, 0.0]
[[members]]
name = "B1"
parent = "Bc"
type = "beam"
position = [0.0, 1.0, 0.0]
axis = [0.0, 1.0, 0.0]
length = 8.0
mass = 20.0
EI_z = 4000.0
modes = { z = 1 }
[orbit]
period = 5400.0
[initial]
pitch = 0.01
roll = 0.002
"""


@pytest.fixture(scope="module")
def model():
    return build(loads_spacecraft(TOML))


@pytest.fixture
def added():
    """Two groups added for one test: one from the state alone, one from the dynamics."""
    deg = O.OutputGroup("test_degrees", lambda m: [O.OutputSpec("pitch_deg", "deg", "pitch in degrees")], False,
                        lambda s: [math.degrees(O._attitude(s)[0])])
    alpha = O.OutputGroup("test_alpha_norm", lambda m: [O.OutputSpec("alpha_norm", "rad/s2", "|alpha|")], True,
                          lambda s: [float(np.linalg.norm(s.dynamics[1]))])
    O.register_group(deg)
    O.register_group(alpha)
    yield
    O.unregister_group("test_degrees")
    O.unregister_group("test_alpha_norm")


def test_order_and_flags_follow_the_groups(model):
    specs = O.output_specs(model)
    dyn = O.needs_dynamics(model)
    k = 0
    for g in O.groups():
        n = len(g.specs(model))
        assert [s.name for s in specs[k:k + n]] == [s.name for s in g.specs(model)]
        assert dyn[k:k + n].tolist() == [g.dynamic] * n
        k += n
    assert k == len(specs)
    assert len({s.name for s in specs}) == len(specs), "output names must be unique"
    # the compiled core computes exactly the built-in groups
    from flexfmu import native
    assert O.core_output_specs(model) == specs
    assert native.Core(model).n_outputs == len(specs)


def test_state_outputs_are_the_full_evaluation_where_state_only(model):
    from flexfmu.dynamics.eom import Inputs
    from flexfmu.propagate import initial_state

    orbit = KeplerOrbit.from_period(5400.0)
    x = initial_state(model, orbit)
    x[model.layout.p] = 1e-3
    full = O.evaluate_outputs(model, 3.0, x, Inputs.zero(model), 1.1e-3, 1.3e-6)
    state = O.evaluate_state_outputs(model, 3.0, x, 1.1e-3)
    dyn = O.needs_dynamics(model)
    assert np.isnan(state[dyn]).all()
    assert np.array_equal(state[~dyn], full[~dyn])          # bitwise, as documented


@pytest.mark.parametrize("engine", ["c", "python"])
def test_added_groups_in_simulate(model, added, engine):
    orbit = KeplerOrbit.from_period(5400.0)
    r = simulate(model, orbit, 20.0, output_interval=2.0, engine=engine)
    assert r.success, r.message
    assert r.names[-2:] == ["pitch_deg", "alpha_norm"]
    assert r.units[-2:] == ["deg", "rad/s2"]
    assert r.y.shape == (r.t.size, len(O.output_specs(model)))
    np.testing.assert_allclose(r.column("pitch_deg"), np.degrees(r.column("pitch")), rtol=1e-15, atol=0)
    a = np.linalg.norm(np.column_stack([r.column(f"alpha_{c}") for c in "xyz"]), axis=1)
    assert np.max(a) > 0
    np.testing.assert_allclose(r.column("alpha_norm"), a, rtol=1e-12, atol=1e-300)


def test_core_specs_leave_added_groups_out(model, added):
    names = [s.name for s in O.core_output_specs(model)]
    assert "pitch_deg" not in names and "pitch_deg" in O.output_names(model)
    assert O.needs_dynamics(model)[-2:].tolist() == [False, True]


def test_registration_errors(added):
    with pytest.raises(ValueError, match="already registered"):
        O.register_group(O.OutputGroup("attitude", lambda m: [], False, lambda s: []))
    with pytest.raises(ValueError, match="OutputGroup"):
        O.register_group("pitch")
    with pytest.raises(KeyError, match="no added output group"):
        O.unregister_group("attitude")


def test_a_group_returning_the_wrong_count_is_named(model):
    from flexfmu.dynamics.eom import Inputs
    from flexfmu.propagate import initial_state

    bad = O.OutputGroup("test_bad", lambda m: [O.OutputSpec("a", "1", ""), O.OutputSpec("b", "1", "")], False,
                        lambda s: [1.0])
    O.register_group(bad)
    try:
        x = initial_state(model, KeplerOrbit.from_period(5400.0))
        with pytest.raises(ValueError, match="'test_bad' returned 1 values for 2 outputs"):
            O.evaluate_outputs(model, 0.0, x, Inputs.zero(model), 1e-3, 1e-6)
    finally:
        O.unregister_group("test_bad")
