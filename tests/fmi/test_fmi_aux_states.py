"""The loads' auxiliary states in the pythonfmu spacecraft FMU (issue 14): a thermal ``lag``'s
curvature kappa_x/y/z and a thruster's ``delta_v`` dv_x/y/z (StateLayout.aux) are states of the
FMU, integrated with the others, outputs, and part of its FMU state.

One free-flying craft (no orbit, no gravity gradient: the FMU's held theta_dot = mu/R^3 = 0 are
exact) with one beam along x_B under a lagged thermal load and a thruster along x_B on the line
through the centre of mass (no torque while the beam is straight), built once for the module:

- co-simulation through fmpy against ``flexfmu simulate`` to 1e-8 of each output's peak on the
  aux outputs and the tips, the craft spinning (the Sun and the thrust turn in B and N), from the
  quasi-static start of the lag (the FMU's start state);
- a throttle pulse through the FMU input with the thermal load off (parameter heat.curvature = 0:
  no bending, no torque, a fixed attitude): |dv| = F T / M along the thrust (eq. T2);
- fmpy's validation finds no problem; the aux outputs have their units and depend on no input;
- FMU state get/set (and serialize) retries a step sequence bitwise, aux outputs included;
- the FMU runs on its own embedded flexfmu copy (the modules it needs for the loads are in it).
"""
from __future__ import annotations

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmi_helpers import Runner
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from test_fmi_build import HIDE_FLEXFMU

from flexfmu import native
from flexfmu.config import loads_spacecraft
from flexfmu.dynamics.structure import build
from flexfmu.fmi.build import build_spacecraft_fmu
from flexfmu.simulate import simulate

pytestmark = pytest.mark.skipif(not native.available(), reason="the loads need the compiled core")

F, THROTTLE, KAPPA0, TAU = 2.0, 0.6, 3e-4, 20.0
TOML = f"""
name = "auxfmu"
description = "free-flying hub with a boom: a lagged thermal load and an offset thruster accumulating delta-v"
orbit = "none"

[central]
mass = 400.0
inertia = [300.0, 250.0, 200.0, 4.0, -3.0, 2.0]

[[members]]
name = "B1"
parent = "Bc"
type = "beam"
length = 8.0
mass = 16.0
position = [0.5, 0.0, 0.0]
axis = [1.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
EI_y = 2000.0
EI_z = 3500.0
modes = {{ y = 1, z = 1 }}
damping_ratio = 0.02

[[environment]]
kind = "thermal"
name = "heat"
member = "B1"
curvature = {KAPPA0}
sun = [0.3, 0.9, -0.2]
lag = {TAU}

[[actuators]]
kind = "thruster"
name = "jet"
thrust = {F}
position = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
throttle = {THROTTLE}
delta_v = true
"""
AUX = ("heat.kappa_x", "heat.kappa_y", "heat.kappa_z", "jet.dv_x", "jet.dv_y", "jet.dv_z")
TIPS = ("B1.tip_y", "B1.tip_z")
RTOL, STOP = 1e-11, 40.0
SPIN = {"pitch_rate": 0.02, "roll_rate": -0.015, "yaw_rate": 0.01}     # rad/s: initial libration rates


@pytest.fixture(scope="module")
def aux_fmu(tmp_path_factory):
    d = tmp_path_factory.mktemp("auxfmu")
    (d / "auxfmu.toml").write_text(TOML, encoding="utf-8")
    return build_spacecraft_fmu(d / "auxfmu.toml", d)


@pytest.fixture(scope="module")
def model():
    return build(loads_spacecraft(TOML, file="auxfmu.toml"))


def _run(path, steps, names, inputs_at=lambda t: {}, **params):
    """(times, outputs) of the FMU stepped by ``steps`` [s], the inputs ``inputs_at(t)`` set before each step."""
    r = Runner(path)
    try:
        r.init(**params)
        ts, ys = [0.0], [r.get(*names)]
        for dt in steps:
            r.set(**inputs_at(r.t))
            r.step(dt)
            ts.append(r.t)
            ys.append(r.get(*names))
        assert not [m for s, _, m in r.messages if s >= 2], r.text()
    finally:
        r.close()
    return np.array(ts), np.array(ys)


def test_aux_outputs_and_tips_match_simulate(aux_fmu, model):
    names = AUX + TIPS
    ts, ys = _run(aux_fmu, [1.0] * int(STOP), names, rtol=RTOL, **{f"{k}0": v for k, v in SPIN.items()})
    spun = build(loads_spacecraft(TOML, file="auxfmu.toml", overrides=SPIN))
    ref = simulate(spun, spun.spacecraft.orbit.to_orbit(), STOP, output_interval=1.0, rtol=RTOL, engine="c")
    assert ref.status == 0, ref.message
    assert np.array_equal(ref.t, ts)
    groups = {n: n.rsplit("_", 1)[0] for n in names}       # heat.kappa, jet.dv: the peak of the vector
    for k, name in enumerate(names):
        want = ref.column(name)
        peak = max(np.max(np.abs(ref.column(m))) for m in names if groups[m] == groups[name])
        assert peak > 0.0, name
        assert np.max(np.abs(ys[:, k] - want)) <= 1e-8 * peak, name
    # the lag starts on the quasi-static curvature (not 0) and then trails the Sun turning in B
    kappa = ys[:, 0:3]
    assert 0.1 * KAPPA0 < np.linalg.norm(kappa[0]) <= KAPPA0
    assert np.max(np.abs(kappa - kappa[0])) > 0.1 * KAPPA0
    # the thrust turns in N with the craft: |dv| below F T / M, each dv component moves
    dv = ys[:, 3:6]
    assert 0.5 * F * THROTTLE * STOP / model.mass < np.linalg.norm(dv[-1]) < F * THROTTLE * STOP / model.mass


