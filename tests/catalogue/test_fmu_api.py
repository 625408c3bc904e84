"""Catalogue (issue 9): FMU API misuse through fmpy's low-level FMU2Slave, against the FMI 2.0
co-simulation calling sequence (FMI 2.0.x, section 4.2.4), enforced by the status shim
(src/flexfmu/fmi/status_shim.c) for every host, and the variable and FMU-state checks of the
slaves (src/flexfmu/fmi/slavebase.py).

Each case asserts the outcome class, ``refused`` (fmi2Error, and a message naming the call and
the state or the variable, and the instance unchanged where it matters) or ``legal`` (fmi2OK
with the value the standard defines), and a fragment of the message.  The FMUs are the
session's (tests/conftest.py: sfu, pmc, orbit), each extracted once for all instances.
"""
from __future__ import annotations

import ctypes
import math
import os

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2ModelExchange

from flexfmu.cosim.participants import _log_callbacks
from flexfmu.fmi import shim

OK, WARNING, DISCARD, ERROR, FATAL = range(5)

pytestmark = pytest.mark.skipif(shim.compiled_shim()[0] is None, reason="no status shim here: " + shim.compiled_shim()[1])


@pytest.fixture(scope="module")
def extracted(fmu_dir):
    out = {}
    for name in ("sfu", "pmc", "orbit"):
        path = fmu_dir / f"{name}.fmu"
        out[name] = (read_model_description(str(path)), extract(str(path)))
    return out


class Inst:
    """One instance through fmpy's FMU2Slave: ``status(call, *args)`` is the fmi2Status it
    returned, ``messages`` its log (status, category, message)."""

    def __init__(self, extracted, fmu, name="i", guid=None):
        self.md, self.unzipdir = extracted[fmu]
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages = []
        self._cb = _log_callbacks(self.messages, limit=None)
        self.fmu = FMU2Slave(guid=self.md.guid if guid is None else guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        self.freed = False

    def vr(self, *names):
        return [self.vars[n].valueReference for n in names]

    def status(self, fn, *args):
        try:
            fn(*args)
        except FMICallException as e:
            return e.status
        return OK

    def call(self, method, *args):
        return self.status(getattr(self.fmu, method), *args)

    def last(self):
        return self.messages[-1][2] if self.messages else ""

    def set(self, **values):
        for n, x in values.items():
            self.fmu.setReal(self.vr(n), [x])

    def get(self, n):
        return self.fmu.getReal(self.vr(n))[0]

    def to(self, state, **values):
        """Drive the instance into ``state`` (``values`` set in Initialization Mode)."""
        if state == "instantiated":
            return self
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**values)
        if state == "init":
            return self
        if state == "error":
            assert self.call("exitInitializationMode") == ERROR
            return self
        self.fmu.exitInitializationMode()
        if state == "step-complete":
            return self
        if state == "step-failed":
            assert self.call("doStep", 0.0, 1.0) == DISCARD, self.messages
            return self
        if state == "terminated":
            self.fmu.terminate()
            return self
        raise ValueError(state)

    def free(self):
        if not self.freed:
            self.freed = True
            self.fmu.fmi2FreeInstance(self.fmu.component)      # not fmpy's freeInstance: no dlclose


@pytest.fixture
def make(extracted):
    made = []

    def _make(fmu="orbit", name="i", guid=None):
        made.append(Inst(extracted, fmu, name, guid))
        return made[-1]

    yield _make
    for i in made:
        i.free()


# how to reach each state, and a bad value that fails the initialization (state Error)
STATE = {"orbit": {"error": {"eccentricity": 2.0}},
         "sfu": {"error": {"rtol": -1.0}, "step-failed": {"pitch0": 0.01, "tumble_limit": 0.005}}}
STATE_NAME = {"instantiated": "Instantiated", "init": "Initialization Mode", "step-complete": "Step Complete",
              "step-failed": "Step Failed", "terminated": "Terminated", "error": "Error"}


