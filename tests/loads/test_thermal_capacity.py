"""The thermal lag derived from the wall's capacity (issue 14): eq. (H1),
rho c h dT_m/dt = -(k h / r^2 + 4 eps sigma T^3) T_m + alpha_s S cos(beta) / 2, so
tau = rho c h / (k h / r^2 + 4 eps sigma T^3), and the lagged curvature's step response is
kappa0 (1 - exp(-t / tau)) with that tau (eq. H4)."""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config.environment import ThermalBending
from flexfmu.simulate import simulate

from test_env_aux_states import _beam, _free, n_of_b
from flexfmu.dynamics.structure import build

SIGMA = 5.670374419e-8                      # W m^-2 K^-4 (CODATA 2018)
# a 2-mil stainless tube, 1/2 inch radius (a STEM-like boom)
TUBE = dict(absorptivity=0.5, radius=0.0127, thickness=5.08e-5, conductivity=16.6, emissivity=0.13,
            temperature=300.0, expansion=1.6e-5)
RHO, C = 7800.0, 500.0


def _tau_closed_form() -> float:
    G = TUBE["conductivity"] * TUBE["thickness"] / TUBE["radius"] ** 2 + \
        4.0 * TUBE["emissivity"] * SIGMA * TUBE["temperature"] ** 3
    return RHO * C * TUBE["thickness"] / G


def test_tau_is_the_capacity_over_the_conductance():
    spec = ThermalBending(member="B1", **TUBE, density=RHO, specific_heat=C)
    tau = _tau_closed_form()
    assert 20.0 < tau < 50.0                 # tens of seconds, as Thornton & Kim report for such booms
    assert spec.tau == pytest.approx(tau, rel=1e-14) and spec.lagged
    assert ThermalBending(member="B1", **TUBE).tau is None
    assert ThermalBending(member="B1", curvature=1e-4, lag=12.5).tau == 12.5


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_step_response_uses_the_derived_tau():
    spec = ThermalBending(member="B1", **TUBE, density=RHO, specific_heat=C, sun=n_of_b((0.0, -1.0, 0.0)),
                          eclipse=False, initial_curvature=(0.0, 0.0, 0.0))
    model = build(_free([_beam()], [spec], hub_mass=1e9, inertia=(1e12, 1e12, 1e12)))
    r = simulate(model, model.spacecraft.orbit.to_orbit(), 150.0, output_interval=5.0, rtol=1e-12, engine="c")
    assert r.status == 0, r.message
    k0, tau = spec.kappa0, _tau_closed_form()
    np.testing.assert_allclose(r.column("thermal1.kappa_y"), k0 * (1.0 - np.exp(-r.t / tau)), rtol=0, atol=1e-9 * k0)
    assert r.column("thermal1.kappa_y")[-1] > 0.9 * k0
