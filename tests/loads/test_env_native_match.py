"""The compiled loads (native/c/loads/) against their Python references (flexfmu/loads/) to 1e-12.

A flexible tree (stiffening on, gravity on, an eccentric orbit) carries every kind at once; at
random states and times, fc_rhs with the loads equals eom.evaluate with the reference
generalized forces as inputs.  Through simulate, the sampled angular accelerations equal the
reference evaluated at the sampled states (the C loop gives the loads the CM's orbit state at
every time).
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config.model import CentralBody, Joint, Member, Modes, Options, OrbitSpec, Spacecraft
from flexfmu.dynamics import eom
from flexfmu.dynamics.structure import build
from flexfmu.loads import registry
from flexfmu.loads.cmg import ControlMomentGyro
from flexfmu.loads.drag import Drag
from flexfmu.loads.magnetic import MagneticTorque
from flexfmu.loads.srp import SolarPressure
from flexfmu.loads.thermal import ThermalBending
from flexfmu.loads.thruster import Thruster
from flexfmu.simulate import simulate

from envload_cases import U

pytestmark = pytest.mark.skipif(not native.available(), reason="the compiled core is not available")

ORBIT = OrbitSpec(a=7.2e6, eccentricity=0.05, true_anomaly=0.4)     # perigee 462 km up


def _loads(sun=(0.3, 0.9, -0.2)):
    env = (SolarPressure(member="P", specular=0.4, diffuse=0.1, pressure=1e-3, sun=sun, facets=5),
           SolarPressure(member="Bc", area=2.0, normal=(1.0, 1.0, 0.0), position=(0.3, 0.0, -0.5), sun=sun),
           Drag(member="B1", area=3.0, normal=(0.0, 1.0, 0.0), density=1e-9, reference_altitude=500e3,
                scale_height=60e3, facets=4),
           Drag(member="P", density=2e-10, reference_altitude=500e3, scale_height=60e3),
           MagneticTorque(dipole=(2.0, -1.0, 0.5), axis=(0.2, 0.3, -0.9)),
           ThermalBending(member="B1", curvature=3e-4, sun=sun),
           SolarPressure(member="H", pressure=5e-4, sun=sun, facets=3))
    act = (Thruster(thrust=0.7, member="B1", position=(5.0, 0.1, 0.0), direction=(0.0, 1.0, 1.0)),
           Thruster(thrust=0.2, position=(0.0, 1.0, 0.5), direction=(1.0, 0.0, 0.0), throttle=0.5),
           ControlMomentGyro(rotor_inertia=0.02, speed=500.0, gimbal_axis=(0.0, 1.0, 1.0), spin_axis=(1.0, 0.0, 0.0),
                             gimbal_angle=0.2, rate=0.05))
    return env, act


def _tree(env, act) -> Spacecraft:
    hub = CentralBody(400.0, (300.0, 250.0, 200.0, 12.0, -8.0, 5.0), cm=(0.1, -0.05, 0.08))
    b1 = Member("B1", "Bc", "beam", 8.0, U(2.0), position=(0.5, 0.2, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
                EI_y=U(2000.0), EI_z=U(3500.0), modes=Modes(y=2, z=1), damping_ratio=0.01)
    p = Member("P", "Bc", "plate", 6.0, U(4.0), position=(-0.4, 0.0, 0.3), axis=(0, -1, 0), normal=(0, 0, 1),
               width=1.5, EI_z=U(8000.0), GJ=U(400.0), modes=Modes(z=1, torsion=1))
    # a panel on a spring hinge: its facets move with the hinge angle (first order in p)
    h = Member("H", "Bc", "plate", 3.0, U(3.0), position=(0.0, 0.6, -0.4), axis=(0, 0, -1), normal=(1, 0, 0),
               width=1.0, joint=Joint("hinge", axis=(0.0, 1.0, 0.0), stiffness=300.0, damping=1.0))
    return Spacecraft("match", hub, (b1, p, h), orbit=ORBIT,
                      options=Options(stiffening=True, gravity=True, quadrature=8),
                      environment=env, actuators=act)


@pytest.fixture(scope="module")
def tree():
    model = build(_tree(*_loads()))
    return model, ORBIT.to_orbit(), registry.resolve(model)


def _reference(model, orbit, env, t, x, u=None):
    tau, Q = env.generalized_force(t, x, orbit, u)
    _, thd, _, _, n2 = orbit.state_scalar(t)
    xd, _ = eom.derivative(model, t, x, eom.Inputs(tau, Q, np.zeros(0)), thd, n2)
    return xd


def test_every_kind_matches_the_reference(tree):
    from flexfmu.loads.native import NativeLoads

    model, orbit, env = tree
    core = native.Core(model)
    loads = NativeLoads(env, orbit)
    rng = np.random.default_rng(7)
    n = model.layout.n
    for t in (0.0, 700.0, 2345.6):
        x = np.zeros(model.layout.size)
        q = rng.normal(size=4)
        x[0:4] = q / np.linalg.norm(q)
        x[4:7] = rng.normal(size=3) * 0.01
        x[7:7 + n] = rng.normal(size=n) * 0.02
        x[7 + n:7 + 2 * n] = rng.normal(size=n) * 0.01
        u = env.inputs_at(t)
        loads.set_inputs(u)
        xd_c, _ = loads.evaluate(core, t, x, orbit)
        xd_p = _reference(model, orbit, env, t, x, u)
        scale = np.abs(xd_p).max()
        np.testing.assert_allclose(xd_c, xd_p, rtol=0, atol=1e-12 * scale)
        # and the loads matter: without them the derivative differs far beyond that
        xd_0, _ = eom.derivative(model, t, x, eom.Inputs.zero(model), *orbit.state_scalar(t)[1:5:3])
        assert np.abs(xd_0 - xd_p).max() > 1e-6 * scale


def test_each_kind_alone_matches_and_contributes(tree):
    from flexfmu.loads.native import NativeLoads

    env_all, act_all = _loads()
    orbit = ORBIT.to_orbit()
    for env, act in [((e,), ()) for e in env_all] + [((), (a,)) for a in act_all]:
        model = build(_tree(env, act))
        e = registry.resolve(model)
        core = native.Core(model)
        loads = NativeLoads(e, orbit)
        x = np.zeros(model.layout.size)
        x[0:4] = [0.9, 0.1, -0.3, 0.2]
        x[0:4] /= np.linalg.norm(x[0:4])
        x[4:7] = [0.01, -0.02, 0.005]
        x[7:] = np.linspace(-0.01, 0.02, x.size - 7)
        tau, Q = e.generalized_force(100.0, x, orbit)
        assert np.abs(np.concatenate([tau, Q])).max() > 0.0, e.loads[0].kind
        loads.set_inputs(e.inputs_at(100.0))
        xd_c, _ = loads.evaluate(core, 100.0, x, orbit)
        xd_p = _reference(model, orbit, e, 100.0, x)
        np.testing.assert_allclose(xd_c, xd_p, rtol=0, atol=1e-12 * np.abs(xd_p).max(), err_msg=e.loads[0].kind)


def test_simulate_samples_equal_the_reference_at_their_states(tree):
    model, orbit, env = tree
    r = simulate(model, orbit, 600.0, output_interval=150.0, engine="c")
    assert r.status == 0, r.message
    for i, t in enumerate(r.t):
        xd = _reference(model, orbit, env, float(t), r.states[i])
        got = np.array([r.column(f"alpha_{a}")[i] for a in "xyz"])
        np.testing.assert_allclose(got, xd[4:7], rtol=0, atol=1e-12 * max(np.abs(xd[4:7]).max(), 1e-12))


def test_the_python_engine_runs_the_reference_loads_as_the_core_does(tree):
    """Cross-engine: simulate's Python engine (scipy DOP853 on eom with the loads' reference
    modules) and its C engine agree over 20 s on the tree with every kind, the CMG's gimbal
    rate and a throttled thruster included, to what two DOP853 runs at rtol 1e-10 allow."""
    model, orbit, _ = tree
    runs = {e: simulate(model, orbit, 20.0, output_interval=1.0, rtol=1e-10, atol=1e-13, engine=e)
            for e in ("c", "python")}
    assert all(r.success for r in runs.values()), {e: r.message for e, r in runs.items()}
    for name in ("pitch", "roll", "yaw", "B1.y1", "P.t1", "H.hinge", "alpha_x", "H_z"):
        c, p = runs["c"].column(name), runs["python"].column(name)
        assert np.max(np.abs(c)) > 0, name
        assert np.max(np.abs(c - p)) <= 1e-7 * np.max(np.abs(c)), name


def test_the_python_engine_integrates_the_aux_states():
    """Thermal lag and a thruster's delta-v on the Python engine: the same aux states as in C."""
    env, act = _loads()
    env = tuple(ThermalBending(member=e.member, curvature=e.curvature, sun=e.sun, lag=30.0)
                if isinstance(e, ThermalBending) else e for e in env)
    act = (Thruster(thrust=0.7, member="B1", position=(5.0, 0.1, 0.0), direction=(0.0, 1.0, 1.0), delta_v=True),)
    model = build(_tree(env, act))
    assert model.layout.n_aux == 6
    orbit = ORBIT.to_orbit()
    runs = {e: simulate(model, orbit, 10.0, output_interval=1.0, rtol=1e-10, atol=1e-13, engine=e)
            for e in ("c", "python")}
    assert all(r.success for r in runs.values()), {e: r.message for e, r in runs.items()}
    aux = model.layout.aux
    c, p = runs["c"].states[:, aux], runs["python"].states[:, aux]
    assert np.max(np.abs(c[-1] - c[0])) > 0
    assert np.max(np.abs(c - p)) <= 1e-8 * np.max(np.abs(c))
