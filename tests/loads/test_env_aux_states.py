"""Auxiliary load states (issue 14): a thermal lag's curvature and a thruster's delta-v.

x = [q | omega | p | p_dot | wheels | aux]: each load kind with states declares them in its
module (thermal.aux_states, thruster.aux_states); the reference derivative is the loads'
(Environment.reference_derivative), the compiled twin writes them in fl_thermal.c /
fl_thruster.c and the C integrator sees the longer state.

Closed forms: the lag's step response kappa(t) = kappa_qs (1 - exp(-t/tau)) (eq. H4 with a
constant kappa_qs: the Sun switched on at t = 0 on a craft fixed in N); the quasi-static limit
(the lag error ~ tau d kappa_qs / dt, first order in tau); delta-v of a pulse F over T,
|dv| = F T / M along C_NB d (eq. T2), and along-track in a circular orbit,
dv_N = F / (M n) (cos n t1 - cos n t0, sin n t1 - sin n t0, 0).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config.model import CentralBody, Member, Modes, Options, OrbitSpec, Spacecraft, Wheel
from flexfmu.dynamics import eom, invariants, outputs
from flexfmu.dynamics.structure import build
from flexfmu.loads import registry
from flexfmu.loads.srp import SolarPressure
from flexfmu.loads.thermal import ThermalBending
from flexfmu.loads.thruster import Thruster
from flexfmu.simulate import simulate

from envload_cases import ORBIT, U, aligned_state, built, n_of_b, spacecraft

needs_core = pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
KAPPA, TAU = 1.0e-4, 40.0


def _beam(modes=Modes(y=1, z=1)) -> Member:
    return Member("B1", "Bc", "beam", 10.0, U(2.0), position=(0.5, 0.0, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
                  EI_y=U(1.0e4), EI_z=U(1.5e4), modes=modes)


def _free(members=(), environment=(), actuators=(), hub_mass=50.0, inertia=(100.0, 200.0, 300.0)) -> Spacecraft:
    """The envload craft in free flight (orbit "none": O is N at t = 0, so a direction (a, b, c) in B at
    q = 1 is (b, c, a) in N, as in orbit at t = 0)."""
    return Spacecraft("auxfree", CentralBody(hub_mass, (*inertia, 0.0, 0.0, 0.0)), tuple(members),
                      orbit=OrbitSpec(type="free"), options=Options(gravity=False, stiffening=False),
                      environment=tuple(environment), actuators=tuple(actuators))


# ------------------------------------------------------------------ layout and outputs
def test_models_without_aux_loads_keep_their_state_and_outputs():
    thr = Thruster(thrust=1.0, direction=(0.0, 0.0, 1.0))
    th = ThermalBending(member="B1", curvature=KAPPA)
    model, _ = built(spacecraft([_beam()], [th], [thr]))
    lay = model.layout
    assert lay.n_aux == 0 and lay.size == 7 + 2 * lay.n + lay.n_wheels
    assert lay.aux == slice(lay.size, lay.size)
    assert outputs.output_names(model) == [s.name for g in outputs.CORE_GROUPS if g.name != "aux"
                                           for s in g.specs(model)]
    if native.available():
        assert native.Core(model).size == lay.size


def test_aux_states_are_last_after_the_wheels_and_named():
    th = ThermalBending(member="B1", curvature=KAPPA, lag=TAU, name="boom")
    thr = Thruster(thrust=1.0, direction=(0.0, 0.0, 1.0), delta_v=True)
    sc = spacecraft([_beam()], [th], [thr])
    import dataclasses

    sc = dataclasses.replace(sc, wheels=(Wheel("W", (0.0, 0.0, 1.0), 0.1, 5.0),))
    model = build(sc)
    lay = model.layout
    assert lay.size == 7 + 2 * lay.n + 1 + 6
    assert lay.wheels == slice(7 + 2 * lay.n, 8 + 2 * lay.n)
    assert [a.name for a in lay.aux_states] == ["boom.kappa_x", "boom.kappa_y", "boom.kappa_z",
                                                "thruster1.dv_x", "thruster1.dv_y", "thruster1.dv_z"]
    assert [a.unit for a in lay.aux_states] == ["1/m"] * 3 + ["m/s"] * 3
    assert lay.aux_slice("thruster1") == slice(lay.size - 3, lay.size)
    with pytest.raises(KeyError, match="no auxiliary states"):
        lay.aux_slice("W")
    specs = outputs.output_specs(model)
    assert [(s.name, s.unit) for s in specs[-6:]] == [(a.name, a.unit) for a in lay.aux_states]
    from flexfmu.propagate import absolute_tolerances

    # each state's absolute tolerance is atol x its declared size: kappa0 [1/m], 1 mm/s
    np.testing.assert_array_equal(absolute_tolerances(model, 1e-10)[lay.aux], 1e-10 * np.array([KAPPA] * 3 + [1e-3] * 3))
    x = np.zeros(lay.size)
    x[0], x[lay.aux] = 1.0, np.arange(1.0, 7.0)
    y = outputs.evaluate_state_outputs(model, 0.0, x, 0.0)
    assert list(y[-6:]) == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


# ------------------------------------------------------------------ C against the reference
def _flexible(env_extra=(), act_extra=()):
    hub = CentralBody(400.0, (300.0, 250.0, 200.0, 12.0, -8.0, 5.0), cm=(0.1, -0.05, 0.08))
    b1 = Member("B1", "Bc", "beam", 8.0, U(2.0), position=(0.5, 0.2, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
                EI_y=U(2000.0), EI_z=U(3500.0), modes=Modes(y=2, z=1), damping_ratio=0.01)
    sun = (0.3, 0.9, -0.2)
    env = (ThermalBending(member="B1", curvature=3e-4, sun=sun, lag=25.0),
           SolarPressure(member="Bc", area=2.0, normal=(1.0, 1.0, 0.0), position=(0.3, 0.0, -0.5), sun=sun),
           *env_extra)
    act = (Thruster(thrust=0.7, member="B1", position=(5.0, 0.1, 0.0), direction=(0.0, 1.0, 1.0), delta_v=True),
           Thruster(thrust=0.2, position=(0.0, 1.0, 0.5), direction=(1.0, 0.0, 0.0), throttle=0.5),
           Thruster(thrust=0.3, position=(0.2, -1.0, 0.5), direction=(1.0, -2.0, 0.5), throttle=0.8, delta_v=True),
           *act_extra)
    return Spacecraft("auxmatch", hub, (b1,), orbit=OrbitSpec(a=7.2e6, eccentricity=0.05, true_anomaly=0.4),
                      options=Options(stiffening=True, gravity=True, quadrature=8), environment=env, actuators=act,
                      wheels=(Wheel("W", (0.0, 0.6, 0.8), 0.05, 30.0),))


@needs_core
def test_native_derivative_and_outputs_match_the_reference_with_aux_states():
    from flexfmu.loads.native import NativeLoads

    model = build(_flexible())
    orbit = model.spacecraft.orbit.to_orbit()
    env = registry.resolve(model)
    lay = model.layout
    assert lay.n_aux == 9
    core = native.Core(model)
    loads = NativeLoads(env, orbit)
    rng = np.random.default_rng(11)
    for t in (0.0, 700.0, 2345.6):
        x = rng.normal(size=lay.size) * 0.01
        x[0:4] = rng.normal(size=4)
        x[lay.aux] = rng.normal(size=lay.n_aux) * np.array([3e-4] * 3 + [1e-3] * 6)
        u = env.inputs_at(t)
        loads.set_inputs(u)
        xd_c, _ = loads.evaluate(core, t, x, orbit)
        xd_p = env.reference_derivative(t, x, orbit, u)
        main = slice(0, lay.aux.start)
        np.testing.assert_allclose(xd_c[main], xd_p[main], rtol=0, atol=1e-12 * np.abs(xd_p[main]).max())
        aux = xd_p[lay.aux]
        np.testing.assert_allclose(xd_c[lay.aux], aux, rtol=0, atol=1e-12 * np.abs(aux).max())
        # the states matter: the lag's derivative is (kappa_qs - kappa) / tau, a thruster's dv' is |F| / M
        assert np.abs(aux[0:3]).max() > 1e-7
        assert np.linalg.norm(aux[3:6]) == pytest.approx(0.7 / model.mass, rel=1e-12)
        assert np.linalg.norm(aux[6:9]) == pytest.approx(0.3 * 0.8 / model.mass, rel=1e-12)
        y = core.outputs(t, x, eom.Inputs.zero(model), 0.0, 0.0)
        assert list(y[-lay.n_aux:]) == list(x[lay.aux])


@needs_core
def test_loads_of_another_layout_are_refused():
    from flexfmu.loads.native import NativeLoads

    with_aux = build(_flexible())
    plain = build(spacecraft([_beam()], [ThermalBending(member="B1", curvature=KAPPA)]))
    loads = NativeLoads(registry.resolve(with_aux), with_aux.spacecraft.orbit.to_orbit())
    with pytest.raises(ValueError, match="auxiliary states"):
        loads.attach(native.Core(plain))


@needs_core
def test_propagator_refuses_loads_with_other_states():
    """fp_set_loads: the loads of a model with 9 auxiliary states on a propagator of a model with a
    different state (a test of the C check: NativeLoads.attach checks a Core)."""
    from flexfmu.loads.native import NativeLoads
    from flexfmu.propagate import Propagator

    with_aux = build(_flexible())
    other = build(_flexible(act_extra=(Thruster(thrust=0.1, direction=(0.0, 0.0, 1.0), delta_v=True),)))
    assert other.layout.n_aux == 12 and other.layout.n == with_aux.layout.n
    prop = Propagator(other)
    with pytest.raises(ValueError, match="the loads have 9 auxiliary states, the model's state 12"):
        prop.set_loads(NativeLoads(registry.resolve(with_aux), with_aux.spacecraft.orbit.to_orbit()))


@needs_core
@pytest.mark.parametrize("row_states,fragment", [(2, "has 2 states, its kind 3 or none"),
                                                 (3, "states outside the data")], ids=["count", "range"])
def test_c_loads_data_check_names_bad_states(row_states, fragment):
    """fl_init: a row's states must be 0 or its kind's count, inside the header's n_aux."""
    import ctypes

    from flexfmu.loads import native as lnative

    model = build(_flexible())
    env = registry.resolve(model)
    lib = lnative._lib()
    iv, dv = env.packed(lambda k: lib.fl_kind_index(k.encode()))
    iv = iv.copy()
    row0 = registry.FL_HEADER_INTS                     # the thermal lag's row: 3 states from 0
    assert iv[row0 + 6] == 3 and iv[row0 + 7] == 0
    iv[row0 + 6] = row_states
    if row_states == 3:
        iv[row0 + 7] = model.layout.n_aux - 1          # runs past the aux block
    u = np.array(env.defaults, float)
    rec = lnative._Env()
    err = ctypes.create_string_buffer(512)
    rc = lib.fl_init(ctypes.addressof(rec), iv.ctypes.data, iv.size, dv.ctypes.data, dv.size, u.ctypes.data, err, 512)
    assert rc == 1 and fragment in err.value.decode() and "load 0 (thermal)" in err.value.decode(), err.value


