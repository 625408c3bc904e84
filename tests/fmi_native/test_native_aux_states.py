"""The loads' auxiliary states in the native spacecraft FMUs (issue 14): a thermal lag's curvature
``boom.kappa_x/y/z`` and a thruster's delta-v ``main.dv_x/y/z`` are continuous states of model
exchange (with their derivatives, nominals and model structure), states of the co-simulation
integrator and of the FMU state, and outputs; they start as the loads say (flexfmu.loads.registry
aux_initial: the thermal lag at rest at the quasi-static curvature, the delta-v at 0).

One small free-flight craft (hub + a beam with one y mode; a lagged thermal load on the beam; a
thruster ``main`` with delta_v through the centre of mass along the beam, and ``att`` off-axis
that turns the craft), built once per module in FMI 2.0 and 3.0.  Against ``simulate`` (both
kinds, both versions, 1e-8 of the peak); closed forms: |dv| = F T / M of a throttle pulse along
C_NB d, and the lag's step response kappa(t) = kappa_qs (1 - exp(-t / tau)) when the Sun input
switches on.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from native_fmu3_helpers import Factory3
from native_fmu_helpers import Factory, at_times, peak_error

from flexfmu.config import load_spacecraft, loads_spacecraft
from flexfmu.dynamics.structure import build
from flexfmu.fmi.native_build import (AUX_REST, AUX_VALUE, NativeBuildError, _aux_starts, build_native_fmu,
                                      fmi3_validation_problems)
from flexfmu.loads import registry
from flexfmu.native import build as core_build
from flexfmu.propagate import initial_state
from flexfmu.simulate import simulate

TOML = """
name = "auxflight"
[orbit]
type = "free"
[options]
gravity = false
stiffening = false
[initial]
yaw_rate = 0.03
roll_rate = 0.03
[central]
mass = 200.0
inertia = [100.0, 120.0, 140.0, 0.0, 0.0, 0.0]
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
damping_ratio = 0.02
modes = {y = 1}
[[environment]]
kind = "thermal"
name = "boom"
member = "B"
curvature = 1e-4
lag = 30.0
[[actuators]]
kind = "thruster"
name = "main"
thrust = 0.5
direction = [1.0, 0.0, 0.0]
delta_v = true
[[actuators]]
kind = "thruster"
name = "att"
thrust = 0.05
position = [0.0, 0.2, 0.0]
direction = [0.0, 0.0, 1.0]
"""
KAPPA0, TAU, THRUST, MASS = 1e-4, 30.0, 0.5, 206.0
AUX = ["boom.kappa_x", "boom.kappa_y", "boom.kappa_z", "main.dv_x", "main.dv_y", "main.dv_z"]
COMPARED = AUX + ["B.tip", "pitch", "roll", "yaw"]
STOP = 30.0
REL = 1e-8
# at q = 1 in free flight a direction (a, b, c) in B is (b, c, a) in N (O is N at t = 0)
SUN_ALONG_BY = {"boom.sun_x": 1.0, "boom.sun_y": 0.0, "boom.sun_z": 0.0}
NO_SUN = {"boom.sun_x": 0.0, "boom.sun_y": 0.0, "boom.sun_z": 0.0}
STILL = {"roll_rate0": 0.0, "yaw_rate0": 0.0, "att.throttle": 0.0}


@pytest.fixture(scope="module")
def toml_path(tmp_path_factory):
    p = tmp_path_factory.mktemp("aux_src") / "auxflight.toml"
    p.write_text(TOML, encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def aux_fmus(toml_path, tmp_path_factory):
    """{2: path, 3: path}: the craft's native FMUs, FMI 2.0 and 3.0."""
    if core_build.find_compiler() is None:  # pragma: no cover - every CI image has cc
        pytest.skip("no C compiler: native FMUs are compiled")
    out = tmp_path_factory.mktemp("aux_fmus")
    return {v: build_native_fmu(toml_path, out / str(v), fmi_version=v) for v in (2, 3)}


@pytest.fixture(scope="module")
def extracted(aux_fmus):
    return {v: {"aux": (read_model_description(str(p)), extract(str(p)))} for v, p in aux_fmus.items()}


@pytest.fixture
def make(extracted):
    """make(version, kind) -> an instance of the FMU (native_fmu_helpers.Inst / Inst3), freed after the test."""
    factories = {2: Factory(extracted[2]), 3: Factory3(extracted[3])}
    yield lambda version=2, kind="cs", **kw: factories[version](fmu="aux", kind=kind, **kw)
    for f in factories.values():
        f.close()


@pytest.fixture(scope="module")
def model(toml_path):
    return build(load_spacecraft(toml_path))