def test_throttle_pulse_through_the_input_gives_f_t_over_m(aux_fmu, model):
    t0, t1 = 5.0, 17.0

    def throttle(t):
        return {"jet.throttle": 1.0 if t0 - 1e-9 <= t < t1 - 1e-9 else 0.0}

    ts, ys = _run(aux_fmu, [0.5] * 50, AUX[3:], throttle, rtol=RTOL, **{"heat.curvature": 0.0})
    dv = np.linalg.norm(ys, axis=1)
    assert np.all(dv[ts <= t0] == 0.0)                                  # off before the pulse
    during = (ts > t0) & (ts <= t1)
    np.testing.assert_allclose(dv[during], F * (ts[during] - t0) / model.mass, rtol=1e-9, atol=0)
    expected = F * (t1 - t0) / model.mass
    after = ts >= t1
    np.testing.assert_allclose(dv[after], expected, rtol=1e-9, atol=0)
    np.testing.assert_array_equal(ys[after], np.tile(ys[-1], (after.sum(), 1)))   # off again: dv held
    # along the thrust x_B, fixed in N: at q = 1 in free flight x_B is N's z (docs: the frozen orbital frame)
    np.testing.assert_allclose(ys[-1] / expected, [0.0, 0.0, 1.0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("sun_N, kappa0, expected", [
    ((1.0, 0.0, 0.0), 1.5e-4, (0.0, -1.5e-4, 0.0)),       # the Sun along y_B: kappa = -kappa0 y_B (eq. H2)
    ((0.0, 0.0, 2.0), KAPPA0, (0.0, 0.0, 0.0)),           # along the boom (x_B = z_N at q = 1): no gradient
], ids=["sun-across-half-curvature", "sun-along-the-boom"])
def test_lag_starts_from_the_fmu_sun_inputs_and_curvature_parameter(aux_fmu, sun_N, kappa0, expected):
    """The start of the lag is the quasi-static curvature of the values the host set before
    fmi2ExitInitializationMode, not of the configuration's (q = 1: B is N's frame turned)."""
    r = Runner(aux_fmu)
    try:
        r.init(**{f"heat.sun_{a}": v for a, v in zip("xyz", sun_N)}, **{"heat.curvature": kappa0})
        np.testing.assert_allclose(r.get(*AUX[0:3]), expected, rtol=0, atol=1e-16 * KAPPA0)
        assert r.get(*AUX[3:]) == [0.0, 0.0, 0.0]
    finally:
        r.close()


def test_fmu_validates_and_declares_the_aux_outputs(aux_fmu):
    assert validate_fmu(str(aux_fmu)) == []
    md = read_model_description(str(aux_fmu))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [v.name for v in outputs[-6:]] == list(AUX)
    assert [v.unit for v in outputs[-6:]] == ["1/m"] * 3 + ["m/s"] * 3
    deps = {u.variable.name: u.dependencies for u in md.outputs}
    assert all(deps[n] == [] for n in AUX)                       # states: no direct input dependency
    assert any(d.name == "jet.throttle" for d in deps["alpha_x"])  # the thrust does feed through
    assert not any(d.name.startswith("heat.sun") for d in deps["alpha_x"])   # the Sun acts through the lag only


def test_state_get_set_retries_bitwise_with_the_aux_states(aux_fmu):
    names = AUX + TIPS + ("pitch", "omega_x")
    r = Runner(aux_fmu)
    try:
        r.init(rtol=1e-10)
        for _ in range(4):
            r.step(1.0)
        state = r.fmu.getFMUstate()
        t_saved = r.t

        def sequence():
            out = []
            for dt, thr in ((1.0, 1.0), (0.5, 0.0), (2.0, 0.3)):
                r.set(**{"jet.throttle": thr})
                r.step(dt)
                out.append(r.get(*names))
            return out

        r.set(**{"jet.throttle": 0.9})                  # the saved state's input is part of the state
        first = sequence()
        assert first[0][3:6] != first[2][3:6] and first[0][0:3] != first[2][0:3]   # the aux states moved
        r.fmu.setFMUstate(state)
        r.t = t_saved
        assert sequence() == first
        blob = r.fmu.serializeFMUstate(state)
        r.fmu.freeFMUstate(state)
        restored = r.fmu.deSerializeFMUstate(blob)
        r.fmu.setFMUstate(restored)
        r.t = t_saved
        assert sequence() == first
        r.fmu.freeFMUstate(restored)
    finally:
        r.close()


def test_fmu_runs_the_loads_on_its_own_copy(aux_fmu, tmp_path):
    script = HIDE_FLEXFMU + textwrap.dedent(f"""
        from fmpy import simulate_fmu
        r = simulate_fmu({str(aux_fmu)!r}, stop_time=4.0, step_size=1.0, output_interval=1.0, output=["jet.dv_y"])
        import flexfmu
        print("FLEXFMU", flexfmu.__file__)
        print("DV", repr(float(r["jet.dv_y"][-1])))
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    lines = dict(line.split(" ", 1) for line in p.stdout.splitlines() if line.startswith(("FLEXFMU", "DV")))
    assert "/resources/flexfmu/" in lines["FLEXFMU"]
    assert math.isfinite(float(lines["DV"])) and float(lines["DV"]) != 0.0