def test_velocity_jump_leaves_the_aux_states_unchanged():
    from flexfmu.config.model import Profile

    dep = Member("D", "Bc", "plate", 5.0, U(1.0), position=(0.8, -0.5, 0.3), axis=(0, -1, 0), normal=(0, 0, 1),
                 width=1.0, EI_z=U(3000.0), modes=Modes(z=1), rigid_below=2.0,
                 deploy=Profile(from_length=2.0, to_length=5.0, duration=100.0, start=0.0))
    model = build(spacecraft([dep], (), [Thruster(thrust=1.0, direction=(0.0, 0.0, 1.0), delta_v=True)]))
    lay = model.layout
    x = aligned_state(model)
    x[lay.aux] = (1e-3, -2e-3, 3e-3)
    x[lay.p] = 0.01
    lens = eom.lengths_at(model, 1.0)
    assert lens[1][0] == pytest.approx(0.03)
    before = (lens[0], np.zeros(1), np.zeros(1))
    y = invariants.velocity_jump(model, 1.0, x, before, lens)
    assert np.abs(y[:lay.aux.start] - x[:lay.aux.start]).max() > 1e-6     # the jump happened
    assert list(y[lay.aux]) == list(x[lay.aux])
    if native.available():
        yc = native.Core(model).velocity_jump(1.0, x, before, lens)
        np.testing.assert_allclose(yc[:lay.aux.start], y[:lay.aux.start], rtol=0, atol=1e-12)
        assert list(yc[lay.aux]) == list(x[lay.aux])