def _args(inst, call):
    vr = inst.vr("pitch" if "pitch" in inst.vars else "theta")
    return {"doStep": (0.0, 1.0), "setupExperiment": (None, 0.0), "getReal": (vr,),
            "getRealOutputDerivatives": (vr, [1]), "getRealStatus": (2,)}.get(call, ())     # 2: fmi2LastSuccessfulTime


def _radius(period):
    """Closed form: the radius of the circular orbit of ``period`` [s] about the Earth [m]."""
    from flexfmu.orbit import MU_EARTH

    return (MU_EARTH * (period / (2 * math.pi)) ** 2) ** (1 / 3)


# ------------------------------------------------------------------------------ the calling sequence
# (FMU, call, state): the call refused with fmi2Error and "<fmi2 call> refused: not allowed in state <state>"
WRONG_STATE = [
    ("orbit", "doStep", "instantiated"),
    ("orbit", "doStep", "init"),
    ("orbit", "doStep", "terminated"),
    ("orbit", "doStep", "error"),
    ("sfu", "doStep", "step-failed"),
    ("orbit", "setupExperiment", "init"),
    ("orbit", "setupExperiment", "step-complete"),
    ("orbit", "enterInitializationMode", "init"),
    ("orbit", "enterInitializationMode", "step-complete"),
    ("orbit", "exitInitializationMode", "instantiated"),
    ("orbit", "exitInitializationMode", "step-complete"),
    ("orbit", "terminate", "instantiated"),
    ("orbit", "terminate", "init"),
    ("orbit", "terminate", "terminated"),
    ("orbit", "terminate", "error"),
    ("orbit", "getReal", "instantiated"),
    ("orbit", "setReal", "terminated"),
    ("orbit", "setReal", "error"),
    ("sfu", "setReal", "step-failed"),
    ("orbit", "cancelStep", "step-complete"),
    ("orbit", "getRealStatus", "instantiated"),
    ("orbit", "getRealOutputDerivatives", "init"),
]


@pytest.mark.parametrize("fmu, call, state", WRONG_STATE, ids=[f"{c}-in-{s}-{f}" for f, c, s in WRONG_STATE])
def test_a_call_in_the_wrong_state_is_refused(make, fmu, call, state):
    i = make(fmu).to(state, **STATE.get(fmu, {}).get(state, {}))
    n = len(i.messages)
    if call == "setReal":
        args = (i.vr("torque_dist_x" if fmu == "sfu" else "period"), [1.0])
    else:
        args = _args(i, call)
    assert i.call(call, *args) == ERROR
    fn = "fmi2" + call[0].upper() + call[1:]
    msg = i.last()
    assert len(i.messages) == n + 1 and i.messages[-1][0] == ERROR
    assert msg.startswith(f"{fn} refused: not allowed in state {STATE_NAME[state]}"), msg
    assert "FMI 2.0 co-simulation allows it in:" in msg
    if state == "error":                        # the state says why
        assert "fmi2ExitInitializationMode returned fmi2Error" in msg and "initialization failed" in msg


def test_a_refused_call_changes_nothing(make):
    """fmi2ExitInitializationMode out of turn, then the right sequence: the numbers are those of
    an instance that never saw the wrong call."""
    ref = make(name="ref").to("step-complete")
    ref.fmu.doStep(0.0, 10.0)
    i = make()
    assert i.call("exitInitializationMode") == ERROR
    assert i.call("doStep", 0.0, 10.0) == ERROR
    i.to("step-complete")
    i.fmu.doStep(0.0, 10.0)
    assert i.get("theta") == ref.get("theta") > 0.0


# (FMU, state, what): legal calls the standard allows, with the value they must give
def _legal_get_in_init(i):
    assert i.get("R") == pytest.approx(_radius(5400.0), rel=1e-12)     # of the start values (a 5400 s orbit)


