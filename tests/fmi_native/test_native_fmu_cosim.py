"""The native spacecraft FMUs as FMI 2.0 co-simulation: agreement with flexfmu.simulate, the
parameters applied in C, FMU states, and the statuses of docs/fmu-status.md."""
from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from native_fmu_helpers import (DISCARD, ERROR, OK, at_times, peak_error, reference, short_deploy_overrides,
                                short_deploy_values)

from flexfmu.config import load_spacecraft
from flexfmu.dynamics.structure import build
from flexfmu.simulate import simulate

REL = 1e-8          # |FMU - simulate| <= REL * peak |simulate|, both at rtol 1e-12
# below these the signals are at the integrators' absolute tolerances (1e-12 on the quaternion,
# 1e-10 m on the elastic coordinates), where 1e-8 of a tiny peak is not resolved
FLOOR = {"rad": 1e-11, "m": 1e-9}


def assert_agrees(values, ref_column, unit, what):
    err = float(np.max(np.abs(np.asarray(values) - np.asarray(ref_column))))
    assert err <= REL * float(np.max(np.abs(ref_column))) + FLOOR[unit], (what, err)


UNIT = {"pitch": "rad", "roll": "rad", "yaw": "rad"}
NAMES = ["pitch", "B1.tip", "B2.tip", "B1.length", "B2.length"]


def test_sfu_deployment_with_both_breakpoints_matches_simulate(native_fmus):
    """20 s of a shortened B1 deployment (both pedals 3 m -> 3.5 m from 2 s to 12 s, velocity
    jumps at both ends), pitch 0.01 rad, B1 tip 1 cm, through fmpy.simulate_fmu, step 0.1 s."""
    start = {**short_deploy_values(), "pitch0": 0.01, "B1.tip0": 0.01, "rtol": 1e-12}
    res = simulate_fmu(str(native_fmus["sfu"]), stop_time=20.0, step_size=0.1, output_interval=0.1,
                       start_values=start, output=NAMES)
    ref = reference("sfu", {**short_deploy_overrides(), "pitch": 0.01, "B1.tip_z": 0.01}, 20.0, 0.1)
    idx = at_times(res, ref.t)
    for name in NAMES:
        assert peak_error(res[name][idx], ref.column(name)) <= REL, name
    assert ref.column("B1.length")[-1] == pytest.approx(3.5, abs=1e-12)      # the deployment is in the run


def test_pmc_boom_tip_matches_simulate(native_fmus):
    """PMC (study A1): power boom tip 1 cm in the local vertical, 20 s, step 0.5 s.  The study's
    outputs to 1e-8 of peak; the other members' tips (peaks ~1e-4 m) to the integrator's
    absolute tolerance of the elastic coordinates (1e-10 m) instead."""
    names = ["pitch", "roll", "Bc.tip_y", "boom_tip.acc_y", "boom_tip.acc_z"]
    small = ["B1.tip_y", "B1.tip_z", "B2.tip", "B9.tip"]
    res = simulate_fmu(str(native_fmus["pmc"]), stop_time=20.0, step_size=0.5, output_interval=0.5,
                       start_values={"Bc.tip_y0": 0.01, "rtol": 1e-12}, output=names + small)
    ref = reference("pmc", {"Bc.tip_y": 0.01}, 20.0, 0.5)
    for name in names[:3]:
        assert peak_error(res[name], ref.column(name)) <= REL, name
    for name in names[3:]:      # accelerations: second derivatives of the coordinates, 10x the error
        assert peak_error(res[name], ref.column(name)) <= 10 * REL, name
    for name in small:
        assert_agrees(res[name], ref.column(name), "m", name)


def test_variable_communication_steps_match_simulate(make):
    steps = [0.5, 1.5, 2.0, 0.25, 0.75, 3.0, 1.0, 5.0, 0.25, 9.75]       # to 24 s, across both breakpoints
    i = make().init(**short_deploy_values(), pitch0=0.01, rtol=1e-12, **{"B2.tip0": -0.005})
    ts, ys = [0.0], [i.get(*NAMES)]
    for dt in steps:
        i.step(dt)
        ts.append(i.t)
        ys.append(i.get(*NAMES))
    ref = reference("sfu", {**short_deploy_overrides(), "pitch": 0.01, "B2.tip_z": -0.005}, ts[-1], 0.25)
    idx = np.round(np.array(ts) / 0.25).astype(int)
    ys = np.array(ys)
    for k, name in enumerate(NAMES):
        assert peak_error(ys[:, k], ref.column(name)[idx]) <= REL, name


