"""Generalized-force inputs ``<coordinate>.Q`` of the spacecraft FMU."""
from __future__ import annotations

import numpy as np
import pytest

from fmi_helpers import Runner
from flexfmu.config import load_spacecraft
from flexfmu.dynamics.eom import Inputs, lengths_at, stiffness_damping
from flexfmu.dynamics.structure import build
from flexfmu.simulate import simulate

FIXED = {"B1.deploy_enabled": False, "B2.deploy_enabled": False}
Q0 = 0.2             # N on the first bending coordinate of B1


def _fmu_run(path, steps, **params):
    r = Runner(path)
    try:
        r.init(**FIXED, **params)
        r.set(**{"B1.z1.Q": Q0})
        rows = []
        for _ in range(steps):
            r.step(1.0)
            rows.append(r.get("pitch", "B1.z1", "B2.z1"))
        return np.array(rows)
    finally:
        r.close()


def test_every_coordinate_has_a_generalized_force_input(fmus):
    r = Runner(fmus["pmc"])
    try:
        model = build(load_spacecraft("pmc"))
        for c in model.layout.coordinates:
            v = r.vars[f"{c.name}.Q"]
            assert v.causality == "input" and v.variability == "continuous"
            assert v.unit == ("N.m" if c.kind in ("torsion", "hinge") else "N")
    finally:
        r.close()


def test_generalized_force_matches_simulate(fmus):
    """Cross-code: the FMU with a held Q equals the monolithic run with the same Inputs.Q."""
    craft = load_spacecraft("sfu", overrides={"B1.deploy.enabled": False, "B2.deploy.enabled": False})
    model = build(craft)
    Q = np.zeros(model.layout.n)
    Q[[c.name for c in model.layout.coordinates].index("B1.z1")] = Q0
    ref = simulate(model, craft.orbit.to_orbit(), 30.0, output_interval=1.0,
                   inputs=Inputs(np.zeros(3), Q, np.zeros(model.layout.n_wheels)))
    got = _fmu_run(fmus["sfu"], 30)
    for k, name in enumerate(("pitch", "B1.z1", "B2.z1")):
        want = ref.column(name)[1:]
        assert np.abs(got[:, k] - want).max() <= 1e-6 * np.abs(want).max() + 1e-12, name   # atol 1e-12
    # the force acts on B1: B1 moves more than B2, which only moves through the hub's reaction
    # (1.6x with the roots at the faces and the stacks at 2.0 m; a Q landing on B2 would invert it)
    assert np.abs(got[:, 1]).max() > 1.2 * np.abs(got[:, 2]).max()


def test_generalized_force_gives_the_static_deflection_Q_over_K(fmus):
    """Closed form: a heavily damped mode under a constant Q settles at p = Q / K (the
    orbital-rate and gravity-gradient stiffnesses, ~n^2 / omega^2 ~ 1e-7, are negligible)."""
    craft = load_spacecraft("sfu", overrides={"B1.deploy.enabled": False, "B2.deploy.enabled": False})
    model = build(craft)
    K, _ = stiffness_damping(model, lengths_at(model, 0.0)[0] if model.deploying else None)
    i = [c.name for c in model.layout.coordinates].index("B1.z1")
    got = _fmu_run(fmus["sfu"], 60, **{"B1.damping_ratio": 0.7})
    assert got[-1, 1] == pytest.approx(Q0 / K[i, i], rel=2e-3)



WHEEL_CRAFT = """
name = "wheelsat"
description = "rigid body with a reaction wheel in torque mode"
[central]
mass = 500.0
inertia = [400.0, 300.0, 350.0, 0.0, 0.0, 0.0]
[[wheels]]
name = "W1"
axis = [1.0, 0.0, 0.0]
inertia = 0.05
mode = "torque"
"""
J_XX, J_W = 400.0, 0.05


def test_wheel_motor_torque_spins_the_wheel_and_counter_rotates_the_body(tmp_path):
    """Rigid body + torque-mode wheel about x (the orbit normal): J_w (a.omega' + Omega') = tau
    and the total momentum about x is conserved, so from rest omega_x' = -tau / (J_xx - J_w)
    and Omega' = tau / J_w + tau / (J_xx - J_w).  The gravity-gradient torque of the pitch
    that builds up is ~1e-5 of tau over 10 s."""
    from flexfmu.fmi.build import build_spacecraft_fmu

    toml = tmp_path / "wheelsat.toml"
    toml.write_text(WHEEL_CRAFT)
    path = build_spacecraft_fmu(toml, tmp_path)
    tau, T = 0.01, 10.0
    r = Runner(path)
    try:
        r.init()
        w0, s0 = r.get("omega_x", "W1.speed")
        r.set(**{"W1.torque": tau})
        for _ in range(int(T)):
            r.step(1.0)
        w1, s1 = r.get("omega_x", "W1.speed")
    finally:
        r.close()
    assert w1 - w0 == pytest.approx(-tau * T / (J_XX - J_W), rel=1e-4)
    assert s1 - s0 == pytest.approx(tau * T / J_W + tau * T / (J_XX - J_W), rel=1e-6)
