"""The native spacecraft FMUs as FMI 3.0 (``build_native_fmu(..., fmi_version=3)``): fmpy's
validation, co-simulation and model exchange (CVode) against flexfmu.simulate across a
deployment's events, the same interface and directional derivatives as the FMI 2.0 FMU, FMU
states (bitwise continuation), the tumble limit and the refusals of FMI 3.0 features the FMU
does not provide."""
from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from native_fmu3_helpers import ERROR, OK, Factory3
from native_fmu_helpers import at_times, peak_error, reference, short_deploy_overrides, short_deploy_values

REL = 1e-8
NAMES = ["pitch", "B1.tip", "B2.tip", "B1.length", "B2.length"]


@pytest.fixture
def make3(native3_extracted):
    f = Factory3(native3_extracted)
    yield f
    f.close()


@pytest.mark.parametrize("fmu", ["sfu", "pmc"])
def test_fmpy_validates_the_fmi3_fmu_without_problems(native3_fmus, fmu):
    assert validate_fmu(str(native3_fmus[fmu])) == []
    md = read_model_description(str(native3_fmus[fmu]))
    assert md.fmiVersion == "3.0" and md.modelExchange is not None and md.coSimulation is not None
    assert md.numberOfEventIndicators == 1
    with zipfile.ZipFile(native3_fmus[fmu]) as z:
        names = set(z.namelist())
    assert f"binaries/x86_64-linux/flexfmu_{fmu}_native3.so" in names       # FMI 3.0 platform tuple
    assert "sources/buildDescription.xml" in names and "sources/fmi3_api.c" in names
    assert not any(n.startswith("sources/fmi2") for n in names)             # the FMI 3.0 wrapper only
    from flexfmu.fmi.native_build import native_fmu_is_current

    assert native_fmu_is_current(native3_fmus[fmu], fmi_version=3)
    assert not native_fmu_is_current(native3_fmus[fmu])                     # not the FMI 2.0 FMU a caller wants


def test_the_interface_is_the_fmi2_fmus_plus_time_and_the_event_indicator(native_fmus, native3_fmus):
    md2 = read_model_description(str(native_fmus["sfu"]))
    md3 = read_model_description(str(native3_fmus["sfu"]))
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    assert set(v3) - set(v2) == {"time", "tumble_margin"} and set(v2) <= set(v3)
    for name, a in v2.items():
        b = v3[name]
        assert (b.valueReference, b.causality, b.variability, b.unit, b.description, b.initial) == \
               (a.valueReference, a.causality, a.variability, a.unit, a.description, a.initial), name
        assert b.type == {"Real": "Float64"}.get(a.type, a.type), name
        if a.type == "Boolean":
            assert str(b.start).lower() == str(a.start).lower(), name
        else:
            assert (b.start is None) == (a.start is None), name
            assert a.start is None or float(b.start) == float(a.start), name
    assert v3["time"].causality == "independent" and v3["tumble_margin"].causality == "local"
    # the same state derivatives, each with the same dependencies (by name)
    deps2 = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md2.derivatives}
    deps3 = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md3.derivatives}
    assert deps2 == deps3 and len(deps3) == md3.numberOfContinuousStates == md2.numberOfContinuousStates
    assert [u.variable.name for u in md3.outputs] == [u.variable.name for u in md2.outputs]
    outs2 = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md2.outputs}
    assert {u.variable.name: sorted(d.name for d in u.dependencies) for u in md3.outputs} == outs2
    assert [u.variable.name for u in md3.eventIndicators] == ["tumble_margin"]