@pytest.fixture(scope="module")
def ref(model):
    return simulate(model, model.spacecraft.orbit.to_orbit(), STOP, output_interval=1.0, rtol=1e-12)


# ------------------------------------------------------------------ the model description
@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_declares_the_aux_states_derivatives_and_structure(extracted, model, version):
    md = extracted[version]["aux"][0]
    lay = model.layout
    assert md.numberOfContinuousStates == lay.size == 7 + 2 * lay.n + 6
    v = {x.name: x for x in md.modelVariables}
    index = {x.name: i + 1 for i, x in enumerate(md.modelVariables)}
    for a in lay.aux_states:
        s, d = v[f"state.{a.name}"], v[f"der(state.{a.name})"]
        assert (s.causality, s.variability, s.initial) == ("local", "continuous", "calculated")
        assert (d.causality, d.variability, d.initial) == ("local", "continuous", "calculated")
        assert s.unit == a.unit and d.unit == {"1/m": "1/(m.s)", "m/s": "m/s2"}[a.unit]
        assert d.derivative is s and a.description in s.description
        assert v[a.name].causality == "output" and v[a.name].unit == a.unit
    # the states are the derivatives' targets in layout order, the aux ones last
    assert [d.variable.derivative.name for d in md.derivatives][-6:] == [f"state.{a}" for a in AUX]
    deps = {d.variable.name: {x.name for x in d.dependencies} for d in md.derivatives}
    # the lag relaxes towards the Sun's curvature in B: its own state, the attitude and the Sun input
    k = deps["der(state.boom.kappa_y)"]
    assert {"state.boom.kappa_y", "state.q0", "boom.sun_x"} <= k and "state.boom.kappa_z" not in k
    assert "main.throttle" not in k
    # the delta-v rate is C_NB F / M: the attitude and the throttle, not the delta-v itself
    d = deps["der(state.main.dv_z)"]
    assert {"state.q0", "main.throttle"} <= d and not any(x.startswith("state.main.dv") for x in d)
    outs = {u.variable.name: {x.name for x in u.dependencies} for u in md.outputs}
    for a in AUX:
        assert outs[a] == {f"state.{a}"}, (a, outs[a])
    initial = {u.variable.name for u in md.initialUnknowns}
    assert {f"state.{a}" for a in AUX} | {f"der(state.{a})" for a in AUX} <= initial
    assert index["state.boom.kappa_x"] < index["der(state.boom.kappa_x)"]


def test_the_fmus_validate_in_fmi2_and_fmi3(aux_fmus):
    assert validate_fmu(str(aux_fmus[2])) == []
    assert fmi3_validation_problems(aux_fmus[3]) == []


def test_nominals_are_the_states_declared_sizes(make, model):
    i = make(2, "me")
    i.init()
    nom = np.zeros(i.nx)
    i.fmu.getNominalsOfContinuousStates(i._ptr(nom), i.nx)
    np.testing.assert_array_equal(nom[model.layout.aux], [a.scale for a in model.layout.aux_states])
    assert list(nom[model.layout.aux]) == [KAPPA0] * 3 + [1e-3] * 3


# ------------------------------------------------------------------ how they start
def test_the_build_measures_how_each_aux_state_starts(model, toml_path):
    env = registry.resolve(model)
    orbit = model.spacecraft.orbit.to_orbit()
    assert _aux_starts(model, env, orbit) == [(AUX_REST, 0.0)] * 3 + [(AUX_VALUE, 0.0)] * 3
    text = TOML.replace("lag = 30.0", "lag = 30.0\ninitial_curvature = [1e-5, -2e-5, 3e-5]")
    given = build(loads_spacecraft(text, file="auxflight-given.toml"))
    starts = _aux_starts(given, registry.resolve(given), orbit)
    assert starts == [(AUX_VALUE, 1e-5), (AUX_VALUE, -2e-5), (AUX_VALUE, 3e-5)] + [(AUX_VALUE, 0.0)] * 3


class _FakeEnv:
    """An Environment stand-in for _aux_starts: initial values and derivatives as given functions."""

    def __init__(self, initial, derivative):
        self.aux_initial = lambda x, orbit, t: initial(x, t)
        self.aux_derivative = lambda t, x, orbit: derivative(x, t)


