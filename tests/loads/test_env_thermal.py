"""Thermal bending: the static tip deflection of a cantilever under a uniform thermal curvature.

A uniform beam on a 1e9 kg hub (the root practically clamped), bending along y_B, the Sun along
-y_B (across the axis): the thermal curvature kappa0 bends it along +y_B (away from the Sun), and
the exact static deflection w'' = kappa, w(0) = w'(0) = 0 has the tip kappa L^2 / 2.  With n
clamped-free modes the Ritz solution K p = Q converges to it from below as ~1/n^2 (the uniform
curvature violates the free end's natural condition w''(L) = 0).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu import native
from flexfmu.problems import ConfigError
from flexfmu.config.model import Member, Modes
from flexfmu.loads import registry
from flexfmu.loads.thermal import STEFAN_BOLTZMANN, ThermalBending
from flexfmu.simulate import simulate

from envload_cases import U, aligned_state, built, n_of_b, spacecraft

L, EI, KAPPA = 10.0, 1.0e4, 1.0e-4


def _beam(modes: int, damping: float = 0.0) -> Member:
    return Member("B1", "Bc", "beam", L, U(2.0), position=(0.5, 0.0, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
                  EI_y=U(EI), modes=Modes(y=modes), damping_ratio=damping)


def _model(modes: int, sun_B=(0.0, -1.0, 0.0), damping: float = 0.0, **kw):
    spec = ThermalBending(member="B1", sun=n_of_b(sun_B), eclipse=False, **({"curvature": KAPPA} | kw))
    return built(spacecraft([_beam(modes, damping)], [spec], hub_mass=1e9, inertia=(1e12, 1e12, 1e12)))


def _static_tip(modes: int, **kw) -> float:
    model, orbit = _model(modes, **kw)
    x = aligned_state(model, omega=(0.0, 0.0, 0.0))
    tau, Q = registry.resolve(model).generalized_force(0.0, x, orbit)
    assert np.abs(tau).max() == 0.0                  # self-equilibrated: no torque
    return float(model.tips["B1.tip"] @ np.linalg.solve(model.K, Q))


def test_static_tip_converges_to_kappa_L2_over_2():
    exact = KAPPA * L * L / 2
    err = {n: _static_tip(n) / exact - 1.0 for n in (3, 6, 12)}
    assert all(e < 0 for e in err.values())          # from below, the Ritz bound of a stiffer model
    assert abs(err[12]) < 1.2e-3
    assert 3.5 < err[6] / err[12] < 4.5 and 3.5 < err[3] / err[6] < 4.5     # second order in 1/n


def test_one_mode_generalized_force_is_EI_kappa_phi_prime_over_L():
    from flexfmu.dynamics.shapes import bending

    model, orbit = _model(1)
    _, Q = registry.resolve(model).generalized_force(0.0, aligned_state(model), orbit)
    assert Q[0] == pytest.approx(EI * KAPPA * float(bending(1, np.array([1.0]))[1][0]) / L, rel=1e-12)


def test_curvature_follows_the_cosine_of_the_sun_incidence():
    beta = math.radians(35.0)                           # Sun tilted towards the axis x_B by 90 - beta
    _, Q0 = _q((0.0, -1.0, 0.0))
    _, Q1 = _q((math.sin(beta), -math.cos(beta), 0.0))
    _, Q2 = _q((1.0, 0.0, 0.0))                         # along the axis: no gradient
    assert Q1[0] == pytest.approx(math.cos(beta) * Q0[0], rel=1e-12)
    assert Q2[0] == 0.0


def _q(sun_B):
    model, orbit = _model(1, sun_B=sun_B)
    return registry.resolve(model).generalized_force(0.0, aligned_state(model), orbit)


def test_tube_properties_give_thornton_kims_curvature():
    tube = dict(absorptivity=0.5, radius=0.01, thickness=1e-4, conductivity=20.0, emissivity=0.1,
                temperature=300.0, expansion=1e-6, solar_flux=1361.0)
    spec = ThermalBending(member="B1", **tube)
    loss = 20.0 * 1e-4 / 0.01 ** 2 + 4 * 0.1 * STEFAN_BOLTZMANN * 300.0 ** 3
    assert spec.kappa0 == pytest.approx(1e-6 * (0.5 * 1361.0 / (2 * loss)) / 0.01, rel=1e-14)
    with pytest.raises(ConfigError, match="missing: conductivity"):
        ThermalBending(member="B1", **{k: v for k, v in tube.items() if k != "conductivity"})
    with pytest.raises(ConfigError, match="radius: not used with 'curvature'"):
        ThermalBending(member="B1", curvature=1e-4, radius=0.01)


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_damped_beam_settles_at_the_static_deflection():
    model, orbit = _model(2, damping=0.7)
    x0 = aligned_state(model, omega=(0.0, 0.0, 0.0))
    r = simulate(model, orbit, 30.0, output_interval=1.0, engine="c", x0=x0)
    assert r.status == 0, r.message
    static = _static_tip(2)
    assert r.column("B1.tip")[-1] == pytest.approx(static, rel=1e-6)
    assert r.column("B1.tip")[0] == 0.0
