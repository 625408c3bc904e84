"""The compiled outputs (flexfmu.native.Core.outputs / state_outputs) equal
flexfmu.dynamics.outputs.evaluate_outputs / evaluate_state_outputs to 1e-12 of
the scale of each output (its largest magnitude over the states compared):
angles, Euler rates, quaternion, rates, angular accelerations, coordinates,
tips, member lengths, point specific forces, wheel speeds, angular momentum
and energies."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import load_spacecraft
from flexfmu.config.model import Point
from flexfmu.dynamics.outputs import evaluate_outputs, evaluate_state_outputs, needs_dynamics, output_names
from flexfmu.dynamics.structure import build

from native_cases import (PROFILES, STOWAGE, TOL, core_available, deployer, jointed, random_inputs,  # noqa: F401
                          random_states, tree)

pytestmark = pytest.mark.usefixtures("core_available")


def _with_probes(sc):
    """The spacecraft with specific-force points on the hub and on members."""
    members = [m.name for m in sc.members]
    pts = (Point("hub", "Bc", (0.3, -0.2, 0.1)),) + tuple(
        Point(f"p{i}", name, (0.8 * m.length, 0.1, 0.0)) for i, (name, m) in
        enumerate(zip(members, sc.members)) if m.deploy is None)
    return dataclasses.replace(sc, points=pts)


def assert_outputs_match(model, cases, theta_dot=1.1e-3, n2=1.3e-6):
    core = native.Core(model)
    names = output_names(model)
    assert core.n_outputs == len(names)
    dyn = needs_dynamics(model)
    ref, got = [], []
    for t, x, u in cases:
        r = evaluate_outputs(model, t, x, u, theta_dot, n2)
        g = core.outputs(t, x, u, theta_dot, n2)
        rs = evaluate_state_outputs(model, t, x, theta_dot)
        gs = core.state_outputs(t, x, theta_dot)
        np.testing.assert_array_equal(np.isnan(gs), dyn)       # NaN exactly where the dynamics is needed
        np.testing.assert_array_equal(np.isnan(rs), dyn)
        np.testing.assert_array_equal(gs[~dyn], g[~dyn])       # the same state part either way
        ref.append(r)
        got.append(g)
    ref, got = np.array(ref), np.array(got)
    assert np.all(np.isfinite(got))
    scale = np.abs(ref).max(axis=0)
    err = np.abs(got - ref)
    bad = (err > TOL * scale).any(axis=0)
    assert not bad.any(), f"outputs {[names[i] for i in np.flatnonzero(bad)]} differ"


@pytest.mark.parametrize("stiff", [True, False], ids=["stiffening", "linear"])
@pytest.mark.parametrize("gravity", [True, False], ids=["gravity", "free"])
@pytest.mark.parametrize("deploy", [True, False], ids=["deploying", "fixed"])
def test_fast_kernel_matrix(stiff, gravity, deploy):
    model = build(_with_probes(tree(stiff, gravity, deploy)))
    assert len(model.probes) >= 3
    rng = np.random.default_rng(21)
    cases = [(t, x, random_inputs(model, rng)) for t in (5.0, 100.0, 250.0) for x in random_states(model, rng, 2)]
    assert_outputs_match(model, cases)


@pytest.mark.parametrize("stiff", [True, False], ids=["stiffening", "linear"])
def test_joints_wheels_probes(stiff):
    model = build(_with_probes(jointed(stiff, True)))
    rng = np.random.default_rng(22)
    cases = [(0.0, x, random_inputs(model, rng)) for x in random_states(model, rng, 5, scale=0.1)]
    assert_outputs_match(model, cases)


@pytest.mark.parametrize("which", ["retrieve-constant", "deploy-trapezoid"])
@pytest.mark.parametrize("stowage", list(STOWAGE), ids=[f"stowage-{k}" for k in STOWAGE])
def test_deployment_lengths_and_energies(which, stowage):
    """Also with the stacks away from the roots: the channel's momentum and kinetic energy
    (v = l_dot u) enter H and T in C as in dynamics/invariants.py."""
    profile, times = PROFILES[which]
    model = build(_with_probes(deployer(profile, stowage=stowage)))
    rng = np.random.default_rng(23)
    cases = [(t, x, random_inputs(model, rng)) for t in times for x in random_states(model, rng, 1)]
    assert_outputs_match(model, cases)
    # the length outputs follow the profile (D) and the fixed-length deploying boom (F)
    core = native.Core(model)
    names = output_names(model)
    y = core.state_outputs(110.0, cases[0][1], 1e-3)
    l_D = y[names.index("D.length")]
    assert profile.to_length < l_D < profile.from_length or profile.from_length < l_D < profile.to_length
    assert y[names.index("F.length")] == 2.0


@pytest.mark.parametrize("name, t", [("sfu", 300.0), ("pmc", 0.0), ("pmc-system", 0.0)])
def test_builtin_spacecraft(name, t):
    sc = load_spacecraft(name)
    model = build(sc)
    rng = np.random.default_rng(24)
    _, thd, _, _, n2 = sc.orbit.to_orbit().state_scalar(t)
    cases = [(t, x, random_inputs(model, rng)) for x in random_states(model, rng, 4, scale=0.01)]
    assert_outputs_match(model, cases, theta_dot=thd, n2=n2)
