"""The controller FMU: PD and LQR closed loops with the spacecraft FMU, saturation, sampling, errors."""
from __future__ import annotations

import numpy as np
import pytest
from fmi_helpers import Runner
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException


def closed_loop(fmus, T=120.0, h=1.0, **controller_params):
    sc, c = Runner(fmus["sfu"], "sc"), Runner(fmus["controller"], "ctrl")
    try:
        sc.init(pitch0=0.05, roll0=0.02, **{"B1.deploy_enabled": False, "B2.deploy_enabled": False})
        c.init(**controller_params)
        xn = [v.name for v in c.md.modelVariables if v.causality == "input" and not v.name.endswith("_ref")]
        ys, us = [sc.get("pitch", "roll", "yaw")], []
        for _ in range(int(round(T / h))):
            c.set(**dict(zip(xn, sc.get(*xn))))
            u = c.get("torque_x", "torque_y", "torque_z")
            sc.set(torque_ctrl_x=u[0], torque_ctrl_y=u[1], torque_ctrl_z=u[2])
            sc.step(h)
            c.step(h)
            ys.append(sc.get("pitch", "roll", "yaw"))
            us.append(u)
        return np.array(ys), np.array(us), c.messages
    finally:
        sc.close()
        c.close()


def test_controller_inputs_are_the_spacecraft_state_outputs(fmus):
    c = read_model_description(str(fmus["controller"]))
    s = read_model_description(str(fmus["sfu"]))
    ins = [v.name for v in c.modelVariables if v.causality == "input" and not v.name.endswith("_ref")]
    outs = {v.name for v in s.modelVariables if v.causality == "output"}
    assert set(ins) <= outs and {"pitch", "B1.z1", "B1.z1_rate", "yaw_rate"} <= set(ins)
    law = next(v for v in c.modelVariables if v.name == "law")
    assert law.type == "Integer" and law.variability == "tunable"
    for u in c.outputs:                        # direct feed-through, declared
        assert {d.name for d in u.dependencies} == set(ins) | {"pitch_ref", "roll_ref", "yaw_ref"}


@pytest.mark.parametrize("law", [1, 2])
def test_pd_and_lqr_stabilize_the_libration(fmus, law):
    ys, us, msgs = closed_loop(fmus, law=law)
    assert np.max(np.abs(ys[-1])) < 1e-3 * 0.05
    assert not any(s >= 3 for s, _, _ in msgs)


def test_saturation_and_sample_period(fmus):
    ys, us, _ = closed_loop(fmus, T=60.0, law=1, torque_max=0.2, sample_period=2.0)
    assert np.max(np.abs(us)) <= 0.2 + 1e-15
    assert np.any(np.abs(us) == 0.2)
    assert np.array_equal(us[0::2], us[1::2])         # held over each 2 s sample period (steps of 1 s)
    assert abs(ys[-1, 0]) < abs(ys[0, 0])


def test_set_point_is_tracked(fmus):
    sc, c = Runner(fmus["sfu"], "sc"), Runner(fmus["controller"], "ctrl")
    try:
        sc.init(**{"B1.deploy_enabled": False, "B2.deploy_enabled": False})
        c.init(law=1)
        c.set(pitch_ref=0.01)
        xn = [v.name for v in c.md.modelVariables if v.causality == "input" and not v.name.endswith("_ref")]
        for _ in range(150):
            c.set(**dict(zip(xn, sc.get(*xn))))
            u = c.get("torque_x", "torque_y", "torque_z")
            sc.set(torque_ctrl_x=u[0], torque_ctrl_y=u[1], torque_ctrl_z=u[2])
            sc.step(1.0)
            c.step(1.0)
        assert abs(sc.get("pitch")[0] - 0.01) < 2e-3      # PD: a small gravity-gradient offset remains
    finally:
        sc.close()
        c.close()


def test_bad_controller_parameter(fmus):
    c = Runner(fmus["controller"])
    try:
        with pytest.raises(FMICallException) as e:
            c.init(law=7)
        assert e.value.status == 3                              # fmi2Error from exitInitialization
        assert any(s == 3 and "law" in m for s, _, m in c.messages)
        with pytest.raises(FMICallException):
            c.step(1.0)
    finally:
        c.close(terminate=False)


def test_nan_measurement_is_an_error_not_a_crash(fmus):
    c = Runner(fmus["controller"])
    try:
        c.init(law=1)
        c.set(pitch=float("nan"))
        with pytest.raises(FMICallException) as e:      # the control law refuses: fmi2Error
            c.get("torque_x")
        assert e.value.status == 3
        assert any("non-finite input pitch" in m for _, _, m in c.messages)
        with pytest.raises(FMICallException):
            c.step(1.0)
    finally:
        c.close()