def test_an_initial_value_neither_constant_nor_at_rest_is_refused_and_rest_comes_first(model):
    lay = model.layout
    orbit = model.spacecraft.orbit.to_orbit()
    moving = _FakeEnv(lambda x, t: np.full(lay.n_aux, x[1]), lambda x, t: np.ones(lay.n_aux))
    with pytest.raises(NativeBuildError, match="initial value of the load state 'boom.kappa_x'.*not the load's state "
                                               "at rest"):
        _aux_starts(model, moving, orbit)
    # the derivative vanishes at the initial value and changes with the state: at rest, even where constant
    relax = _FakeEnv(lambda x, t: np.zeros(lay.n_aux), lambda x, t: -x[lay.aux])
    assert _aux_starts(model, relax, orbit) == [(AUX_REST, 0.0)] * lay.n_aux
    # a derivative that does not change with the state is no rest state (a zero throttle's delta-v)
    still = _FakeEnv(lambda x, t: np.zeros(lay.n_aux), lambda x, t: np.zeros(lay.n_aux))
    assert _aux_starts(model, still, orbit) == [(AUX_VALUE, 0.0)] * lay.n_aux


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["cs", "me"])
def test_the_lag_starts_at_rest_at_the_quasi_static_curvature_of_the_start(make, toml_path, version, kind):
    """The FMU's attitude parameters move the Sun in B: the start is the loads' aux_initial of that
    configuration, and x_dot of the lag is 0 there."""
    angles = {"pitch": 0.3, "roll": -0.2, "yaw": 0.5}
    i = make(version, kind)
    i.init(**{f"{k}0": v for k, v in angles.items()})
    other = build(load_spacecraft(toml_path, overrides=angles))
    orbit = other.spacecraft.orbit.to_orbit()
    expected = initial_state(other, orbit)[other.layout.aux]
    got = np.array(i.get(*AUX))
    assert np.max(np.abs(got - expected)) <= 1e-15 * KAPPA0, (got, expected)
    assert abs(got[1]) > 0.1 * KAPPA0 and abs(got[2]) > 0.1 * KAPPA0        # the Sun is off the beam's axes
    assert list(got[3:]) == [0.0, 0.0, 0.0]
    if kind == "me":
        lay = other.layout
        assert np.array_equal(i.states()[lay.aux], got)
        kd = i.derivatives()[lay.aux][:3]
        assert np.max(np.abs(kd)) <= 1e-14 * KAPPA0 / TAU, kd


@pytest.mark.parametrize("version", [2, 3])
def test_the_rest_start_follows_the_sun_input_and_the_curvature_parameter(make, version):
    """At q = 1 the Sun input N y is B z: kappa_qs = -kappa0 (s - (s.e1) e1) = (0, 0, -kappa0), with
    kappa0 the parameter boom.curvature as set before initialization."""
    i = make(version, "cs")
    i.init(**{"boom.sun_x": 0.0, "boom.sun_y": 1.0, "boom.sun_z": 0.0, "boom.curvature": 2.5e-4})
    kx, ky, kz = i.get("boom.kappa_x", "boom.kappa_y", "boom.kappa_z")
    assert kx == 0.0 and ky == 0.0 and kz == pytest.approx(-2.5e-4, rel=1e-15, abs=0.0)


# ------------------------------------------------------------------ against simulate
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
def test_the_fmu_matches_simulate_on_the_aux_outputs_and_the_tip(aux_fmus, ref, version, fmi_type):
    """30 s of the turning craft (the lag follows the Sun in B, the delta-v accumulates): CVode at
    rtol 1e-12 (model exchange), the FMU's own DOP853 at rtol = 1e-12 (co-simulation)."""
    res = simulate_fmu(str(aux_fmus[version]), fmi_type=fmi_type, stop_time=STOP, output_interval=1.0,
                       relative_tolerance=1e-12, output=COMPARED, start_values={"rtol": 1e-12})
    idx = at_times(res, ref.t)
    for name in COMPARED:
        if name == "boom.kappa_x":                   # along the beam: no curvature, in both
            assert not np.any(res[name][idx]) and not np.any(ref.column(name))
            continue
        err = peak_error(res[name][idx], ref.column(name))
        assert err <= REL, (name, err)
    # the run is not trivial: the lag lags, the delta-v grows, the craft turns
    assert np.ptp(ref.column("boom.kappa_y")) > 0.05 * KAPPA0 and np.ptp(ref.column("boom.kappa_z")) > 0.05 * KAPPA0
    assert ref.column("main.dv_z")[-1] > 0.5 * THRUST * STOP / MASS


