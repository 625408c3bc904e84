"""Deployment and retrieval in free space: conservation of angular momentum
about the centre of mass and of mass, and the length profiles.

A plate deploys 3 -> 9.7 m at constant velocity, starting at t = 1.3 s (the
velocity jumps at start and stop, handled by simulate's momentum-conserving
impulse); a beam retracts 8 -> 4 m with a trapezoidal velocity profile.  Both
bend.  No gravity, no torque: the inertial angular momentum about the CM is
constant although the inertia changes several-fold.

simulate's frame O rotates at the orbit rate theta_dot (it is only a
kinematic frame with gravity off), so the inertial components are
H_N = R_x(theta(t)) C_OB(q) H_B with theta = n t (circular, nu0 = 0).

At exactly a breakpoint time the state (before/after the jump) and the
profile velocity are ambiguous, so the output grid (multiples of 0.5 s)
avoids every breakpoint.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.config.model import (CentralBody, Distribution, Initial, Member, Modes, Options, Profile,
                                  Spacecraft)
from flexfmu.dynamics.attitude import quat_to_dcm, rot_x
from flexfmu.dynamics.eom import kinematics, mass_terms
from flexfmu.dynamics.invariants import invariants
from flexfmu.dynamics.structure import build
from flexfmu.propagate import deployment_breakpoints
from flexfmu.simulate import simulate

U = Distribution.uniform
PLATE = Profile(3.0, 9.7, 50.3, start=1.3)                       # 0.1332 m/s, jumps at 1.3 and 51.6 s
BEAM = Profile(8.0, 4.0, 40.7, start=5.1, acceleration=0.05)      # trapezoid 5.1 .. 45.8 s
STOP = 58.0
DT = 0.5


def spacecraft() -> Spacecraft:
    hub = CentralBody(100.0, (50.0, 40.0, 60.0, 2.0, -1.0, 3.0), cm=(0.05, 0.02, -0.03))
    plate = Member("B1", "Bc", "plate", 10.0, U(2.0), position=(0.6, 0.1, 0.0), axis=(1, 0, 0),
                   normal=(0, 0, 1), width=1.2, EI_z=U(300.0), modes=Modes(z=1), deploy=PLATE,
                   initial_modes=(0.01,))
    beam = Member("B2", "Bc", "beam", 8.0, U(1.0), position=(-0.5, 0.0, 0.2), axis=(-1, 0, 1),
                  normal=(1, 0, 1), EI_y=U(600.0), EI_z=U(900.0), modes=Modes(y=1, z=1), deploy=BEAM,
                  initial_modes=(-0.01, 0.005))
    return Spacecraft("deploying", hub, (plate, beam),
                      initial=Initial(pitch_rate=0.01, roll_rate=-0.02, yaw_rate=0.015),
                      options=Options(gravity=False, quadrature=8))


def expected_length(t, prof: Profile):
    """Independent profile: constant velocity, or accelerate / cruise /
    decelerate with |a| and the cruise speed v solving v (T - v / a) = |dl|."""
    l0, l1, T, t0, a = prof.from_length, prof.to_length, prof.duration, prof.start, prof.acceleration
    sgn = math.copysign(1.0, l1 - l0)
    d = abs(l1 - l0)
    tau = np.clip(np.asarray(t, float) - t0, 0.0, T)
    if a is None:
        return l0 + sgn * d * tau / T
    v = (a * T - math.sqrt(a * a * T * T - 4.0 * a * d)) / 2.0
    ta = v / a
    s = np.where(tau < ta, 0.5 * a * tau ** 2,
                 np.where(tau <= T - ta, 0.5 * a * ta ** 2 + v * (tau - ta), d - 0.5 * a * (T - tau) ** 2))
    return l0 + sgn * s


@pytest.fixture(scope="module")
def run():
    sc = spacecraft()
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    bps = [t for t, _ in deployment_breakpoints(model, STOP)]
    # guard the sampling assumption: no breakpoint on the output grid
    assert all(abs(t / DT - round(t / DT)) > 1e-3 for t in bps), bps
    assert [j for _, j in deployment_breakpoints(model, STOP)].count(True) == 2   # start and stop jumps
    res = simulate(model, orbit, STOP, output_interval=DT, rtol=1e-11)
    assert res.success, res.message
    return model, orbit, res


def test_angular_momentum_about_cm_is_conserved(run):
    model, orbit, res = run
    H = []
    for t, x in zip(res.t, res.states):
        theta = orbit.state_scalar(float(t))[0]
        H.append(rot_x(theta) @ quat_to_dcm(x[0:4]) @ invariants(model, float(t), x).H_B)
    H = np.array(H)
    assert res.t[-1] == pytest.approx(STOP)
    # before, during (both profiles, all phases) and after the motion;
    # rtol 1e-11 gives ~1e-9; a missing mass-flux or jump term gives ~1e-2
    err = np.linalg.norm(H - H[0], axis=1) / np.linalg.norm(H[0])
    assert err.max() < 1e-7, (res.t[np.argmax(err)], err.max())


def test_inertia_changes_but_mass_is_constant(run):
    model, _, res = run
    n = model.layout.n
    J, mass = [], []
    for t, x in zip(res.t, res.states):
        kin = kinematics(model, float(t), x[7:7 + n], x[7 + n:7 + 2 * n])
        J.append(mass_terms(model, kin).J)
        mass.append(kin.m.sum())
    J = np.array(J)
    # the test above is not trivial: the inertia changes a lot (> 10 %)
    assert np.linalg.norm(J[-1] - J[0]) > 0.1 * np.linalg.norm(J[0])
    # deployed + stowed material: total mass exact to round-off
    expected = 100.0 + 2.0 * 10.0 + 1.0 * 8.0
    assert model.mass == pytest.approx(expected, rel=1e-14)
    np.testing.assert_allclose(mass, expected, rtol=1e-13)


def test_length_outputs_follow_the_profiles(run):
    _, _, res = run
    t = res.t
    np.testing.assert_allclose(res.column("B1.length"), expected_length(t, PLATE), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.column("B2.length"), expected_length(t, BEAM), rtol=0, atol=1e-12)
    # sanity of the reference itself: end points and continuity of the trapezoid
    assert expected_length(BEAM.end, BEAM) == pytest.approx(4.0, abs=1e-12)
    assert res.column("B1.length")[-1] == pytest.approx(9.7, abs=1e-12)
    assert res.column("B2.length")[-1] == pytest.approx(4.0, abs=1e-12)
    assert res.column("B1.length")[0] == 3.0 and res.column("B2.length")[0] == 8.0
