"""Catalogue (issue 9, issue 11): bad inputs to the native spacecraft FMU (src/flexfmu/native/c/fmi2),
through fmpy's low-level API.

Each case asserts the outcome class and a fragment of the message:

* ``refused at initialization``: fmi2ExitInitializationMode returns fmi2Error with
  "initialization failed at t = 0 s: <why>" naming the parameter or input, the instance is in
  state Error and says why when called again;
* ``refused``: the call returns fmi2Error (fmi2Discard where FMI 2.0 model exchange asks the
  integrator to retry) with a message naming the call and the variable, and changes nothing.
"""
from __future__ import annotations

import ctypes
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fmi_native"))

from native_fmu_helpers import DISCARD, ERROR, OK, Factory  # noqa: E402


@pytest.fixture(scope="module")
def extracted(tmp_path_factory):
    from fmpy import extract, read_model_description

    from flexfmu.fmi.native_build import build_native_fmu
    from flexfmu.native import build as core_build

    if core_build.find_compiler() is None:  # pragma: no cover
        pytest.skip("no C compiler: native FMUs are compiled")
    path = build_native_fmu("sfu", tmp_path_factory.mktemp("native_catalogue"))
    return {"sfu": (read_model_description(str(path)), extract(str(path)))}


@pytest.fixture
def make(extracted):
    f = Factory(extracted)
    yield f
    f.close()


# ------------------------------------------------------------------------------ parameters and inputs
# case: (values set in Initialization Mode, message fragment)
AT_INITIALIZATION = {
    "rtol-negative": ({"rtol": -1.0}, "parameter rtol = -1: must be in (0, 1)"),
    "rtol-nan": ({"rtol": math.nan}, "non-finite parameter rtol = nan"),
    "tumble-limit-zero": ({"tumble_limit": 0.0}, "parameter tumble_limit = 0: must be > 0"),
    "pitch0-infinite": ({"pitch0": math.inf}, "non-finite parameter pitch0 = inf"),
    "deploy-to-beyond-the-length": ({"B1.deploy_to": 12.0}, "parameter B1.deploy_to = 12 m exceeds the full length "
                                                            "9.6999999999999993 m of B1"),
    "deploy-from-below-rigid": ({"B2.deploy_from": 2.0}, "parameter B2.deploy_from = 2 m is below the rigid minimum "
                                                         "rigid_below = 3 m of B2"),
    "deploy-duration-zero": ({"B2.deploy_duration": 0.0}, "parameter B2.deploy_duration = 0 s: must be > 0"),
    "deploy-start-negative": ({"B1.deploy_start": -1.0}, "parameter B1.deploy_start = -1 s: must be >= 0"),
    "deploy-acceleration-negative": ({"B1.deploy_acceleration": -0.1},
                                     "parameter B1.deploy_acceleration = -0.10000000000000001 m/s2: must be >= 0"),
    "deploy-acceleration-infeasible": ({"B1.deploy_acceleration": 1e-5},
                                       "parameter B1.deploy_acceleration = 1e-05 m/s2 cannot change the length of B1 "
                                       "by 6.7 m in 600 s (needs >= 7.444e-05)"),
    "damping-ratio-one": ({"B1.damping_ratio": 1.0}, "parameter B1.damping_ratio = 1: must be in [0, 1)"),
    "tip-beyond-the-small-deflection-bound": ({"B1.tip0": 0.5}, "parameter B1.tip0 = 0.5 m exceeds the "
                                                                "small-deflection bound |tip| <= 0.1 x initial length "
                                                                "deploy.from = 0.3 m"),
    "tip-bound-follows-deploy-from": ({"B1.tip0": 0.35, "B1.deploy_from": 3.4},
                                      "bound |tip| <= 0.1 x initial length deploy.from = 0.34 m"),
    "stiffening-off": ({"stiffening": False}, "parameter stiffening = false differs from the value this native FMU was "
                                              "built with (true): it changes the structure"),
    "linear-on": ({"linear": True}, "parameter linear = true is not supported by the native FMU"),
    "theta-dot-nan": ({"theta_dot": math.nan}, "non-finite input theta_dot = nan"),
    "two-problems-both-named": ({"rtol": 2.0, "B2.deploy_to": 11.0},
                                "parameter rtol = 2: must be in (0, 1); parameter B2.deploy_to = 11 m exceeds"),
}


