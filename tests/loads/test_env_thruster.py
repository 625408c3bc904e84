"""Thrusters: angular impulse through simulate, generalized forces on a flexible member.

Rigid hub (principal I_B, CM at O_c), gravity off, spinning at the orbit rate about x_B.  A
thruster of thrust T at r = (0, 1, 0) along z_B gives the couple r x F = T x_B about the CM: the
inertial angular momentum stays along x_B and grows by the angular impulse T r dt while it fires.
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.problems import ConfigError
from flexfmu.config.model import Modes
from flexfmu.dynamics import eom
from flexfmu.loads import registry
from flexfmu.loads.thruster import Thruster
from flexfmu.simulate import simulate

from envload_cases import I_B, aligned_state, built, plate_along_y, spacecraft

T, ARM = 0.4, 1.0


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_angular_impulse_of_a_scheduled_thruster():
    thr = Thruster(thrust=T, position=(0.0, ARM, 0.0), direction=(0.0, 0.0, 1.0), on=((1.0, 2.5), (3.0, 3.5)))
    model, orbit = built(spacecraft(actuators=[thr]))
    r = simulate(model, orbit, 4.0, output_interval=0.25, engine="c", x0=aligned_state(model))
    assert r.status == 0, r.message
    H = np.column_stack([r.column(f"H_{a}") for a in "xyz"])
    on = np.clip(r.t - 1.0, 0.0, 1.5) + np.clip(r.t - 3.0, 0.0, 0.5)          # seconds fired by t
    np.testing.assert_allclose(H[:, 0], H[0, 0] + T * ARM * on, rtol=0, atol=1e-10)
    assert np.abs(H[:, 1:]).max() < 1e-10
    # delta omega = I^-1 (angular impulse); alpha_x = T ARM / I_xx while it fires, 0 off
    assert r.column("omega_x")[-1] - r.column("omega_x")[0] == pytest.approx(T * ARM * 2.0 / I_B[0], rel=1e-9)
    firing = ((r.t >= 1.0) & (r.t < 2.5)) | ((r.t >= 3.0) & (r.t < 3.5))
    np.testing.assert_allclose(r.column("alpha_x"), np.where(firing, T * ARM / I_B[0], 0.0), rtol=0, atol=1e-12)


def test_a_thruster_through_the_cm_gives_no_torque_and_the_throttle_scales_it():
    thr = Thruster(thrust=T, position=(0.0, 0.0, 0.0), direction=(1.0, 1.0, 0.0))
    model, orbit = built(spacecraft(actuators=[thr]))
    env = registry.resolve(model)
    tau, _ = env.generalized_force(0.0, aligned_state(model), orbit)
    assert np.abs(tau).max() == 0.0
    thr = Thruster(thrust=T, position=(0.0, 2.0, 0.0), direction=(0.0, 0.0, 1.0), throttle=0.25)
    model, orbit = built(spacecraft(actuators=[thr]))
    tau, _ = registry.resolve(model).generalized_force(0.0, aligned_state(model), orbit)
    np.testing.assert_allclose(tau, [0.25 * T * 2.0, 0.0, 0.0], rtol=1e-15)


def test_tip_thruster_on_a_flexible_plate_loads_its_mode():
    # Q = Phi_tip . F - S . F / M: the tip-normalized mode takes F (less the CM share)
    plate = plate_along_y(1.0, 4.0, 1.0, 2.0, modes=Modes(z=1), EI=5e3)
    thr = Thruster(thrust=T, member="P", position=(4.0, 0.0, 0.0), direction=(0.0, 0.0, 1.0))
    model, orbit = built(spacecraft([plate], actuators=[thr]))
    x = aligned_state(model)
    tau, Q = registry.resolve(model).generalized_force(0.0, x, orbit)
    mt = eom.mass_terms(model, eom.kinematics(model, 0.0, x[7:8], x[8:9]))
    F = np.array([0.0, 0.0, T])
    assert Q[0] == pytest.approx(T - mt.S_p[:, 0] @ F / model.mass, rel=1e-13)
    np.testing.assert_allclose(tau, np.cross(np.array([0.0, 5.0, 0.0]) - mt.r_c, F), rtol=1e-13)


def test_schedule_checks():
    with pytest.raises(ConfigError, match=r"on\[1\].*before the previous interval ends"):
        Thruster(thrust=1.0, on=((0.0, 2.0), (1.0, 3.0)))
    with pytest.raises(ConfigError, match=r"on\[0\].*0 <= start < end"):
        Thruster(thrust=1.0, on=((2.0, 1.0),))
    thr = Thruster(thrust=1.0, throttle=0.5, on=((1.0, 2.0),))
    assert (thr.throttle_at(0.99), thr.throttle_at(1.0), thr.throttle_at(1.99), thr.throttle_at(2.0)) == \
        (0.0, 0.5, 0.5, 0.0)


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_thruster_in_free_flight():
    # no orbit (mu = h = 0): the loads see the CM at rest; a couple T r about x from rest gives
    # omega_x = T r t / I_xx and H_x = T r t exactly
    import dataclasses

    from flexfmu.config.model import OrbitSpec

    thr = Thruster(thrust=T, position=(0.0, ARM, 0.0), direction=(0.0, 0.0, 1.0), on=((0.0, 2.0),))
    sc = dataclasses.replace(spacecraft(actuators=[thr]), orbit=OrbitSpec(type="free"))
    model, orbit = built(sc)
    r = simulate(model, orbit, 3.0, output_interval=0.5, engine="c", x0=aligned_state(model, omega=(0.0, 0.0, 0.0)))
    assert r.status == 0, r.message
    fired = np.clip(r.t, 0.0, 2.0)
    np.testing.assert_allclose(r.column("H_x"), T * ARM * fired, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.column("omega_x"), T * ARM * fired / I_B[0], rtol=0, atol=1e-14)


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_angular_impulse_r_cross_F_in_free_flight_from_an_offset_centre_of_mass():
    # an isotropic hub (I about its CM c = (0.1, -0.2, 0.3)) at rest in free flight; a thruster at
    # r with a skew direction d fires T over [0, 2) s: the couple (r - c) x T d keeps its direction
    # (the body turns about it), so H = (r - c) x F min(t, 2) and omega = H / I, in B and in N.
    # (Its delta-v F t / m is not a state of the model: the CM keeps its orbit, docs/model.md.)
    import dataclasses

    from flexfmu.config.model import CentralBody, OrbitSpec

    I, c, r = 150.0, np.array([0.1, -0.2, 0.3]), np.array([0.5, 1.0, -0.4])
    d = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    thr = Thruster(thrust=T, position=tuple(r), direction=tuple(d), on=((0.0, 2.0),))
    sc = dataclasses.replace(spacecraft(actuators=[thr]), orbit=OrbitSpec(type="free"),
                             central=CentralBody(50.0, (I, I, I, 0.0, 0.0, 0.0), cm=tuple(c)))
    model, orbit = built(sc)
    r_ = simulate(model, orbit, 3.0, output_interval=0.25, engine="c", x0=aligned_state(model, omega=(0.0, 0.0, 0.0)))
    assert r_.status == 0, r_.message
    tau = np.cross(r - c, T * d)
    assert abs(tau @ d) < 1e-15 and np.abs(tau).min() > 0.05          # skew: every axis takes a share
    fired = np.clip(r_.t, 0.0, 2.0)[:, None]
    H = np.column_stack([r_.column(f"H_{a}") for a in "xyz"])
    w = np.column_stack([r_.column(f"omega_{a}") for a in "xyz"])
    np.testing.assert_allclose(H, tau * fired, rtol=0, atol=1e-12)
    np.testing.assert_allclose(w, tau * fired / I, rtol=0, atol=1e-14)
