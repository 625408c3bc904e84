"""Magnetic torque: tau = m x B of a residual dipole in the dipole field (flexfmu/loads/magnetic.py).

At t = 0 the CM is at R x_N.  Equatorial axis a = -z_N: a . r^ = 0, so B_N = B0 (R0/R)^3 z_N,
which is x_B.  Axis a = x_N (in the orbit plane, a polar orbit): B_N = 2 B0 (R0/R)^3 x_N = 2 k y_B.
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.loads import registry
from flexfmu.loads.magnetic import MagneticTorque, field_N
from flexfmu.simulate import simulate

from envload_cases import I_B, aligned_state, built, spacecraft

B0, R0 = 3.12e-5, 6378137.0
M_B = (0.3, -1.2, 2.5)                  # A m^2 in B


def _tau(axis):
    model, orbit = built(spacecraft(environment=[MagneticTorque(dipole=M_B, field=B0, radius=R0, axis=axis)]))
    tau, Q = registry.resolve(model).generalized_force(0.0, aligned_state(model), orbit)
    return tau, orbit


@pytest.mark.parametrize("axis, B_dir_B, factor", [((0.0, 0.0, -1.0), (1.0, 0.0, 0.0), 1.0),
                                                    ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), 2.0)],
                         ids=["equatorial", "polar"])
def test_torque_is_m_cross_B(axis, B_dir_B, factor):
    tau, orbit = _tau(axis)
    k = B0 * (R0 / orbit.a) ** 3
    B_B = factor * k * np.array(B_dir_B)
    expected = np.cross(M_B, B_B)
    np.testing.assert_allclose(tau, expected, rtol=1e-13, atol=1e-13 * np.abs(expected).max())


def test_the_dipole_field_falls_as_the_inverse_cube():
    a = np.array([0.0, 0.0, -1.0])
    r1, r2 = np.array([7.0e6, 0.0, 0.0]), np.array([14.0e6, 0.0, 0.0])
    assert np.linalg.norm(field_N(B0, R0, a, r1)) / np.linalg.norm(field_N(B0, R0, a, r2)) == pytest.approx(8.0,
                                                                                                         rel=1e-14)
    # on the axis the field is twice the equatorial one, along the axis
    np.testing.assert_allclose(field_N(B0, R0, a, np.array([0.0, 0.0, R0])), 2 * B0 * a, rtol=1e-14)


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_simulate_rigid_hub_accelerates_as_I_inverse_m_cross_B():
    model, orbit = built(spacecraft(environment=[MagneticTorque(dipole=M_B, field=B0, radius=R0)]))
    r = simulate(model, orbit, 1.0, output_interval=1.0, engine="c", x0=aligned_state(model))
    assert r.status == 0, r.message
    k = B0 * (R0 / orbit.a) ** 3
    expected = np.cross(M_B, (k, 0.0, 0.0)) / np.array(I_B)
    got = np.array([r.column(f"alpha_{a}")[0] for a in "xyz"])
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-10 * np.abs(expected).max())