def test_cs_deployment_with_both_breakpoints_matches_simulate(native3_fmus):
    start = {**short_deploy_values(), "pitch0": 0.01, "B1.tip0": 0.01, "rtol": 1e-12}
    res = simulate_fmu(str(native3_fmus["sfu"]), stop_time=20.0, step_size=0.1, output_interval=0.1,
                       start_values=start, output=NAMES)
    ref = reference("sfu", {**short_deploy_overrides(), "pitch": 0.01, "B1.tip_z": 0.01}, 20.0, 0.1)
    idx = at_times(res, ref.t)
    for name in NAMES:
        assert peak_error(res[name][idx], ref.column(name)) <= REL, name
    assert ref.column("B1.length")[-1] == pytest.approx(3.5, abs=1e-12)


def test_me_cvode_with_time_events_matches_simulate(native3_fmus):
    res = simulate_fmu(str(native3_fmus["sfu"]), fmi_type="ModelExchange", stop_time=20.0, output_interval=0.02,
                       relative_tolerance=1e-12, output=NAMES,
                       start_values={**short_deploy_values(), "pitch0": 0.01, "B1.tip0": 0.01})
    ref = reference("sfu", {**short_deploy_overrides(), "pitch": 0.01, "B1.tip_z": 0.01}, 20.0, 0.1)
    idx = at_times(res, ref.t)
    for name in NAMES:
        assert peak_error(res[name][idx], ref.column(name)) <= REL, name
    # fmpy records a row before and after each time event (the FMU announced both breakpoints)
    assert np.count_nonzero(np.abs(res["time"] - 2.0) < 1e-9) == 2
    assert np.count_nonzero(np.abs(res["time"] - 12.0) < 1e-9) == 2


def test_pmc_cs_and_me_match_simulate(native3_fmus):
    names = ["pitch", "Bc.tip_y"]
    ref = reference("pmc", {"Bc.tip_y": 0.01}, 10.0, 0.5)
    cs = simulate_fmu(str(native3_fmus["pmc"]), stop_time=10.0, step_size=0.5, output_interval=0.5,
                      start_values={"Bc.tip_y0": 0.01, "rtol": 1e-12}, output=names)
    me = simulate_fmu(str(native3_fmus["pmc"]), fmi_type="ModelExchange", stop_time=10.0, output_interval=0.02,
                      relative_tolerance=1e-12, output=names, start_values={"Bc.tip_y0": 0.01})
    for name in names:
        assert peak_error(cs[name], ref.column(name)) <= REL, name
        assert peak_error(me[name][at_times(me, ref.t)], ref.column(name)) <= REL, name


def _continue(inst, steps, outs):
    rows = []
    for dt in steps:
        inst.step(dt)
        rows.append(inst.get(*outs))
    return np.array(rows)


def test_fmu_state_round_trip_continues_bitwise(make3):
    """A state taken before the deployment starts, restored in place and, serialized, in a new
    instance: the continuation across both breakpoints is bitwise the first one."""
    a = make3().init(**short_deploy_values(), pitch0=0.01, **{"B1.tip0": 0.01})
    outs = a.outputs()
    a.step(0.7)
    a.step(0.8)                                 # t = 1.5 s: the integrator's step size is in the state
    state = a.fmu.getFMUState()
    t_saved = a.t
    steps = [0.5, 2.0, 1.25, 4.0, 3.0, 0.75, 2.5]          # to 15.5 s, across 2 s and 12 s
    first = _continue(a, steps, outs)
    a.fmu.setFMUState(state)
    a.t = t_saved
    again = _continue(a, steps, outs)
    blob = a.fmu.serializeFMUState(state)
    a.fmu.freeFMUState(state)
    b = make3(name="other")
    restored = b.fmu.deserializeFMUState(blob)
    b.fmu.setFMUState(restored)
    b.t = t_saved
    other = _continue(b, steps, outs)
    b.fmu.freeFMUState(restored)
    assert np.all(np.isfinite(first)) and np.any(first[0] != first[-1])
    assert np.array_equal(first, again) and np.array_equal(first, other)


