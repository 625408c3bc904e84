"""Time-varying loads (flexfmu.loads) through simulate, on both engines, against closed forms.

Rigid hub, gravity off: the only torque is the load, so the inertial angular momentum
obeys dH/dt = tau exactly; with the spin (the orbit rate, set by the initial state) along
the principal x axis and the torque along x, H stays along x in B and H_x(t) is the
integral of the torque.  A step generalized force Q on a damped member coordinate settles
at the static deflection Q / K (hub of 1e9 kg: the root is practically clamped).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu import native
from flexfmu.problems import ConfigError
from flexfmu.config.model import CentralBody, Distribution, Member, Modes, Options, OrbitSpec, Spacecraft
from flexfmu.dynamics.eom import stiffness_damping
from flexfmu.dynamics.structure import build
from flexfmu.loads import Load, read_csv, schedule
from flexfmu.simulate import simulate

ORBIT = OrbitSpec(period=5400.0)
I_B = (100.0, 200.0, 300.0)                    # kg m^2, principal
ENGINES = ["python"] + (["c"] if native.available() else [])


@pytest.fixture(scope="module")
def rigid():
    sc = Spacecraft("rigid", CentralBody(50.0, (*I_B, 0.0, 0.0, 0.0)), orbit=ORBIT, options=Options(gravity=False))
    return build(sc), ORBIT.to_orbit()


@pytest.fixture(scope="module")
def beam():
    b1 = Member("B1", "Bc", "beam", 10.0, Distribution.uniform(5.0), position=(1.0, 0.0, 0.0), axis=(1, 0, 0),
                normal=(0, 0, 1), EI_y=Distribution.uniform(1.6e5), modes=Modes(y=1), damping_ratio=0.2)
    sc = Spacecraft("beam", CentralBody(1e9, (1e12, 1e12, 1e12, 0.0, 0.0, 0.0)), (b1,), orbit=ORBIT,
                    options=Options(gravity=False, stiffening=False))
    return build(sc), ORBIT.to_orbit()


def _H(r):
    return np.column_stack([r.column("H_x"), r.column("H_y"), r.column("H_z")])


@pytest.mark.parametrize("engine", ENGINES)
def test_torque_pulse_gives_the_angular_impulse(rigid, engine):
    model, orbit = rigid
    tau, start, duration = 0.5, 1.0, 2.0                       # N m, s, s
    r = simulate(model, orbit, 5.0, output_interval=0.25, engine=engine,
                 loads=[Load(torque="x", shape="pulse", start=start, duration=duration, value=tau)])
    assert r.status == 0, r.message
    H = _H(r)
    H0 = H[0]
    assert abs(H0[1]) < 1e-12 and abs(H0[2]) < 1e-12           # the spin is along x
    expected = H0[0] + tau * np.clip(r.t - start, 0.0, duration)
    np.testing.assert_allclose(H[:, 0], expected, rtol=0, atol=1e-9)
    assert np.abs(H[:, 1:]).max() < 1e-9
    dw = r.column("omega_x")[-1] - r.column("omega_x")[0]
    assert dw == pytest.approx(tau * duration / I_B[0], rel=1e-9)  # delta omega = I^-1 delta H
    assert abs(r.column("omega_y")[-1]) < 1e-11 and abs(r.column("omega_z")[-1]) < 1e-11


@pytest.mark.parametrize("engine", ENGINES)
def test_ramp_torque_gives_the_quadratic_momentum(rigid, engine):
    model, orbit = rigid
    # 0.2 t N m up to t = 4 s, then 0.8 N m held: H = H0 + 0.1 t^2, then H0 + 1.6 + 0.8 (t - 4)
    r = simulate(model, orbit, 6.0, output_interval=0.25, engine=engine,
                 loads=[Load(torque=(1.0, 0.0, 0.0), times=(0.0, 4.0), values=(0.0, 0.8), interpolation="linear")])
    assert r.status == 0, r.message
    t, H = r.t, _H(r)
    expected = H[0, 0] + np.where(t <= 4.0, 0.1 * t ** 2, 1.6 + 0.8 * (t - 4.0))
    np.testing.assert_allclose(H[:, 0], expected, rtol=0, atol=1e-9)
    # alpha_x = tau / I_xx in the outputs: the load is evaluated at the sample times too
    np.testing.assert_allclose(r.column("alpha_x"), np.minimum(0.2 * t, 0.8) / I_B[0], rtol=0, atol=1e-12)


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_engines_agree_on_a_piecewise_constant_table(rigid):
    model, orbit = rigid
    ld = Load(torque=(0.0, 0.6, 0.8), times=(0.5, 1.5, 2.5), values=(0.3, -0.2, 0.0), interpolation="constant")
    rp = simulate(model, orbit, 4.0, output_interval=0.25, engine="python", loads=[ld])
    rc = simulate(model, orbit, 4.0, output_interval=0.25, engine="c", loads=[ld])
    assert rp.status == rc.status == 0
    np.testing.assert_array_equal(rp.t, rc.t)
    peak = np.abs(rp.y).max(axis=0) + 1e-300
    assert (np.abs(rp.y - rc.y).max(axis=0) / np.maximum(peak, 1e-12)).max() < 1e-9
    # the y-z torque tilts H away from x: the load did act (|H_yz| = |impulse|, 0.3 - 0.2 = 0.1 N m s)
    assert math.hypot(rc.column("H_y")[-1], rc.column("H_z")[-1]) == pytest.approx(0.1, rel=1e-3)


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_engines_agree_on_a_piecewise_linear_force(beam):
    model, orbit = beam
    ld = Load(coordinate="B1.y1", times=(0.5, 1.0, 2.0, 2.2), values=(0.0, 1.0, -0.5, 0.0))
    rp = simulate(model, orbit, 4.0, output_interval=0.1, engine="python", loads=[ld])
    rc = simulate(model, orbit, 4.0, output_interval=0.1, engine="c", loads=[ld])
    assert rp.status == rc.status == 0
    q = rp.column("B1.y1")
    assert np.abs(q).max() > 1e-4                               # the force did bend the member
    err = np.abs(rp.column("B1.y1") - rc.column("B1.y1")).max() / np.abs(q).max()
    assert err < 1e-9


@pytest.mark.parametrize("engine", ENGINES)
def test_step_force_gives_the_static_deflection(beam, engine):
    model, orbit = beam
    K = stiffness_damping(model, None)[0][0, 0]                 # N/m of the one mode
    Q = 1.0                                                     # N
    r = simulate(model, orbit, 15.0, output_interval=0.5, engine=engine,
                 loads=[Load(coordinate="B1.y1", shape="step", time=1.0, value=Q)])
    assert r.status == 0, r.message
    q = r.column("B1.y1")
    assert np.abs(q[r.t < 1.0]).max() < 1e-12                   # nothing before the step
    assert q[-1] == pytest.approx(Q / K, rel=1e-3)


def test_loads_add_to_the_constant_inputs(rigid):
    model, _ = rigid
    from flexfmu.dynamics.eom import Inputs

    s = schedule(model, [Load(torque="y", shape="step", time=1.0, value=2.0)],
                 Inputs(np.array([1.0, 0.0, 0.0]), np.zeros(0), np.zeros(0)))
    np.testing.assert_array_equal(s.inputs_at(0.5).torque, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(s.inputs_at(1.0).torque, [1.0, 2.0, 0.0])            # right-continuous
    np.testing.assert_array_equal(s.inputs_at(1.0, left=True).torque, [1.0, 0.0, 0.0])  # left limit


def test_table_evaluation():
    lin = Load(coordinate="B1.y1", times=(1.0, 3.0, 4.0), values=(2.0, 6.0, 0.0))
    assert [lin.value_at(t) for t in (0.5, 1.0, 2.0, 3.5, 4.0, 9.0)] == [0.0, 2.0, 4.0, 3.0, 0.0, 0.0]
    const = Load(coordinate="B1.y1", times=(1.0, 3.0), values=(2.0, 6.0), interpolation="constant")
    assert [const.value_at(t) for t in (0.5, 1.0, 2.9, 3.0, 7.0)] == [0.0, 2.0, 2.0, 6.0, 6.0]
    assert const.value_at(3.0, left=True) == 2.0
    assert const.breaks() == (1.0, 3.0) and const.piecewise_constant and not lin.piecewise_constant


def test_unknown_coordinate_is_named_with_a_suggestion(beam):
    model, _ = beam
    with pytest.raises(ConfigError, match=r"loads\[0\]\.coordinate: unknown coordinate 'B1\.y2' "
                                          r"\(did you mean 'B1\.y1'\?\)"):
        schedule(model, [Load(coordinate="B1.y2", shape="step", time=0.0, value=1.0)])


def test_csv_columns_become_linear_tables(tmp_path):
    p = tmp_path / "loads.csv"
    p.write_text("# a ramp and a force\ntime,torque_x,B1.y1\n0,0,1\n2,1,1\n2.001,0,0\n")
    lx, lq = read_csv(p)
    assert lx.torque == "x" and lq.coordinate == "B1.y1"
    assert lx.value_at(1.0) == pytest.approx(0.5) and lq.value_at(3.0) == 0.0
    assert lx.breaks() == (0.0, 2.0, 2.001)


RIGID_TOML = """name = "rigid"
[central]
mass = 50.0
inertia = [100.0, 200.0, 300.0, 0.0, 0.0, 0.0]
[options]
gravity = false