# parameters the C wrapper applies itself (no Python): each case against simulate with the
# same configuration overrides
PARAMETER_CASES = {
    "damping-ratios": ({"B1.damping_ratio": 0.05, "B2.damping_ratio": 0.2, "B1.tip0": 0.01},
                       {"B1.damping_ratio": 0.05, "B2.damping_ratio": 0.2, "B1.tip_z": 0.01}),
    "B2-disabled-at-its-from": ({"B2.deploy_enabled": False, "B2.deploy_from": 3.2},
                                {"B2.deploy.enabled": False, "B2.deploy.from": 3.2}),
    "trapezoidal-profile": ({"B1.deploy_acceleration": 0.05, "B2.deploy_acceleration": 0.02},
                            {"B1.deploy.acceleration": 0.05, "B2.deploy.acceleration": 0.02}),
    "initial-libration-rates": ({"roll0": 0.02, "yaw0": -0.01, "pitch_rate0": 1e-4, "yaw_rate0": -2e-4},
                                {"roll": 0.02, "yaw": -0.01, "pitch_rate": 1e-4, "yaw_rate": -2e-4}),
}


@pytest.mark.parametrize("case", list(PARAMETER_CASES))
def test_parameters_are_applied_natively(make, case):
    values, overrides = PARAMETER_CASES[case]
    names = ["pitch", "roll", "yaw", "B1.tip", "B2.tip", "B1.length", "B2.length"]
    i = make().init(**short_deploy_values(), rtol=1e-12, **values)
    ys = [i.get(*names)]
    for _ in range(40):
        i.step(0.5)
        ys.append(i.get(*names))
    ref = reference("sfu", {**short_deploy_overrides(), **overrides}, 20.0, 0.5)
    ys = np.array(ys)
    for k, name in enumerate(names):
        assert_agrees(ys[:, k], ref.column(name), UNIT.get(name, "m"), (case, name))
    if case == "B2-disabled-at-its-from":
        assert np.all(ys[:, names.index("B2.length")] == 3.2)


def test_two_instances_are_independent(make):
    """No global state: two interleaved instances with different parameters give what each
    gives alone."""
    names = ["pitch", "B1.tip", "B1.length"]

    def alone(**values):
        i = make(name="alone").init(**values)
        out = []
        for _ in range(10):
            i.step(1.0)
            out.append(i.get(*names))
        return np.array(out)

    pa, pb = {"pitch0": 0.01}, {"pitch0": -0.02, "B1.deploy_enabled": False, "B1.tip0": 0.02}
    ra, rb = alone(**pa), alone(**pb)
    a, b = make(name="a").init(**pa), make(name="b").init(**pb)
    ya, yb = [], []
    for _ in range(10):
        a.step(1.0)
        b.step(1.0)
        ya.append(a.get(*names))
        yb.append(b.get(*names))
    assert np.array_equal(np.array(ya), ra) and np.array_equal(np.array(yb), rb)
    assert not np.array_equal(ra, rb)


def _continuation(i, t, steps):
    out = []
    names = i.outputs()
    for k, dt in enumerate(steps):
        i.fmu.doStep(t, dt)
        t += dt
        out.append(i.get(*names))
    return np.array(out)


def test_fmu_state_round_trip_continues_bitwise(make):
    """get/set and serialize/deserialize: the continuation (every output, across a breakpoint)
    is bitwise that of the uninterrupted run, the integrator's step size included."""
    steps = [0.7] * 12 + [1.3] * 4                  # the jump at 12 s falls inside a step
    i = make().init(**short_deploy_values(), pitch0=0.01)
    for k in range(5):
        i.fmu.doStep(0.7 * k, 0.7)
    t = 3.5
    state = i.fmu.getFMUstate()
    blob = i.fmu.serializeFMUstate(state)
    first = _continuation(i, t, steps)
    i.fmu.setFMUstate(state)
    again = _continuation(i, t, steps)
    restored = i.fmu.deSerializeFMUstate(blob)
    other = make(name="other").init(pitch0=-0.3)       # another instance, other parameters
    other.fmu.setFMUstate(restored)
    from_bytes = _continuation(other, t, steps)
    assert np.array_equal(first, again, equal_nan=True)
    assert np.array_equal(first, from_bytes, equal_nan=True)
    assert np.all(np.isfinite(first[:, :6]))
    i.fmu.freeFMUstate(state)
    other.fmu.freeFMUstate(restored)