# ------------------------------------------------------------------ thermal lag
def _thermal_free(lag, **kw):
    """The beam on a 1e9 kg hub in free flight (it stays fixed in N), the Sun along -y_B."""
    spec = ThermalBending(member="B1", curvature=KAPPA, sun=n_of_b((0.0, -1.0, 0.0)), eclipse=False, lag=lag, **kw)
    return build(_free([_beam()], [spec], hub_mass=1e9, inertia=(1e12, 1e12, 1e12)))


@needs_core
def test_lag_step_response_is_one_minus_exp():
    model = _thermal_free(TAU, initial_curvature=(0.0, 0.0, 0.0))    # dark before t = 0: the Sun comes on at 0
    r = simulate(model, model.spacecraft.orbit.to_orbit(), 200.0, output_interval=5.0, rtol=1e-12, engine="c")
    assert r.status == 0, r.message
    exact = KAPPA * (1.0 - np.exp(-r.t / TAU))           # kappa_vec = -kappa0 s_perp = +kappa0 y_B
    np.testing.assert_allclose(r.column("thermal1.kappa_y"), exact, rtol=0, atol=1e-9 * KAPPA)
    for a in "xz":
        assert np.abs(r.column(f"thermal1.kappa_{a}")).max() < 1e-9 * KAPPA
    assert r.column("thermal1.kappa_y")[-1] > 0.99 * KAPPA     # and it did rise


