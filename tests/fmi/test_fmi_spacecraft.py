"""The spacecraft FMUs through fmpy: agreement with flexfmu.simulate, variable steps, independent
instances, FMU state get/set, error handling."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from fmi_helpers import Runner
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

from flexfmu.config import load_spacecraft
from flexfmu.dynamics.structure import build
from flexfmu.simulate import simulate

REL = 1e-6   # |FMU - simulate| <= REL * peak |simulate|


def reference(name, overrides, stop, interval):
    sc = load_spacecraft(name, overrides=overrides)
    return simulate(build(sc), sc.orbit.to_orbit(), float(stop), output_interval=interval)


def run_steps(path, steps, names, **params):
    r = Runner(path)
    try:
        r.init(**params)
        ts, ys = [0.0], [r.get(*names)]
        for dt in steps:
            r.step(dt)
            ts.append(r.t)
            ys.append(r.get(*names))
    finally:
        r.close()
    return np.array(ts), np.array(ys)


def test_sfu_in_plane_deployment_matches_simulate(fmus):
    """120 s of the SFU deployment (3 m -> 9.7 m in 600 s), pitch 0.01 rad, B1 tip 1 cm, step 1 s (fmpy.simulate_fmu)."""
    res = simulate_fmu(str(fmus["sfu"]), stop_time=120.0, step_size=1.0, output_interval=1.0,
                       start_values={"pitch0": 0.01, "B1.tip0": 0.01}, output=["pitch", "B1.tip", "B1.length"])
    ref = reference("sfu", {"pitch": 0.01, "B1.tip_z": 0.01}, 120.0, 1.0)
    np.testing.assert_allclose(res["time"], ref.t, rtol=0, atol=1e-9)
    for name in ("pitch", "B1.tip", "B1.length"):
        b = ref.column(name)
        err = np.max(np.abs(res[name] - b))
        assert err <= REL * np.max(np.abs(b)), (name, err)


def test_sfu_variable_steps_match_simulate(fmus):
    steps = [0.5, 1.5, 2.0, 0.25, 0.75, 3.0, 1.0, 5.0, 0.25, 9.75] * 2     # to 48 s
    ts, ys = run_steps(fmus["sfu"], steps, ["pitch", "B1.tip", "B2.tip"], pitch0=0.01, **{"B2.tip0": -0.005})
    ref = reference("sfu", {"pitch": 0.01, "B2.tip_z": -0.005}, ts[-1], 0.25)
    idx = np.round(ts / 0.25).astype(int)
    np.testing.assert_allclose(ref.t[idx], ts, atol=1e-9)
    for i, name in enumerate(["pitch", "B1.tip", "B2.tip"]):
        b = ref.column(name)
        assert np.max(np.abs(ys[:, i] - b[idx])) <= REL * np.max(np.abs(b)) + 1e-9, name


def test_pmc_power_boom_tip_matches_simulate(fmus):
    """PMC, power boom tip displaced 1 cm in the local vertical, 20 s, step 1 s."""
    names = ["pitch", "Bc.tip_y"]
    ts, ys = run_steps(fmus["pmc"], [1.0] * 20, names, **{"Bc.tip_y0": 0.01})
    ref = reference("pmc", {"Bc.tip_y": 0.01}, 20.0, 1.0)
    for i, name in enumerate(names):
        b = ref.column(name)
        assert np.max(np.abs(ys[:, i] - b)) <= REL * np.max(np.abs(b)), name


def test_two_instances_are_independent(fmus):
    names = ["pitch", "B1.tip", "B1.length"]
    alone_a = run_steps(fmus["sfu"], [1.0] * 10, names, pitch0=0.01)[1]
    alone_b = run_steps(fmus["sfu"], [2.0] * 5, names, pitch0=-0.02, **{"B1.deploy_enabled": False})[1]
    a, b = Runner(fmus["sfu"], "a"), Runner(fmus["sfu"], "b")
    try:
        a.init(pitch0=0.01)
        b.init(pitch0=-0.02, **{"B1.deploy_enabled": False})
        ya, yb = [a.get(*names)], [b.get(*names)]
        for k in range(10):
            a.step(1.0)
            ya.append(a.get(*names))
            if k % 2:
                b.step(2.0)
                yb.append(b.get(*names))
    finally:
        a.close()
        b.close()
    assert np.array_equal(np.array(ya), alone_a)
    assert np.array_equal(np.array(yb), alone_b)
    assert yb[-1][2] == 3.0                 # B1 of instance b does not deploy


def test_two_different_fmus_in_one_process(fmus):
    s, p, o = Runner(fmus["sfu"], "s"), Runner(fmus["pmc"], "p"), Runner(fmus["orbit"], "o")
    try:
        for r in (s, p, o):
            r.init()
            r.step(1.0)
        assert s.get("B1.length")[0] > 3.0
        assert abs(p.get("Bc.tip_y")[0]) < 1e-4
        assert o.get("theta")[0] > 0.0
    finally:
        for r in (s, p, o):
            r.close()


def _outputs(r):
    return r.fmu.getReal([v.valueReference for v in r.md.modelVariables if v.causality == "output"])


def test_state_get_step_set_step_is_bitwise_identical(fmus):
    r = Runner(fmus["sfu"])
    try:
        r.init(pitch0=0.01, **{"B1.tip0": 0.01})
        for _ in range(5):
            r.step(1.0)
        state = r.fmu.getFMUstate()
        t_saved = r.t
        first = []
        for dt in (1.0, 0.5, 2.0):
            r.step(dt)
            first.append(_outputs(r))
        r.fmu.setFMUstate(state)
        r.t = t_saved
        second = []
        for dt in (1.0, 0.5, 2.0):
            r.step(dt)
            second.append(_outputs(r))
        assert first == second
        # serialized state: the same again
        blob = r.fmu.serializeFMUstate(state)
        r.fmu.freeFMUstate(state)
        restored = r.fmu.deSerializeFMUstate(blob)
        r.fmu.setFMUstate(restored)
        r.t = t_saved
        third = []
        for dt in (1.0, 0.5, 2.0):
            r.step(dt)
            third.append(_outputs(r))
        assert third == first
        r.fmu.freeFMUstate(restored)
    finally:
        r.close()


def test_state_includes_inputs_and_tunable_parameters(fmus):
    r = Runner(fmus["sfu"])
    try:
        r.init()
        state = r.fmu.getFMUstate()
        r.set(torque_ctrl_x=5.0, rtol=1e-6)
        r.fmu.setFMUstate(state)
        assert r.get("torque_ctrl_x", "rtol") == [0.0, 1e-9]
        r.fmu.freeFMUstate(state)
    finally:
        r.close()


def test_nan_input_is_an_fmi2error_with_a_message_and_the_fmu_recovers(fmus):
    r = Runner(fmus["sfu"])
    try:
        r.init()
        r.step(1.0)
        r.set(torque_dist_y=math.nan)
        with pytest.raises(FMICallException) as e:
            r.step(1.0)
        assert e.value.status == 3  # fmi2Error (the status shim: logged at fmi2Error)
        assert any(s == 3 and "non-finite input torque_dist_y" in m and "t = 1" in m for s, _, m in r.messages)
        r.t = 1.0
        r.set(torque_dist_y=0.0)
        r.step(1.0)                                       # usable again
        assert np.isfinite(r.get("pitch")[0])
    finally:
        r.close()


@pytest.mark.parametrize("param, value, words", [
    ("B1.deploy_duration", -5.0, ["duration", "B1.deploy_duration"]),
    ("rtol", -1.0, ["rtol"]),
    ("pitch0", math.inf, ["pitch0"]),
])
def test_bad_parameter_is_an_fmi2error_at_exit_initialization_with_a_message(fmus, param, value, words):
    """fmi2ExitInitializationMode logs the error and returns fmi2Error (the status shim), doStep
    then refuses with fmi2Error; no Python exception reaches pythonfmu (whose exception path
    frees the instance twice and crashes the process later)."""
    r = Runner(fmus["sfu"])
    try:
        with pytest.raises(FMICallException) as e:
            r.init(**{param: value})
        assert e.value.status == 3 and "fmi2ExitInitializationMode" in str(e.value)
        errors = [m for s, _, m in r.messages if s == 3]
        assert errors and "initialization failed" in errors[0] and all(w in errors[0] for w in words), errors
        with pytest.raises(FMICallException) as e:
            r.step(1.0)
        assert e.value.status == 3
        assert "refused" in r.messages[-1][2]
    finally:
        r.close(terminate=False)
    # fmpy.simulate_fmu raises too, with the message in its log
    logged = []
    with pytest.raises(FMICallException) as e:
        simulate_fmu(str(fmus["sfu"]), stop_time=2.0, step_size=1.0, start_values={param: value}, output=["pitch"],
                     logger=lambda c, i, s, cat, m: logged.append((s, m.decode())))
    assert e.value.status == 3 and any(s == 3 and "initialization failed" in m for s, m in logged)
    assert run_steps(fmus["sfu"], [1.0], ["pitch"])[1].shape == (2, 1)   # the process lives on


def test_corrupt_serialized_state_is_an_fmi2error_not_a_crash(fmus):
    """Bytes that are not a flexfmu state are refused at fmi2DeSerializeFMUstate (the status
    shim checks the header: the instance is unchanged); a state whose header is right but whose
    JSON payload is not is refused by the slave at fmi2SetFMUstate, and the instance then
    refuses to step (its state is unknown)."""
    import zlib

    r = Runner(fmus["sfu"])
    try:
        r.init()
        with pytest.raises(FMICallException) as e:
            r.fmu.deSerializeFMUstate(b"not a state")
        assert e.value.status == 3
        assert any(s == 3 and "fmi2DeSerializeFMUstate refused" in m and "not a serialized flexfmu FMU state" in m
                   for s, _, m in r.messages)
        r.step(1.0)                              # refused before anything changed
        payload = b"{not json"
        blob = (f"FLEXFMU-STATE 1 {r.md.guid} initialized {len(payload)} {zlib.crc32(payload):08x}\n".encode()
                + payload)
        state = r.fmu.deSerializeFMUstate(blob)
        with pytest.raises(FMICallException) as e:
            r.fmu.setFMUstate(state)
        assert e.value.status == 3
        assert any(s == 3 and "invalid FMU state" in m and "cannot decode" in m for s, _, m in r.messages)
        with pytest.raises(FMICallException) as e:
            r.step(1.0)
        assert e.value.status == 3
        r.fmu.freeFMUstate(state)
    finally:
        r.close()


def test_tumble_limit_is_an_fmi2discard(fmus):
    r = Runner(fmus["sfu"])
    try:
        r.init(pitch0=0.01, tumble_limit=0.005)
        with pytest.raises(FMICallException) as e:
            r.step(1.0)
        assert e.value.status == 2  # fmi2Discard
        assert any(s == 2 and "tumbling" in m and "pitch" in m and "t = 1" in m for s, _, m in r.messages)
    finally:
        r.close()


def test_inputs_change_the_motion(fmus):
    """A control torque about the orbit normal (body x) drives pitch; outputs react only after doStep."""
    r = Runner(fmus["sfu"])
    try:
        r.init(**{"B1.deploy_enabled": False, "B2.deploy_enabled": False})
        before = r.get("pitch", "alpha_x")
        r.set(torque_ctrl_x=1.0)
        assert r.get("pitch", "alpha_x") == before          # no direct feed-through
        r.step(10.0)
        pitch, alpha = r.get("pitch", "alpha_x")
        assert pitch > 0 and alpha > 0
    finally:
        r.close()


def test_do_step_cost(fmus, capsys):
    r = Runner(fmus["sfu"])
    try:
        r.init()
        t0 = time.perf_counter()
        for _ in range(50):
            r.step(1.0)
        per = (time.perf_counter() - t0) / 50
    finally:
        r.close()
    with capsys.disabled():
        print(f"\n  sfu doStep(1 s) mid-deployment: {per * 1e3:.1f} ms")
    assert per < 0.25
