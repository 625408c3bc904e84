"""Spacecraft of the environment and actuator load tests (tests/loads/).

B_c rigid (I_B principal, CM at O_c), gravity off unless asked, circular orbit of period
5400 s with nu0 = 0.  At t = 0 with q_OB = identity, the perifocal frame N and B are related
by x_B = z_N (orbit normal), y_B = x_N (local vertical: the CM is at R x_N), z_B = y_N (along
track: v_N = v y_N), so a direction (a, b, c) in B is (b, c, a) in N.
"""
from __future__ import annotations

import numpy as np

from flexfmu.config.model import CentralBody, Distribution, Member, Modes, Options, OrbitSpec, Spacecraft
from flexfmu.dynamics.structure import build

U = Distribution.uniform
ORBIT = OrbitSpec(period=5400.0)
I_B = (100.0, 200.0, 300.0)            # kg m^2, principal
HUB_MASS = 50.0


def n_of_b(v_B) -> tuple:
    """A direction given in B at t = 0 (q = 1) in N components."""
    a, b, c = v_B
    return (float(b), float(c), float(a))


def plate_along_y(offset: float = 1.0, length: float = 4.0, width: float = 1.0, mu: float = 2.0, modes=Modes(),
                  EI: float = 2.0e3, damping: float = 0.0) -> Member:
    """A plate from (0, offset, 0) along y_B, normal z_B (its mass in the y-z plane... a line on y_B)."""
    return Member("P", "Bc", "plate", length, U(mu), position=(0.0, offset, 0.0), axis=(0, 1, 0), normal=(0, 0, 1),
                  width=width, modes=modes, EI_z=U(EI) if modes.z else None, damping_ratio=damping)


def spacecraft(members=(), environment=(), actuators=(), gravity: bool = False, hub_mass: float = HUB_MASS,
               inertia=I_B, stiffening: bool = False) -> Spacecraft:
    return Spacecraft("envload", CentralBody(hub_mass, (*inertia, 0.0, 0.0, 0.0)), tuple(members), orbit=ORBIT,
                      options=Options(gravity=gravity, stiffening=stiffening), environment=tuple(environment),
                      actuators=tuple(actuators))


def aligned_state(model, omega=None) -> np.ndarray:
    """q_OB = 1, omega = the orbit rate along x_B (B stays aligned with O) unless given, p = p' = 0."""
    x = np.zeros(model.layout.size)
    x[0] = 1.0
    orbit = ORBIT.to_orbit()
    x[4:7] = (orbit.n, 0.0, 0.0) if omega is None else omega
    return x


def built(sc: Spacecraft):
    return build(sc), sc.orbit.to_orbit()
