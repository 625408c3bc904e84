"""Catalogue (issue 9, issue 11): bad inputs to the choice of FMU kind (`flexfmu build` /
`flexfmu run` --native / --python, ``fmu_kind=``), to the controller's spacecraft in a
scenario, and to the FMI 3.0 orbit and controller FMUs (instantiation, values).

Outcome classes:

* ``usage``: the command line is refused, exit code 2, the message on stderr;
* ``refused``: ValueError / ConfigError before anything is built or run, naming the argument or
  the scenario key (``fmus[i] (instance)``);
* ``not instantiated``: fmi3Instantiate* returns NULL and the logger got the reason;
* ``refused call``: the FMI 3.0 call returns fmi3Error with a message naming call and variable.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from flexfmu.cli import main
from flexfmu.problems import ConfigError

ROOT = Path(__file__).resolve().parents[2]
B1 = ROOT / "scenarios" / "B1-sfu-deploy-in-plane.toml"

# ------------------------------------------------------------------------------ command lines
USAGE = {
    "run-native-and-python": (["run", str(B1), "--native", "--python"], "argument --python: not allowed with "
                                                                        "argument --native"),
    "build-native-and-python": (["build", "--native", "--python", "sfu"], "argument --python: not allowed with "
                                                                          "argument --native"),
    "build-fmi-4": (["build", "--fmi", "4", "sfu"], "argument --fmi: invalid choice: 4"),
}


@pytest.mark.parametrize("argv, fragment", USAGE.values(), ids=USAGE.keys())
def test_command_line_case(argv, fragment, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv + ["--out", str(tmp_path / "o")])
    assert e.value.code == 2
    assert fragment in capsys.readouterr().err


def test_python_with_fmi3_is_refused(tmp_path, capsys):
    assert main(["build", "--python", "--fmi", "3", "sfu", "--out", str(tmp_path)]) == 2
    assert "--fmi 3: the pythonfmu FMUs are FMI 2.0 only" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.fmu"))


# ------------------------------------------------------------------------------ API arguments
def _kind(v):
    import flexfmu

    return flexfmu.run(str(B1), {"experiment.stop_time": 1.0}, fmu_kind=v)


def _resolve_kind(v):
    from flexfmu.cosim.run import resolve_fmu

    return resolve_fmu("orbit", ROOT, ROOT / "fmus-never-built", kind=v)


def _orbit3(v):
    from flexfmu.fmi.native_small import build_native_orbit_fmu

    return build_native_orbit_fmu(ROOT / "fmus-never-built", fmi_version=v)


def _controller3(v):
    from flexfmu.fmi.native_small import build_native_controller_fmu

    return build_native_controller_fmu(ROOT / "fmus-never-built", "sfu", fmi_version=v)


API = {
    "run-fmu-kind-unknown": (_kind, "fortran", "FMU kind 'fortran': expected one of native, python"),
    "run-fmu-kind-capitalised": (_kind, "Native", "FMU kind 'Native': expected one of native, python"),
    "resolve-kind-unknown": (_resolve_kind, "pythonfmu", "FMU kind 'pythonfmu': expected one of native, python"),
    "orbit-fmi-version-4": (_orbit3, 4, "fmi_version = 4: the native orbit and controller FMUs are FMI 2.0 or 3.0"),
    "controller-fmi-version-1": (_controller3, 1, "fmi_version = 1: the native orbit and controller FMUs are FMI 2.0"),
}


@pytest.mark.parametrize("call, value, fragment", API.values(), ids=API.keys())
def test_api_argument_case(call, value, fragment):
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")):
        call(value)
    assert not (ROOT / "fmus-never-built").exists()           # refused before anything is built


# ------------------------------------------------------------------------------ the controller's spacecraft
ATTITUDE = ["pitch", "roll", "yaw", "pitch_rate", "roll_rate", "yaw_rate"]


def _scenario(tmp_path, crafts: dict, links: dict) -> Path:
    text = 'name = "c"\n[experiment]\nstop_time = 2.0\nstep = 1.0\n'
    for inst, fmu in crafts.items():
        text += f'[[fmus]]\nname = "{inst}"\nfmu = "{fmu}"\n'
    text += '[[fmus]]\nname = "ctrl"\nfmu = "controller"\n'
    for inst, names in links.items():
        for n in names:
            text += f'[[connections]]\nfrom = "{inst}.{n}"\nto = "ctrl.{n}"\n'
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


SPACECRAFT = {
    "connected-to-two-spacecraft": ({"a": "sfu", "b": "pmc"}, {"a": ATTITUDE[:3], "b": ATTITUDE[3:]}, 2,
                                    "the controller is built for one spacecraft, and it is connected to a (sfu), "
                                    "b (pmc): give each spacecraft its own controller instance"),
    "measures-an-fmu-file": ({"a": "given.fmu"}, {"a": ATTITUDE}, 1,
                             "the controller is built for the spacecraft it measures, 'given.fmu', which is no "
                             "built-in spacecraft or .toml description: give the controller as an .fmu file too"),
}


@pytest.mark.parametrize("crafts, links, index, fragment", SPACECRAFT.values(), ids=SPACECRAFT.keys())
def test_controller_spacecraft_case(tmp_path, crafts, links, index, fragment):
    from flexfmu.cosim.run import scenario_fmus
    from flexfmu.cosim.scenario import load_scenario

    p = _scenario(tmp_path, crafts, links)
    (tmp_path / "given.fmu").write_bytes(b"")                  # exists: only the controller can object
    with pytest.raises(ConfigError) as e:
        scenario_fmus(load_scenario(p), tmp_path / "fmus", kind="native")
    problems = [pr for pr in e.value.problems if pr.key.startswith(f"fmus[{index}] (ctrl)")]
    assert len(problems) == 1 and fragment in problems[0].message, e.value.problems
    assert problems[0].file == str(p) or str(problems[0].file).endswith("c.toml")
    assert not list((tmp_path / "fmus").rglob("*controller*.fmu"))


# ------------------------------------------------------------------------------ FMI 3.0 orbit and controller
@pytest.fixture(scope="module")
def small3(tmp_path_factory):
    from flexfmu.fmi.native_small import build_native_controller_fmu, build_native_orbit_fmu
    from flexfmu.native import build as core_build

    if core_build.find_compiler() is None:  # pragma: no cover
        pytest.skip("no C compiler: native FMUs are compiled")
    d = tmp_path_factory.mktemp("native_small3_catalogue")
    paths = {"orbit": build_native_orbit_fmu(d, fmi_version=3),
             "controller": build_native_controller_fmu(d, "sfu", fmi_version=3)}
    return {k: (read_model_description(str(p)), extract(str(p))) for k, p in paths.items()}


def _instantiate(small3, kind, how):
    md, unzip = small3[kind]
    messages = []

    def log(env, status, category, message):
        messages.append(message.decode())

    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="i")
    cb = fmu.dll.fmi3InstantiateCoSimulation if how != "me" else fmu.dll.fmi3InstantiateModelExchange
    log_t = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
    c_log = log_t(log)
    token = b"{00000000-0000-0000-0000-000000000000}" if how == "token" else md.guid.encode()
    cb.restype = ctypes.c_void_p
    if how == "me":
        cb.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_bool, ctypes.c_bool,
                       ctypes.c_void_p, log_t]
        inst = cb(b"i", token, None, False, True, None, c_log)
    else:
        cb.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_bool, ctypes.c_bool,
                       ctypes.c_bool, ctypes.c_bool, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, log_t,
                       ctypes.c_void_p]
        inst = cb(b"i", token, None, False, True, how == "event-mode", False, None, 0, None, c_log, None)
    return inst, messages


INSTANTIATION = {
    "orbit-wrong-token": ("orbit", "token", "fmi3InstantiateCoSimulation refused: instantiationToken "
                                            "{00000000-0000-0000-0000-000000000000} is not this FMU's"),
    "orbit-model-exchange": ("orbit", "me", "fmi3InstantiateModelExchange refused: this FMU is co-simulation only"),
    "controller-event-mode": ("controller", "event-mode", "eventModeUsed = true, and this FMU has no event mode in "
                                                          "co-simulation (hasEventMode = false)"),
    "controller-model-exchange": ("controller", "me", "fmi3InstantiateModelExchange refused: this FMU is "
                                                      "co-simulation only"),
}


@pytest.mark.parametrize("kind, how, fragment", INSTANTIATION.values(), ids=INSTANTIATION.keys())
def test_fmi3_small_instantiation_case(small3, kind, how, fragment):
    inst, messages = _instantiate(small3, kind, how)
    assert inst is None
    assert any(fragment in m for m in messages), messages


def _values_n(i):
    vr = (ctypes.c_uint32 * 1)(*[i.vars["theta"].valueReference])
    vals = (ctypes.c_double * 2)(0.0, 0.0)
    return i.fmu.fmi3GetFloat64(i.fmu.component, vr, 1, vals, 2)


class _Inst:
    def __init__(self, small3, kind):
        md, unzip = small3[kind]
        self.vars = {v.name: v for v in md.modelVariables}
        self.messages = []
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName="i")
        self.fmu.instantiate(loggingOn=True, logMessage=lambda env, st, cat, msg: self.messages.append(msg.decode()))
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()

    def vr(self, name):
        return [self.vars[name].valueReference]


CALLS = {
    "orbit-get-more-values-than-references": ("orbit", _values_n,
                                              "fmi3GetFloat64 refused: 1 value references and 2 values"),
    "orbit-set-time": ("orbit", lambda i: i.fmu.setFloat64(i.vr("time"), [5.0]),
                       "fmi3SetFloat64: time is the independent variable: it cannot be set; nothing set"),
    "orbit-get-unknown-vr": ("orbit", lambda i: i.fmu.getFloat64([9999]),
                             "fmi3GetFloat64: no variable has value reference 9999"),
    "orbit-period-as-int32": ("orbit", lambda i: i.fmu.getInt32(i.vr("period")),
                              "fmi3GetInt32: period (value reference 0) is a Float64 variable, not Int32"),
    "controller-law-as-boolean": ("controller", lambda i: i.fmu.getBoolean(i.vr("law")),
                                  "is an Int32 variable, not Boolean"),
    "controller-directional-derivative": ("controller",
                                          lambda i: i.fmu.getDirectionalDerivative(i.vr("torque_x"), i.vr("pitch"),
                                                                                   [1.0]),
                                          "fmi3GetDirectionalDerivative refused: this FMU provides no directional "
                                          "derivatives"),
    "controller-step-negative": ("controller", lambda i: i.fmu.doStep(0.0, -1.0),
                                 "doStep at t = 0 s refused: invalid communication step -1 s"),
    "controller-step-at-another-time": ("controller", lambda i: i.fmu.doStep(5.0, 1.0),
                                        "doStep at t = 5 s refused: the FMU is at t = 0 s"),
}


@pytest.mark.parametrize("kind, call, fragment", CALLS.values(), ids=CALLS.keys())
def test_fmi3_small_call_case(small3, kind, call, fragment):
    i = _Inst(small3, kind)
    try:
        with pytest.raises(FMICallException) as e:
            call(i)
        assert e.value.status == 3                              # fmi3Error
        assert any(fragment in m for m in i.messages), i.messages
    finally:
        i.fmu.fmi3FreeInstance(i.fmu.component)
