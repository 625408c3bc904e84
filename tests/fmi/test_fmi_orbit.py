"""The orbit FMU alone, and coupled to the spacecraft FMU in a fixed-step loop."""
from __future__ import annotations

import numpy as np
from fmi_helpers import Runner

from flexfmu.config import load_spacecraft
from flexfmu.dynamics.structure import build
from flexfmu.orbit import KeplerOrbit
from flexfmu.simulate import simulate

ORBIT_OUT = ["theta", "theta_dot", "theta_ddot", "R", "mu_over_R3", "r_x", "r_y", "r_z", "v_x", "v_y", "v_z"]


def test_orbit_fmu_outputs_are_the_kepler_orbit(fmus):
    orbit = KeplerOrbit.from_period(6000.0, e=0.1, nu0=0.3)
    r = Runner(fmus["orbit"])
    try:
        r.init(period=6000.0, eccentricity=0.1, true_anomaly0=0.3)
        for k in range(12):
            y = r.get(*ORBIT_OUT)
            st = orbit.state_scalar(r.t)
            pos, vel = orbit.position_velocity(np.array(r.t))
            np.testing.assert_allclose(y[:5], st, rtol=1e-13)
            np.testing.assert_allclose(y[5:8], pos, rtol=1e-12, atol=1e-6)
            np.testing.assert_allclose(y[8:], vel, rtol=1e-12, atol=1e-9)
            r.step(500.0 if k % 2 else 250.0)
    finally:
        r.close()


def test_orbit_semi_major_axis_takes_precedence(fmus):
    r = Runner(fmus["orbit"])
    try:
        r.init(semi_major_axis=7.0e6)
        assert abs(r.get("R")[0] - 7.0e6) < 1e-6
    finally:
        r.close()


def test_spacecraft_and_orbit_fmus_coupled_on_an_eccentric_orbit(fmus):
    """Jacobi loop, step h = 1 s, e = 0.05, SFU deploying, 300 s: the orbit FMU's theta_dot and mu/R^3
    (held over each step) drive the spacecraft FMU; compare with flexfmu.simulate on the same orbit.
    The zero-order hold of the orbit inputs gives an O(h) error: measured max |pitch error| 4.4e-6 rad
    = 1.6e-4 of the 0.027 rad excursion for h = 1 s, 2.2e-6 rad for h = 0.5 s; tolerance 1e-3."""
    e, T, h, period = 0.05, 300.0, 1.0, 6000.0        # perigee 402 km above the Earth
    sc_ov = {"orbit.period": period, "orbit.eccentricity": e, "pitch": 0.01}
    orb, sc = Runner(fmus["orbit"], "orbit"), Runner(fmus["sfu"], "sfu")
    names = ["pitch", "B1.tip"]
    try:
        orb.init(period=period, eccentricity=e)
        sc.fmu.setupExperiment(startTime=0.0)
        sc.fmu.enterInitializationMode()
        sc.set(pitch0=0.01, **dict(zip(["theta_dot", "mu_over_R3"], orb.get("theta_dot", "mu_over_R3"))))
        sc.fmu.exitInitializationMode()
        ys = [sc.get(*names)]
        for _ in range(int(T / h)):
            sc.set(**dict(zip(["theta_dot", "mu_over_R3"], orb.get("theta_dot", "mu_over_R3"))))
            sc.step(h)
            orb.step(h)
            ys.append(sc.get(*names))
    finally:
        orb.close()
        sc.close()
    ys = np.array(ys)
    s = load_spacecraft("sfu", overrides=sc_ov)
    ref = simulate(build(s), s.orbit.to_orbit(), T, output_interval=h)
    pitch_ref = ref.column("pitch")
    err = np.max(np.abs(ys[:, 0] - pitch_ref))
    excursion = np.ptp(pitch_ref)
    assert excursion > 1e-4
    assert err <= 1e-3 * excursion, (err, excursion)
    tip_ref = ref.column("B1.tip")
    assert np.max(np.abs(ys[:, 1] - tip_ref)) <= 1e-3 * np.max(np.abs(tip_ref)) + 1e-9


def test_outputs_in_initialization_mode_follow_the_parameters(fmus):
    """A master propagating outputs to inputs in initialization mode must see the eccentric orbit."""
    orbit = KeplerOrbit.from_period(5400.0, e=0.1)
    o, s = Runner(fmus["orbit"], "o"), Runner(fmus["sfu"], "s")
    try:
        for r in (o, s):
            r.fmu.setupExperiment(startTime=0.0)
            r.fmu.enterInitializationMode()
        o.set(eccentricity=0.1)
        assert o.get("theta_dot")[0] == orbit.state_scalar(0.0)[1]
        s.set(pitch0=0.02, theta_dot=o.get("theta_dot")[0])
        assert s.get("pitch")[0] == 0.02 and abs(s.get("pitch_rate")[0]) < 1e-15
        for r in (o, s):
            r.fmu.exitInitializationMode()
        assert s.get("pitch")[0] == 0.02 and abs(s.get("pitch_rate")[0]) < 1e-15
    finally:
        o.close()
        s.close()
