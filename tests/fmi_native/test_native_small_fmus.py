"""The native orbit and controller FMUs (flexfmu.fmi.native_small): validation, libc/libm only,
the pythonfmu twins' interface, the orbit against Kepler's closed form and the pythonfmu orbit,
the controller against -K x and the pythonfmu slave, sampling, saturation, the build-time LQR
weights, FMU states, and scenarios run with all-native FMUs against the pythonfmu run."""
from __future__ import annotations

import math
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from flexfmu.config import builtin_path
from flexfmu.cosim.participants import _log_callbacks
from flexfmu.orbit import KeplerOrbit

ROOT = Path(__file__).resolve().parents[2]


class Slave:
    """One co-simulation instance through fmpy's low-level API; ``messages`` its log."""

    def __init__(self, path, name="i"):
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list = []
        self._cb = _log_callbacks(self.messages, limit=None)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        self.t = 0.0

    def vr(self, *names):
        return [self.vars[n].valueReference for n in names]

    def set(self, **values):
        for n, x in values.items():
            if self.vars[n].type == "Integer":
                self.fmu.setInteger(self.vr(n), [int(x)])
            else:
                self.fmu.setReal(self.vr(n), [float(x)])

    def get(self, *names):
        return np.array(self.fmu.getReal(self.vr(*names)))

    def init(self, **values):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()
        return self

    def step(self, dt):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=dt)
        self.t += dt

    def last(self) -> str:
        return self.messages[-1][2] if self.messages else ""

    def free(self):
        self.fmu.fmi2FreeInstance(self.fmu.component)


@pytest.fixture
def inst(native_small_fmus):
    made = []

    def make(kind, name="i"):
        made.append(Slave(native_small_fmus[kind], name))
        return made[-1]

    yield make
    for m in made:
        m.free()


# ------------------------------------------------------------------ files and interface
@pytest.mark.parametrize("kind", ["orbit", "controller"])
def test_the_native_fmu_validates_and_links_only_libc_and_libm(native_small_fmus, kind, tmp_path):
    path = native_small_fmus[kind]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.coSimulation is not None and md.modelExchange is None and not md.coSimulation.needsExecutionTool
    with zipfile.ZipFile(path) as z:
        z.extractall(tmp_path)
    lib = tmp_path / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    assert lib.is_file() and (tmp_path / "sources" / "sfm_data.c").is_file()
    if shutil.which("readelf"):
        out = subprocess.run(["readelf", "-d", str(lib)], capture_output=True, text=True).stdout
        needed = {line.split("[")[1].split("]")[0] for line in out.splitlines() if "(NEEDED)" in line}
        assert needed <= {"libc.so.6", "libm.so.6"}, needed


def _interface(path):
    md = read_model_description(str(path))
    variables = [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit, v.description,
                  None if v.start is None else str(v.start)) for v in md.modelVariables]
    outputs = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    initial = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.initialUnknowns}
    return variables, outputs, initial, md.description


def test_the_interfaces_are_the_pythonfmu_twins(fmu_dir, python_controller_fmu, native_small_fmus):
    assert _interface(native_small_fmus["orbit"]) == _interface(fmu_dir / "orbit.fmu")
    native, python = _interface(native_small_fmus["controller"]), _interface(python_controller_fmu)
    assert native == python
    assert native[1]["torque_x"][:3] == ["B1.z1", "B1.z1_rate", "B2.z1"]     # feed-through declared (inputs)