@needs_core
def test_lag_after_eclipse_exit_follows_the_turning_sun():
    """In a circular orbit from mid-eclipse (nu0 = pi, the Sun along x_N), B tracking O, the boom
    along the orbit normal x_B: in the shadow kappa = kappa_qs = 0; after the exit at
    t_e = asin(R_shadow / R) / n the quasi-static curvature turns in B, kappa_y + i kappa_z =
    -kappa0 exp(-i theta(t)), and eq. (H4) from kappa(t_e) = 0 gives
    kappa = -kappa0 / (1 - i n tau) [exp(-i theta) - exp(-i theta_e) exp(-(t - t_e) / tau)]."""
    from flexfmu.orbit import R_EARTH

    spec = ThermalBending(member="B1", curvature=KAPPA, sun=(1.0, 0.0, 0.0), lag=TAU)
    sc = Spacecraft("auxecl", CentralBody(1e9, (1e12, 1e12, 1e12, 0.0, 0.0, 0.0)), (_beam(),),
                    orbit=OrbitSpec(period=5400.0, true_anomaly=math.pi), options=Options(gravity=False),
                    environment=(spec,))
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    n = orbit.n
    t_e = math.asin(R_EARTH / orbit.a) / n
    x0 = aligned_state(model)
    from flexfmu.propagate import initial_state

    np.testing.assert_array_equal(initial_state(model, orbit)[model.layout.aux], 0.0)     # dark at the start
    x0[model.layout.aux] = 0.0
    r = simulate(model, orbit, t_e + 200.0, output_interval=20.0, rtol=1e-12, engine="c", x0=x0)
    assert r.status == 0, r.message
    k = r.column("thermal1.kappa_y") + 1j * r.column("thermal1.kappa_z")
    theta = math.pi + n * r.t
    lit = r.t > t_e
    exact = np.where(lit, -KAPPA / (1.0 - 1j * n * TAU) * (np.exp(-1j * theta) - np.exp(-1j * (math.pi + n * t_e))
                                                            * np.exp(-(r.t - t_e) / TAU)), 0.0)
    assert lit.sum() >= 10 and (~lit).sum() >= 50
    np.testing.assert_allclose(k.real, exact.real, rtol=0, atol=1e-9 * KAPPA)
    np.testing.assert_allclose(k.imag, exact.imag, rtol=0, atol=1e-9 * KAPPA)
    assert np.abs(k[-1]) > 0.9 * KAPPA
    assert np.abs(r.column("thermal1.kappa_x")).max() < 1e-9 * KAPPA


def test_lag_starts_at_the_quasi_static_curvature_and_forces_match_it():
    model = _thermal_free(TAU)
    qs = _thermal_free(None)
    orbit = model.spacecraft.orbit.to_orbit()
    from flexfmu.propagate import initial_state

    x = initial_state(model, orbit)
    np.testing.assert_array_equal(x[model.layout.aux], [0.0, KAPPA, 0.0])
    env, env_qs = registry.resolve(model), registry.resolve(qs)
    rng = np.random.default_rng(3)
    for _ in range(3):
        x = rng.normal(size=model.layout.size) * 0.01
        x[0:4] = rng.normal(size=4)
        x_qs = x[:qs.layout.size]
        kqs = registry.resolve(qs).loads[0]
        from flexfmu.loads import envbase, thermal

        ctx = envbase.context(qs, 0.0, x_qs, orbit)
        x[model.layout.aux] = thermal.curvature_B(kqs, ctx, env_qs.inputs_at(0.0))
        _, Q = env.generalized_force(0.0, x, orbit)
        _, Q_qs = env_qs.generalized_force(0.0, x_qs, orbit)
        np.testing.assert_allclose(Q, Q_qs, rtol=1e-15, atol=0)
        assert np.abs(env.aux_derivative(0.0, x, orbit)).max() == 0.0       # on the quasi-static curve
        x[model.layout.aux] *= 0.5
        assert np.abs(env.aux_derivative(0.0, x, orbit)).max() > 0.0


