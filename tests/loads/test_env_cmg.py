"""Control moment gyro (flexfmu/loads/cmg.py): the gyroscopic torque and the total momentum.

Rigid hub at rest in N (omega = 0), gravity off; rotor J Omega along a0 = x_B at delta = 0, gimbal
axis g = z_B turning at delta' = r: h = J Omega (cos delta, sin delta, 0) and the body feels
-dh/dt - omega x h, at t = 0 the gyroscopic torque -J Omega r y_B.  With no external torque the
inertial angular momentum of body and rotor, C_NB (H_B + h_B), is constant.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu import native
from flexfmu.problems import ConfigError
from flexfmu.dynamics.attitude import quat_to_dcm
from flexfmu.loads import registry
from flexfmu.loads.cmg import ControlMomentGyro, momentum_B
from flexfmu.loads.envbase import orbit_frame
from flexfmu.simulate import simulate

from envload_cases import I_B, aligned_state, built, spacecraft

J, OMEGA, RATE = 0.05, 600.0, 0.2         # kg m^2, rad/s (30 N m s), rad/s


def _cmg(**kw):
    return ControlMomentGyro(**({"rotor_inertia": J, "speed": OMEGA, "rate": RATE} | kw))


def test_gyroscopic_torque_at_rest():
    model, orbit = built(spacecraft(actuators=[_cmg(gimbal_angle=0.3)]))
    tau, _ = registry.resolve(model).generalized_force(0.0, aligned_state(model, omega=(0.0, 0.0, 0.0)), orbit)
    a = np.array([math.cos(0.3), math.sin(0.3), 0.0])
    np.testing.assert_allclose(tau, -J * OMEGA * RATE * np.cross([0.0, 0.0, 1.0], a), rtol=1e-14, atol=1e-15)


def test_body_rate_coupling_is_minus_omega_cross_h():
    model, orbit = built(spacecraft(actuators=[_cmg(rate=0.0)]))
    w = np.array([0.01, -0.02, 0.03])
    tau, _ = registry.resolve(model).generalized_force(0.0, aligned_state(model, omega=w), orbit)
    np.testing.assert_allclose(tau, -np.cross(w, [J * OMEGA, 0.0, 0.0]), rtol=1e-14)


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_total_angular_momentum_is_conserved_while_the_gimbal_turns():
    cmg = _cmg(on=((1.0, 4.0),))
    model, orbit = built(spacecraft(actuators=[cmg]))
    r = simulate(model, orbit, 6.0, output_interval=0.25, engine="c", x0=aligned_state(model, omega=(0.0, 0.0, 0.0)),
                 rtol=1e-11, atol=1e-14)
    assert r.status == 0, r.message
    par = registry.resolve(model).loads[0].par
    H_B = np.column_stack([r.column(f"H_{a}") for a in "xyz"])
    q = np.column_stack([r.column(f"q{i}") for i in range(4)])
    total = np.array([orbit_frame(orbit.state_scalar(float(t))[0]) @ quat_to_dcm(qi)
                      @ (h + momentum_B(par, cmg.angle_at(t))) for t, qi, h in zip(r.t, q, H_B)])
    np.testing.assert_allclose(total, np.tile(total[0], (len(r.t), 1)), rtol=0, atol=1e-10 * J * OMEGA)
    # and the body took up a large share of it (not a vacuous constant): |H_B| ~ J Omega delta
    assert np.linalg.norm(H_B[-1]) > 0.3 * J * OMEGA * RATE * 3.0
    # alpha at t = 1 (the gimbal starts, the body still at rest): -J Omega r / I_yy about y
    i = int(np.searchsorted(r.t, 1.0))
    assert r.column("alpha_y")[i] == pytest.approx(-J * OMEGA * RATE / I_B[1], rel=1e-9)
    assert r.column("alpha_y")[0] == 0.0


def test_cmg_checks():
    with pytest.raises(ConfigError, match="spin_axis: must be perpendicular to gimbal_axis"):
        _cmg(spin_axis=(1.0, 0.0, 1.0))
    with pytest.raises(ConfigError, match="member: a CMG sits on the central body"):
        _cmg(member="B1")
    cmg = _cmg(gimbal_angle=0.1, on=((1.0, 2.0), (3.0, 5.0)))
    assert cmg.angle_at(0.5) == 0.1 and cmg.angle_at(4.0) == pytest.approx(0.1 + RATE * 2.0, rel=1e-15)
    assert (cmg.rate_at(2.0), cmg.rate_at(3.0)) == (0.0, RATE)