def _legal_get_in_terminated(i):
    theta = i.get("theta")
    i.fmu.terminate()
    assert i.get("theta") == theta > 0.0


def _legal_get_in_step_failed(i):
    assert abs(i.get("pitch")) > 0.005                                  # the outputs show why (beyond the limit)


def _legal_get_in_error(i):
    assert i.get("eccentricity") == 2.0


def _legal_terminate_after_discard(i):
    assert i.call("terminate") == OK


def _legal_debug_logging_in_terminated(i):
    i.fmu.terminate()
    assert i.call("setDebugLogging", True, ["logStatusError"]) == OK


def _legal_reset_in_terminated(i):
    i.fmu.terminate()
    assert i.call("reset") == OK
    i.to("step-complete")
    i.fmu.doStep(0.0, 10.0)
    assert i.get("theta") == pytest.approx(2 * math.pi * 10 / 5400, rel=1e-12)


def _legal_reset_in_error(i):
    assert i.call("reset") == OK
    i.to("step-complete", eccentricity=0.0)
    assert i.call("doStep", 0.0, 10.0) == OK


def _legal_step_again_after_an_error_of_do_step(i):
    """flexfmu: a doStep refused for a non-finite input changed nothing; the instance steps again."""
    i.set(torque_dist_x=math.nan)
    assert i.call("doStep", 0.0, 1.0) == ERROR and "non-finite input torque_dist_x" in i.last()
    i.set(torque_dist_x=0.0)
    assert i.call("doStep", 0.0, 1.0) == OK


def _legal_set_fixed_parameter_in_init(i):
    i.set(period=6000.0)
    i.fmu.exitInitializationMode()
    i.fmu.doStep(0.0, 10.0)
    assert i.get("theta") == pytest.approx(2 * math.pi * 10 / 6000, rel=1e-12)


def _legal_set_tunable_parameter_after_init(i):
    i.set(rtol=1e-7)
    assert i.get("rtol") == 1e-7 and i.call("doStep", 0.0, 1.0) == OK


def _legal_set_input_after_init(i):
    i.set(torque_dist_y=1e-3)
    assert i.get("torque_dist_y") == 1e-3 and i.call("doStep", 0.0, 1.0) == OK


LEGAL = {
    "get-in-initialization-mode": ("orbit", "init", {}, _legal_get_in_init),
    "get-in-terminated": ("orbit", "step-complete", {}, lambda i: (i.fmu.doStep(0.0, 10.0), _legal_get_in_terminated(i))),
    "get-in-step-failed": ("sfu", "step-failed", STATE["sfu"]["step-failed"], _legal_get_in_step_failed),
    "get-in-error": ("orbit", "error", STATE["orbit"]["error"], _legal_get_in_error),
    "terminate-in-step-failed": ("sfu", "step-failed", STATE["sfu"]["step-failed"], _legal_terminate_after_discard),
    "debug-logging-in-terminated": ("orbit", "step-complete", {}, _legal_debug_logging_in_terminated),
    "reset-in-terminated": ("orbit", "step-complete", {}, _legal_reset_in_terminated),
    "reset-in-error": ("orbit", "error", STATE["orbit"]["error"], _legal_reset_in_error),
    "step-again-after-do-step-error": ("sfu", "step-complete", {}, _legal_step_again_after_an_error_of_do_step),
    "set-fixed-parameter-in-initialization-mode": ("orbit", "init", {}, _legal_set_fixed_parameter_in_init),
    "set-tunable-parameter-after-initialization": ("sfu", "step-complete", {}, _legal_set_tunable_parameter_after_init),
    "set-input-after-initialization": ("sfu", "step-complete", {}, _legal_set_input_after_init),
}


@pytest.mark.parametrize("case", list(LEGAL))
def test_a_legal_call_is_ok(make, case):
    fmu, state, values, check = LEGAL[case]
    i = make(fmu).to(state, **values)
    check(i)
    assert not [m for s, _, m in i.messages if s >= ERROR and "refused" in m]