@needs_core
def test_lag_to_zero_converges_to_the_quasi_static_response():
    """In orbit with B tracking O the Sun turns in B at the orbit rate n: once settled the lagged
    curvature trails the quasi-static one by the angle n tau (eq. H4: kappa = kappa_qs rotated back by
    atan(n tau), shrunk by cos), so the (damped) tips differ from the quasi-static run's by n tau of
    their size: first order in tau, gone as tau -> 0."""
    n = ORBIT.to_orbit().n

    def tip(lag):
        spec = ThermalBending(member="B1", curvature=KAPPA, sun=n_of_b((0.0, -1.0, 0.0)), eclipse=False, lag=lag)
        beam = _beam()
        import dataclasses

        model, orbit = built(spacecraft([dataclasses.replace(beam, damping_ratio=0.05)], [spec]))
        r = simulate(model, orbit, 300.0, output_interval=10.0, rtol=1e-11, engine="c")
        assert r.status == 0, r.message
        return np.concatenate([r.column("B1.tip_y"), r.column("B1.tip_z")])

    base = tip(None)
    size = np.abs(base).max()
    assert size > 1e-3
    d = {lag: np.abs(tip(lag) - base).max() for lag in (1.0, 0.1)}
    for lag, dl in d.items():
        assert dl / size == pytest.approx(n * lag, rel=0.02)
    assert d[1.0] / d[0.1] == pytest.approx(10.0, rel=1e-2)


# ------------------------------------------------------------------ thruster delta-v
F, T0, T1 = 2.0, 5.0, 25.0


@needs_core
def test_pulse_delta_v_in_free_flight():
    d_B = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    thr = Thruster(thrust=F, direction=tuple(d_B), on=((T0, T1),), delta_v=True)   # at O_c = the CM
    model = build(_free(actuators=[thr]))
    r = simulate(model, model.spacecraft.orbit.to_orbit(), 40.0, output_interval=1.0, rtol=1e-12, engine="c")
    assert r.status == 0, r.message
    dv = np.array([r.column(f"thruster1.dv_{a}") for a in "xyz"]).T
    expected = F * (T1 - T0) / model.mass
    assert np.linalg.norm(dv[-1]) == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(dv[-1] / np.linalg.norm(dv[-1]), n_of_b(d_B), rtol=0, atol=1e-12)
    before, during = r.t <= T0, (r.t > T0) & (r.t < T1)
    assert np.abs(dv[before]).max() == 0.0
    np.testing.assert_allclose(np.linalg.norm(dv[during], axis=1), F * (r.t[during] - T0) / model.mass,
                               rtol=1e-12, atol=0)
    np.testing.assert_allclose(dv[r.t >= T1], np.tile(dv[-1], ((r.t >= T1).sum(), 1)), rtol=0, atol=1e-15 * expected)


@needs_core
def test_pulse_delta_v_in_orbit():
    """B tracks O (q = 1, omega = n x_B, no torque): a thrust along the orbit normal x_B = z_N keeps its
    inertial direction; one along track z_B turns with the orbit."""
    n = ORBIT.to_orbit().n
    for d_B, closed in [((1.0, 0.0, 0.0), lambda M: F * (T1 - T0) / M * np.array([0.0, 0.0, 1.0])),
                        ((0.0, 0.0, 1.0), lambda M: F / (M * n) * np.array([math.cos(n * T1) - math.cos(n * T0),
                                                                            math.sin(n * T1) - math.sin(n * T0),
                                                                            0.0]))]:
        thr = Thruster(thrust=F, direction=d_B, on=((T0, T1),), delta_v=True)
        model, orbit = built(spacecraft(actuators=[thr]))
        x0 = aligned_state(model)
        r = simulate(model, orbit, 30.0, output_interval=5.0, rtol=1e-12, engine="c", x0=x0)
        assert r.status == 0, r.message
        dv = np.array([r.column(f"thruster1.dv_{a}")[-1] for a in "xyz"])
        want = closed(model.mass)
        np.testing.assert_allclose(dv, want, rtol=0, atol=1e-11 * np.linalg.norm(want))
        assert np.linalg.norm(dv) == pytest.approx(F * (T1 - T0) / model.mass, rel=1e-12 if d_B[0] else 1e-4)
