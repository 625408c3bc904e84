"""Drag torque on an offset boom against the closed form (flexfmu/loads/drag.py eqs. D1-D3).

A rigid plate of width w on y_B from y = d to d + L, normal z_B = the along-track direction, B
aligned with O (omega = n x_B): each strip at y moves at (v + n (y - y_c)) z_B through the
atmosphere (v = R n, y_c the system CM), so with rho the density at the CM radius

    tau_x = -1/2 rho C_D w int_d^{d+L} (y - y_c) (v + n (y - y_c))^2 dy      (tau_y = tau_z = 0).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu import native
from flexfmu.dynamics import eom
from flexfmu.loads import registry
from flexfmu.loads.drag import Drag, density
from flexfmu.orbit import R_EARTH
from flexfmu.simulate import simulate

from envload_cases import HUB_MASS, aligned_state, built, plate_along_y, spacecraft

D, L, W, MU = 2.0, 6.0, 0.5, 1.5
RHO0, H0, SCALE, CD = 3.0e-11, 300e3, 50e3, 2.2


def closed_form(orbit):
    rho = RHO0 * math.exp(-(orbit.a - R_EARTH - H0) / SCALE)
    n = orbit.n
    v = orbit.a * n
    m_p = MU * L
    y_c = m_p * (D + L / 2) / (HUB_MASS + m_p)
    a, b = D - y_c, D + L - y_c                      # the boom in u = y - y_c
    # int_a^b u (v + n u)^2 du = v^2 (b^2 - a^2)/2 + 2 v n (b^3 - a^3)/3 + n^2 (b^4 - a^4)/4
    integral = v * v * (b * b - a * a) / 2 + 2 * v * n * (b ** 3 - a ** 3) / 3 + n * n * (b ** 4 - a ** 4) / 4
    return np.array([-0.5 * rho * CD * W * integral, 0.0, 0.0]), rho


def _model(facets=256):
    spec = Drag(member="P", density=RHO0, reference_altitude=H0, scale_height=SCALE, drag_coefficient=CD,
                facets=facets)
    return built(spacecraft([plate_along_y(D, L, W, MU)], [spec]))


def test_offset_boom_drag_torque_is_the_closed_form():
    model, orbit = _model()
    tau, _ = registry.resolve(model).generalized_force(0.0, aligned_state(model), orbit)
    expected, _ = closed_form(orbit)
    # facets at the midpoints of 256 strips: exact for the dominant linear part of the integrand, 3e-12 off
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-10 * abs(expected[0]))
    assert abs(expected[0]) > 1e-5


def test_density_is_exponential_in_altitude():
    assert density(2.0, 100.0, 10.0, 0.0, 100.0) == 2.0
    assert density(2.0, 100.0, 10.0, 0.0, 120.0) == pytest.approx(2.0 * math.exp(-2.0), rel=1e-15)


def test_the_drag_force_opposes_the_flow_and_damps_a_spin_about_the_boom_normal():
    # a faster spin about x raises the outer strips' speed: the torque grows more negative
    model, orbit = _model()
    env = registry.resolve(model)
    x = aligned_state(model)
    tau0, _ = env.generalized_force(0.0, x, orbit)
    x[4] += 0.01
    tau1, _ = env.generalized_force(0.0, x, orbit)
    assert tau0[0] < 0 and tau1[0] < tau0[0]


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_simulate_sees_the_drag_torque_at_t0():
    model, orbit = _model()
    r = simulate(model, orbit, 1.0, output_interval=1.0, engine="c", x0=aligned_state(model))
    assert r.status == 0, r.message
    expected, _ = closed_form(orbit)
    mt = eom.mass_terms(model, eom.kinematics(model, 0.0, np.zeros(0), np.zeros(0)))
    alpha = np.linalg.solve(mt.J, expected)
    got = np.array([r.column(f"alpha_{a}")[0] for a in "xyz"])
    np.testing.assert_allclose(got, alpha, rtol=0, atol=1e-9 * abs(alpha[0]))
