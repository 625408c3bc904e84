"""A CMG with its gimbal angle as a state (``gimbal = "state"``) in the native spacecraft FMU.

The FMU carries the state ``state.g.gimbal_angle`` like the other load states (a continuous state,
its derivative, an output ``g.gimbal_angle``) and exposes the rate command ``g.gimbal_rate`` as the
CMG's only input (no ignored gimbal_angle / gimbal_epoch inputs).  A co-simulation run driven by
that input (0, then 0.15 rad/s over [2, 6) s, then 0) equals ``flexfmu simulate`` of the same craft
with ``rate = 0.15, on = [[2, 6]]`` to 1e-8 of each output's peak; the gimbal angle is then
delta0 + 0.15 (min(t, 6) - 2) after t = 2 s (eq. G4).  The pythonfmu spacecraft FMU does the same.

One small free-flying craft (hub with products of inertia, a beam with one y and one z mode,
tumbling slowly), built once per module: native FMI 2.0 and pythonfmu.
"""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from flexfmu import native
from flexfmu.config import load_spacecraft, loads_spacecraft
from flexfmu.dynamics.structure import build
from flexfmu.fmi.build import build_spacecraft_fmu
from flexfmu.fmi.native_build import build_native_fmu
from flexfmu.native import build as core_build
from flexfmu.problems import ConfigError
from flexfmu.simulate import simulate

pytestmark = pytest.mark.skipif(not native.available(), reason="the loads need the compiled core")

TOML = """
name = "cmgflight"
[orbit]
type = "free"
[options]
gravity = false
stiffening = false
[initial]
yaw_rate = 0.02
roll_rate = -0.01
[central]
mass = 200.0
inertia = [100.0, 120.0, 140.0, 2.0, -1.0, 0.5]
[[members]]
name = "B"
parent = "Bc"
type = "beam"
length = 6.0
mass_per_length = 1.0
position = [0.5, 0.0, 0.0]
axis = [1.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
EI_y = 300.0
EI_z = 400.0
damping_ratio = 0.02
modes = {y = 1, z = 1}
[[actuators]]
kind = "cmg"
name = "g"
gimbal = "state"
rotor_inertia = 0.05
speed = 600.0
gimbal_axis = [0.0, 1.0, 1.0]
spin_axis = [1.0, 0.0, 0.0]
gimbal_angle = 0.3
"""
RATE, T_ON, T_OFF, DELTA0, STOP, STEP = 0.15, 2.0, 6.0, 0.3, 10.0, 0.5
SCHEDULED = TOML.replace("gimbal_angle = 0.3", f"gimbal_angle = 0.3\nrate = {RATE}\non = [[{T_ON}, {T_OFF}]]")
COMPARED = ["g.gimbal_angle", "pitch", "roll", "yaw", "omega_x", "omega_y", "omega_z", "H_x", "H_y", "H_z",
            "B.tip_y", "B.tip_z"]
REL = 1e-8


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    src = tmp_path_factory.mktemp("cmg_src") / "cmgflight.toml"
    src.write_text(TOML, encoding="utf-8")
    return src


def _extracted(path):
    return read_model_description(str(path)), extract(str(path))


@pytest.fixture(scope="module")
def native_path(source, tmp_path_factory):
    """The craft's native FMU (FMI 2.0)."""
    if core_build.find_compiler() is None:  # pragma: no cover - every CI image has cc
        pytest.skip("no C compiler: native FMUs are compiled")
    return build_native_fmu(source, tmp_path_factory.mktemp("cmg_fmu"), fmi_version=2)


@pytest.fixture(scope="module")
def fmu(native_path):
    """(model description, extraction folder) of the native FMU."""
    return _extracted(native_path)


@pytest.fixture(scope="module")
def fmus(fmu, source, tmp_path_factory):
    """{"native": ..., "pythonfmu": ...}: both spacecraft FMU kinds of the craft, extracted."""
    return {"native": fmu, "pythonfmu": _extracted(build_spacecraft_fmu(source, tmp_path_factory.mktemp("cmg_py")))}


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    """simulate of the craft with the rate command as a schedule (rate over [T_ON, T_OFF))."""
    src = tmp_path_factory.mktemp("cmg_sched") / "cmgflight-scheduled.toml"
    src.write_text(SCHEDULED, encoding="utf-8")
    model = build(load_spacecraft(src))
    return simulate(model, model.spacecraft.orbit.to_orbit(), STOP, output_interval=STEP, rtol=1e-12)


