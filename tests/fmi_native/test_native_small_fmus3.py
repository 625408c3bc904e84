"""The native orbit and controller FMUs as FMI 3.0 co-simulation (``build_native_orbit_fmu(...,
fmi_version=3)``, ``build_native_controller_fmu(..., fmi_version=3)``, `flexfmu build --fmi 3`):
fmpy's validation, the FMI 2.0 twins' interface plus ``time``, fmpy's simulate_fmu against the
FMI 2.0 FMUs (the same C models: bitwise) and Kepler's closed form, FMU states, the Int32 law
and the refusals of what a co-simulation-only FMU does not provide."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from native_fmu3_helpers import ERROR, OK

from flexfmu.orbit import KeplerOrbit


@pytest.fixture(scope="session")
def small3(tmp_path_factory):
    from flexfmu.fmi.native_small import build_native_controller_fmu, build_native_orbit_fmu
    from flexfmu.native import build as core_build

    if core_build.find_compiler() is None:  # pragma: no cover
        pytest.skip("no C compiler: native FMUs are compiled")
    out = tmp_path_factory.mktemp("native_small3")
    return {"orbit": build_native_orbit_fmu(out, fmi_version=3),
            "controller": build_native_controller_fmu(out, "sfu", fmi_version=3)}


class Slave3:
    """One FMI 3.0 co-simulation instance; ``messages`` its log (status, category, message)."""

    def __init__(self, path, name="i", token=None):
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list = []

        def log(env, status, category, message):
            self.messages.append((status, (category or b"").decode(), (message or b"").decode()))

        self._log = log
        self.fmu = FMU3Slave(guid=self.md.guid if token is None else token, unzipDirectory=extract(str(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(loggingOn=True, logMessage=log)
        self.t = 0.0

    def vr(self, *names):
        return [self.vars[n].valueReference for n in names]

    def init(self, **values):
        self.fmu.enterInitializationMode(startTime=0.0)
        for n, x in values.items():
            if self.vars[n].type == "Int32":
                self.fmu.setInt32(self.vr(n), [int(x)])
            else:
                self.fmu.setFloat64(self.vr(n), [float(x)])
        self.fmu.exitInitializationMode()
        return self

    def get(self, *names):
        return np.array(self.fmu.getFloat64(self.vr(*names)))

    def step(self, dt):
        out = self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=dt)
        self.t += dt
        return out

    def free(self):
        self.fmu.fmi3FreeInstance(self.fmu.component)


@pytest.mark.parametrize("kind", ["orbit", "controller"])
def test_fmpy_validates_the_fmi3_fmus_and_the_interface_is_the_fmi2_twins(small3, native_small_fmus, kind):
    from flexfmu.fmi.native_build import fmi3_validation_problems
    from flexfmu.fmi.native_small import native_small_is_current

    assert fmi3_validation_problems(small3[kind]) == []
    md3, md2 = read_model_description(str(small3[kind])), read_model_description(str(native_small_fmus[kind]))
    assert md3.fmiVersion == "3.0" and md3.modelExchange is None and md3.coSimulation is not None
    assert md3.coSimulation.modelIdentifier == md2.coSimulation.modelIdentifier + "3"
    v3 = {v.name: v for v in md3.modelVariables}
    v2 = {v.name: v for v in md2.modelVariables}
    assert set(v3) - set(v2) == {"time"} and v3["time"].causality == "independent"
    for name, v in v2.items():
        w = v3[name]
        assert (w.valueReference, w.causality, w.variability, w.unit, w.description) == \
            (v.valueReference, v.causality, v.variability, v.unit, v.description), name
        assert w.type == {"Real": "Float64", "Integer": "Int32"}[v.type], name
        assert (w.start is None) == (v.start is None) and (v.start is None or float(w.start) == float(v.start)), name
    assert [o.variable.name for o in md3.outputs] == [o.variable.name for o in md2.outputs]
    assert native_small_is_current(small3[kind], kind, fmi_version=3)
    assert not native_small_is_current(small3[kind], kind)                  # not the FMI 2.0 FMU a caller wants


def test_the_fmi3_orbit_is_the_fmi2_orbit_and_keplers_closed_form(small3, native_small_fmus):
    start = {"period": 6600.0, "eccentricity": 0.1, "true_anomaly0": 0.3}
    a = simulate_fmu(str(small3["orbit"]), stop_time=6600.0, output_interval=50.0, start_values=start)
    b = simulate_fmu(str(native_small_fmus["orbit"]), stop_time=6600.0, output_interval=50.0, start_values=start)
    assert a.shape == b.shape and a.shape[0] == 133
    for name in b.dtype.names:
        assert np.array_equal(a[name], b[name]), name            # the same C model, bitwise
    orbit = KeplerOrbit.from_period(6600.0, e=0.1, nu0=0.3)
    for k in (0, 40, 132):
        t = float(a["time"][k])
        ref = orbit.state(t)
        assert a["R"][k] == pytest.approx(float(ref.R), rel=1e-12), t
        assert a["theta_dot"][k] == pytest.approx(float(ref.theta_dot), rel=1e-12), t
        assert a["theta"][k] == pytest.approx(float(ref.theta), rel=1e-12), t


@pytest.mark.parametrize("law, extra", [(1, {}), (2, {}), (2, {"sample_period": 2.5, "torque_max": 0.5})],
                         ids=["pd", "lqr", "lqr-sampled-saturated"])
def test_the_fmi3_controller_is_the_fmi2_controller(small3, native_small_fmus, law, extra):
    start = {"law": law, "pitch": 0.01, "roll": -0.02, "yaw_rate": 1e-4, "B1.z1": 0.003, **extra}
    a = simulate_fmu(str(small3["controller"]), stop_time=10.0, output_interval=0.5, start_values=start)
    b = simulate_fmu(str(native_small_fmus["controller"]), stop_time=10.0, output_interval=0.5, start_values=start)
    for name in ("torque_x", "torque_y", "torque_z"):
        assert np.array_equal(a[name], b[name]), name
    assert np.all(np.isfinite(a["torque_x"])) and np.max(np.abs(a["torque_x"])) > 1e-4
    if "torque_max" in extra:
        assert np.max(np.abs(a["torque_z"])) == pytest.approx(0.5, rel=1e-15)


def test_fmi3_fmu_state_round_trip_continues_bitwise(small3):
    a = Slave3(small3["controller"])
    try:
        a.init(law=2, sample_period=1.5, pitch=0.01)
        a.step(1.0)
        state = a.fmu.getFMUState()
        blob = a.fmu.serializeFMUState(state)
        for _ in range(6):
            a.step(0.5)
        first = [tuple(a.get("torque_x", "torque_y"))]
        a.fmu.setFMUState(state)
        a.t = 1.0
        for _ in range(6):
            a.step(0.5)
        again = [tuple(a.get("torque_x", "torque_y"))]
        b = Slave3(small3["controller"], name="other")
        try:
            restored = b.fmu.deserializeFMUState(blob)
            b.fmu.setFMUState(restored)
            b.t = 1.0
            for _ in range(6):
                b.step(0.5)
            other = [tuple(b.get("torque_x", "torque_y"))]
            b.fmu.freeFMUState(restored)
        finally:
            b.free()
        a.fmu.freeFMUState(state)
        assert first == again == other and first[0][0] != 0.0
        assert a.fmu.getFloat64([a.md.modelVariables[-1].valueReference]) == [4.0]     # time, the last variable
    finally:
        a.free()


def _status(fn, *args):
    from fmpy.fmi1 import FMICallException

    try:
        fn(*args)
    except FMICallException as e:
        return e.status
    return OK


def test_fmi3_refusals_name_the_variable_and_the_reason(small3):
    c = Slave3(small3["controller"])
    try:
        c.init(law=1)
        law = c.vr("law")
        assert c.fmu.getInt32(law) == [1]
        assert _status(c.fmu.setFloat64, law, [2.0]) == ERROR
        assert "fmi3SetFloat64: law (value reference" in c.messages[-1][2] and "is an Int32 variable, not Float64" \
            in c.messages[-1][2]
        assert _status(c.fmu.setFloat64, c.vr("torque_x"), [1.0]) == ERROR
        assert "torque_x is an output: it cannot be set; nothing set" in c.messages[-1][2]
        assert _status(c.fmu.setInt32, law, [2]) == OK                  # law is tunable ...
        assert c.fmu.getInt32(law) == [2]
        assert _status(c.fmu.setFloat64, c.vr("sample_period"), [2.0]) == ERROR      # ... sample_period is fixed
        assert "parameter sample_period is fixed: it cannot be set after initialization" in c.messages[-1][2]
        assert _status(c.fmu.enterEventMode) == ERROR
        assert "fmi3EnterEventMode refused: not allowed in state Step Mode" in c.messages[-1][2]
        assert c.step(1.0) == (False, False, False, 1.0)                # no events, no early return
    finally:
        c.free()
    md = read_model_description(str(small3["orbit"]))
    messages = []
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(small3["orbit"])),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="me")
    with pytest.raises(Exception):
        fmu.instantiate(loggingOn=True, logMessage=lambda env, st, cat, msg: messages.append(msg.decode()),
                        eventModeUsed=True)
    assert any("eventModeUsed = true, and this FMU has no event mode" in m for m in messages), messages


@pytest.fixture(scope="module")
def host3_small(small3, tmp_path_factory):
    """(host executable, {fmu: (library, token, vr of an input/parameter, vr of an output)}): the
    plain C host of the spacecraft FMUs (fmu3_c_host.c, cs mode: set one value to 0.01, 60 doSteps
    of 1 s with an FMU state round trip, read one output)."""
    import subprocess
    import zipfile
    from pathlib import Path

    from flexfmu.native import build as core_build

    cc = core_build.find_compiler()
    if cc is None:  # pragma: no cover
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("c_host3_small")
    fmus = {}
    for name, (given, read) in {"orbit": ("eccentricity", "theta"), "controller": ("pitch", "torque_x")}.items():
        with zipfile.ZipFile(small3[name]) as z:
            z.extractall(d / name)
        md = read_model_description(str(small3[name]))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        lib = d / name / "binaries" / "x86_64-linux" / f"{md.coSimulation.modelIdentifier}.so"
        fmus[name] = (lib, md.guid, vr[given], vr[read])
    exe = d / "fmu3_c_host"
    host = Path(__file__).with_name("fmu3_c_host.c")
    res = subprocess.run(cc.split() + ["-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-I",
                                       str(d / "orbit" / "sources"), str(host), "-o", str(exe), "-ldl", "-lm"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return exe, fmus


@pytest.mark.parametrize("fmu", ["orbit", "controller"])
def test_a_c_host_runs_the_fmi3_small_fmus_without_environment(host3_small, fmu):
    """5 processes with an empty environment: exit 0, nothing on stderr, the same value."""
    import subprocess

    exe, fmus = host3_small
    lib, token, given, read = fmus[fmu]
    args = [str(exe), str(lib), token, "cs", "60", str(given), str(read), "0"]
    outs = set()
    for _ in range(5):
        res = subprocess.run(args, capture_output=True, text=True, env={}, timeout=60)
        assert res.returncode == 0 and res.stderr == "", (res.returncode, res.stderr[-2000:])
        outs.add(res.stdout)
    assert len(outs) == 1
    value = float(outs.pop().split()[1])
    start = {v.name: v.start for v in read_model_description(str(lib.parents[2] / "modelDescription.xml"))
             .modelVariables}
    if fmu == "orbit":          # theta after 60 s of the default 5400 s orbit with e = 0.01: ~ n t (1 + 2 e)
        assert value == pytest.approx(2 * np.pi * 60.0 / 5400.0, rel=0.03)
    else:                       # PD (law 1, the default) on pitch 0.01 rad at rest: torque_x = -kp_x 0.01
        assert int(start["law"]) == 1
        assert value == pytest.approx(-float(start["kp_x"]) * 0.01, rel=1e-12)


@pytest.mark.skipif(__import__("shutil").which("valgrind") is None,
                    reason="valgrind is not installed (Debian package valgrind): the memcheck run is skipped")
@pytest.mark.parametrize("fmu", ["orbit", "controller"])
def test_valgrind_finds_no_invalid_access_and_no_definite_leak_fmi3_small(host3_small, fmu):
    from c_host_checks import assert_valgrind_clean

    exe, fmus = host3_small
    lib, token, given, read = fmus[fmu]
    assert_valgrind_clean([str(exe), str(lib), token, "cs", "5", str(given), str(read), "0"])
