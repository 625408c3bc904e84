"""Catalogue (issue 9, issue 11): bad inputs to the FMI 3.0 native spacecraft FMU
(src/flexfmu/native/c/fmi3) and to the native orbit and controller FMUs
(src/flexfmu/native/c/simple_fmu), through fmpy's low-level API.

Each case asserts the outcome class and a fragment of the message:

* ``refused``: the call returns fmi3Error / fmi2Error (fmi3Discard where model exchange asks
  the integrator to retry) with a message naming the call and the variable, and changes nothing;
* ``refused at initialization``: ExitInitializationMode returns Error with "initialization
  failed at t = 0 s: <why>" naming the parameter;
* ``not instantiated``: Instantiate returns NULL and the logger got the reason.
"""
from __future__ import annotations

import ctypes
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fmi_native"))

from native_fmu3_helpers import DISCARD, ERROR, Factory3  # noqa: E402

from flexfmu.cosim.participants import _log_callbacks  # noqa: E402


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    from flexfmu.fmi.native_build import build_native_fmu
    from flexfmu.fmi.native_small import build_native_controller_fmu, build_native_orbit_fmu
    from flexfmu.native import build as core_build

    if core_build.find_compiler() is None:  # pragma: no cover
        pytest.skip("no C compiler: native FMUs are compiled")
    d = tmp_path_factory.mktemp("native3_catalogue")
    paths = {"sfu": build_native_fmu("sfu", d / "3", fmi_version=3), "orbit": build_native_orbit_fmu(d / "2"),
             "controller": build_native_controller_fmu(d / "2", "sfu")}
    return {k: (read_model_description(str(p)), extract(str(p))) for k, p in paths.items()}


@pytest.fixture
def make3(built):
    f = Factory3(built)
    yield f
    f.close()


# ------------------------------------------------------------------------------ FMI 3.0
def _init(i, **values):
    i.fmu.enterInitializationMode(startTime=0.0)
    i.set(**values)
    i.fmu.exitInitializationMode()
    return i


def _dd_known_parameter(i):
    vr_der = i.md.derivatives[0].variable.valueReference
    return i.fmu.getDirectionalDerivative([vr_der], i.vr("rtol"), [1.0])


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _me_states(i, n):
    x = np.zeros(n)
    i.fmu.enterContinuousTimeMode()
    return i.fmu.fmi3SetContinuousStates(i.fmu.component, _ptr(x), n)


def _me_nan_state(i):
    i.fmu.enterContinuousTimeMode()
    x = np.full(i.nx, math.nan)
    return i.fmu.fmi3SetContinuousStates(i.fmu.component, _ptr(x), i.nx)


def _truncated_state(i):
    blob = i.fmu.serializeFMUState(i.fmu.getFMUState())
    return i.fmu.deserializeFMUState(blob[:-9])


def _raw_do_step(i):
    """fmi3DoStep on a model-exchange instance (fmpy's FMU3Model has no doStep: the raw symbol)."""
    f = i.fmu.dll.fmi3DoStep
    f.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool] + [ctypes.c_void_p] * 4
    f.restype = ctypes.c_int
    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()
    st = f(i.fmu.component, 0.0, 1.0, True, *[ctypes.addressof(x) for x in flags], ctypes.addressof(last))
    if st > 1:
        raise FMICallException("fmi3DoStep", st)


def _float64_n(i):
    vr = (ctypes.c_uint32 * 1)(*i.vr("pitch"))
    vals = (ctypes.c_double * 2)(0.0, 0.0)
    return i.fmu.fmi3GetFloat64(i.fmu.component, vr, 1, vals, 2)