# ------------------------------------------------------------------ orbit
def test_the_orbit_matches_keplers_closed_form_over_one_period(inst):
    """e = 0.1, T = 6600 s, nu0 = 0.3 rad: every output of every 60 s step against
    KeplerOrbit.state_scalar / position_velocity, and the invariants of the Kepler problem."""
    names = ["theta", "theta_dot", "theta_ddot", "R", "mu_over_R3", "r_x", "r_y", "r_z", "v_x", "v_y", "v_z"]
    o = inst("orbit").init(period=6600.0, eccentricity=0.1, true_anomaly0=0.3)
    ref = KeplerOrbit.from_period(6600.0, e=0.1, nu0=0.3)
    rows, times = [o.get(*names)], [0.0]
    for _ in range(110):
        o.step(60.0)
        rows.append(o.get(*names))
        times.append(o.t)
    y = np.array(rows)
    expected = np.array([list(ref.state_scalar(t)) for t in times])
    r, v = ref.position_velocity(np.array(times))
    expected = np.column_stack([expected, r, v])
    scale = np.max(np.abs(expected), axis=0) + 1e-300
    assert np.all(np.abs(y - expected) <= 1e-13 * scale + 1e-300)
    assert y[-1, 0] == pytest.approx(0.3 + 2 * math.pi, abs=1e-9)        # one revolution, unwrapped
    h = y[:, 5] * y[:, 9] - y[:, 6] * y[:, 8]                            # |r x v|: constant
    energy = 0.5 * (y[:, 8] ** 2 + y[:, 9] ** 2) - ref.mu / y[:, 3]
    assert np.ptp(h) <= 1e-12 * ref.h and np.max(np.abs(energy + ref.mu / (2 * ref.a))) <= 1e-12 * ref.mu / ref.a
    assert np.allclose(np.hypot(y[:, 5], y[:, 6]), y[:, 3], rtol=1e-14, atol=0)


def test_the_orbit_agrees_with_the_pythonfmu_orbit(fmu_dir, native_small_fmus):
    start = {"semi_major_axis": 7.2e6, "eccentricity": 0.05, "true_anomaly0": -1.0}
    a = simulate_fmu(str(native_small_fmus["orbit"]), stop_time=3000.0, step_size=30.0, start_values=start)
    b = simulate_fmu(str(fmu_dir / "orbit.fmu"), stop_time=3000.0, step_size=30.0, start_values=start)
    for name in a.dtype.names[1:]:
        peak = np.max(np.abs(b[name])) + 1e-300
        assert np.max(np.abs(a[name] - b[name])) <= 1e-14 * peak, name


def test_bad_orbit_elements_are_refused_at_initialization_with_every_problem(inst):
    o = inst("orbit")
    o.fmu.setupExperiment(startTime=0.0)
    o.fmu.enterInitializationMode()
    o.set(eccentricity=1.5, mu=-1.0, semi_major_axis=7e6)
    assert np.all(np.isnan(o.get("R")))                      # the preview of invalid parameters
    with pytest.raises(FMICallException):
        o.fmu.exitInitializationMode()
    assert "initialization failed at t = 0 s: invalid KeplerOrbit: eccentricity e must satisfy 0 <= e < 1, " \
           "got 1.5; gravitational parameter mu must be finite and > 0 m^3/s^2, got -1" in o.last()


def test_a_fixed_orbit_parameter_is_refused_after_initialization(inst):
    o = inst("orbit").init()
    with pytest.raises(FMICallException):
        o.set(eccentricity=0.2)
    assert "parameter eccentricity is fixed: it cannot be set after initialization" in o.last()


# ------------------------------------------------------------------ controller
def _python_controller(tmp_path, **params):
    from flexfmu.fmi.controller_slave import ControllerSlave

    res = tmp_path / "slave" / "resources"
    res.mkdir(parents=True)
    (res / "spacecraft.toml").write_text(builtin_path("sfu").read_text(encoding="utf-8"), encoding="utf-8")
    s = ControllerSlave(instance_name="ref", resources=str(res))
    s._p.update(params)
    s.setup_experiment(0.0)
    s.exit_initialization_mode()
    return s


STATE = {"pitch": 0.02, "roll": -0.01, "yaw": 0.005, "B1.z1": 0.003, "B2.z1": -0.002, "pitch_rate": 1e-4,
         "roll_rate": -2e-4, "yaw_rate": 3e-5, "B1.z1_rate": 1e-3, "B2.z1_rate": 2e-3, "pitch_ref": 0.01,
         "roll_ref": 0.0, "yaw_ref": -0.004}