# ------------------------------------------------------------------ closed forms
@pytest.mark.parametrize("version", [2, 3])
def test_delta_v_of_a_throttle_pulse_is_thrust_times_duration_over_mass(make, version):
    """main fires through the centre of mass along the beam (B x = N z at q = 1): no torque, so
    dv_N = (0, 0, F T / M) for a pulse of T = 4 s, and constant after it."""
    i = make(version, "cs")
    i.init(**STILL, **NO_SUN, **{"main.throttle": 1.0, "rtol": 1e-12})
    for _ in range(4):
        i.step(1.0)
    i.set(**{"main.throttle": 0.0})
    for _ in range(3):
        i.step(1.0)
    dv = np.array(i.get("main.dv_x", "main.dv_y", "main.dv_z"))
    expected = THRUST * 4.0 / MASS
    assert np.max(np.abs(dv - [0.0, 0.0, expected])) <= 1e-13 * expected, (dv, expected)
    assert i.get("boom.kappa_x", "boom.kappa_y", "boom.kappa_z") == [0.0, 0.0, 0.0]    # no Sun: at rest at 0
    assert max(abs(a) for a in i.get("pitch", "roll", "yaw")) <= 1e-15


@pytest.mark.parametrize("version", [2, 3])
def test_the_lag_step_response_when_the_sun_switches_on(make, version):
    """Started at rest without a Sun (kappa = 0), the Sun along B y from t = 0:
    kappa_y(t) = -kappa0 (1 - exp(-t / tau)) (eq. H4 with kappa_qs = -kappa0 (s - (s.e1) e1)); the
    beam's bending turns the craft about z by ~1e-4 rad, which changes kappa_qs at second order."""
    i = make(version, "cs")
    i.init(**STILL, **NO_SUN, **{"main.throttle": 0.0, "rtol": 1e-12})
    assert i.get("boom.kappa_y") == [0.0]
    i.set(**SUN_ALONG_BY)
    worst = 0.0
    for k in range(1, 31):
        i.step(2.0)
        expected = -KAPPA0 * (1.0 - math.exp(-2.0 * k / TAU))
        kx, ky, kz = i.get("boom.kappa_x", "boom.kappa_y", "boom.kappa_z")
        worst = max(worst, abs(ky - expected) / KAPPA0)
        assert kx == 0.0 and abs(kz) <= 1e-12 * KAPPA0
    assert worst <= 1e-8, worst                      # measured 1.3e-9
    assert i.get("boom.kappa_y")[0] == pytest.approx(-KAPPA0 * (1.0 - math.exp(-2.0)), rel=1e-7)


def test_directional_derivatives_reach_the_aux_states(make):
    """d der(dv_z) / d throttle = F / M along B x = N z at q = 1 (exact: the rate is linear in it), and
    d der(kappa_y) / d kappa_y = -1 / tau (eq. H4)."""
    i = make(2, "me")
    i.init(**STILL)
    i.new_discrete_states()
    i.fmu.enterContinuousTimeMode()
    (d_dv,) = i.fmu.getDirectionalDerivative(i.vr("der(state.main.dv_z)"), i.vr("main.throttle"), [1.0])
    assert d_dv == pytest.approx(THRUST / MASS, rel=1e-9)
    (d_k,) = i.fmu.getDirectionalDerivative(i.vr("der(state.boom.kappa_y)"), i.vr("state.boom.kappa_y"), [1.0])
    assert d_k == pytest.approx(-1.0 / TAU, rel=1e-9)


# ------------------------------------------------------------------ FMU states
def _get_state(i, version):
    return i.fmu.getFMUstate() if version == 2 else i.fmu.getFMUState()


def _set_state(i, version, state):
    return i.fmu.setFMUstate(state) if version == 2 else i.fmu.setFMUState(state)


@pytest.mark.parametrize("version", [2, 3])
def test_a_restored_fmu_state_steps_bitwise_the_same(make, version):
    """Save mid-run, step, restore, step again: every output (the aux ones too) is the same bit for
    bit; and so in another instance from the serialized state."""
    a = make(version, "cs", name="a")
    a.init(**{"rtol": 1e-10})
    for _ in range(5):
        a.step(2.0)
    outs = a.outputs()
    state = _get_state(a, version)
    before = a.get(*AUX)
    a.step(3.0)
    first = a.get(*outs)
    assert a.get(*AUX) != before                     # the step moved the aux states
    _set_state(a, version, state)
    a.t -= 3.0
    assert a.get(*AUX) == before
    a.step(3.0)
    assert a.get(*outs) == first
    if version == 2:
        blob = a.fmu.serializeFMUstate(state)
        a.fmu.freeFMUstate(state)
    else:
        blob = a.fmu.serializeFMUState(state)
        a.fmu.freeFMUState(state)
    b = make(version, "cs", name="b")
    b.init()
    restored = b.fmu.deSerializeFMUstate(blob) if version == 2 else b.fmu.deserializeFMUState(blob)
    _set_state(b, version, restored)
    b.t = 10.0
    assert b.get(*AUX) == before
    b.step(3.0)
    assert b.get(*outs) == first
    (b.fmu.freeFMUstate if version == 2 else b.fmu.freeFMUState)(restored)