def test_me_fmu_state_restores_the_continuous_state_and_the_event_index(make3):
    """Model exchange: a state taken before the first breakpoint, the breakpoint handled (the
    velocity jump), the state restored: x, the derivatives and nextEventTime are those before."""
    i = make3(kind="me")
    i.fmu.enterInitializationMode(startTime=0.0)
    i.set(**short_deploy_values(), pitch0=0.01)
    i.fmu.exitInitializationMode()
    i.fmu.updateDiscreteStates()
    i.fmu.enterContinuousTimeMode()
    i.fmu.setTime(1.0)
    x0, dx0 = i.states(), i.derivatives()
    state = i.fmu.getFMUState()
    i.fmu.setTime(2.0)
    i.fmu.enterEventMode()
    assert i.fmu.updateDiscreteStates()[3]                  # the jump at 2 s changed the states
    i.fmu.setFMUState(state)
    assert np.array_equal(i.states(), x0) and np.array_equal(i.derivatives(), dx0)
    i.fmu.setTime(2.0)
    i.fmu.enterEventMode()
    need, term, _, changed, defined, t_next = i.fmu.updateDiscreteStates()
    assert changed and defined and t_next == 12.0           # the breakpoint at 2 s is pending again
    i.fmu.freeFMUState(state)


def test_a_corrupted_serialized_state_is_refused_with_the_reason(make3):
    a = make3().init()
    blob = bytearray(a.fmu.serializeFMUState(a.fmu.getFMUState()))
    blob[-20] ^= 0xFF
    assert a.status(a.fmu.deserializeFMUState, bytes(blob)) == ERROR
    assert "fmi3DeserializeFMUState refused: the FMU state is corrupted (checksum mismatch)" in a.last()


def test_the_tumble_limit_requests_termination_and_refuses_further_steps(make3):
    i = make3().init(pitch0=0.01, tumble_limit=0.005)
    handling, terminate, early, last = i.step(1.0)
    assert (handling, terminate, early) == (False, True, False) and last == 1.0
    assert "tumbling: |pitch| =" in i.last() and "exceeds tumble_limit = 0.005 rad at t = 1 s" in i.last()
    assert abs(i.get("pitch")[0]) > 0.005                  # the outputs show the state at the step's end
    assert i.status(i.fmu.doStep, 1.0, 1.0) == ERROR
    assert "fmi3DoStep refused: not allowed in state Step Mode (terminateSimulation requested)" in i.last()
    assert i.status(i.fmu.terminate) == OK


def test_the_event_indicator_variable_is_the_event_indicator(make3):
    i = make3(kind="me")
    i.fmu.enterInitializationMode(startTime=0.0)
    i.set(pitch0=0.2, roll0=-0.3, tumble_limit=1.0)
    i.fmu.exitInitializationMode()
    margin = i.get("tumble_margin")[0]
    assert margin == i.indicator() and margin == pytest.approx(1.0 - 0.3, abs=1e-12)
    assert i.get("time") == [0.0]


def test_me_time_event_jump_and_next_event_time(make3):
    i = make3(kind="me")
    i.fmu.enterInitializationMode(startTime=0.0)
    i.set(**short_deploy_values(), pitch0=0.01)
    i.fmu.exitInitializationMode()
    need, term, _, changed, defined, t_next = i.fmu.updateDiscreteStates()
    assert (need, term, changed, defined, t_next) == (False, False, False, True, 2.0)
    i.fmu.enterContinuousTimeMode()
    x = i.states()
    i.fmu.setTime(2.0)
    i.set_states(x)
    i.fmu.enterEventMode()
    need, term, _, changed, defined, t_next = i.fmu.updateDiscreteStates()
    assert changed and defined and t_next == 12.0
    y = i.states()
    assert np.array_equal(y[:4], x[:4]) and np.max(np.abs(y[4:] - x[4:])) > 0       # the rates jumped


