"""The pythonfmu controller refuses a doStep from another time than its own, as the spacecraft
slave and the native controller do (slavebase.SlaveChecks._step_refusal): a sampled law stepped
from the wrong instant would sample it silently.  After the refusal, a step from the FMU's time
still works and gives the law's torque."""
from __future__ import annotations

import pytest
from fmpy.fmi1 import FMICallException  # fmpy raises this class for FMI 2 calls too

from fmi_helpers import Runner


def test_controller_refuses_a_step_from_the_wrong_time_and_steps_again(fmus):
    r = Runner(fmus["controller"])
    try:
        r.init(kp_x=2.0, kp_y=2.0, kp_z=2.0, kd_x=0.0, kd_y=0.0, kd_z=0.0)
        r.set(pitch=0.25)
        r.step(1.0)                                              # 0 -> 1 s
        with pytest.raises(FMICallException):
            r.fmu.doStep(currentCommunicationPoint=5.0, communicationStepSize=1.0)
        assert "doStep at t = 5.0 s but the FMU is at t = 1.0 s" in r.text(), r.text()
        r.step(1.0)                                              # 1 -> 2 s: still accepted
        torque = sorted(r.get("torque_x", "torque_y", "torque_z"), key=abs)
        assert torque[:2] == [0.0, 0.0] and torque[2] == pytest.approx(-2.0 * 0.25, rel=1e-12)   # PD: -kp pitch
    finally:
        r.close()


def test_controller_refuses_a_step_before_initialization(fmus):
    """The status shim refuses it by the FMI 2.0 state machine before the slave sees it."""
    r = Runner(fmus["controller"])
    try:
        with pytest.raises(FMICallException):
            r.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.0)
        assert "not allowed in state Instantiated" in r.text(), r.text()
    finally:
        r.close(terminate=False)
