"""The integration loop in C (src/flexfmu/native/c/propagate.c) and its Python side
(flexfmu.propagate): one C call integrates a chunk with DOP853, breakpoints, velocity
jumps, the tumble event and the output samples.

Checked against:
- today's scipy path (flexfmu.simulate.simulate, scipy's DOP853 over the numba right-hand
  side), on the same sample grid, to 1e-9 of each output's peak: B1 shortened (deployment
  start and stop inside the run), A1, a hub with two hinged panels in orbit, an eccentric
  orbit (theta_dot and mu / R^3 from the Kepler solve in C).  The two take the same steps
  (simulate_native restarts the integrator where simulate restarts scipy's solver), so they
  differ only by round-off amplified through the step-size control, measured 2e-10 .. 6e-10;
- invariants: the angular momentum about the CM in the inertial frame through a free
  deployment (gravity off, no torque), and the generalized momenta across a velocity jump;
- invariants.velocity_jump (the reference) for the jump applied in C;
- a dense scipy run's crossing of the tumble limit;
- closed forms: a rigid body under a held torque, orbit.py's KeplerOrbit.state_scalar.
Units: SI, times in s.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexfmu.config import load_spacecraft
from flexfmu.config.model import (CentralBody, Distribution, Initial, Joint, Member, Modes, Options, OrbitSpec,
                                  Profile, Spacecraft, Wheel)
from flexfmu.dynamics.attitude import dcm_to_euler, quat_to_dcm
from flexfmu.dynamics.eom import Inputs, derivative, lengths_at
from flexfmu.dynamics.invariants import velocity_jump
from flexfmu.dynamics.structure import build
from flexfmu.orbit import KeplerOrbit
from flexfmu.propagate import Propagator, deployment_breakpoints
from flexfmu.simulate import CHUNKS, _segments, chunk_edges, sample_times, simulate, simulate_native

from native_cases import core_available  # noqa: F401

pytestmark = pytest.mark.usefixtures("core_available")
U = Distribution.uniform


# ------------------------------------------------------------------ models
def hinged_panels(**initial) -> Spacecraft:
    """A hub with two rigid 3 m panels on torsional hinges about z (100 N m/rad), in a
    90-minute circular orbit with gravity gradient."""
    panels = tuple(
        Member(name, "Bc", "rigid", 3.0, U(10.0), position=(0.0, s, 0.0), axis=(0, s, 0), normal=(0, 0, 1),
               width=0.0, joint=Joint("hinge", axis=(0.0, 0.0, 1.0), stiffness=100.0, damping=0.5, initial=a))
        for name, s, a in (("P1", 1.0, 0.05), ("P2", -1.0, -0.03)))
    return Spacecraft("hinged", CentralBody(750.0, (900.0, 800.0, 600.0, 0.0, 0.0, 0.0)), panels,
                      orbit=OrbitSpec(period=5400.0), initial=Initial(**initial),
                      options=Options(gravity=True, quadrature=8))


def free_deployer(profile: Profile) -> Spacecraft:
    """Gravity off: a hub with a deploying plate (two bending modes), a hinged beam and a
    torque-mode wheel; the angular momentum about the CM is conserved."""
    members = (
        Member("D", "Bc", "plate", 9.0, U(2.0), position=(0.2, 1.0, 0.0), axis=(0, 1, 0), normal=(0, 0, 1),
               width=1.0, EI_z=U(2e3), EI_y=U(4e3), modes=Modes(y=1, z=1), damping_ratio=0.01, deploy=profile),
        Member("H", "Bc", "beam", 2.0, U(3.0), position=(0.0, -1.0, 0.3), axis=(0, -1, 0), normal=(1, 0, 0),
               EI_y=U(800.0), modes=Modes(y=1), joint=Joint("hinge", (0, 0, 1), 60.0, 0.5, initial=0.05)),
    )
    return Spacecraft("free", CentralBody(600.0, (300.0, 250.0, 280.0, 2.0, 1.0, -1.5), cm=(0.0, 0.1, 0.0)),
                      members, wheels=(Wheel("w", (1, 0, 1), 0.2, 30.0),),
                      options=Options(stiffening=True, gravity=False, quadrature=8))


def deploy(start: float, duration: float) -> dict:
    return {f"{b}.deploy.{k}": v for b in ("B1", "B2") for k, v in (("start", start), ("duration", duration))}


def spinning(model, w=(0.02, -0.01, 0.03)) -> np.ndarray:
    """A state with attitude identity, rates w [rad/s], coordinates 0.01 and the wheel speeds."""
    lay = model.layout
    x = np.zeros(lay.size)
    x[0] = 1.0
    x[lay.omega] = w
    x[lay.p] = 0.01
    x[lay.wheels] = [wh.speed for wh in model.spacecraft.wheels]
    return x


# ------------------------------------------------------------------ against today's scipy path
# B1 shortened: the pedals deploy 3 -> 9.7 m over [20, 220] s inside a 300 s run, from a
# 1 mrad pitch.  (From the exact zero-libration equilibrium the pre-deployment rest is a
# state where the numba right-hand side is exactly zero and the scipy run stays at rest, while
# any round-off seeds the pedal mode the error control does not see below its absolute
# tolerance (1e-10 m): both are within the tolerance, but not comparable at 1e-9 of the tiny
# alpha_x peak.)
AGREEMENT = {
    "B1-short": (lambda: load_spacecraft("sfu", overrides={**deploy(20.0, 200.0), "pitch": 1e-3}), 300.0),
    "A1": (lambda: load_spacecraft("pmc", overrides={"Bc.tip_y": 0.01}), 0.02 * 5562.8),
    "hinged-panels": (lambda: hinged_panels(pitch=0.02, roll=0.01, yaw_rate=1e-4), 200.0),
    "eccentric": (lambda: load_spacecraft("sfu", overrides={**deploy(20.0, 200.0), "orbit.eccentricity": 0.03,
                                                             "orbit.true_anomaly": 0.5, "pitch": 0.01}), 300.0),
}


def output_scale(res) -> np.ndarray:
    """Per output its peak |value| over the run, floored at 1e-6 of the largest peak among the
    outputs of the same unit: an output that is zero in exact arithmetic (roll in an in-plane
    case peaks at 1e-28, round-off) has no peak to be relative to."""
    peak = np.abs(res.y).max(axis=0)
    units = np.array(res.units)
    family = np.array([peak[units == u].max() for u in units])
    return np.maximum(peak, 1e-6 * family)


@pytest.mark.parametrize("case", list(AGREEMENT))
def test_agrees_with_the_scipy_path_to_1e9_of_each_peak(case):
    make, stop = AGREEMENT[case]
    sc = make()
    model, orbit = build(sc), sc.orbit.to_orbit()
    ref = simulate(model, orbit, stop, output_interval=1.0, method="DOP853", engine="python")
    got = simulate_native(model, orbit, stop, output_interval=1.0)
    assert ref.status == 0 and got.status == 0, (ref.message, got.message)
    assert got.names == ref.names and got.units == ref.units
    np.testing.assert_array_equal(got.t, ref.t)
    err = np.abs(got.y - ref.y).max(axis=0) / output_scale(ref)
    worst = int(np.argmax(err))
    # 1e-9 of each peak; 1e-8 for the hinged panels, whose hinge rates start at 0 with the tight
    # energy-scaled absolute tolerance (3e-15 rad/s, docs/model.md "Absolute tolerances"): the
    # initial-step estimate then rests on round-off-sized differences of the two right-hand sides,
    # and the engines' steps differ by the integration error of the first seconds (4.4e-9 of the
    # alpha_z peak, constant after t = 5 s), not by round-off
    bound = 1e-8 if case == "hinged-panels" else 1e-9
    assert err[worst] <= bound, f"{ref.names[worst]} differs by {err[worst]:.3g} of its peak"
    np.testing.assert_allclose(got.states, ref.states, rtol=0, atol=bound * np.abs(ref.states).max())
    inner = [b for b, _ in deployment_breakpoints(model, stop) if b > 0]
    if case in ("B1-short", "eccentric"):       # the jumps at the deployment's start and stop are inside
        assert inner == [20.0, 220.0]


def test_chunks_are_simulates_segments():
    """simulate_native ends its C calls where simulate restarts scipy's solver: the breakpoints
    and 1/50 of the run (what makes a restarted run take the same steps)."""
    for profile, stop in ((Profile(3.0, 9.0, 200.0, 10.0), 300.0), (Profile(9.0, 3.0, 33.3, 7.7, 0.05), 100.0),
                          (Profile(3.0, 9.0, 200.0, 0.0), 150.0)):
        model = build(free_deployer(profile))
        prop = Propagator(model)
        assert chunk_edges([b for b, _ in prop.breakpoints], stop) == _segments(model, stop)[0]


def test_sample_grid_is_simulates_with_the_final_state():
    """The grid of simulate (0, dt, ..., and stop_time itself when it is not a multiple)."""
    sc = hinged_panels(pitch=0.01)
    model, orbit = build(sc), sc.orbit.to_orbit()
    res = simulate_native(model, orbit, 10.5, output_interval=1.0)
    np.testing.assert_array_equal(res.t, sample_times(10.5, 1.0))
    assert res.t[-1] == 10.5 and res.t.size == 12 and res.samples_planned == 12
    assert res.t_reached == 10.5 and res.status == 0


# ------------------------------------------------------------------ conservation and jumps
def inertial_momentum(prop, res) -> np.ndarray:
    """H in N (= O when theta_dot = 0): C_OB(q) H_B per sample."""
    ih = [prop.names.index(f"H_{a}") for a in "xyz"]
    return np.array([quat_to_dcm(x[:4] / np.linalg.norm(x[:4])) @ y[ih] for x, y in zip(res.states, res.samples)])


def test_angular_momentum_is_conserved_through_a_free_deployment():
    """Gravity off, no torque: H about the CM (the C outputs H_x, H_y, H_z, rotated to the
    inertial frame) stays constant to 1e-9 of |H| across the deployment's start (t = 10 s, a
    velocity jump), the extrusion and its stop (t = 110 s, another jump)."""
    model = build(free_deployer(Profile(3.0, 9.0, 100.0, 10.0)))
    prop = Propagator(model, convention="exact")
    x0 = prop.jump(0.0, spinning(model))
    ts = np.linspace(0.0, 150.0, 151)
    res = prop.advance(x0, 0.0, 150.0, theta_dot=0.0, n2=0.0, sample_times=ts)
    assert res.ok and res.stats.jumps == 2 and res.samples.shape == (151, prop.n_outputs)
    H = inertial_momentum(prop, res)
    assert np.linalg.norm(H[0]) > 1.0
    dev = np.linalg.norm(H - H[0], axis=1).max() / np.linalg.norm(H[0])
    assert dev <= 1e-9, f"|H(t) - H(0)| reaches {dev:.3g} |H|"
    i_len = prop.names.index("D.length")
    assert res.samples[10, i_len] == 3.0 and res.samples[110, i_len] == 9.0 and res.samples[60, i_len] == 6.0


@pytest.mark.parametrize("convention", ["simulate", "exact"])
def test_velocity_jump_in_c_is_invariants_velocity_jump(convention):
    """The state a call returns at a constant-velocity start (end_jump True) is the state
    before it (end_jump False) after invariants.velocity_jump, to 1e-12 of the jump, with the
    lengths of the convention: at tb -+ eps (simulate.py's) or l(tb) with one-sided rates."""
    model = build(free_deployer(Profile(3.0, 9.0, 100.0, 10.0)))
    prop = Propagator(model, convention=convention)
    x0 = spinning(model)
    tb, eps = 10.0, 1e-9 * 10.0
    before = prop.advance(x0, 0.0, tb, theta_dot=0.0, n2=0.0, end_jump=False)
    prop.reset_step()
    after = prop.advance(x0, 0.0, tb, theta_dot=0.0, n2=0.0)
    assert before.ok and after.ok and before.stats.jumps == 0 and after.stats.jumps == 1
    np.testing.assert_array_equal(before.x[:4], after.x[:4])
    lb, la = lengths_at(model, tb - eps), lengths_at(model, tb + eps)
    if convention == "exact":
        l0 = lengths_at(model, tb)[0]
        lb, la = (l0, lb[1], lb[2]), (l0, la[1], la[2])
    ref = velocity_jump(model, tb, before.x, lb, la)
    jump = np.abs(ref - before.x).max()
    assert jump > 1e-4                                      # a real jump of the rates
    assert np.abs(after.x - ref).max() <= 1e-12 * jump
    if convention == "exact":                               # the momenta are continuous to round-off
        pi_b, _ = prop.core.momentum(tb, before.x, lb)
        pi_a, _ = prop.core.momentum(tb, after.x, la)
        assert np.abs(pi_a - pi_b).max() <= 1e-13 * np.abs(pi_b).max()


def test_exact_convention_samples_at_a_start_see_the_moving_material():
    """Exact convention: the sample at a constant-velocity start (after its jump) takes the
    profile's right limit, so its kinetic energy is the limit of the later samples' (so do the
    "simulate" convention's samples since the breakpoint-sample fix; its jump differs)."""
    model = build(free_deployer(Profile(3.0, 9.0, 100.0, 10.0)))
    prop = Propagator(model, convention="exact")
    x0 = prop.jump(0.0, spinning(model))
    ts = np.array([10.0, 10.0 + 1e-7, 10.0 + 2e-7])
    res = prop.advance(x0, 0.0, 11.0, theta_dot=0.0, n2=0.0, sample_times=ts)
    T = res.samples[:, prop.names.index("kinetic_energy")]
    limit = 2.0 * T[1] - T[2]                               # linear extrapolation to t = 10 s
    assert abs(T[0] - limit) <= 1e-9 * abs(T[0])


def test_breakpoints_are_the_profiles_and_restart_the_integrator():
    model = build(free_deployer(Profile(3.0, 9.0, 100.0, 10.0, acceleration=0.005)))
    prop = Propagator(model)
    assert prop.breakpoints == deployment_breakpoints(model, math.inf)
    assert [j for _, j in prop.breakpoints] == [False] * 4      # trapezoidal: no velocity jump
    tb = prop.breakpoints[1][0]                                  # end of the acceleration
    x0 = spinning(model)
    res = prop.advance(x0, 0.0, tb, theta_dot=0.0, n2=0.0)
    assert res.ok and res.t == tb and res.stats.jumps == 0
    assert res.stats.h_next == 0.0 and prop.step == 0.0        # restarted: the next step is selected anew
    mid = prop.advance(res.x, tb, tb + 5.0, theta_dot=0.0, n2=0.0)
    assert mid.ok and mid.stats.h_next > 0.0
    cv = Propagator(build(free_deployer(Profile(3.0, 9.0, 100.0, 10.0))))
    assert cv.breakpoints == [(10.0, True), (110.0, True)]


# ------------------------------------------------------------------ tumble
def test_tumble_limit_stops_at_a_dense_scipy_runs_crossing():
    """|roll| rises through 0.2 rad: the call returns 'tumbled' at the crossing of a scipy
    DOP853 run at rtol 1e-12 (event located on its dense output), to 1e-7 s."""
    sc = hinged_panels(pitch=0.01, roll_rate=0.01)
    model, orbit = build(sc), sc.orbit.to_orbit()
    lim = 0.2
    prop = Propagator(model, orbit=orbit, tumble_limit=lim)
    x0 = prop.initial_state()
    ts = np.arange(0.0, 60.0, 0.5)
    res = prop.advance(x0, 0.0, 60.0, sample_times=ts)
    u = Inputs.zero(model)

    def f(t, y):
        _, thd, _, _, n2 = orbit.state_scalar(t)
        return derivative(model, t, y, u, thd, n2)[0]

    def g(t, y):
        pitch, roll, _ = dcm_to_euler(quat_to_dcm(y[:4] / np.linalg.norm(y[:4])))
        return max(abs(pitch), abs(roll)) - lim

    g.terminal, g.direction = True, 1
    sol = solve_ivp(f, (0.0, 60.0), x0, method="DOP853", rtol=1e-12, atol=1e-14, events=g)
    t_ref = float(sol.t_events[0][0])
    assert res.status == "tumbled" and 10.0 < res.t < 60.0
    assert abs(res.t - t_ref) <= 1e-7
    assert "|roll|" in res.message and "tumble_limit = 0.2 rad" in res.message
    roll = dcm_to_euler(quat_to_dcm(res.x[:4] / np.linalg.norm(res.x[:4])))[1]
    assert 0.0 <= roll - lim <= 1e-12
    assert res.samples.shape[0] == int(np.sum(ts <= res.t))          # no sample after the crossing
    # already beyond the limit: tumbled at once, the sample at t only
    again = prop.advance(res.x, res.t, res.t + 1.0, sample_times=[res.t, res.t + 0.5])
    assert again.status == "tumbled" and again.t == res.t and again.samples.shape[0] == 1
    assert again.stats.steps == 0


# ------------------------------------------------------------------ continuity, inputs, statuses
def test_step_size_carries_over_from_call_to_call():
    """40 calls of 5 s (each continuing with the step the previous one proposed) take at most
    1.1 x the steps of one call and cost no accuracy: against a converged run (rtol 1e-13),
    the split run's error is that of the one call (within 1.5 x, per state component), the
    two differ by less than that error, and by less than 1e-9 of the state's scale."""
    sc = hinged_panels(pitch=0.02, roll=0.01, yaw_rate=1e-4)
    model, orbit = build(sc), sc.orbit.to_orbit()
    ts = np.linspace(0.0, 200.0, 201)
    one = Propagator(model, orbit=orbit)
    x0 = one.initial_state()
    ref = one.advance(x0, 0.0, 200.0, sample_times=ts)
    conv = Propagator(model, 1e-13, 1e-16, orbit=orbit).advance(x0, 0.0, 200.0, sample_times=ts)
    split = Propagator(model, orbit=orbit)
    x, steps, hs, states = x0, 0, [], []
    edges = np.linspace(0.0, 200.0, 41)
    for a, b in zip(edges[:-1], edges[1:]):
        r = split.advance(x, a, b, sample_times=ts[((ts > a) | (a == 0.0)) & (ts <= b)])
        assert r.ok and r.t == b
        x, steps = r.x, steps + r.stats.steps
        hs.append(r.stats.h_next)
        states.append(r.states)
    states = np.vstack(states)
    assert steps <= 1.1 * ref.stats.steps
    assert min(hs) > 0.05 * max(hs)              # no call restarts from a tiny initial step
    e_one = np.abs(ref.states - conv.states).max(axis=0)
    e_split = np.abs(states - conv.states).max(axis=0)
    diff = np.abs(states - ref.states).max(axis=0)
    assert np.all(e_split <= 1.5 * e_one + 1e-16), e_split / e_one
    assert np.all(diff <= e_one + 1e-16), diff / e_one
    assert diff.max() <= 1e-9 * np.abs(ref.states).max()
    assert split.step == hs[-1]
    split.reset_step()
    assert split.step == 0.0
    split.step = 0.25
    assert split.step == 0.25


def test_held_orbit_values_equal_a_circular_kepler_orbit():
    """For e = 0 the orbit in C gives the held values themselves: the two runs are equal."""
    sc = hinged_panels(pitch=0.02)
    model, orbit = build(sc), sc.orbit.to_orbit()
    _, thd, _, _, n2 = orbit.state_scalar(0.0)
    a, b = Propagator(model, orbit=orbit), Propagator(model)
    x0 = a.initial_state()
    ts = np.linspace(0.0, 30.0, 7)
    ra = a.advance(x0, 0.0, 30.0, sample_times=ts)
    rb = b.advance(x0, 0.0, 30.0, theta_dot=thd, n2=n2, sample_times=ts)
    np.testing.assert_array_equal(ra.x, rb.x)
    np.testing.assert_array_equal(ra.samples, rb.samples)


def test_held_torque_spins_up_a_rigid_body_as_the_closed_form():
    """A rigid principal-axis body, gravity off, torque tau about x: omega_x = tau t / I_xx."""
    sc = Spacecraft("rigid", CentralBody(100.0, (20.0, 30.0, 40.0, 0.0, 0.0, 0.0)), (),
                    options=Options(gravity=False))
    model = build(sc)
    prop = Propagator(model)
    x0 = np.zeros(model.layout.size)
    x0[0] = 1.0
    u = Inputs(np.array([0.5, 0.0, 0.0]), np.zeros(0), np.zeros(0))
    ts = np.array([0.0, 1.0, 4.0, 10.0])
    res = prop.advance(x0, 0.0, 10.0, u, theta_dot=0.0, n2=0.0, sample_times=ts)
    i = prop.names.index("omega_x")
    np.testing.assert_allclose(res.samples[:, i], 0.5 * ts / 20.0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(res.samples[:, prop.names.index("alpha_x")], 0.025, rtol=1e-12)


def test_integration_failure_is_a_status_with_the_state_reached():
    sc = hinged_panels(pitch=0.02)
    model, orbit = build(sc), sc.orbit.to_orbit()
    prop = Propagator(model, orbit=orbit, max_steps=5)
    x0 = prop.initial_state()
    res = prop.advance(x0, 0.0, 100.0, sample_times=np.linspace(0.0, 100.0, 101))
    assert res.status == "failed" and not res.ok
    assert "integration failed at t = " in res.message and "max_steps = 5" in res.message
    assert 0.0 < res.t < 100.0 and np.all(np.isfinite(res.x))
    assert res.samples.shape[0] == int(np.sum(np.linspace(0.0, 100.0, 101) <= res.t))
    assert res.stats.steps + res.stats.rejected == 5


def test_kepler_in_c_is_orbit_state_scalar():
    """theta, theta_dot, R and mu / R^3 of the C Kepler solve equal KeplerOrbit.state_scalar
    to round-off, circular to e = 0.999, over several revolutions and negative times."""
    prop = Propagator(build(hinged_panels()))
    ts = np.concatenate([np.linspace(-6000.0, 20000.0, 301), [1e6, 3.3e7]])
    for e in (0.0, 1e-3, 0.05, 0.3, 0.7, 0.95, 0.999):
        for nu0 in (0.0, 2.0, -1.3):
            orbit = KeplerOrbit.from_period(5400.0, e=e, nu0=nu0)
            prop.set_orbit(orbit)
            got = np.array([prop.orbit_state(t) for t in ts])
            ref = np.array([[s[0], s[1], s[3], s[4]] for s in map(orbit.state_scalar, ts)])
            np.testing.assert_allclose(got, ref, rtol=2e-15, atol=0, err_msg=f"e = {e}, nu0 = {nu0}")


# ------------------------------------------------------------------ simulate_native: chunks, stop, sink
def test_progress_sink_and_a_stop_between_chunks_keep_what_was_computed():
    sc = hinged_panels(pitch=0.02)
    model, orbit = build(sc), sc.orbit.to_orbit()
    fractions, chunks = [], []
    full = simulate_native(model, orbit, 50.0, output_interval=0.5, progress=fractions.append,
                           sink=lambda t, y: chunks.append((t.copy(), y.copy())))
    assert full.status == 0 and len(fractions) == CHUNKS and fractions[-1] == 1.0
    assert fractions == sorted(fractions)
    np.testing.assert_array_equal(np.concatenate([c[0] for c in chunks]), full.t)
    np.testing.assert_array_equal(np.vstack([c[1] for c in chunks]), full.y)
    calls = []
    stopped = simulate_native(model, orbit, 50.0, output_interval=0.5,
                              should_stop=lambda: calls.append(1) or len(calls) > 10)
    assert stopped.status == -2 and stopped.verdict == "interrupted"
    assert stopped.t_reached == 10.0 and stopped.t[-1] == 10.0 and stopped.t.size == 21
    np.testing.assert_array_equal(stopped.y, full.y[:21])
    assert any("80 of 101 planned samples not computed" in w for w in stopped.warnings)

    def ctrl_c(fraction):
        if fraction > 0.3:
            raise KeyboardInterrupt

    cut = simulate_native(model, orbit, 50.0, output_interval=0.5, progress=ctrl_c)
    assert cut.status == -2 and "interrupted at t = 16" in cut.message
    assert cut.t[-1] == 16.0 and np.array_equal(cut.y, full.y[:cut.t.size])


def test_simulate_native_ends_a_tumbling_run_with_status_1():
    sc = hinged_panels(pitch=0.01, roll_rate=0.01)
    model, orbit = build(sc), sc.orbit.to_orbit()
    res = simulate_native(model, orbit, 60.0, output_interval=1.0, tumble_limit=0.2)
    assert res.status == 1 and "tumbling: |roll|" in res.message
    assert 10.0 < res.t_reached < 60.0 and res.t[-1] <= res.t_reached