def test_a_state_of_another_model_is_refused(make):
    src = make("pmc", name="pmc").init()
    src.step(1.0)
    blob = src.fmu.serializeFMUstate(src.fmu.getFMUstate())
    i = make().init(pitch0=0.01)
    i.step(1.0)
    before = i.get("pitch")
    assert i.status(i.fmu.deSerializeFMUstate, blob) == ERROR
    assert "fmi2DeSerializeFMUstate refused: the FMU state was made by another FMU" in i.last()
    assert i.status(i.fmu.deSerializeFMUstate, blob[:-9]) == ERROR       # truncated
    assert "fmi2DeSerializeFMUstate refused" in i.last()
    i.step(1.0)
    assert i.get("pitch") != before                                      # the instance lives on


def test_a_corrupted_state_is_refused(make):
    i = make().init(pitch0=0.01)
    i.step(1.0)
    blob = bytearray(i.fmu.serializeFMUstate(i.fmu.getFMUstate()))
    blob[100] ^= 0x01
    assert i.status(i.fmu.deSerializeFMUstate, bytes(blob)) == ERROR
    assert "corrupted (checksum mismatch)" in i.last()


def test_a_wrong_guid_is_refused_at_instantiate(native_extracted):
    from native_fmu_helpers import Inst

    md = native_extracted["sfu"][0]
    with pytest.raises(Exception, match="Failed to instantiate model"):
        Inst(native_extracted, "sfu", guid="{00000000-0000-0000-0000-000000000000}")
    pmc_guid = native_extracted["pmc"][0].guid
    import ctypes

    from flexfmu.cosim.participants import _log_callbacks
    from fmpy.fmi2 import FMU2Slave, fmi2CoSimulation

    messages = []
    fmu = FMU2Slave(guid=pmc_guid, unzipDirectory=native_extracted["sfu"][1],
                    modelIdentifier=md.coSimulation.modelIdentifier)
    cb = _log_callbacks(messages, limit=None)
    c = fmu.fmi2Instantiate(b"wrong", fmi2CoSimulation, pmc_guid.encode(), b"", ctypes.byref(cb), 0, 0)
    assert not c
    assert [s for s, _, _ in messages] == [ERROR]
    assert f"fmi2Instantiate refused: GUID {pmc_guid} is not this FMU's {md.guid}" in messages[0][2]


# (call, state, args): refused with fmi2Error, "<call> refused: not allowed in state <state>"
WRONG_STATE = [
    ("doStep", "Instantiated", (0.0, 1.0)),
    ("doStep", "Initialization Mode", (0.0, 1.0)),
    ("exitInitializationMode", "Instantiated", ()),
    ("terminate", "Initialization Mode", ()),
    ("getReal", "Instantiated", ([0],)),
    ("setupExperiment", "Step Complete", (None, 0.0)),
    ("enterInitializationMode", "Step Complete", ()),
    ("doStep", "Terminated", (1.0, 1.0)),
    ("setReal", "Terminated", ([0], [1.0])),
    ("doStep", "Step Failed", (1.0, 1.0)),
    ("fmi2EnterEventMode", "Step Complete", ()),          # a model-exchange call on a co-simulation instance
]


def _to(i, state):
    if state == "Instantiated":
        return
    i.fmu.setupExperiment(startTime=0.0)
    i.fmu.enterInitializationMode()
    if state == "Initialization Mode":
        return
    if state == "Step Failed":
        i.set(pitch0=0.01, tumble_limit=0.005)
    i.fmu.exitInitializationMode()
    if state == "Terminated":
        i.fmu.doStep(0.0, 1.0)
        i.fmu.terminate()
    if state == "Step Failed":
        assert i.call("doStep", 0.0, 1.0) == DISCARD