def test_a_state_saved_before_a_failed_initialization_restores_instantiated(make):
    i = make()
    saved = i.fmu.getFMUstate()
    i.to("error", eccentricity=2.0)
    assert i.call("doStep", 0.0, 10.0) == ERROR
    i.fmu.setFMUstate(saved)                                  # back to Instantiated: initialize again
    i.fmu.freeFMUstate(saved)
    i.to("step-complete", eccentricity=0.0)
    i.fmu.doStep(0.0, 10.0)
    assert i.get("theta") == pytest.approx(2 * math.pi * 10 / 5400, rel=1e-12)


def test_a_saved_state_set_into_a_terminated_instance_resumes_it(make):
    i = make().to("step-complete")
    i.fmu.doStep(0.0, 10.0)
    saved = i.fmu.getFMUstate()
    i.fmu.doStep(10.0, 10.0)
    i.fmu.terminate()
    assert i.call("doStep", 20.0, 10.0) == ERROR
    i.fmu.setFMUstate(saved)
    i.fmu.doStep(10.0, 10.0)
    assert i.get("theta") == pytest.approx(2 * math.pi * 20 / 5400, rel=1e-12)
    i.fmu.freeFMUstate(saved)


# ------------------------------------------------------------------------------ variables (the slaves)
VARIABLES = {
    # case: (FMU, state, call, value references (names or ints), values, message fragment)
    "fixed-parameter-after-initialization": ("orbit", "step-complete", "setReal", ["period"], [6000.0],
                                             "parameter period is fixed: it cannot be set after initialization"),
    "fixed-boolean-parameter-after-initialization": ("sfu", "step-complete", "setBoolean", ["stiffening"], [False],
                                                     "parameter stiffening is fixed"),
    "output": ("orbit", "init", "setReal", ["theta"], [1.0], "theta is an output: it cannot be set"),
    "unknown-value-reference-set": ("orbit", "init", "setReal", [99999], [1.0],
                                    "fmi2SetReal: no variable has value reference 99999"),
    "unknown-value-reference-get": ("orbit", "init", "getReal", [99999], None,
                                    "fmi2GetReal: no variable has value reference 99999"),
    "real-set-on-boolean": ("sfu", "init", "setReal", ["stiffening"], [1.0], "is a Boolean variable, not Real"),
    "boolean-set-on-real": ("sfu", "init", "setBoolean", ["pitch0"], [True], "is a Real variable, not Boolean"),
    "integer-set-on-real": ("orbit", "init", "setInteger", ["period"], [1], "is a Real variable, not Integer"),
    "integer-get-of-real": ("orbit", "init", "getInteger", ["theta"], None, "is a Real variable, not Integer"),
    "boolean-get-of-real": ("orbit", "init", "getBoolean", ["theta"], None, "is a Real variable, not Boolean"),
    "string-set": ("orbit", "init", "setString", ["period"], ["x"], "is a Real variable, not String"),
    "string-get": ("orbit", "init", "getString", ["period"], None, "is a Real variable, not String"),
}


@pytest.mark.parametrize("case", list(VARIABLES))
def test_a_bad_variable_access_is_refused_and_changes_nothing(make, case):
    fmu, state, call, refs, values, fragment = VARIABLES[case]
    i = make(fmu).to(state)
    vrs = [r if isinstance(r, int) else i.vr(r)[0] for r in refs]
    before = {r: i.fmu.getReal(i.vr(r)) for r in refs if isinstance(r, str) and i.vars[r].type == "Real"}
    args = (vrs,) if values is None else (vrs, values)
    assert i.call(call, *args) == ERROR
    assert i.messages[-1][0] == ERROR and fragment in i.last(), i.last()
    assert {r: i.fmu.getReal(i.vr(r)) for r in before} == before
    if state == "init":
        i.fmu.exitInitializationMode()
    assert i.call("doStep", 0.0, 1.0) == OK                 # the instance lives on