@pytest.mark.parametrize("case", list(AT_INITIALIZATION))
def test_a_bad_value_is_refused_at_initialization(make, case):
    values, fragment = AT_INITIALIZATION[case]
    i = make()
    i.fmu.setupExperiment(startTime=0.0)
    i.fmu.enterInitializationMode()
    i.set(**values)
    assert i.call("exitInitializationMode") == ERROR
    msg = i.last()
    assert msg.startswith("initialization failed at t = 0 s: ") and fragment in msg, msg
    if not case.startswith("theta"):
        assert "\nparameters set: " in msg and list(values)[0] in msg.split("parameters set: ")[1]
    assert i.call("doStep", 0.0, 1.0) == ERROR
    assert ("not allowed in state Error (fmi2ExitInitializationMode returned fmi2Error: initialization failed"
            in i.last())
    assert i.call("reset") == OK                                   # and back: a clean start works
    i.init()
    assert i.call("doStep", 0.0, 1.0) == OK


# ------------------------------------------------------------------------------ variables and calls
def _init(i):
    return i.init()


def _vr(i, name):
    return i.vr(name)[0]


# case: (kind, prepare, call (instance -> status), message fragment, what must be unchanged or None)
def _set_real(names, values):
    return lambda i: i.call("setReal", [n if isinstance(n, int) else _vr(i, n) for n in names], values)


def _dd(unknown, known):
    return lambda i: i.status(i.fmu.getDirectionalDerivative, i.vr(*unknown), i.vr(*known), [1.0])


def _raw(name, argtypes, *args):
    def call(i):
        fn = getattr(i.fmu.dll, name)
        fn.argtypes = [ctypes.c_void_p] + argtypes
        return fn(i.fmu.component, *args)
    return call


def _to_cont(i):
    i.init()
    i.new_discrete_states()
    i.fmu.enterContinuousTimeMode()
    return i


def _me_state_into_cs(i):
    from native_fmu_helpers import Inst

    me = Inst(i._extracted, "sfu", kind="me", name="me")
    me.init()
    state = me.fmu.getFMUstate()
    status = i.call("setFMUstate", state)
    me.free()
    return status