# case: (kind "cs" | "me", setup values (None: no initialization), action(i), status, message fragment)
FMI3 = {
    "rtol-negative-at-init": ("cs", None, lambda i: _init(i, rtol=-1.0), ERROR,
                              "initialization failed at t = 0 s: parameter rtol = -1: must be in (0, 1)"),
    "deploy-to-beyond-length-at-init": ("me", None, lambda i: _init(i, **{"B1.deploy_to": 12.0}), ERROR,
                                        "parameter B1.deploy_to = 12 m exceeds the full length"),
    "get-more-values-than-references": ("cs", {}, _float64_n, ERROR,
                                        "fmi3GetFloat64 refused: 2 values for 1 value references"),
    "get-unknown-value-reference": ("cs", {}, lambda i: i.fmu.getFloat64([123456]), ERROR,
                                    "fmi3GetFloat64: no variable has value reference 123456"),
    "set-an-output": ("cs", {}, lambda i: i.fmu.setFloat64(i.vr("pitch"), [0.1]), ERROR,
                      "fmi3SetFloat64: pitch is an output: it cannot be set; nothing set"),
    "set-fixed-parameter-after-init": ("cs", {}, lambda i: i.fmu.setFloat64(i.vr("pitch0"), [0.1]), ERROR,
                                       "parameter pitch0 is fixed: it cannot be set after initialization"),
    "set-the-time-variable": ("cs", {}, lambda i: i.fmu.setFloat64(i.vr("time"), [1.0]), ERROR,
                              "fmi3SetFloat64: time is the independent variable: it cannot be set"),
    "set-the-event-indicator": ("me", {}, lambda i: i.fmu.setFloat64(i.vr("tumble_margin"), [1.0]), ERROR,
                                "tumble_margin is a local variable (the event indicator): it cannot be set"),
    "boolean-as-float64": ("cs", None, lambda i: i.fmu.setFloat64(i.vr("linear"), [1.0]), ERROR,
                           "is a Boolean variable, not Float64; nothing set"),
    "float64-as-int32": ("cs", {}, lambda i: i.fmu.getInt32(i.vr("pitch")), ERROR,
                         "fmi3GetInt32: pitch (value reference"),
    "linear-true": ("cs", None, lambda i: _init(i, linear=True), ERROR,
                    "parameter linear = true is not supported by the native FMU"),
    "configuration-mode": ("cs", None, lambda i: i.fmu.fmi3EnterConfigurationMode(i.fmu.component), ERROR,
                           "fmi3EnterConfigurationMode refused: this FMU has no structural parameters"),
    "adjoint-derivatives": ("me", {}, lambda i: i.fmu.fmi3GetAdjointDerivative(i.fmu.component, None, 0, None, 0,
                                                                                  None, 0, None, 0), ERROR,
                            "providesAdjointDerivatives = false"),
    "directional-derivative-known-parameter": ("me", {}, _dd_known_parameter, ERROR,
                                               "fmi3GetDirectionalDerivative refused: known rtol is not a state or "
                                               "an input"),
    "do-step-zero": ("cs", {}, lambda i: i.fmu.doStep(0.0, 0.0), ERROR,
                     "doStep at t = 0 s: invalid communication step 0 s (must be finite and > 0)"),
    "do-step-wrong-time": ("cs", {}, lambda i: i.fmu.doStep(5.0, 1.0), ERROR,
                           "doStep at t = 5 s but the FMU is at t = 0 s"),
    "do-step-in-model-exchange": ("me", {}, lambda i: _raw_do_step(i), ERROR,
                                  "fmi3DoStep refused: not allowed in state Event Mode (FMI 3.0 model exchange allows "
                                  "it in: no state of this instance)"),
    "enter-event-mode-in-co-simulation": ("cs", {}, lambda i: i.fmu.enterEventMode(), ERROR,
                                          "fmi3EnterEventMode refused: not allowed in state Step Mode"),
    "truncated-serialized-state": ("cs", {}, _truncated_state, ERROR,
                                   "fmi3DeserializeFMUState refused: the FMU state has"),
    "set-states-wrong-count": ("me", {}, lambda i: _me_states(i, 3), ERROR,
                               "fmi3SetContinuousStates refused: continuousStates has 3 elements, this FMU has"),
    "set-states-nan": ("me", {}, _me_nan_state, DISCARD,
                       "fmi3SetContinuousStates: state.q0 = nan is not finite at t = 0 s; not set"),
    "unknown-log-category": ("cs", None, lambda i: i.fmu.setDebugLogging(True, ["logNothing"]), ERROR,
                             "fmi3SetDebugLogging refused: unknown log category 'logNothing'"),
}


@pytest.mark.parametrize("case", list(FMI3), ids=list(FMI3))
def test_fmi3_spacecraft_case(make3, case):
    kind, setup, action, status, fragment = FMI3[case]
    i = make3(kind=kind)
    if setup is not None:
        _init(i, **setup)
    with pytest.raises(FMICallException) as e:
        action(i)
    assert e.value.status == status
    assert fragment in i.text(), i.text()[-800:]


def _not_instantiated(built, **kwargs):
    md, d = built["sfu"]
    messages = []

    def log(env, status, category, message):
        messages.append(message.decode())

    fmu = FMU3Slave(guid=kwargs.pop("token", md.guid), unzipDirectory=d,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(logMessage=log, **kwargs)
    return "\n".join(messages)


NOT_INSTANTIATED = {
    "wrong-instantiation-token": ({"token": "{00000000-0000-0000-0000-000000000000}"},
                                  "fmi3InstantiateCoSimulation refused: instantiationToken "
                                  "{00000000-0000-0000-0000-000000000000} is not this FMU's"),
    "event-mode-used": ({"eventModeUsed": True}, "eventModeUsed = true, but this FMU has no event mode in "
                                                 "co-simulation (hasEventMode = false"),
    "intermediate-variables": ({"requiredIntermediateVariables": [0]},
                               "providesIntermediateUpdate = false"),
}


@pytest.mark.parametrize("case", list(NOT_INSTANTIATED), ids=list(NOT_INSTANTIATED))
def test_fmi3_instantiation_case(built, case):
    kwargs, fragment = NOT_INSTANTIATED[case]
    assert fragment in _not_instantiated(built, **dict(kwargs))


# ------------------------------------------------------------------------------ orbit and controller (FMI 2.0)
class Small:
    def __init__(self, built, fmu):
        self.md, d = built[fmu]
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list = []
        self._cb = _log_callbacks(self.messages, limit=None)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=d, modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName="c")
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)

    def set(self, **values):
        for n, x in values.items():
            vr = [self.vars[n].valueReference]
            self.fmu.setInteger(vr, [int(x)]) if self.vars[n].type == "Integer" else self.fmu.setReal(vr, [float(x)])

    def init(self, **values):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()
        return self

    def text(self):
        return "\n".join(m for _, _, m in self.messages)


