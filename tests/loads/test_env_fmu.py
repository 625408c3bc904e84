"""Environment and actuator loads in FMUs: the native spacecraft FMU (FMI 2.0 CS and ME, FMI 3.0 CS)
and the pythonfmu one against `flexfmu simulate` (the compiled propagator) with the same loads.

One spacecraft carries every kind (a flexible plate under SRP and drag, a boom under thermal
bending and a thruster, a magnetic dipole, a CMG) on a circular orbit, where the FMUs' held
orbital rate is exact, so an FMU and simulate integrate the same equations:

- the FMUs run through fmpy match simulate to 1e-8 of each output's peak (co-simulation; model
  exchange under CVode to 1e-7);
- each load input (``<load>.<input>``) and main parameter (``<load>.<parameter>``) set through fmpy
  changes the result exactly as the same value given to simulate in the TOML (to 1e-8 of peak),
  and the change is large against that tolerance (the test can fail);
- both FMU kinds have the same load variables (names, causality, variability, units) and fmpy's
  validation finds no problem;
- a schedule (``on``) is refused at build time with the input that replaces it; a bad tunable
  load parameter set after initialization is refused and the old value kept (bad values at
  initialization: tests/catalogue/test_env_fmu_variables.py);
- the ``[[loads]]`` time tables apply in every FMU kind as in simulate; the FMU state carries
  the load inputs and parameters; a theta_dot input off the loads' orbit is said once.
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import ConfigError, loads_spacecraft
from flexfmu.simulate import run

pytestmark = pytest.mark.skipif(not native.available(), reason="the compiled core is not available")

TOML = """
name = "envfmu"
description = "hub with a flexible plate and a boom under every environment and actuator load"

[central]
mass = 400.0
inertia = [300.0, 250.0, 200.0, 12.0, -8.0, 5.0]

[[members]]
name = "P"
parent = "Bc"
type = "plate"
length = 6.0
mass = 24.0
width = 1.5
position = [-0.4, 0.0, 0.3]
axis = [0.0, -1.0, 0.0]
normal = [0.0, 0.0, 1.0]
EI_z = 8000.0
modes = { z = 1 }
damping_ratio = 0.01