@pytest.mark.parametrize("call, state, args", WRONG_STATE, ids=[f"{c}-in-{s}" for c, s, _ in WRONG_STATE])
def test_a_call_in_the_wrong_state_is_refused(make, call, state, args):
    i = make()
    _to(i, state)
    n = len(i.messages)
    if call.startswith("fmi2"):
        status = getattr(i.fmu.dll, call)(ctypes.c_void_p(i.fmu.component))
    else:
        status = i.call(call, *args)
    assert status == ERROR
    assert len(i.messages) == n + 1 and i.messages[-1][0] == ERROR
    fn = call if call.startswith("fmi2") else "fmi2" + call[0].upper() + call[1:]
    assert i.last().startswith(f"{fn} refused: not allowed in state {state}"), i.last()
    assert "FMI 2.0 co-simulation allows it in:" in i.last()


def test_tumbling_is_a_discard_and_the_outputs_show_it(make):
    i = make().init(pitch0=0.01, tumble_limit=0.005)
    assert i.call("doStep", 0.0, 1.0) == DISCARD
    assert i.last().startswith("tumbling: |pitch| = 0.0099")
    assert "exceeds tumble_limit = 0.005 rad at t = 1 s" in i.last()
    assert abs(i.get("pitch")[0]) > 0.005
    assert i.fmu.getRealStatus(2) == 1.0                   # fmi2LastSuccessfulTime: the step's end
    assert i.fmu.getBooleanStatus(3) is True               # fmi2Terminated
    assert i.call("terminate") == OK


def test_an_integration_failure_is_a_discard_and_the_state_stays_at_the_steps_start(make):
    i = make().init(pitch0=0.01)
    i.step(1.0)
    before = i.get("pitch", "B1.tip", "B1.length")
    i.set(torque_dist_x=1e200)                   # finite, but no step size resolves it
    assert i.call("doStep", 1.0, 1.0) == DISCARD
    assert i.last().startswith("integration failed at t = 1 s (step from 1 s, size 1 s): ")      # the slave's words
    assert "step size" in i.last()
    assert i.get("pitch", "B1.tip", "B1.length") == before
    assert i.fmu.getRealStatus(2) == 1.0                   # fmi2LastSuccessfulTime
    assert i.call("doStep", 1.0, 1.0) == ERROR and "not allowed in state Step Failed" in i.last()


def test_a_non_finite_input_is_refused_by_name_and_the_instance_steps_again(make):
    i = make().init()
    i.set(torque_dist_x=math.nan)
    assert i.call("doStep", 0.0, 1.0) == ERROR
    assert "doStep at t = 0 s: non-finite input torque_dist_x = nan" in i.last()
    i.set(torque_dist_x=1e-3)
    assert i.call("doStep", 0.0, 1.0) == OK
    i.t = 1.0
    for _ in range(4):
        i.step(1.0)
    from flexfmu.dynamics.eom import Inputs

    sc = load_spacecraft("sfu")
    model = build(sc)
    ref = simulate(model, sc.orbit.to_orbit(), 5.0, output_interval=1.0,
                   inputs=Inputs(np.array([1e-3, 0.0, 0.0]), np.zeros(2), np.zeros(0)))
    # the held torque acted as simulate's constant one (pitch: the rigid response, a few 1e-7 rad)
    assert abs(i.get("pitch")[0] - ref.column("pitch")[-1]) <= 1e-6 * abs(ref.column("pitch")[-1])


def test_outputs_refer_to_the_inputs_of_the_last_step(make):
    """Co-simulation: setting an input after a step does not change the outputs until the next
    step (the declared input dependencies are model exchange's, an over-approximation here)."""
    i = make().init()
    i.set(torque_ctrl_y=0.5)
    i.step(1.0)
    a = i.get("alpha_y", "pitch")
    i.set(torque_ctrl_y=-0.5)
    assert i.get("alpha_y", "pitch") == a
    i.step(1.0)
    assert i.get("alpha_y")[0] < 0.0 < a[0]


def test_rtol_is_tunable_after_initialization(make):
    i = make().init(pitch0=0.01)
    i.step(1.0)
    i.set(rtol=1e-7)
    assert i.get("rtol") == [1e-7] and i.call("doStep", 1.0, 1.0) == OK
    assert i.call("setReal", i.vr("rtol"), [2.0]) == ERROR and "must be in (0, 1)" in i.last()
    assert i.get("rtol") == [1e-7]