def test_lqr_output_is_u_op_minus_k_times_the_state_error(inst, tmp_path):
    c = inst("controller").init(law=2)
    c.set(**STATE)
    u = c.get("torque_x", "torque_y", "torque_z")
    ref = _python_controller(tmp_path, law=2)
    K, x_op, u_op = ref._lqr()
    x = np.array([STATE[n] for n in ref._xnames])
    dx = x - x_op
    dx[:3] -= [STATE["pitch_ref"], STATE["roll_ref"], STATE["yaw_ref"]]
    expected = u_op - K @ dx
    assert np.max(np.abs(u - expected)) <= 1e-13 * np.max(np.abs(expected)) and np.max(np.abs(expected)) > 0
    ref._u_in.update(STATE)
    assert np.max(np.abs(u - np.array(ref._law()))) <= 1e-13 * np.max(np.abs(expected))


def test_pd_law_saturation_and_law_off(inst, tmp_path):
    c = inst("controller").init(law=1)
    c.set(**STATE)
    ref = _python_controller(tmp_path, law=1)
    ref._u_in.update(STATE)
    expected = np.array(ref._law())
    kp = c.get("kp_x", "kp_z", "kp_y")
    kd = c.get("kd_x", "kd_z", "kd_y")
    e = np.array([STATE[a] - STATE[f"{a}_ref"] for a in ("pitch", "roll", "yaw")])
    tau = -kp * e - kd * np.array([STATE["pitch_rate"], STATE["roll_rate"], STATE["yaw_rate"]])
    assert np.array_equal(expected, [tau[0], tau[2], tau[1]])          # the slave's PD, by its formula
    assert np.array_equal(c.get("torque_x", "torque_y", "torque_z"), expected)
    lim = 0.5 * np.max(np.abs(expected))
    c.set(torque_max=lim)                                               # tunable
    assert np.array_equal(c.get("torque_x", "torque_y", "torque_z"), np.clip(expected, -lim, lim))
    c.set(law=0)
    assert np.array_equal(c.get("torque_x", "torque_y", "torque_z"), [0.0, 0.0, 0.0])


def test_sampling_holds_the_torque_as_the_pythonfmu_slave(inst, tmp_path):
    c = inst("controller").init(law=1, sample_period=2.0)
    ref = _python_controller(tmp_path, law=1, sample_period=2.0)
    got, want = [], []
    for k in range(12):
        values = {n: v * (1 + 0.3 * k) for n, v in STATE.items()}
        c.set(**values)
        ref._u_in.update(values)
        got.append(c.get("torque_x", "torque_y", "torque_z"))
        want.append([ref._output(i) for i in range(3)])
        c.step(0.5)
        assert ref.do_step(ref._t, 0.5)
    got, want = np.array(got), np.array(want)
    assert np.max(np.abs(got - want)) <= 1e-15 * np.max(np.abs(want))
    assert np.array_equal(got[0], got[3]) and not np.array_equal(got[3], got[4])   # held for 2 s, then resampled


def test_non_finite_input_fails_the_law_and_refuses_the_next_step(inst):
    c = inst("controller").init(law=1)
    c.set(pitch=math.nan)
    c.get("torque_x")
    assert "control law failed at t = 0 s: non-finite input pitch" in c.last()
    with pytest.raises(FMICallException):
        c.step(1.0)
    assert "doStep at t = 0 s refused: the model failed before" in c.last()


def test_other_lqr_weights_are_refused_and_a_rebuild_takes_them(inst, tmp_path):
    from flexfmu.fmi.native_small import build_native_controller_fmu

    c = inst("controller")
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.set(q_angle=2e4, law=2)
    with pytest.raises(FMICallException):
        c.fmu.exitInitializationMode()
    assert "parameter q_angle = 20000 differs from the value the LQR gain of this native FMU was computed with at " \
           "build time (10000): rebuild the FMU" in c.last()
    path = build_native_controller_fmu(tmp_path / "w", "sfu", weights={"q_angle": 2e4})
    other = Slave(path)
    try:
        other.init(law=2)
        other.set(**STATE)
        u = other.get("torque_x", "torque_y", "torque_z")
        ref = _python_controller(tmp_path, law=2, q_angle=2e4)
        ref._u_in.update(STATE)
        expected = np.array(ref._law())
        assert np.max(np.abs(u - expected)) <= 1e-13 * np.max(np.abs(expected))
        assert float(read_model_description(str(path)).modelVariables[other.vr("q_angle")[0]].start) == 2e4
    finally:
        other.free()


