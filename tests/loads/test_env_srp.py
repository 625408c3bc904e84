"""Solar radiation pressure on a flat plate against the closed form (flexfmu/loads/srp.py eq. S1).

A rigid plate of L x w on y_B from y = d, normal z_B; the Sun at angle alpha from the normal in
the y-z plane of B.  Closed form: F = -P A cos(alpha) [(1 - rho_s) s + 2 (rho_s cos(alpha) +
rho_d / 3) n], applied at the plate's centre c = (0, d + L / 2, 0) (uniform pressure), so the
torque about the system CM r_c = m_p c / M is (c - r_c) x F.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu import native
from flexfmu.dynamics import eom
from flexfmu.loads import registry
from flexfmu.loads.srp import SolarPressure
from flexfmu.simulate import simulate

from envload_cases import HUB_MASS, aligned_state, built, n_of_b, plate_along_y, spacecraft

P, RHO_S, RHO_D = 4.56e-6, 0.3, 0.2
D, L, W, MU = 1.0, 4.0, 1.0, 2.0


def closed_form(alpha: float, rho_s=RHO_S, rho_d=RHO_D):
    s = np.array([0.0, math.sin(alpha), math.cos(alpha)])
    n = np.array([0.0, 0.0, 1.0])
    c = abs(math.cos(alpha))
    if math.cos(alpha) < 0:
        n = -n
    F = -P * L * W * c * ((1 - rho_s) * s + 2 * (rho_s * c + rho_d / 3) * n)
    m_p = MU * L
    centre = np.array([0.0, D + L / 2, 0.0])
    r_c = m_p * centre / (HUB_MASS + m_p)
    return F, np.cross(centre - r_c, F)


def model_for(alpha: float, eclipse: bool = True, sun_B=None, facets: int = 8):
    sun_B = sun_B if sun_B is not None else (0.0, math.sin(alpha), math.cos(alpha))
    spec = SolarPressure(member="P", specular=RHO_S, diffuse=RHO_D, pressure=P, sun=n_of_b(sun_B), eclipse=eclipse,
                         facets=facets)
    return built(spacecraft([plate_along_y(D, L, W, MU)], [spec]))


@pytest.mark.parametrize("alpha_deg", [0.0, 30.0, 75.0, 150.0])
def test_flat_plate_torque_is_the_closed_form(alpha_deg):
    alpha = math.radians(alpha_deg)
    model, orbit = model_for(alpha)
    env = registry.resolve(model)
    tau, Q = env.generalized_force(0.0, aligned_state(model), orbit)
    F, tau_cf = closed_form(alpha)
    assert Q.size == 0
    np.testing.assert_allclose(tau, tau_cf, rtol=0, atol=1e-12 * np.abs(tau_cf).max())
    assert np.abs(tau).max() > 1e-6                    # a real torque: ~P A L


def test_the_torque_of_the_back_side_is_the_mirror_of_the_front():
    # the plate is two-sided: the Sun from -z pushes along +z with the same magnitude
    model, orbit = model_for(0.0, sun_B=(0.0, 0.0, -1.0))
    tau_back, _ = registry.resolve(model).generalized_force(0.0, aligned_state(model), orbit)
    model, orbit = model_for(0.0)
    tau_front, _ = registry.resolve(model).generalized_force(0.0, aligned_state(model), orbit)
    np.testing.assert_allclose(tau_back, -tau_front, rtol=1e-14, atol=0)


def test_the_cylindrical_shadow_switches_the_pressure_off():
    # the CM is at R x_N; a Sun along -x_N puts it behind the Earth, on the Sun line
    sun_B_behind = (0.0, -0.8, 0.6)                     # mostly -x_N: 0.6 R < R_E off the Sun line
    for eclipse, zero in ((True, True), (False, False)):
        model, orbit = model_for(0.0, eclipse=eclipse, sun_B=sun_B_behind)
        tau, _ = registry.resolve(model).generalized_force(0.0, aligned_state(model), orbit)
        assert (np.abs(tau).max() == 0.0) == zero, (eclipse, tau)


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_simulate_sees_the_srp_torque_at_t0():
    alpha = math.radians(30.0)
    model, orbit = model_for(alpha)
    x0 = aligned_state(model)
    r = simulate(model, orbit, 2.0, output_interval=1.0, engine="c", x0=x0)
    assert r.status == 0, r.message
    _, tau_cf = closed_form(alpha)
    mt = eom.mass_terms(model, eom.kinematics(model, 0.0, np.zeros(0), np.zeros(0)))
    # omega along the principal x axis: omega x J omega = 0, so alpha = J^-1 tau
    alpha_expected = np.linalg.solve(mt.J, tau_cf)
    got = np.array([r.column(f"alpha_{a}")[0] for a in "xyz"])
    np.testing.assert_allclose(got, alpha_expected, rtol=1e-9, atol=1e-9 * np.abs(alpha_expected).max())
