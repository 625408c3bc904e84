"""The native spacecraft FMUs as FMI 2.0 model exchange: fmpy's CVode against flexfmu.simulate
with the deployment's time events, the velocity jump at an event, the tumble-limit event
indicator, and the directional derivatives (finite differences in C) against central
differences of fmi2GetDerivatives and against flexfmu's linearization."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest
from fmpy import simulate_fmu
from native_fmu_helpers import OK, at_times, peak_error, reference, short_deploy_overrides, short_deploy_values

from flexfmu.config import load_spacecraft
from flexfmu.dynamics.invariants import velocity_jump
from flexfmu.dynamics.linear import EulerForm, linearize
from flexfmu.dynamics.structure import build
from flexfmu.propagate import jump_lengths

REL = 1e-8


def test_sfu_cvode_with_time_events_matches_simulate(native_fmus):
    """20 s of the shortened B1 deployment with CVode (BDF, rtol 1e-12): the FMU announces the
    breakpoints (nextEventTime) and applies the velocity jumps at the events."""
    names = ["pitch", "B1.tip", "B2.tip", "B1.length", "B2.length"]
    res = simulate_fmu(str(native_fmus["sfu"]), fmi_type="ModelExchange", stop_time=20.0, output_interval=0.02,
                       relative_tolerance=1e-12, output=names,
                       start_values={**short_deploy_values(), "pitch0": 0.01, "B1.tip0": 0.01})
    ref = reference("sfu", {**short_deploy_overrides(), "pitch": 0.01, "B1.tip_z": 0.01}, 20.0, 0.1)
    idx = at_times(res, ref.t)
    for name in names:
        assert peak_error(res[name][idx], ref.column(name)) <= REL, name
    # the events are in the result (fmpy records a row before and after each)
    assert np.count_nonzero(np.abs(res["time"] - 2.0) < 1e-9) == 2
    assert np.count_nonzero(np.abs(res["time"] - 12.0) < 1e-9) == 2


def test_pmc_cvode_matches_simulate(native_fmus):
    names = ["pitch", "Bc.tip_y"]
    res = simulate_fmu(str(native_fmus["pmc"]), fmi_type="ModelExchange", stop_time=10.0, output_interval=0.02,
                       relative_tolerance=1e-12, output=names, start_values={"Bc.tip_y0": 0.01})
    ref = reference("pmc", {"Bc.tip_y": 0.01}, 10.0, 0.1)
    idx = at_times(res, ref.t)
    for name in names:
        assert peak_error(res[name][idx], ref.column(name)) <= REL, name


def _me(make, **values):
    i = make(kind="me")
    i.fmu.setupExperiment(startTime=0.0)
    i.fmu.enterInitializationMode()
    i.set(**values)
    i.fmu.exitInitializationMode()
    return i


def test_a_time_event_applies_the_momentum_conserving_velocity_jump(make):
    i = _me(make, **short_deploy_values(), pitch0=0.01, **{"B1.tip0": 0.01})
    info = i.new_discrete_states()
    assert info.nextEventTimeDefined and info.nextEventTime == 2.0          # the deployment starts
    assert not info.valuesOfContinuousStatesChanged and not info.terminateSimulation
    i.fmu.enterContinuousTimeMode()
    x = i.states()
    i.fmu.setTime(2.0)                          # the state at the event: the one the integrator reached
    i.set_states(x)
    i.fmu.enterEventMode()
    info = i.new_discrete_states()
    assert info.valuesOfContinuousStatesChanged
    assert info.nextEventTimeDefined and info.nextEventTime == 12.0         # ... and stops
    y = i.states()
    model = build(load_spacecraft("sfu", overrides={**short_deploy_overrides(), "B1.tip_z": 0.01}))
    # the FMU's breakpoint convention, "exact": l(tb) with the one-sided rates (flexfmu.propagate)
    expected = velocity_jump(model, 2.0, x, *jump_lengths(model, 2.0, "exact"))
    assert np.all(y[:4] == x[:4])                                            # attitude unchanged
    assert np.max(np.abs(y - expected)) <= 1e-12 * np.max(np.abs(expected[4:]))
    jump = np.max(np.abs(expected - x))
    assert jump > 0 and np.max(np.abs(y - x)) == pytest.approx(jump, rel=1e-6)   # the rates did jump
    again = i.new_discrete_states()                                          # handled once
    assert not again.valuesOfContinuousStatesChanged and np.array_equal(i.states(), y)
    assert "velocity jump is applied" in i.text()


def test_the_tumble_indicator_and_the_termination(make, native_fmus):
    i = _me(make, pitch0=0.01, tumble_limit=0.5)
    i.new_discrete_states()
    i.fmu.enterContinuousTimeMode()
    assert i.indicator() == pytest.approx(0.5 - 0.01, abs=1e-15)            # limit - max(|pitch|, |roll|, |yaw|)
    messages = []
    res = simulate_fmu(str(native_fmus["sfu"]), fmi_type="ModelExchange", stop_time=300.0, output_interval=1.0,
                       start_values={"pitch0": 0.01, "pitch_rate0": 2e-3, "tumble_limit": 0.05},
                       output=["pitch"], logger=lambda *a: messages.append(a[-1].decode() if isinstance(a[-1], bytes)
                                                                            else str(a[-1])))
    t_end = res["time"][-1]
    assert t_end < 300.0                                                     # terminateSimulation
    assert abs(res["pitch"][-1]) == pytest.approx(0.05, abs=1e-6)            # at the crossing (CVode's root)
    assert np.all(np.abs(res["pitch"][:-1]) < 0.05 + 1e-6)
    assert any("tumbling: |pitch|" in m and "terminateSimulation" in m for m in messages), messages


def _events_logged(make, logging, categories):
    i = make(kind="me", logging=logging)
    if categories is not None:
        i.fmu.setDebugLogging(True, categories)
    i.init(**short_deploy_values())
    i.new_discrete_states()
    i.fmu.enterContinuousTimeMode()
    i.fmu.setTime(2.0)
    i.fmu.enterEventMode()
    assert i.new_discrete_states().valuesOfContinuousStatesChanged
    return [m for _, c, m in i.messages if c == "logEvents"]


def test_event_messages_follow_the_log_categories(make):
    assert _events_logged(make, False, None) == []                       # loggingOn = false
    assert _events_logged(make, True, ["logStatusError"]) == []           # another category
    logged = _events_logged(make, True, ["logEvents"])
    assert logged == ["time event at t = 2 s: deployment breakpoint 2 s, the velocity jump is applied"]
    assert len(_events_logged(make, True, None)) == 1                     # all categories


def _vr_lists(i):
    states = [v for v in i.md.modelVariables if v.name.startswith("state.")]
    ders = [v for v in i.md.modelVariables if v.name.startswith("der(state.")]
    return [v.valueReference for v in states], [v.valueReference for v in ders]


def _jacobian_fmu(i, unknown, known):
    J = np.zeros((len(unknown), len(known)))
    for j, k in enumerate(known):
        J[:, j] = i.fmu.getDirectionalDerivative(unknown, [k], [1.0])
    return J


def test_directional_derivatives_match_central_differences_of_the_derivatives(make):
    """At a generic state mid-deployment: d x_dot / d x and d x_dot / d u from
    fmi2GetDirectionalDerivative against central differences of fmi2GetDerivatives."""
    i = _me(make, **short_deploy_values(), pitch0=0.02, roll0=-0.01, **{"B1.tip0": 0.01, "B2.tip0": -0.004})
    i.new_discrete_states()
    i.fmu.enterContinuousTimeMode()
    i.fmu.setTime(5.0)                   # between the breakpoints (the event at 2 s is due: handle it first)
    i.fmu.enterEventMode()
    i.new_discrete_states()
    i.fmu.enterContinuousTimeMode()
    rng = np.random.default_rng(3)
    x = i.states()
    x[4:7] += 1e-4 * rng.standard_normal(3)
    x[7:] += 1e-3 * rng.standard_normal(x.size - 7)
    i.set_states(x)
    i.set(torque_ctrl_x=0.01, torque_dist_z=-0.02)
    sv, dv = _vr_lists(i)
    inputs = i.vr("torque_ctrl_x", "torque_dist_y", "B1.z1.Q", "theta_dot")
    J = _jacobian_fmu(i, dv, sv + inputs)
    nom = np.zeros(i.nx)
    i.fmu.getNominalsOfContinuousStates(i._ptr(nom), i.nx)
    ref = np.zeros_like(J)
    for j in range(i.nx):
        h = 1e-5 * max(abs(x[j]), nom[j])
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        i.set_states(xp)
        fp = i.derivatives()
        i.set_states(xm)
        ref[:, j] = (fp - i.derivatives()) / (xp[j] - xm[j])
    i.set_states(x)
    for k, name in enumerate(["torque_ctrl_x", "torque_dist_y", "B1.z1.Q", "theta_dot"]):
        u0 = i.get(name)[0]
        h = 1e-5 * max(abs(u0), 1e-3 if name == "theta_dot" else 1.0)
        i.set(**{name: u0 + h})
        fp = i.derivatives()
        i.set(**{name: u0 - h})
        ref[:, i.nx + k] = (fp - i.derivatives()) / (2 * h)
        i.set(**{name: u0})
    scale = np.max(np.abs(ref), axis=0)
    assert np.all(scale > 0)
    assert np.all(np.max(np.abs(J - ref), axis=0) <= 1e-6 * scale)
    # and the directional form: J . d in one call equals the sum of the columns
    d = rng.standard_normal(len(sv))
    assert np.allclose(i.fmu.getDirectionalDerivative(dv, sv, list(d)), J[:, :len(sv)] @ d, rtol=1e-12, atol=1e-18)


def test_directional_derivatives_match_the_linearization(make):
    """At the gravity-gradient equilibrium of the SFU with fixed pedals: the FMU's Jacobians in
    the quaternion state, J_x and J_u, against flexfmu's linearization in the Euler-angle state
    (A, B): with x = g(x_e) and G = dg/dx_e, x' = G x_e' gives J_x G = G A and J_u = G B there
    (x_e' = 0)."""
    fixed = {"B1.deploy.enabled": False, "B2.deploy.enabled": False}
    sc = load_spacecraft("sfu", overrides=fixed)
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    lin = linearize(model, orbit)
    _, thd, thdd, _, n2 = orbit.state_scalar(0.0)
    form = EulerForm(model, thd, thdd, n2)
    xe = lin.x_op
    G = np.zeros((model.layout.size, xe.size))
    for j in range(xe.size):
        h = 1e-6 * max(1e-3, abs(xe[j]))
        d = np.zeros_like(xe)
        d[j] = h
        G[:, j] = (form.to_state(xe + d) - form.to_state(xe - d)) / (2 * h)
    i = _me(make, **{"B1.deploy_enabled": False, "B2.deploy_enabled": False})
    i.new_discrete_states()
    i.fmu.enterContinuousTimeMode()
    i.set_states(form.to_state(xe))
    sv, dv = _vr_lists(i)
    Jx = _jacobian_fmu(i, dv, sv)
    Ju = _jacobian_fmu(i, dv, i.vr("torque_ctrl_x", "torque_ctrl_y", "torque_ctrl_z", "B1.z1.Q", "B2.z1.Q"))
    GA, GB = G @ lin.A, G @ lin.B
    assert np.max(np.abs(Jx @ G - GA)) <= 1e-6 * np.max(np.abs(GA))
    assert np.max(np.abs(Ju - GB)) <= 1e-6 * np.max(np.abs(GB))
    assert np.max(np.abs(i.derivatives())) <= 1e-12                          # it is an equilibrium


def test_model_exchange_refuses_co_simulation_calls_and_the_reverse(make):
    me = _me(make)
    do_step = me.fmu.dll.fmi2DoStep
    do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert do_step(me.fmu.component, 0.0, 1.0, 1) == 3
    assert me.last().startswith("fmi2DoStep refused: not allowed in state Event Mode (FMI 2.0 model exchange "
                                "allows it in: no state of this instance)")
    assert me.call("terminate") == OK
    assert me.call("enterContinuousTimeMode") == 3 and "not allowed in state Terminated" in me.last()


def test_non_finite_input_is_refused_at_set_in_model_exchange(make):
    i = _me(make)
    assert i.call("setReal", i.vr("torque_dist_x"), [float("inf")]) == 3
    assert "fmi2SetReal: non-finite input torque_dist_x = inf; nothing set" in i.last()
    assert i.get("torque_dist_x") == [0.0]