def _after_init(**values):
    def act(s):
        s.init()
        s.set(**values)
        s.fmu.getReal([s.vars["torque_x"].valueReference])
        s.fmu.doStep(0.0, 1.0)
    return act


# case: (fmu, action(s), fragment); every case is an fmi2Error
SMALL = {
    "orbit-eccentricity-1.5": ("orbit", lambda s: s.init(eccentricity=1.5),
                               "initialization failed at t = 0 s: invalid KeplerOrbit: eccentricity e must satisfy "
                               "0 <= e < 1, got 1.5"),
    "orbit-period-negative": ("orbit", lambda s: s.init(period=-1.0), "period must be finite and > 0 s, got -1"),
    "orbit-nu0-infinite": ("orbit", lambda s: s.init(true_anomaly0=math.inf),
                           "true anomaly nu0 must be finite (rad), got inf"),
    "orbit-boolean": ("orbit", lambda s: s.fmu.setBoolean([0], [True]),
                      "fmi2SetBoolean: period (value reference 0) is a Real variable, not Boolean; nothing set"),
    "orbit-set-output": ("orbit", lambda s: s.fmu.setReal([s.vars["theta"].valueReference], [1.0]),
                         "fmi2SetReal: theta is an output: it cannot be set; nothing set"),
    "orbit-do-step-negative": ("orbit", lambda s: (s.init(), s.fmu.doStep(0.0, -1.0)),
                               "invalid communication step -1 s (must be finite and > 0)"),
    "orbit-do-step-before-init": ("orbit", lambda s: s.fmu.doStep(0.0, 1.0),
                                  "fmi2DoStep refused: not allowed in state Instantiated (FMI 2.0 co-simulation "
                                  "allows it in: Step Complete)"),
    "controller-law-3": ("controller", lambda s: s.init(law=3),
                         "parameter law = 3: must be 0 (off), 1 (PD) or 2 (LQR)"),
    "controller-sample-period-negative": ("controller", lambda s: s.init(sample_period=-1.0),
                                          "parameter sample_period = -1 must be >= 0"),
    "controller-r-torque-zero": ("controller", lambda s: s.init(r_torque=0.0), "parameter r_torque = 0 must be > 0"),
    "controller-other-weight": ("controller", lambda s: s.init(q_rate=1.0),
                                "parameter q_rate = 1 differs from the value the LQR gain of this native FMU was "
                                "computed with at build time (0)"),
    "controller-law-5-after-init": ("controller", _after_init(law=5), "control law failed at t = 0 s: law = 5: must "
                                                                      "be 0, 1 or 2"),
    "controller-fixed-after-init": ("controller", _after_init(sample_period=2.0),
                                    "parameter sample_period is fixed: it cannot be set after initialization"),
    "controller-integer-as-real": ("controller", lambda s: s.fmu.setReal([s.vars["law"].valueReference], [2.0]),
                                   "fmi2SetReal: law (value reference 13) is an Integer variable, not Real"),
}


@pytest.mark.parametrize("case", list(SMALL), ids=list(SMALL))
def test_orbit_and_controller_case(built, case):
    fmu, action, fragment = SMALL[case]
    s = Small(built, fmu)
    try:
        with pytest.raises(FMICallException) as e:
            action(s)
        assert e.value.status == ERROR
        assert fragment in s.text(), s.text()[-800:]
    finally:
        s.fmu.fmi2FreeInstance(s.fmu.component)


def test_the_orbit_fmu_refuses_model_exchange(built):
    """fmi2Instantiate with fmi2ModelExchange (0): NULL, and the logger says why (fmpy's FMU2Model
    cannot even load a co-simulation-only FMU: the model-exchange functions are not exported)."""
    s = Small(built, "orbit")
    try:
        comp = s.fmu.fmi2Instantiate(b"m", 0, s.md.guid.encode(), b"", ctypes.byref(s._cb), 0, 1)
        assert not comp
        assert "fmi2Instantiate refused: fmuType 0 is not fmi2CoSimulation (1): this FMU is co-simulation only" \
            in s.text()
    finally:
        s.fmu.fmi2FreeInstance(s.fmu.component)