def test_controller_state_round_trip_is_bitwise(inst):
    c = inst("controller").init(law=1, sample_period=1.5)
    c.set(**STATE)
    c.step(0.5)
    state = c.fmu.getFMUstate()
    blob = c.fmu.serializeFMUstate(state)
    runs = []
    for _ in range(2):
        rows = []
        for k in range(6):
            c.set(pitch=0.01 * k)
            rows.append(c.get("torque_x", "torque_y", "torque_z"))
            c.step(0.5)
        runs.append(np.array(rows))
        c.fmu.setFMUstate(c.fmu.deSerializeFMUstate(blob))
        c.t = 0.5
    c.fmu.freeFMUstate(state)
    assert np.array_equal(runs[0], runs[1]) and np.any(runs[0][0] != runs[0][-1])


# ------------------------------------------------------------------ scenarios, all native
def _scenario(tmp_path, name, fmus: dict) -> Path:
    """scenarios/<name>.toml with each ``fmu = "<builtin>"`` replaced by the path given for it."""
    text = (ROOT / "scenarios" / f"{name}.toml").read_text(encoding="utf-8")
    for builtin, path in fmus.items():
        text = text.replace(f'fmu = "{builtin}"', f'fmu = "{Path(path).as_posix()}"')
    out = tmp_path / f"{name}-{len(list(tmp_path.glob('*.toml')))}.toml"
    out.write_text(text, encoding="utf-8")
    return out


# below this a recorded signal is round-off (sc.roll of an in-plane deployment peaks at ~1e-20 rad):
# far under the integrators' absolute tolerances (1e-12 on the quaternion, 1e-10 m on the elastic
# coordinates), so 1e-9 of its peak is not resolved
FLOOR = 1e-13


def _compare_runs(a, b, rel=1e-9):
    assert a.verdict == b.verdict == "completed"
    names = [n for n in b.data.dtype.names if n != "time"]
    assert np.array_equal(a.data["time"], b.data["time"]) and len(a.data) > 10
    resolved = 0
    for n in names:
        peak = np.max(np.abs(b.data[n]))
        assert np.max(np.abs(a.data[n] - b.data[n])) <= rel * peak + FLOOR, n
        resolved += peak > 1e3 * FLOOR
    assert resolved >= 4                        # pitch, the tips and the lengths are real signals


def test_x1_runs_with_native_fmus_as_with_the_pythonfmu_ones(tmp_path, fmu_dir, native_dir, native_small_fmus):
    """X1 (B1 deployment on an eccentric orbit, orbit FMU -> spacecraft FMU), 120 s."""
    from flexfmu.cosim.run import run

    native = run(_scenario(tmp_path, "X1-sfu-deploy-eccentric-orbit",
                           {"orbit": native_small_fmus["orbit"], "sfu": native_dir / "sfu.fmu"}),
                 stop_time=120.0, fmus=tmp_path / "unused")
    python = run(_scenario(tmp_path, "X1-sfu-deploy-eccentric-orbit",
                           {"orbit": fmu_dir / "orbit.fmu", "sfu": fmu_dir / "sfu.fmu"}),
                 stop_time=120.0, fmus=tmp_path / "unused")
    _compare_runs(native, python)


def test_x3_runs_with_native_fmus_as_with_the_pythonfmu_ones(tmp_path, fmu_dir, native_dir, native_small_fmus,
                                                            python_controller_fmu):
    """X3 (B1 deployment with the PD controller in the loop: spacecraft -> controller -> spacecraft), 120 s."""
    from flexfmu.cosim.run import run

    native = run(_scenario(tmp_path, "X3-sfu-deploy-with-control",
                           {"orbit": native_small_fmus["orbit"], "sfu": native_dir / "sfu.fmu",
                            "controller": native_small_fmus["controller"]}),
                 stop_time=120.0, fmus=tmp_path / "unused")
    python = run(_scenario(tmp_path, "X3-sfu-deploy-with-control",
                           {"orbit": fmu_dir / "orbit.fmu", "sfu": fmu_dir / "sfu.fmu",
                            "controller": python_controller_fmu}),
                 stop_time=120.0, fmus=tmp_path / "unused")
    _compare_runs(native, python)