def test_the_state_its_derivative_and_the_one_rate_input(fmu, native_path):
    assert validate_fmu(str(native_path)) == []
    md, _ = fmu
    v = {x.name: x for x in md.modelVariables}
    s, d = v["state.g.gimbal_angle"], v["der(state.g.gimbal_angle)"]
    assert (s.causality, s.variability, s.unit) == ("local", "continuous", "rad")
    assert d.derivative is s and d.unit == "rad/s"
    assert (v["g.gimbal_angle"].causality, v["g.gimbal_angle"].unit) == ("output", "rad")
    assert (v["g.gimbal_rate"].causality, v["g.gimbal_rate"].unit) == ("input", "rad/s")
    assert float(v["g.gimbal_rate"].start) == 0.0
    assert not {"g.gimbal_epoch"} & set(v)             # no input the state mode would ignore
    assert [x.name for x in md.modelVariables if x.causality == "input" and x.name.startswith("g.")] == \
        ["g.gimbal_rate"]
    lay = build(loads_spacecraft(TOML, file="cmgflight.toml")).layout
    assert md.numberOfContinuousStates == lay.size == 7 + 2 * lay.n + 1
    deps = {x.variable.name: [y.name for y in x.dependencies] for x in md.derivatives}
    assert deps["der(state.g.gimbal_angle)"] == ["g.gimbal_rate"]
    # the body rates feel the gimbal: through its angle (the state) and its rate (the input)
    assert {"state.g.gimbal_angle", "g.gimbal_rate"} <= set(deps["der(state.omega_y)"])


def _drive(md, unzipdir) -> np.ndarray:
    """The COMPARED outputs at t = 0, STEP, ... STOP of a co-simulation run whose steering law commands
    RATE over [T_ON, T_OFF), 0 elsewhere, through the input g.gimbal_rate (held over each step)."""
    vr = {x.name: x.valueReference for x in md.modelVariables}
    inst = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                     instanceName="cmg")
    inst.instantiate()
    try:
        inst.setupExperiment(startTime=0.0)
        inst.enterInitializationMode()
        inst.setReal([vr["rtol"]], [1e-12])
        inst.exitInitializationMode()
        rows, t = [inst.getReal([vr[n] for n in COMPARED])], 0.0
        for k in range(int(STOP / STEP)):
            if t in (T_ON, T_OFF):
                inst.setReal([vr["g.gimbal_rate"]], [RATE if t == T_ON else 0.0])
            inst.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
            t = (k + 1) * STEP
            rows.append(inst.getReal([vr[n] for n in COMPARED]))
        inst.terminate()
    finally:
        inst.freeInstance()
    return np.array(rows)


@pytest.mark.parametrize("kind", ["native", "pythonfmu"])
def test_co_simulation_driven_by_the_rate_input_matches_simulate(fmus, ref, kind):
    got = _drive(*fmus[kind])
    assert ref.status == 0, ref.message
    times = np.arange(len(got)) * STEP
    np.testing.assert_allclose(ref.t, times, rtol=0, atol=1e-12)
    for j, name in enumerate(COMPARED):
        col = ref.column(name)
        err = np.abs(got[:, j] - col).max() / np.abs(col).max()
        assert err <= REL, (name, err)                 # measured <= 2.5e-13 (native)
    # the closed form of the state (eq. G4)
    delta = DELTA0 + RATE * np.clip(times - T_ON, 0.0, T_OFF - T_ON)
    np.testing.assert_allclose(got[:, 0], delta, rtol=0, atol=1e-12)


def test_the_gimbal_motion_moves_the_craft(ref):
    """Not a vacuous match: without the rotor the attitude differs by > 1e-3 rad."""
    still = build(loads_spacecraft(TOML.replace("rotor_inertia = 0.05", "rotor_inertia = 0.0"), file="still.toml"))
    free = simulate(still, still.spacecraft.orbit.to_orbit(), STOP, output_interval=STEP, rtol=1e-12)
    assert np.abs(ref.column("pitch") - free.column("pitch")).max() > 1e-3


def test_the_pythonfmu_fmu_has_the_one_rate_input_and_the_angle_output(fmus):
    md, _ = fmus["pythonfmu"]
    v = {x.name: x for x in md.modelVariables}
    assert [x.name for x in md.modelVariables if x.causality == "input" and x.name.startswith("g.")] == \
        ["g.gimbal_rate"]
    assert (v["g.gimbal_angle"].causality, v["g.gimbal_angle"].unit) == ("output", "rad")


def test_a_schedule_on_a_gimbal_state_is_refused_naming_its_rate_input(tmp_path):
    src = tmp_path / "cmgflight-scheduled.toml"
    src.write_text(SCHEDULED, encoding="utf-8")
    with pytest.raises(ConfigError) as e:
        build_native_fmu(src, tmp_path / "out", fmi_version=2)
    text = str(e.value)
    assert "actuators[0].on" in text and "g.{gimbal_rate}" in text and str(src) in text, text