[[members]]
name = "B1"
parent = "Bc"
type = "beam"
length = 8.0
mass = 16.0
position = [0.5, 0.2, 0.0]
axis = [1.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
EI_y = 2000.0
EI_z = 3500.0
modes = { y = 1, z = 1 }
damping_ratio = 0.01

[orbit]
period = 5400.0

[options]
gravity = true

[[environment]]
kind = "srp"
name = "solar"
member = "P"
specular = 0.3
diffuse = 0.1
pressure = 1e-3
sun = [0.3, 0.9, -0.2]
facets = 4

[[environment]]
kind = "drag"
member = "P"
density = 1e-11
reference_altitude = 280e3
scale_height = 60e3
facets = 4

[[environment]]
kind = "magnetic"
dipole = [20.0, -10.0, 5.0]

[[environment]]
kind = "thermal"
member = "B1"
curvature = 3e-4
sun = [0.3, 0.9, -0.2]

[[actuators]]
kind = "thruster"
thrust = 0.01
member = "B1"
position = [7.0, 0.0, 0.0]
direction = [0.0, 1.0, 1.0]
throttle = 0.5

[[actuators]]
kind = "cmg"
rotor_inertia = 0.02
speed = 500.0
gimbal_axis = [0.0, 1.0, 1.0]
spin_axis = [1.0, 0.0, 0.0]
gimbal_angle = 0.2
rate = 0.001
"""
STOP, DT, RTOL = 20.0, 1.0, 1e-11
OUTPUTS = ("pitch", "roll", "yaw", "P.tip", "B1.tip_y", "B1.tip_z", "omega_x", "omega_y", "omega_z")
SUN2 = (-0.5, 0.2, 0.8)
# (id, FMU start values, the same in the TOML: (old line, new line) replacements)
CASES = [
    ("sun", {**{f"solar.sun_{a}": v for a, v in zip("xyz", SUN2)},
             **{f"thermal1.sun_{a}": v for a, v in zip("xyz", SUN2)}},
     [("sun = [0.3, 0.9, -0.2]", "sun = [-0.5, 0.2, 0.8]")]),
    ("density", {"drag1.density": 4e-11}, [("density = 1e-11", "density = 4e-11")]),
    ("throttle", {"thruster1.throttle": 1.0}, [("throttle = 0.5", "throttle = 1.0")]),
    ("dipole", {"magnetic1.dipole_x": -30.0, "magnetic1.dipole_y": 0.0, "magnetic1.dipole_z": 10.0},
     [("dipole = [20.0, -10.0, 5.0]", "dipole = [-30.0, 0.0, 10.0]")]),
    ("gimbal_rate", {"cmg1.gimbal_rate": -0.003}, [("rate = 0.001", "rate = -0.003")]),
    ("gimbal_angle", {"cmg1.gimbal_angle": 1.0}, [("gimbal_angle = 0.2", "gimbal_angle = 1.0")]),
    ("specular", {"solar.specular": 0.8}, [("specular = 0.3", "specular = 0.8")]),
    ("pressure", {"solar.pressure": 3e-3}, [("pressure = 1e-3", "pressure = 3e-3")]),
    ("drag_coefficient", {"drag1.drag_coefficient": 4.0}, [('member = "P"\ndensity', 'member = "P"\n'
                                                           'drag_coefficient = 4.0\ndensity')]),
    ("thrust", {"thruster1.thrust": 0.03}, [("thrust = 0.01", "thrust = 0.03")]),
    ("field", {"magnetic1.field": 9e-5}, [('kind = "magnetic"', 'kind = "magnetic"\nfield = 9e-5')]),
    ("curvature", {"thermal1.curvature": -5e-4}, [("curvature = 3e-4", "curvature = -5e-4")]),
    ("momentum", {"cmg1.momentum": 4.0}, [("rotor_inertia = 0.02", "rotor_inertia = 0.008")]),
]
ALL = {k: v for _, sv, _ in CASES for k, v in sv.items()}
ALL_EDITS = [e for _, _, edits in CASES for e in edits]


def _text(edits=()) -> str:
    text = TOML
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)          # every occurrence (the Sun of srp and thermal)
    return text


_REF: dict = {}


def _reference(edits=()) -> dict:
    """simulate's outputs (name -> samples) of the TOML with ``edits``."""
    key = tuple(edits)
    if key not in _REF:
        r = run(loads_spacecraft(_text(edits), file="envfmu.toml"), STOP, output_interval=DT, rtol=RTOL)
        assert r.status == 0, r.message
        _REF[key] = {n: r.y[:, r.names.index(n)] for n in OUTPUTS}
    return _REF[key]


def _fmu(path, start_values=None, fmi_type="CoSimulation", **kw) -> dict:
    from fmpy import simulate_fmu

    sv = {"rtol": RTOL, **(start_values or {})}
    r = simulate_fmu(str(path), stop_time=STOP, output_interval=DT, fmi_type=fmi_type, start_values=sv,
                     output=list(OUTPUTS), record_events=False, **kw)      # the samples of the output grid
    return {n: np.asarray(r[n]) for n in OUTPUTS}


def _worst(a: dict, b: dict) -> tuple:
    """(largest |a - b| / peak |b| over the outputs, its output)."""
    return max((float(np.abs(a[n] - b[n]).max() / np.abs(b[n]).max()), n) for n in OUTPUTS)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """{"native": FMI 2.0 ME+CS, "native3": FMI 3.0, "pythonfmu": CS} of TOML, built once."""
    from flexfmu.fmi.build import build_spacecraft_fmu
    from flexfmu.fmi.native_build import build_native_fmu
    from flexfmu.native import build as core_build

    if core_build.find_compiler() is None:  # pragma: no cover - every CI image has cc
        pytest.skip("no C compiler: native FMUs are compiled")
    d = tmp_path_factory.mktemp("envfmu")
    f = d / "envfmu.toml"
    f.write_text(TOML)
    return {"native": build_native_fmu(f, d / "n2"), "native3": build_native_fmu(f, d / "n3", fmi_version=3),
            "pythonfmu": build_spacecraft_fmu(f, d / "py")}


@pytest.mark.parametrize("kind", ["native", "native3", "pythonfmu"])
def test_fmu_with_loads_matches_simulate(fmus, kind):
    worst, name = _worst(_fmu(fmus[kind]), _reference())
    assert worst < 1e-8, f"{kind}: {name} differs from simulate by {worst:.3g} of its peak"


@pytest.mark.parametrize("kind", ["native", "native3"])
def test_model_exchange_with_loads_matches_simulate(fmus, kind):
    out = _fmu(fmus[kind], fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-12)
    worst, name = _worst(out, _reference())
    assert worst < 1e-7, f"{kind} model exchange: {name} differs from simulate by {worst:.3g} of its peak"


@pytest.mark.parametrize("start,edits", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_load_variable_set_through_fmpy_acts_as_in_simulate(fmus, start, edits):
    ref = _reference(edits)
    change, _ = _worst(_reference(), ref)
    assert change > 1e-5, f"the change moves the outputs by only {change:.3g} of their peak: not a test"
    worst, name = _worst(_fmu(fmus["native"], start), ref)
    assert worst < 1e-8, f"{name} differs from simulate with {start} by {worst:.3g} of its peak"


@pytest.mark.parametrize("kind", ["native3", "pythonfmu"])
def test_every_load_variable_at_once_in_the_other_fmus(fmus, kind):
    worst, name = _worst(_fmu(fmus[kind], ALL), _reference(ALL_EDITS))
    assert worst < 1e-8, f"{kind}: {name} differs from simulate by {worst:.3g} of its peak"


def test_time_varying_throttle_input_equals_a_schedule(fmus):
    # the FMU input replaces the schedule: throttle 0 until 8 s, then 1 = simulate with on = [[8, 20]]
    signal = np.array([(0.0, 0.0), (8.0, 0.0), (8.0, 1.0), (STOP, 1.0)],
                      dtype=[("time", float), ("thruster1.throttle", float)])
    out = _fmu(fmus["native"], input=signal)
    ref = _reference([("throttle = 0.5", "throttle = 1.0\non = [[8.0, 30.0]]")])
    worst, name = _worst(out, ref)
    assert worst < 1e-8, f"{name} differs from simulate's schedule by {worst:.3g} of its peak"


def test_both_fmu_kinds_have_the_same_load_variables(fmus):
    from fmpy import read_model_description

    def table(p):
        return [(v.name, v.causality, v.variability, v.unit, v.start)
                for v in read_model_description(str(p)).modelVariables
                if v.name.split(".")[0] in ("solar", "drag1", "magnetic1", "thermal1", "thruster1", "cmg1")]

    py, nat, nat3 = table(fmus["pythonfmu"]), table(fmus["native"]), table(fmus["native3"])
    assert py == nat
    assert [(n, c, u) for n, c, _, u, _ in nat3] == [(n, c, u) for n, c, _, u, _ in nat]
    got = {n: (c, var, u) for n, c, var, u, _ in py}
    assert got["solar.sun_x"] == ("input", "continuous", None)
    assert got["drag1.density"] == ("input", "continuous", "kg/m3")
    assert got["thruster1.throttle"] == ("input", "continuous", None)
    assert got["magnetic1.dipole_z"] == ("input", "continuous", "A.m2")
    assert got["cmg1.gimbal_rate"] == ("input", "continuous", "rad/s")
    assert got["solar.specular"] == ("parameter", "tunable", None)
    assert got["drag1.drag_coefficient"] == ("parameter", "tunable", None)
    assert got["thruster1.thrust"] == ("parameter", "tunable", "N")
    assert got["magnetic1.field"] == ("parameter", "tunable", "T")
    assert got["cmg1.momentum"] == ("parameter", "tunable", "N.m.s")
    assert len(py) == 14 + 8


def test_fmus_with_loads_validate(fmus):
    from fmpy.validation import validate_fmu

    from flexfmu.fmi.native_build import fmi3_validation_problems

    assert validate_fmu(str(fmus["native"])) == []
    assert validate_fmu(str(fmus["pythonfmu"])) == []
    assert fmi3_validation_problems(fmus["native3"]) == []


def test_a_schedule_is_refused_at_build_time_with_the_input_that_replaces_it(tmp_path):
    from flexfmu.fmi.native_build import build_native_fmu

    f = tmp_path / "sched.toml"
    f.write_text(_text([("throttle = 0.5", "throttle = 0.5\non = [[1.0, 2.0]]")]))
    with pytest.raises(ConfigError) as err:
        build_native_fmu(f, tmp_path / "out")
    text = str(err.value)
    assert str(f) in text and "actuators[0].on" in text and "thruster1.{throttle}" in text


TABLES = """
[[loads]]
coordinate = "B1.z1"
times = [2.0, 6.5, 11.0, 14.0]
values = [0.0, 0.8, -0.4, 0.0]

[[loads]]
torque = [0.0, 0.6, 0.8]
shape = "step"
time = 4.5
value = 0.02

[[loads]]
torque = "x"
shape = "pulse"
start = 9.5
duration = 3.0
value = -0.03

[[loads]]
coordinate = "P.z1"
times = [0.0, 7.5]
values = [0.2, -0.1]
interpolation = "constant"
"""


@pytest.fixture(scope="module")
def table_fmus(tmp_path_factory):
    """The FMUs of TOML with [[loads]] time tables (break times between the communication points)."""
    from flexfmu.fmi.build import build_spacecraft_fmu
    from flexfmu.fmi.native_build import build_native_fmu

    d = tmp_path_factory.mktemp("envfmu_tables")
    f = d / "envtab.toml"
    f.write_text(TOML.replace('name = "envfmu"', 'name = "envtab"') + TABLES)
    return {"native": build_native_fmu(f, d / "n2"), "native3": build_native_fmu(f, d / "n3", fmi_version=3),
            "pythonfmu": build_spacecraft_fmu(f, d / "py")}


@pytest.mark.parametrize("kind,fmi_type", [("native", "CoSimulation"), ("native", "ModelExchange"),
                                           ("native3", "CoSimulation"), ("native3", "ModelExchange"),
                                           ("pythonfmu", "CoSimulation")])
def test_time_table_loads_in_fmus_match_simulate(table_fmus, kind, fmi_type):
    # a linear table, a step, a pulse and a held table: each step is cut at their breaks (CS), or
    # they are time events (ME); the result is simulate's, whose chunks end at the same breaks
    r = run(loads_spacecraft(_text() + TABLES, file="envtab.toml"), STOP, output_interval=DT, rtol=RTOL)
    assert r.status == 0, r.message
    ref = {n: r.y[:, r.names.index(n)] for n in OUTPUTS}
    base = _reference()
    change, _ = _worst(base, ref)
    assert change > 1e-3, f"the tables move the outputs by only {change:.3g} of their peak: not a test"
    me = fmi_type == "ModelExchange"
    out = _fmu(table_fmus[kind], fmi_type=fmi_type, **({"solver": "CVode", "relative_tolerance": 1e-12} if me else {}))
    worst, name = _worst(out, ref)
    assert worst < (1e-7 if me else 1e-8), f"{kind} {fmi_type}: {name} differs from simulate by {worst:.3g}"


def _slave(tmp_path):
    from flexfmu.fmi import spacecraft_slave

    res = tmp_path / "slave" / "resources"
    res.mkdir(parents=True)
    (res / "spacecraft.toml").write_text(TOML)
    s = spacecraft_slave.SpacecraftSlave(instance_name="envfmu", resources=str(res))
    s.setup_experiment(0.0)
    return s


def test_pythonfmu_slave_refuses_loads_without_the_compiled_core(tmp_path, monkeypatch):
    # the loads are evaluated in C only: the Python path refuses them, never runs without them
    from flexfmu.fmi import spacecraft_slave

    s = _slave(tmp_path)
    monkeypatch.setattr(spacecraft_slave, "_ENGINE", {"engine": "python", "note": "FLEXFMU_NATIVE=0 (test)"})
    s.engine, s._engine_note = "python", "FLEXFMU_NATIVE=0 (test)"
    s.exit_initialization_mode()
    assert "evaluated by the compiled core only" in s._init_error and "solar.sun_x" in s._init_error
    assert s.do_step(0.0, 1.0) is False


def test_pythonfmu_slave_refuses_linear_with_loads(tmp_path):
    s = _slave(tmp_path)
    s._p["linear"] = True
    s.exit_initialization_mode()
    assert "linear equations do not include the environment and actuator loads" in s._init_error
    assert "solar" in s._init_error and "thruster1" in s._init_error


def test_native_fmu_with_loads_is_clean_under_sanitizers(fmus, tmp_path):
    """The loads FMU's sources/ in the C host of tests/fmi_native with -fsanitize=address,undefined:
    co-simulation and model exchange run without a finding (the loads data, inputs and parameters
    are the instance's own buffers)."""
    import subprocess
    import zipfile
    from pathlib import Path

    from fmpy import read_model_description

    from flexfmu.native import build as core_build

    host = Path(__file__).parents[1] / "fmi_native" / "fmu_c_host.c"
    with zipfile.ZipFile(fmus["native"]) as z:
        z.extractall(tmp_path / "fmu")
    src = tmp_path / "fmu" / "sources"
    cmd = core_build.find_compiler().split() + [
        "-std=c99", "-O0", "-g", "-Wall", "-Wextra", "-Werror", "-I", str(src), str(host), "-DFMU_STATIC",
        "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"] + \
        [str(p) for p in sorted(src.glob("*.c"))] + ["-o", str(tmp_path / "host"), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0 and "sanitize" in res.stderr.lower():  # pragma: no cover - a compiler without them
        pytest.skip(f"the compiler cannot build with sanitizers here: {res.stderr[-300:]}")
    assert res.returncode == 0, res.stderr[-3000:]
    md = read_model_description(str(fmus["native"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for mode, steps in (("cs", 20), ("me", 200)):
        out = subprocess.run([str(tmp_path / "host"), "-", md.guid, mode, str(steps), str(vr["pitch0"]),
                              str(vr["pitch"]), str(md.numberOfContinuousStates)], capture_output=True, text=True,
                             timeout=300, env={"ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "print_stacktrace=1"})
        assert out.returncode == 0, (mode, out.stderr[-3000:])
        assert out.stdout.startswith("pitch ")


@pytest.mark.parametrize("kind", ["native", "pythonfmu"])
def test_a_theta_dot_input_off_the_loads_orbit_is_said(fmus, kind):
    # the loads see the configuration's orbit: a master driving another orbital rate is warned, once
    from fmpy import simulate_fmu

    messages = []

    def logger(env, instance, status, category, message):
        messages.append(message.decode() if isinstance(message, bytes) else str(message))

    n = 2.0 * np.pi / 5400.0
    for rate, said in ((n, 0), (1.5 * n, 1)):
        messages.clear()
        simulate_fmu(str(fmus[kind]), stop_time=3.0, output_interval=1.0, start_values={"theta_dot": rate},
                     logger=logger, debug_logging=True)
        hits = [m for m in messages if "is not the rate" in m and "the orbit the environment and actuator loads see"
                in m]
        assert len(hits) == said, messages


def _slave_fmu(path, name):
    """An instantiated fmpy FMU2Slave of ``path`` with callbacks of its own: fmpy's default callbacks
    go through its one global logger proxy, which a previous simulate_fmu(logger=...) leaves
    pointing at freed callbacks (a crash on the first message)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    from fmpy import calloc, free

    md = read_model_description(str(path))
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda *args: None)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate(callbacks=cb, loggingOn=False)
    fmu._own_callbacks = cb                  # alive as long as the instance
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize("kind", ["native", "pythonfmu"])
def test_fmu_state_holds_the_load_inputs_and_parameters(fmus, kind):
    # get state, change a load input and a tunable load parameter, step; set state, step: the
    # restored run repeats the first bit for bit (the state carries the inputs and parameters)
    fmu, vr = _slave_fmu(fmus[kind], "state")
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        out = [vr[n] for n in ("pitch", "P.tip", "B1.tip_z")]

        def steps(t0):
            for k in range(5):
                fmu.doStep(currentCommunicationPoint=t0 + k, communicationStepSize=1.0)
            return fmu.getReal(out)

        steps(0.0)
        state = fmu.getFMUstate()
        first = steps(5.0)
        fmu.setFMUstate(state)
        fmu.setReal([vr["thruster1.throttle"], vr["thruster1.thrust"]], [1.0, 0.03])
        changed = steps(5.0)
        fmu.setFMUstate(state)
        again = steps(5.0)
        fmu.freeFMUstate(state)
        assert again == first
        assert max(abs(a - b) / abs(b) for a, b in zip(changed, first)) > 1e-4     # the change was real
    finally:
        fmu.terminate()
        fmu.freeInstance()


@pytest.mark.parametrize("kind", ["native", "pythonfmu"])
def test_a_bad_tunable_load_parameter_after_initialization_is_refused_and_the_old_kept(fmus, kind):
    fmu, vr = _slave_fmu(fmus[kind], "tunable")
    messages = []
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        try:
            fmu.setReal([vr["solar.diffuse"]], [0.9])          # 0.3 + 0.9 > 1
        except Exception as e:  # noqa: BLE001 - fmpy raises on fmi2Error (the native FMU)
            messages.append(str(e))
        assert fmu.getReal([vr["solar.diffuse"]]) == [0.1]
        fmu.setReal([vr["solar.diffuse"]], [0.5])             # 0.3 + 0.5: accepted
        assert fmu.getReal([vr["solar.diffuse"]]) == [0.5]
    finally:
        fmu.terminate()
        fmu.freeInstance()


RIGID_TABLES = """
name = "rigidtab"
[central]
mass = 50.0
inertia = [100.0, 200.0, 300.0, 0.0, 0.0, 0.0]
[options]
gravity = false
[[loads]]
torque = "x"
shape = "pulse"
start = 1.0
duration = 2.0
value = 0.5
[[loads]]
torque = "x"
times = [0.5, 2.5]
values = [0.0, 0.4]
"""


@pytest.mark.parametrize("engine", ["c", "python"])
def test_pythonfmu_slave_applies_time_tables_on_both_engines(tmp_path, monkeypatch, engine):
    # H_x grows by the angular impulse of a pulse (0.5 N m over [1, 3) s) and a ramp to 0.4 N m
    # over [0.5, 2.5] s held after: steps of 0.7 s cut at the breaks, on the C and the Python path
    from flexfmu.fmi import spacecraft_slave

    res = tmp_path / "slave" / "resources"
    res.mkdir(parents=True)
    (res / "spacecraft.toml").write_text(RIGID_TABLES)
    s = spacecraft_slave.SpacecraftSlave(instance_name="tables", resources=str(res))
    if engine == "python":
        monkeypatch.setattr(spacecraft_slave, "_ENGINE", {"engine": "python", "note": "test"})
        s.engine, s._engine_note = "python", "test"
    s.setup_experiment(0.0)
    s.exit_initialization_mode()
    assert s._init_error == ""
    k = [sp.name for sp in s._sc.specs].index("H_x")
    H0, t, got = s._output(k), 0.0, []
    while t < 4.0 - 1e-9:
        assert s.do_step(t, 0.7)
        t += 0.7
        got.append((t, s._output(k) - H0))
    for tt, dH in got:
        ramp = 0.1 * min(max(tt - 0.5, 0.0), 2.0) ** 2 + 0.4 * max(tt - 2.5, 0.0)
        assert dH == pytest.approx(0.5 * min(max(tt - 1.0, 0.0), 2.0) + ramp, abs=1e-9), tt


def test_pythonfmu_slave_refuses_linear_with_time_tables(tmp_path):
    from flexfmu.fmi import spacecraft_slave

    res = tmp_path / "slave" / "resources"
    res.mkdir(parents=True)
    (res / "spacecraft.toml").write_text(RIGID_TABLES)
    s = spacecraft_slave.SpacecraftSlave(instance_name="tables", resources=str(res))
    s.setup_experiment(0.0)
    s._p["linear"] = True
    s.exit_initialization_mode()
    assert "the linear equations do not apply the [[loads]] time tables (2)" in s._init_error