[[loads]]                  # 0.5 N m about x for 2 s
torque = "x"
shape = "pulse"
start = 1.0
duration = 2.0
value = 0.5
"""


def _results(path):
    import csv

    rows = list(csv.DictReader(path.open()))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.mark.parametrize("engine", ENGINES)
def test_cli_applies_toml_and_csv_loads(tmp_path, engine):
    import json

    from flexfmu.cli import main

    sc = tmp_path / "rigid.toml"
    sc.write_text(RIGID_TOML)
    csvf = tmp_path / "ramp.csv"
    csvf.write_text("time,torque_x\n4,0\n5,1\n")                  # a ramp 0 -> 1 N m over [4, 5] s, then held
    out = tmp_path / "out"
    assert main(["simulate", str(sc), "--stop-time", "6", "--interval", "0.5", "--loads", str(csvf),
                 "--engine", engine, "--out", str(out)]) == 0
    r = _results(out / "results.csv")
    t = r["time"]
    # impulse: pulse 0.5 x clip(t - 1, 0, 2), ramp (t - 4)^2 / 2 on [4, 5], then 0.5 + (t - 5)
    ramp = np.where(t <= 4, 0.0, np.where(t <= 5, 0.5 * (t - 4) ** 2, 0.5 + (t - 5)))
    np.testing.assert_allclose(r["H_x"] - r["H_x"][0], 0.5 * np.clip(t - 1, 0, 2) + ramp, rtol=0, atol=1e-9)
    summary = json.loads((out / "simulate.json").read_text())
    assert summary["loads"] == ["torque_x", "torque_x"] and summary["engine"] == engine


def test_cli_bad_loads_file_exits_2_naming_it(tmp_path, capsys):
    from flexfmu.cli import main

    sc = tmp_path / "rigid.toml"
    sc.write_text(RIGID_TOML)
    csvf = tmp_path / "bad.csv"
    csvf.write_text("time,torque_x,B1.z1\n0,0,0\n")
    rc = main(["simulate", str(sc), "--stop-time", "1", "--loads", str(csvf), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert f"{csvf}: column B1.z1: unknown coordinate 'B1.z1'" in err and "the model is rigid" in err
    assert not (tmp_path / "o").exists()                         # refused before any work


@pytest.mark.parametrize("builder", ["pythonfmu", "native"])
def test_fmu_builders_apply_time_table_loads(tmp_path, builder):
    """A [[loads]] table is not dropped by an FMU: both kinds add it to their torque input, so
    the pulse of 0.5 N m about x over [1, 3) s (between communication points of 0.4 s it is
    cut at its breaks) raises H_x by its angular impulse, exactly as in simulate."""
    from fmpy import simulate_fmu

    from flexfmu import native
    from flexfmu.fmi import build as fmi_build
    from flexfmu.fmi import native_build

    if not native.available():
        pytest.skip("the compiled core is not available")
    p = tmp_path / "rigid.toml"
    p.write_text(RIGID_TOML)
    if builder == "pythonfmu":
        fmu = fmi_build.build_spacecraft_fmu(p, tmp_path / "out")
    else:
        fmu = native_build.build_native_fmu(p, tmp_path / "out")
    r = simulate_fmu(str(fmu), stop_time=4.0, output_interval=0.4, output=["H_x"])
    t = r["time"]
    assert np.any((t > 1.0) & (t < 3.0)) and not np.any(np.isin(t, [1.0, 3.0]))   # the breaks fall inside steps
    np.testing.assert_allclose(r["H_x"] - r["H_x"][0], 0.5 * np.clip(t - 1.0, 0.0, 2.0), rtol=0, atol=1e-10)
