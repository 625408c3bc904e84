"""A CMG's gimbal angle as a state (issue 14; flexfmu/loads/cmg.py eq. G4).

With ``gimbal = "state"`` the gimbal angle delta is the auxiliary state '<name>.gimbal_angle' [rad]
from ``gimbal_angle``, d delta/dt = the one input '<name>.gimbal_rate' (``rate``/``on`` drive it in
simulate).  Closed forms and invariants:

- the same rate history as the prescribed mode gives the same run (1e-12 of every output's peak);
- a constant rate command: delta = delta0 + rate t (1e-12);
- the gyroscopic torque J Omega delta' (a x g), a = cos delta a0 + sin delta (g x a0), exact at
  omega = 0 and on a craft held still by a huge inertia along a run (I alpha);
- free flight: C_NB (H_B + h_B(delta)) is conserved (1e-10 of J Omega) while the gimbal turns;
- the compiled twin (fl_cmg.c) equals the reference to 1e-12, derivative of delta included; its
  data check takes a row's input count from its mode (3 inputs prescribed, 1 with the state).
"""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config.model import CentralBody, Member, Modes, Options, OrbitSpec, Spacecraft
from flexfmu.dynamics.attitude import quat_to_dcm
from flexfmu.dynamics.structure import build
from flexfmu.loads import native as lnative, registry
from flexfmu.loads.cmg import ControlMomentGyro, momentum_B
from flexfmu.loads.envbase import orbit_frame
from flexfmu.loads.native import NativeLoads
from flexfmu.loads.thruster import Thruster
from flexfmu.propagate import initial_state
from flexfmu.simulate import simulate

from envload_cases import U, aligned_state, built, spacecraft

needs_core = pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
J, OMEGA, RATE, DELTA0 = 0.05, 600.0, 0.2, 0.3          # kg m^2, rad/s (30 N m s), rad/s, rad
G_B, A0_B = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
ON = ((1.0, 4.0), (5.0, 6.5))


def _cmg(**kw) -> ControlMomentGyro:
    return ControlMomentGyro(**({"rotor_inertia": J, "speed": OMEGA, "rate": RATE, "gimbal_angle": DELTA0,
                                 "gimbal": "state"} | kw))


def _axis(delta: float) -> np.ndarray:
    """a(delta) for g = z, a0 = x (eq. G1)."""
    return math.cos(delta) * A0_B + math.sin(delta) * np.cross(G_B, A0_B)