REFUSED = {
    "set-an-output": ("cs", _init, _set_real(["pitch"], [1.0]), "fmi2SetReal: pitch is an output: it cannot be set; "
                                                              "nothing set", "pitch"),
    "set-a-fixed-parameter-after-initialization": ("cs", _init, _set_real(["pitch0"], [0.2]),
                                                   "parameter pitch0 is fixed: it cannot be set after initialization",
                                                   "pitch0"),
    "set-a-state-variable": ("cs", _init, _set_real(["state.q0"], [0.5]),
                             "state.q0 is a local variable (a continuous state): it cannot be set", "state.q0"),
    "set-a-derivative-variable": ("cs", _init, _set_real(["der(state.q0)"], [0.5]),
                                  "der(state.q0) is a local variable (a state derivative)", None),
    "unknown-value-reference": ("cs", _init, _set_real([99999], [1.0]),
                                "fmi2SetReal: no variable has value reference 99999", None),
    "one-bad-reference-sets-none": ("cs", lambda i: i.fmu.setupExperiment(startTime=0.0) or
                                    i.fmu.enterInitializationMode(), _set_real(["pitch0", 99999], [0.3, 1.0]),
                                    "no variable has value reference 99999; nothing set", "pitch0"),
    "real-set-on-a-boolean": ("cs", _init, _set_real(["stiffening"], [0.0]),
                              "stiffening (value reference 33) is a Boolean variable, not Real", None),
    "boolean-set-on-a-real": ("cs", _init, lambda i: i.call("setBoolean", i.vr("rtol"), [True]),
                              "rtol (value reference 34) is a Real variable, not Boolean", "rtol"),
    "integer-get": ("cs", _init, lambda i: i.call("getInteger", i.vr("pitch")),
                    "fmi2GetInteger: pitch (value reference 36) is a Real variable, not Integer", None),
    "string-set": ("cs", _init, lambda i: i.call("setString", i.vr("rtol"), ["x"]), "is a Real variable, not String",
                   "rtol"),
    "tunable-rtol-out-of-range": ("cs", _init, _set_real(["rtol"], [0.0]), "parameter rtol = 0: must be in (0, 1); "
                                                                          "not applied", "rtol"),
    "tunable-tumble-limit-negative": ("cs", _init, _set_real(["tumble_limit"], [-1.0]),
                                      "parameter tumble_limit = -1: must be > 0; not applied", "tumble_limit"),
    "unknown-log-category": ("cs", _init, lambda i: i.call("setDebugLogging", True, ["logNothing"]),
                             "unknown log category 'logNothing'", None),
    "doStep-at-the-wrong-time": ("cs", _init, lambda i: i.call("doStep", 5.0, 1.0),
                                 "doStep at t = 5 s but the FMU is at t = 0 s", "pitch"),
    "doStep-of-zero-size": ("cs", _init, lambda i: i.call("doStep", 0.0, 0.0),
                            "doStep at t = 0 s: invalid communication step 0 s (must be finite and > 0)", "pitch"),
    "doStep-of-infinite-size": ("cs", _init, lambda i: i.call("doStep", 0.0, math.inf),
                                "invalid communication step inf s", "pitch"),
    "input-derivatives": ("cs", _init, lambda i: i.call("setRealInputDerivatives", i.vr("torque_dist_x"), [1], [1.0]),
                          "canInterpolateInputs = false", None),
    "output-derivatives": ("cs", _init, lambda i: i.call("getRealOutputDerivatives", i.vr("pitch"), [1]),
                           "maxOutputDerivativeOrder = 0", None),
    "directional-derivative-of-a-parameter": ("cs", _init, _dd(["der(state.q0)"], ["pitch0"]),
                                              "known pitch0 is not a state or an input", None),
    "directional-derivative-for-an-input": ("cs", _init, _dd(["torque_dist_x"], ["state.q0"]),
                                            "unknown torque_dist_x is an input", None),
    "a-model-exchange-state-into-co-simulation": ("cs", _init, _me_state_into_cs,
                                                  "made by a model-exchange instance; this is a co-simulation instance",
                                                  "pitch"),
    "me-states-of-the-wrong-count": ("me", _to_cont, _raw("fmi2SetContinuousStates", [ctypes.c_void_p, ctypes.c_size_t],
                                                          (ctypes.c_double * 3)(1, 0, 0), 3),
                                     "fmi2SetContinuousStates refused: x has 3 elements, this FMU has 11", "state.q0"),
    "me-event-indicators-of-the-wrong-count": ("me", _to_cont, _raw("fmi2GetEventIndicators",
                                                                    [ctypes.c_void_p, ctypes.c_size_t],
                                                                    (ctypes.c_double * 2)(), 2),
                                               "eventIndicators has 2 elements, this FMU has 1", None),
    "me-tunable-parameter-in-continuous-time-mode": ("me", _to_cont, _set_real(["tumble_limit"], [1.0]),
                                                     "tumble_limit cannot be set in Continuous-Time Mode",
                                                     "tumble_limit"),
    "me-boolean-in-continuous-time-mode": ("me", _to_cont, lambda i: i.call("setBoolean", i.vr("linear"), [False]),
                                           "fmi2SetBoolean refused: not allowed in state Continuous-Time Mode", None),
    "me-set-time-infinite": ("me", _to_cont, lambda i: i.call("setTime", math.inf),
                             "fmi2SetTime refused: time = inf s is not finite", "pitch"),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_a_bad_call_is_refused_and_changes_nothing(make, case):
    kind, prepare, call, fragment, keep = REFUSED[case]
    i = make(kind=kind)
    i._extracted = make.extracted
    prepare(i)
    before = i.get(keep) if keep else None
    n = len(i.messages)
    assert call(i) == ERROR
    assert len(i.messages) == n + 1 and i.messages[-1][0] == ERROR
    assert fragment in i.last(), i.last()
    if keep:
        assert i.get(keep) == before


def test_a_non_finite_state_is_a_discard_in_model_exchange(make):
    """FMI 2.0 model exchange: fmi2Discard asks the integrator for a smaller step; nothing is set."""
    i = _to_cont(make(kind="me"))
    x = i.states()
    bad = x.copy()
    bad[5] = math.nan
    assert i.status(i.set_states, bad) == DISCARD
    assert "fmi2SetContinuousStates: state.omega_y = nan is not finite at t = 0 s; not set" in i.last()
    assert np.array_equal(i.states(), x)
