"""FMI 3.0 co-simulation failure semantics of the native spacecraft FMU, as the FMI 2.0 tests
(test_native_fmu_cosim.py) check them for FMI 2.0:

* an integration failure is fmi3Discard: lastSuccessfulTime is the step's start, nothing
  advanced (outputs as before), the instance stays in Step Mode and a retried step continues
  bitwise as an instance that never failed;
* the tumble limit ends the run: fmi3OK with terminateSimulation = true and lastSuccessfulTime
  the step's end (FMI 3.0 has no fmi2Discard-after-the-step), further steps refused; an FMU
  state taken before the step, restored, steps again (the master's rollback).

fmi3DoStep is called through ctypes so that its out-arguments are read whatever the status
(fmpy raises on fmi3Discard and drops them)."""
from __future__ import annotations

import ctypes

import pytest
from native_fmu3_helpers import DISCARD, ERROR, OK, Factory3

NAMES = ["pitch", "roll", "B1.tip", "B1.length"]


@pytest.fixture
def make3(native3_extracted):
    f = Factory3(native3_extracted)
    yield f
    f.close()


def _do_step(i, t: float, h: float) -> tuple:
    """(status, eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)."""
    handling, terminate, early = ctypes.c_bool(True), ctypes.c_bool(True), ctypes.c_bool(True)
    last = ctypes.c_double(-1.0)
    fn = i.fmu.dll.fmi3DoStep
    fn.restype = ctypes.c_int
    fn.argtypes = ([ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool]
                   + [ctypes.POINTER(ctypes.c_bool)] * 3 + [ctypes.POINTER(ctypes.c_double)])
    status = fn(i.fmu.component, t, h, False, ctypes.byref(handling), ctypes.byref(terminate), ctypes.byref(early),
                ctypes.byref(last))
    return status, handling.value, terminate.value, early.value, last.value


def test_an_integration_failure_is_a_discard_at_the_steps_start_and_a_retry_continues(make3):
    a = make3().init(pitch0=0.01)
    assert _do_step(a, 0.0, 1.0) == (OK, False, False, False, 1.0)
    before = a.get(*NAMES)
    a.set(torque_dist_x=1e200)                    # finite, but no step size resolves it
    status, handling, terminate, early, last = _do_step(a, 1.0, 1.0)
    assert (status, handling, terminate, early, last) == (DISCARD, False, False, False, 1.0)
    assert a.last().startswith("integration failed at t = 1 s (step from 1 s, size 1 s): ")
    assert a.get(*NAMES) == before                 # nothing advanced
    a.set(torque_dist_x=0.0)
    assert _do_step(a, 1.0, 1.0) == (OK, False, False, False, 2.0)      # still in Step Mode: the retry runs
    b = make3(name="never-failed").init(pitch0=0.01)
    assert _do_step(b, 0.0, 1.0)[0] == OK and _do_step(b, 1.0, 1.0)[0] == OK
    assert a.get(*NAMES) == b.get(*NAMES) and a.get("pitch") != before[:1]      # bitwise, and it moved


def test_the_tumble_limit_ends_the_run_and_a_restored_state_steps_again(make3):
    a = make3().init(pitch_rate0=0.01, tumble_limit=0.005)        # pitch ~ 0.01 rad/s t: the limit at ~0.5 s
    state = a.fmu.getFMUState()
    status, handling, terminate, early, last = _do_step(a, 0.0, 1.0)
    assert (status, handling, terminate, early, last) == (OK, False, True, False, 1.0)
    assert "exceeds tumble_limit = 0.005 rad at t = 1 s" in a.last()
    pitch_at_end = a.get("pitch")[0]
    assert abs(pitch_at_end) > 0.005                    # the outputs are the step's end
    assert _do_step(a, 1.0, 1.0)[0] == ERROR
    assert "fmi3DoStep refused: not allowed in state Step Mode (terminateSimulation requested)" in a.last()
    a.fmu.setFMUState(state)                            # the master's rollback: back to t = 0, Step Mode
    a.fmu.freeFMUState(state)
    assert a.get("pitch") == [0.0]
    status, _, terminate, _, last = _do_step(a, 0.0, 0.25)     # a shorter step stays below the limit
    assert (status, terminate, last) == (OK, False, 0.25) and abs(a.get("pitch")[0]) < 0.005
    status, _, terminate, _, last = _do_step(a, 0.25, 0.75)    # and the rest of it tumbles as before
    assert (status, terminate, last) == (OK, True, 1.0)
    assert a.get("pitch")[0] == pytest.approx(pitch_at_end, rel=1e-8)
