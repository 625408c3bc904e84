"""The system-mode method: FE stage modes in the dynamics core."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexfmu.config import ConfigError, load_spacecraft, loads_spacecraft
from flexfmu.dynamics.linear import linearize
from flexfmu.dynamics.structure import build
from flexfmu.orbit import KeplerOrbit

FAR = KeplerOrbit(a=1e13)           # orbital rate ~1e-12 rad/s: inertial vibration frequencies


def _no_gravity(sc):
    return dataclasses.replace(sc, options=dataclasses.replace(sc.options, gravity=False))


@pytest.fixture(scope="module")
def pmc_system():
    sc = _no_gravity(load_spacecraft("pmc-system"))
    return sc, build(sc)


def _fe_hz(model):
    Mpp = np.einsum("j,jak,jal->kl", model.static.m, model.static.Phi, model.static.Phi)
    return np.sqrt(np.diag(model.K) / np.diag(Mpp)) / (2 * np.pi), Mpp


def test_model_shape(pmc_system):
    sc, m = pmc_system
    assert m.layout.n == 20 and m.layout.names[0] == "S1"       # N_q = 3 + 20
    assert m.mass == pytest.approx(160319.0)
    assert np.allclose((m.static.m[:, None] * m.static.rho0).sum(0), 0.0, atol=1e-6)   # B at the CM
    _, Mpp = _fe_hz(m)
    assert np.abs(Mpp - np.diag(np.diag(Mpp))).max() < 1e-10 * np.diag(Mpp).max()


def test_linear_frequencies_equal_fe(pmc_system):
    sc, m = pmc_system
    fe, _ = _fe_hz(m)
    f = linearize(m, FAR, find_equilibrium=False).frequencies_hz(min_hz=1e-4)
    assert f.size == 20
    np.testing.assert_allclose(f, fe, rtol=1e-6)


def test_agrees_with_component_mode_model(pmc_system):
    """Lowest 9 coupled frequencies: component-mode pmc vs system-mode pmc-system.

    Both describe the same structure.  The component model is a Ritz model of
    it with far fewer admissible functions (one clamped mode per appendage,
    one symmetric boom mode per plane; truss rigid in torsion and axially), so
    its sorted frequencies are upper bounds of the structure's (Poincare
    separation).  The FE side is converged to ~0.1 %.  Hence 0 - 0.5 % <=
    f_cm / f_sm - 1 <= 5 %; the 5 % is the measured effect of the missing
    kinematics (chiefly truss torsion: with GJ x 1000 the spread drops to
    3.6 %, see docs/fem.md).
    """
    _, m = pmc_system
    fs = linearize(m, FAR, find_equilibrium=False).frequencies_hz(min_hz=1e-4)[:9]
    pc = _no_gravity(load_spacecraft("pmc"))
    fc = linearize(build(pc), FAR, find_equilibrium=False).frequencies_hz(min_hz=1e-3)[:9]
    r = fc / fs - 1
    assert np.all(r > -0.005), r
    assert np.all(r < 0.05), r


def test_torque_free_conserves_angular_momentum():
    from flexfmu.dynamics.invariants import invariants
    from flexfmu.propagate import initial_state
    from flexfmu.simulate import simulate

    text = """
    [system_modes]
    stage = "mb1"
    count = 6
    initial_modes = [0.05, -0.03, 0.02, 0.0, 0.01, 0.0]
    [initial]
    pitch_rate = 0.002
    yaw_rate = 0.001
    [options]
    gravity = false
    """
    sc = loads_spacecraft(text)
    m = build(sc)
    orbit = sc.orbit.to_orbit()
    res = simulate(m, orbit, 30.0, output_interval=1.0, rtol=1e-10)
    assert res.success
    H = res.y[:, [res.names.index(f"H_{a}") for a in "xyz"]]
    # body components rotate; the inertial magnitude is conserved
    Hn = np.linalg.norm(H, axis=1)
    assert np.ptp(Hn) < 1e-8 * Hn.max()
    assert np.abs(res.y[:, res.names.index("S1")]).max() > 0.01


def test_toml_errors_name_file_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[system_modes]\nstage = "mb7"\ncount = 0\n[central]\nmass = 1\ninertia = [1,1,1,0,0,0]\n'
                   '[options]\nstiffening = true\n')
    with pytest.raises(ConfigError) as e:
        load_spacecraft(str(bad))
    msg = str(e.value)
    assert "bad.toml: system_modes.stage: unknown stage 'mb7'" in msg
    assert "system_modes.count" in msg
    assert "bad.toml: central: not allowed with [system_modes]" in msg
    assert "options.stiffening" in msg
    with pytest.raises(ConfigError, match="system_modes.colour: unknown key"):
        loads_spacecraft('[system_modes]\nstage = "pmc"\ncolour = 1\n')


def test_stage_file_relative_to_spacecraft(tmp_path):
    from flexfmu.fem.stages import stage_path

    (tmp_path / "mine.toml").write_text(stage_path("mb1").read_text())
    (tmp_path / "sc.toml").write_text('[system_modes]\nstage = "mine.toml"\ncount = 4\n')
    sc = load_spacecraft(str(tmp_path / "sc.toml"))
    assert build(sc).layout.n == 4


def test_cli_simulate_system_modes(tmp_path):
    from flexfmu.cli import main

    assert main(["simulate", "pmc-system", "--stop-time", "2", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "results.csv").is_file()