def _beam() -> Member:
    return Member("B1", "Bc", "beam", 6.0, U(1.5), position=(0.5, 0.0, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
                  EI_y=U(800.0), EI_z=U(1200.0), modes=Modes(y=1, z=1), damping_ratio=0.01)


def _free(actuators, inertia=(100.0, 120.0, 140.0, 3.0, -2.0, 1.0), members=()) -> Spacecraft:
    return Spacecraft("cmgfree", CentralBody(80.0, inertia), tuple(members), orbit=OrbitSpec(type="free"),
                      options=Options(gravity=False, stiffening=False), actuators=tuple(actuators))


# ------------------------------------------------------------------ the description and its layout
def test_state_mode_declares_one_state_and_only_the_rate_input():
    model, orbit = built(spacecraft(actuators=[_cmg(name="g")]))
    lay = model.layout
    assert [(a.name, a.unit, a.scale) for a in lay.aux_states] == [("g.gimbal_angle", "rad", 1.0)]
    env = registry.resolve(model)
    assert env.input_names == ("g.gimbal_rate",)
    assert list(env.inputs_at(0.0)) == [RATE]
    assert [v.name for v in env.fmu_inputs()] == ["g.gimbal_rate"]
    np.testing.assert_array_equal(initial_state(model, orbit)[lay.aux], [DELTA0])
    # the prescribed CMG keeps its three inputs and no state
    pm, _ = built(spacecraft(actuators=[_cmg(name="g", gimbal="prescribed")]))
    assert pm.layout.n_aux == 0
    assert registry.resolve(pm).input_names == ("g.gimbal_angle", "g.gimbal_rate", "g.gimbal_epoch")
    assert ControlMomentGyro().gimbal == "prescribed"


def test_the_scheduled_rate_drives_the_input():
    env = registry.resolve(built(spacecraft(actuators=[_cmg(on=ON)]))[0])
    assert [float(env.inputs_at(t)[0]) for t in (0.5, 1.0, 3.9, 4.0, 5.5, 7.0)] == [0.0, RATE, RATE, 0.0, RATE, 0.0]
    assert env.breaks(10.0) == [1.0, 4.0, 5.0, 6.5]


# ------------------------------------------------------------------ torque: closed forms and the C twin
@pytest.mark.parametrize("delta", [0.0, 0.3, -2.1])
def test_gyroscopic_torque_from_the_state_and_the_rate_input(delta):
    model, orbit = built(spacecraft(actuators=[_cmg()]))
    env = registry.resolve(model)
    x = aligned_state(model, omega=(0.0, 0.0, 0.0))
    x[model.layout.aux] = delta
    u = np.array([-0.35])
    tau, _ = env.generalized_force(0.0, x, orbit, u)
    np.testing.assert_allclose(tau, J * OMEGA * -0.35 * np.cross(_axis(delta), G_B), rtol=0, atol=1e-14 * J * OMEGA)
    assert np.linalg.norm(tau) == pytest.approx(J * OMEGA * 0.35, rel=1e-14)       # a x g is a unit vector
    np.testing.assert_array_equal(env.aux_derivative(0.0, x, orbit, u), [-0.35])


def test_state_and_prescribed_give_the_same_reference_forces():
    """At a state whose delta is the prescribed delta(t) the two modes' torques agree (the same
    arithmetic: delta_e + rate (t - t) = delta(t) exactly; 1e-14, not bitwise, for BLAS kernels that
    round by the arrays' alignment)."""
    model, orbit = built(spacecraft([_beam()], actuators=[_cmg(on=ON)]))
    pm, _ = built(spacecraft([_beam()], actuators=[_cmg(on=ON, gimbal="prescribed")]))
    env, penv = registry.resolve(model), registry.resolve(pm)
    spec = env.loads[0].spec
    rng = np.random.default_rng(5)
    for t in (0.5, 2.0, 4.5, 5.7):
        x = rng.normal(size=model.layout.size) * 0.05
        x[0:4] = rng.normal(size=4)
        x[model.layout.aux] = spec.angle_at(t)
        tau, Q = env.generalized_force(t, x, orbit)
        tau_p, Q_p = penv.generalized_force(t, x[:pm.layout.size], orbit)
        np.testing.assert_allclose(tau, tau_p, rtol=0, atol=1e-14 * np.abs(tau_p).max())
        np.testing.assert_allclose(Q, Q_p, rtol=0, atol=1e-14 * np.abs(Q_p).max())
        assert np.abs(tau_p).max() > 0.1 * J * OMEGA * 0.005            # the gimbal acts (omega x h at least)


def _mixed():
    """A flexible craft on an eccentric orbit with a delta-v thruster (3 states), a prescribed CMG and
    two CMGs with states: the gimbal states sit at aux offsets 3 and 4, the inputs interleave."""
    hub = CentralBody(400.0, (300.0, 250.0, 200.0, 12.0, -8.0, 5.0), cm=(0.1, -0.05, 0.08))
    act = (Thruster(thrust=0.7, member="B1", position=(5.0, 0.1, 0.0), direction=(0.0, 1.0, 1.0), delta_v=True),
           _cmg(name="a", gimbal_axis=(0.0, 1.0, 1.0), spin_axis=(1.0, 0.0, 0.0)),
           _cmg(name="p", gimbal="prescribed", rate=-0.1, gimbal_angle=1.0),
           _cmg(name="b", rotor_inertia=0.02, speed=-900.0, gimbal_axis=(1.0, 0.0, 0.0), spin_axis=(0.0, 0.6, 0.8)))
    return build(Spacecraft("cmgmix", hub, (_beam(),), orbit=OrbitSpec(a=7.2e6, eccentricity=0.05, true_anomaly=0.4),
                            options=Options(stiffening=True, gravity=True, quadrature=8), actuators=act))


@needs_core
def test_native_derivative_matches_the_reference():
    model = _mixed()
    orbit = model.spacecraft.orbit.to_orbit()
    env = registry.resolve(model)
    lay = model.layout
    assert [a.name for a in lay.aux_states][3:] == ["a.gimbal_angle", "b.gimbal_angle"]
    assert env.input_names == ("thruster1.throttle", "a.gimbal_rate", "p.gimbal_angle", "p.gimbal_rate",
                               "p.gimbal_epoch", "b.gimbal_rate")
    core = native.Core(model)
    loads = NativeLoads(env, orbit)
    rng = np.random.default_rng(17)
    for t in (0.0, 3.3, 812.5):
        x = rng.normal(size=lay.size) * 0.01
        x[0:4] = rng.normal(size=4)
        x[lay.aux] = rng.normal(size=lay.n_aux) * np.array([1e-3] * 3 + [1.0] * 2)
        u = env.inputs_at(t) + np.array([0.0, 0.13, 0.05, 0.02, 0.7, -0.31])
        loads.set_inputs(u)
        xd_c, _ = loads.evaluate(core, t, x, orbit)
        xd_p = env.reference_derivative(t, x, orbit, u)
        np.testing.assert_allclose(xd_c, xd_p, rtol=0, atol=1e-12 * np.abs(xd_p).max())
        # the gimbal states' derivatives are their rate inputs, exactly
        assert list(xd_c[lay.aux][3:]) == [u[1], u[5]]
        # and their angles reach the couple: another delta changes omega_dot
        x2 = x.copy()
        x2[lay.aux.start + 3] += 0.5
        assert np.abs(loads.evaluate(core, t, x2, orbit)[0][lay.omega] - xd_c[lay.omega]).max() > 1e-6


def _check(iv, dv, u):
    lib = lnative._lib()
    rec, err = lnative._Env(), ctypes.create_string_buffer(512)
    rc = lib.fl_init(ctypes.addressof(rec), iv.ctypes.data, iv.size, dv.ctypes.data, dv.size, u.ctypes.data, err, 512)
    return rc, err.value.decode()


@needs_core
@pytest.mark.parametrize("gimbal,n_inputs,ok", [("state", 1, True), ("prescribed", 2, False), ("prescribed", 3, True)],
                         ids=["state-1", "prescribed-2", "prescribed-3"])
def test_c_data_check_takes_the_input_count_from_the_mode(gimbal, n_inputs, ok):
    """fl_init: a CMG row with its state reads 1 input, one without 3 (the header's n_inputs bounds them)."""
    model, _ = built(spacecraft(actuators=[_cmg(gimbal=gimbal)]))
    lib = lnative._lib()
    iv, dv = registry.resolve(model).packed(lambda k: lib.fl_kind_index(k.encode()))
    iv = iv.copy()
    iv[7] = n_inputs                                   # the header's n_inputs
    rc, msg = _check(iv, dv, np.zeros(3))
    if ok:
        assert (rc, msg) == (0, "")
    else:
        assert rc == 1 and "load 0 (cmg) has its facets, parameters, inputs or states outside the data" in msg, msg


@needs_core
def test_c_data_check_refuses_a_cmg_row_with_other_states():
    model, _ = built(spacecraft(actuators=[_cmg()]))
    lib = lnative._lib()
    iv, dv = registry.resolve(model).packed(lambda k: lib.fl_kind_index(k.encode()))
    iv = iv.copy()
    row = registry.FL_HEADER_INTS
    assert (iv[row + 6], iv[row + 7]) == (1, 0)
    iv[row + 6] = 2
    iv[8] = 2                                          # the header's n_aux: the count, not the range, is wrong
    rc, msg = _check(iv, dv, np.zeros(1))
    assert rc == 1 and "load 0 (cmg) has 2 states, its kind 1 or none" in msg, msg


# ------------------------------------------------------------------ runs
@needs_core
def test_state_mode_equals_the_prescribed_mode_for_the_same_rate_history():
    """Not bitwise: the extra state changes the integrator's error norm (its RMS over the components),
    so the steps differ; at rtol 1e-13 the runs agree to ~1e-13 of each output's peak (measured 1.1e-13
    on B1.z1_rate), and delta(t) to round-off."""
    sc_s = spacecraft([_beam()], actuators=[_cmg(on=ON)])
    sc_p = spacecraft([_beam()], actuators=[_cmg(on=ON, gimbal="prescribed")])
    (ms, orbit), (mp, _) = built(sc_s), built(sc_p)
    x0 = aligned_state(mp, omega=(0.01, -0.005, 0.008))
    rs = simulate(ms, orbit, 8.0, output_interval=0.25, engine="c", x0=np.concatenate([x0, [DELTA0]]), rtol=1e-13)
    rp = simulate(mp, orbit, 8.0, output_interval=0.25, engine="c", x0=x0, rtol=1e-13)
    assert rs.status == 0 and rp.status == 0, (rs.message, rp.message)
    np.testing.assert_array_equal(rs.t, rp.t)
    spec = sc_s.actuators[0]
    np.testing.assert_allclose(rs.column("cmg1.gimbal_angle"), [spec.angle_at(t) for t in rs.t], rtol=0, atol=1e-12)
    compared = 0
    for name in rp.names:
        if name == "t":
            continue
        ref = rp.column(name)
        peak = np.abs(ref).max()
        assert np.abs(rs.column(name) - ref).max() <= 1e-12 * peak, name
        compared += 1
    assert compared > 20
    # the gimbal motion mattered: it turned the craft and bent the beam
    assert np.abs(rp.column("H_y")).max() > 0.3 * J * OMEGA * RATE * 3.0
    assert np.ptp(rp.column("B1.tip_y")) > 1e-5


@needs_core
@pytest.mark.parametrize("engine", ["c", "python"])
def test_constant_rate_command_turns_the_gimbal_linearly(engine):
    model = build(_free([_cmg(rate=-0.25, gimbal_angle=-0.4)]))
    r = simulate(model, model.spacecraft.orbit.to_orbit(), 8.0, output_interval=0.5, engine=engine, rtol=1e-11)
    assert r.status == 0, r.message
    np.testing.assert_allclose(r.column("cmg1.gimbal_angle"), -0.4 - 0.25 * r.t, rtol=0, atol=1e-12)
    assert r.column("cmg1.gimbal_angle")[-1] == pytest.approx(-2.4, rel=1e-12)


@needs_core
def test_gyroscopic_torque_on_a_craft_held_still():
    """Hub inertia 1e12 kg m^2: omega stays < 1e-10 rad/s, so I alpha = J Omega delta' (a(delta) x g)
    along the run (the omega x h and omega x I omega terms are < 1e-9 of it), delta from the state."""
    big = 1e12
    model, orbit = built(spacecraft(actuators=[_cmg(on=ON)], inertia=(big, big, big), hub_mass=1e6))
    r = simulate(model, orbit, 7.0, output_interval=0.25, engine="c", x0=np.concatenate(
        [aligned_state(model, omega=(0.0, 0.0, 0.0))[:model.layout.aux.start], [DELTA0]]), rtol=1e-11)
    assert r.status == 0, r.message
    spec = model.spacecraft.actuators[0]
    torque = big * np.column_stack([r.column(f"alpha_{a}") for a in "xyz"])
    closed = np.array([J * OMEGA * spec.rate_at(t) * np.cross(_axis(spec.angle_at(t)), G_B) for t in r.t])
    np.testing.assert_allclose(torque, closed, rtol=0, atol=1e-8 * J * OMEGA * RATE)
    assert np.linalg.norm(closed, axis=1).max() == pytest.approx(J * OMEGA * RATE, rel=1e-12)      # it acted
    assert (np.abs(closed[(r.t > 4.0) & (r.t < 5.0)]).max(), np.abs(torque[r.t < 1.0]).max()) == (0.0, 0.0)


@needs_core
def test_total_angular_momentum_is_conserved_in_free_flight():
    """No external torque: C_NB (H_B + h_B(delta)) is constant while the state delta turns under the
    rate command, the body tumbling (products of inertia, a flexible beam)."""
    model = build(_free([_cmg(on=ON, gimbal_axis=(0.0, 1.0, 1.0), spin_axis=(1.0, 0.0, 0.0))], members=(_beam(),)))
    orbit = model.spacecraft.orbit.to_orbit()
    x0 = initial_state(model, orbit)
    x0[model.layout.omega] = (0.02, -0.01, 0.015)
    r = simulate(model, orbit, 8.0, output_interval=0.25, engine="c", x0=x0, rtol=1e-12)
    assert r.status == 0, r.message
    par = registry.resolve(model).loads[0].par
    H_B = np.column_stack([r.column(f"H_{a}") for a in "xyz"])
    q = np.column_stack([r.column(f"q{i}") for i in range(4)])
    delta = r.column("cmg1.gimbal_angle")
    total = np.array([orbit_frame(orbit.state_scalar(float(t))[0]) @ quat_to_dcm(qi) @ (h + momentum_B(par, d))
                      for t, qi, h, d in zip(r.t, q, H_B, delta)])
    np.testing.assert_allclose(total, np.tile(total[0], (len(r.t), 1)), rtol=0, atol=1e-10 * J * OMEGA)
    assert delta[-1] == pytest.approx(DELTA0 + RATE * 4.5, rel=1e-12)        # the gimbal turned 0.9 rad
    assert np.linalg.norm(H_B[-1] - H_B[0]) > 0.3 * J * OMEGA                 # and the body took up momentum