def test_directional_derivatives_are_the_fmi2_fmus(make, make3):
    """Same finite differences in C (ffm_instance.c) behind both interfaces: bitwise equal."""
    values = dict(pitch0=0.02, roll0=-0.01, **{"B1.tip0": 0.01})
    a = make(kind="me")
    a.fmu.setupExperiment(startTime=0.0)
    a.fmu.enterInitializationMode()
    a.set(**values)
    a.fmu.exitInitializationMode()
    b = make3(kind="me")
    b.fmu.enterInitializationMode(startTime=0.0)
    b.set(**values)
    b.fmu.exitInitializationMode()
    md = b.md
    unknowns = [u.variable.valueReference for u in md.derivatives] + [b.vars["pitch"].valueReference]
    knowns = [u.variable.derivative.valueReference for u in md.derivatives][:9]
    knowns.append(b.vars["torque_ctrl_x"].valueReference)
    for k in knowns:
        d2 = a.fmu.getDirectionalDerivative(unknowns, [k], [1.0])
        d3 = b.fmu.getDirectionalDerivative(unknowns, [k], [1.0])
        assert np.array_equal(d2, d3) and np.any(np.array(d3) != 0.0), k


def test_instantiation_refusals_name_the_reason(native3_extracted, make3):
    with pytest.raises(Exception, match="Failed to instantiate"):
        make3(token="{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(Exception, match="Failed to instantiate"):
        make3(event_mode=True)


def test_refusals_of_features_the_fmu_does_not_provide(make3):
    i = make3().init()
    assert i.status(i.fmu.getInt32, [0]) == ERROR
    assert "fmi3GetInt32: " in i.last() and "(value reference 0) is a Float64 variable, not Int32" in i.last()
    assert i.status(i.fmu.setFloat64, i.vr("pitch"), [1.0]) == ERROR
    assert "fmi3SetFloat64: pitch is an output: it cannot be set; nothing set" in i.last()
    assert i.status(i.fmu.setFloat64, i.vr("pitch0"), [0.1]) == ERROR
    assert "parameter pitch0 is fixed: it cannot be set after initialization" in i.last()
    assert i.status(i.fmu.setFloat64, i.vr("time"), [1.0]) == ERROR
    assert "time is the independent variable: it cannot be set" in i.last()
    assert i.status(i.fmu.fmi3EnterEventMode, i.fmu.component) == ERROR
    assert "fmi3EnterEventMode refused: not allowed in state Step Mode" in i.last()
    assert i.status(i.fmu.getFloat64, [10 ** 6]) == ERROR
    assert "no variable has value reference 1000000" in i.last()
    # the tunable parameter is applied mid-run
    assert i.status(i.fmu.setFloat64, i.vr("rtol"), [1e-10]) == OK and i.get("rtol") == [1e-10]


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed (fmpy builds sources/ with it)")
def test_sources_rebuild_the_fmi3_binary_with_bitwise_the_same_results(native3_fmus, tmp_path):
    """fmpy.build.build_platform_binary reads sources/buildDescription.xml and compiles sources/ alone."""
    from fmpy.build import build_platform_binary

    path = str(native3_fmus["sfu"])
    shipped = extract(path, unzipdir=str(tmp_path / "shipped"))
    rebuilt = extract(path, unzipdir=str(tmp_path / "rebuilt"))
    shutil.rmtree(Path(rebuilt) / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(rebuilt, build_dir=tmp_path / "build")
    assert (Path(rebuilt) / "binaries" / "x86_64-linux" / "flexfmu_sfu_native3.so").is_file()
    md = read_model_description(path)
    runs = []
    for folder in (shipped, rebuilt):
        f = Factory3({"sfu": (md, folder)})
        try:
            i = f().init(**short_deploy_values(), pitch0=0.01)
            runs.append(_continue(i, [0.5] * 30, i.outputs()))
        finally:
            f.close()
    assert np.all(np.isfinite(runs[0][:, :6])) and np.array_equal(runs[0], runs[1], equal_nan=True)