def test_a_set_with_one_bad_reference_sets_none(make):
    i = make().to("init")
    assert i.call("setReal", i.vr("period") + [99999], [6000.0, 1.0]) == ERROR
    assert i.get("period") == 5400.0 and "nothing set" in i.last()
    i.fmu.exitInitializationMode()
    i.fmu.doStep(0.0, 10.0)
    assert i.get("theta") == pytest.approx(2 * math.pi * 10 / 5400, rel=1e-12)


# ------------------------------------------------------------------------------ instantiation
@pytest.mark.parametrize("guid", ["{00000000-0000-0000-0000-000000000000}", "", "pmc"], ids=["wrong", "empty", "pmc's"])
def test_a_wrong_guid_is_refused_at_instantiate(extracted, guid):
    md, unzipdir = extracted["sfu"]
    if guid == "pmc":
        guid = extracted["pmc"][0].guid
    messages = []
    fmu = FMU2Slave(guid=guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="wrong-guid")
    with pytest.raises(Exception, match="Failed to instantiate model"):
        fmu.instantiate(callbacks=_log_callbacks(messages, limit=None), loggingOn=False)
    assert [s for s, _, _ in messages] == [ERROR]
    assert f"fmi2Instantiate refused: GUID {guid} is not this FMU's {md.guid}" in messages[0][2]


def test_model_exchange_is_refused_at_instantiate(extracted):
    md, unzipdir = extracted["orbit"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier)
    messages = []
    cb = _log_callbacks(messages, limit=None)
    uri = ("file://" + os.path.join(unzipdir, "resources")).encode()
    c = fmu.fmi2Instantiate(b"me", fmi2ModelExchange, md.guid.encode(), uri, ctypes.byref(cb), 0, 0)
    assert not c
    assert [s for s, _, _ in messages] == [ERROR] and "co-simulation only" in messages[0][2]


# ------------------------------------------------------------------------------ FMU states
def _stepped_state(i):
    i.to("step-complete")
    i.fmu.doStep(0.0, 1.0)
    return i.fmu.getFMUstate()


@pytest.mark.parametrize("other", ["pmc", "orbit"])
def test_a_state_of_another_model_is_refused_at_set(make, other):
    ref = make("sfu", "ref").to("step-complete")
    ref.fmu.doStep(0.0, 1.0)
    ref.fmu.doStep(1.0, 1.0)
    src = make(other, "src")
    state = _stepped_state(src)
    i = make("sfu").to("step-complete")
    i.fmu.doStep(0.0, 1.0)
    assert i.call("setFMUstate", state) == ERROR
    msg = i.last()
    assert msg.startswith("i: fmi2SetFMUstate refused: the FMU state was made by another FMU (Flexfmu")
    assert f"GUID {src.md.guid}); this is FlexfmuSfuSpacecraft, GUID {i.md.guid}" in msg
    i.fmu.doStep(1.0, 1.0)                                # unchanged: steps on as if nothing happened
    assert i.get("pitch") == ref.get("pitch")
    src.fmu.freeFMUstate(state)


def _serialized(make, fmu, state="step-complete"):
    src = make(fmu, "src")
    s = _stepped_state(src) if state == "step-complete" else src.fmu.getFMUstate()
    blob = src.fmu.serializeFMUstate(s)
    src.fmu.freeFMUstate(s)
    return blob


def _flip(b: bytes) -> bytes:
    b = bytearray(b)
    b[-10] ^= 0x01
    return bytes(b)


