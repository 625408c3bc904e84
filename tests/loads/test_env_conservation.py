"""Every environment and actuator load configured but zero: angular momentum and energy are conserved.

The flexible tree of test_env_native_match (stiffening on, gravity off) carries every kind with a
zero magnitude (pressure, density, dipole, curvature, thrust, rotor inertia).  The inertial angular momentum
about the CM, C_NO(theta) C_OB(q) H_B, and the energy T + U_el stay constant to the
integration tolerance; with one load switched on (a small thruster) they do not (the control).
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config.model import Options
from flexfmu.dynamics.attitude import quat_to_dcm
from flexfmu.dynamics.structure import build
from flexfmu.loads.cmg import ControlMomentGyro
from flexfmu.loads.drag import Drag
from flexfmu.loads.envbase import orbit_frame
from flexfmu.loads.magnetic import MagneticTorque
from flexfmu.loads.srp import SolarPressure
from flexfmu.loads.thermal import ThermalBending
from flexfmu.loads.thruster import Thruster
from flexfmu.simulate import simulate

from test_env_native_match import ORBIT, _tree

pytestmark = pytest.mark.skipif(not native.available(), reason="the compiled core is not available")


def _zero_loads(thrust: float = 0.0):
    sun = (0.3, 0.9, -0.2)
    env = (SolarPressure(member="P", pressure=0.0, sun=sun), SolarPressure(member="Bc", area=2.0, pressure=0.0),
           Drag(member="B1", area=3.0, density=0.0, scale_height=60e3),
           MagneticTorque(dipole=(0.0, 0.0, 0.0)), ThermalBending(member="B1", curvature=0.0, sun=sun))
    act = (Thruster(thrust=thrust, member="B1", position=(5.0, 0.1, 0.0), direction=(0.0, 1.0, 1.0)),
           ControlMomentGyro(rotor_inertia=0.0, speed=500.0, rate=0.1))
    return env, act


def _run(thrust: float):
    import dataclasses

    sc = _tree(*_zero_loads(thrust))
    undamped = tuple(dataclasses.replace(m, damping_ratio=0.0, joint=dataclasses.replace(m.joint, damping=0.0))
                     for m in sc.members)                                   # T + U_el then constant
    sc = dataclasses.replace(sc, members=undamped, options=Options(stiffening=True, gravity=False, quadrature=8))
    model = build(sc)
    orbit = ORBIT.to_orbit()
    x0 = np.zeros(model.layout.size)
    x0[0:4] = [1.0, 0.0, 0.0, 0.0]
    x0[4:7] = [0.02, -0.01, 0.03]
    n = model.layout.n
    x0[7:7 + n] = 0.02 * np.linspace(-1.0, 1.0, n)
    x0[7 + n:7 + 2 * n] = 0.01 * np.linspace(1.0, -0.5, n)
    r = simulate(model, orbit, 60.0, output_interval=2.0, engine="c", x0=x0, rtol=1e-11, atol=1e-14)
    assert r.status == 0, r.message
    H_B = np.column_stack([r.column(f"H_{a}") for a in "xyz"])
    q = np.column_stack([r.column(f"q{i}") for i in range(4)])
    theta = np.array([orbit.state_scalar(float(t))[0] for t in r.t])
    H_N = np.array([orbit_frame(th) @ quat_to_dcm(qi) @ h for th, qi, h in zip(theta, q, H_B)])
    E = r.column("kinetic_energy") + r.column("elastic_energy")
    return H_N, E


def test_zero_loads_conserve_momentum_and_energy():
    H_N, E = _run(0.0)
    assert np.abs(H_N - H_N[0]).max() < 1e-9 * np.linalg.norm(H_N[0])
    assert np.abs(E - E[0]).max() < 1e-9 * abs(E[0])


def test_control_a_firing_thruster_breaks_both():
    H_N, E = _run(0.05)
    assert np.abs(H_N - H_N[0]).max() > 1e-4 * np.linalg.norm(H_N[0])
    assert np.abs(E - E[0]).max() > 1e-6 * abs(E[0])