BLOBS = {
    "another-model": (lambda make: _serialized(make, "pmc"), "the serialized FMU state was made by another FMU (GUID"),
    "truncated": (lambda make: _serialized(make, "sfu")[:-40], "payload bytes, its header says"),
    "padded": (lambda make: _serialized(make, "sfu") + b" ", "(truncated or padded)"),
    "corrupted": (lambda make: _flip(_serialized(make, "sfu")), "is corrupted (CRC-32 mismatch)"),
    "random-bytes": (lambda make: os.urandom(256), "are not a serialized flexfmu FMU state"),
    "empty": (lambda make: b"", "the 0 bytes are not a serialized flexfmu FMU state"),
    "json-without-header": (lambda make: b'{"_t": 0.0}', "no 'FLEXFMU-STATE 1' header"),
    "header-without-newline": (lambda make: b"FLEXFMU-STATE 1 {x} initialized 0 00000000",
                               "header of the serialized FMU state (42 bytes) is not terminated"),
}


@pytest.mark.parametrize("case", list(BLOBS))
def test_a_foreign_or_damaged_serialized_state_is_refused_at_deserialize(make, case):
    make_blob, fragment = BLOBS[case]
    blob = make_blob(make)
    i = make("sfu").to("step-complete")
    assert i.call("deSerializeFMUstate", blob) == ERROR
    assert i.messages[-1][0] == ERROR and i.last().startswith("fmi2DeSerializeFMUstate refused: ")
    assert fragment in i.last(), i.last()
    assert i.call("doStep", 0.0, 1.0) == OK                # the instance is unchanged


def test_a_serialized_state_restores_another_instance_of_the_model(make):
    """Legal: serialized in one instance after two steps, restored into a fresh one, which then
    steps to the numbers of the first."""
    a = make("sfu", "a").to("step-complete", pitch0=0.01)
    a.fmu.doStep(0.0, 1.0)
    saved = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(saved)
    a.fmu.freeFMUstate(saved)
    a.fmu.doStep(1.0, 1.0)
    b = make("sfu", "b").to("step-complete")
    state = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(state)
    b.fmu.freeFMUstate(state)
    b.fmu.doStep(1.0, 1.0)
    assert b.get("pitch") == a.get("pitch") and b.get("B1.length") == a.get("B1.length")


def test_a_state_serialized_before_initialization_lets_the_instance_initialize(make):
    blob = _serialized(make, "orbit", state="instantiated")
    assert b" instantiated " in blob.split(b"\n", 1)[0]
    i = make().to("step-complete")
    state = i.fmu.deSerializeFMUstate(blob)
    i.fmu.setFMUstate(state)                                 # back to Instantiated
    i.fmu.freeFMUstate(state)
    i.to("step-complete", period=6000.0)
    i.fmu.doStep(0.0, 10.0)
    assert i.get("theta") == pytest.approx(2 * math.pi * 10 / 6000, rel=1e-12)


def test_a_freed_state_cannot_be_set(make):
    """fmi2FreeFMUstate sets the host's pointer to NULL; setting it is refused; freeing it again
    is the legal no-op of a NULL state."""
    i = make()
    state = _stepped_state(i)
    i.fmu.freeFMUstate(state)
    assert not state
    assert i.call("setFMUstate", state) == ERROR and i.last() == "fmi2SetFMUstate refused: the FMU state is NULL"
    assert i.call("freeFMUstate", state) == OK


# ------------------------------------------------------------------------------ after fmi2FreeInstance
@pytest.mark.parametrize("call", ["getReal", "doStep", "terminate", "setDebugLogging"])
def test_a_call_after_free_instance_is_refused(make, call):
    i = make(name="gone").to("step-complete")
    i.free()
    args = {"getReal": (i.vr("theta"),), "doStep": (0.0, 1.0), "setDebugLogging": (True, [])}.get(call, ())
    assert i.call(call, *args) == ERROR
    fn = "fmi2" + call[0].upper() + call[1:]
    assert i.last() == f"{fn} refused: instance 'gone' was freed by fmi2FreeInstance"


def test_free_instance_twice_does_not_crash(make):
    i = make(name="twice").to("step-complete")
    i.free()
    i.fmu.fmi2FreeInstance(i.fmu.component)
    assert i.last() == "fmi2FreeInstance refused: instance 'twice' was freed by fmi2FreeInstance"
