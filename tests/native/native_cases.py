"""Models, states and inputs shared by the tests of the compiled core (tests/native)."""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config.model import (CentralBeam, CentralBody, Distribution, Joint, Member, Modes, Options, Profile, Spacecraft,
                                  Wheel)
from flexfmu.dynamics.eom import Inputs
from flexfmu.native import build as native_build

U = Distribution.uniform
TOL = 1e-12


def tree(stiff: bool, gravity: bool, deploy: bool) -> Spacecraft:
    """The configuration matrix of the retired numba-kernel test (tests/test_fast_kernel.py):
    a deploying or fixed plate, a tapered beam with torsion carrying a hinged beam, a central
    free-free beam, two wheels (torque and speed mode), CM offset and products of inertia."""
    prof = Profile(3.0, 9.0, 200.0, 10.0) if deploy else None
    members = (
        Member("B1", "Bc", "plate", 9.0, U(5.0), position=(0.1, 2.0, 0.0), axis=(0, 1, 0), normal=(0, 0, 1),
               width=2.0, EI_z=U(4000.0), modes=Modes(z=2), damping_ratio=0.01, deploy=prof),
        Member("B2", "Bc", "beam", 8.0, Distribution((6.0, 2.0), (0.0, 1.0)), position=(0.0, -2.0, 0.3),
               axis=(0, -1, 0), normal=(1, 0, 0), EI_y=Distribution((9e3, 3e3), (0.0, 1.0)), EI_z=U(5e3),
               GJ=U(2e3), polar_inertia_per_length=U(0.4), modes=Modes(y=2, z=1, torsion=1)),
        Member("B3", "B2", "beam", 3.0, U(2.0), position=(6.0, 0.0, 0.2), axis=(0, 0, 1), normal=(1, 0, 0),
               EI_y=U(800.0), modes=Modes(y=1), joint=Joint("hinge", (0, 1, 0), 50.0, 1.0)),
    )
    beam = None if deploy else CentralBeam(6.0, U(20.0), EI_y=U(1e5), EI_z=U(1e5), modes=Modes(y=2, z=1))
    return Spacecraft("t", CentralBody(800.0, (400.0, 300.0, 350.0, 5.0, 3.0, 2.0), cm=(0.1, 0.0, 0.05), beam=beam),
                      members, wheels=(Wheel("w1", (0, 0, 1), 0.2, 100.0), Wheel("w2", (1, 1, 0), 0.1, 50.0, "speed")),
                      options=Options(stiffening=stiff, gravity=gravity, quadrature=8))


@pytest.fixture(scope="module")
def core_available():
    if not native.available():
        if native_build.find_compiler() is None:
            pytest.skip("no C compiler: the compiled core cannot be built here")
        pytest.fail(f"a C compiler exists but the core is unavailable: {native.unavailable_reason()}")


def random_states(model, rng, count, scale=0.05):
    """States with random attitude (quaternion norm not 1, as an integrator leaves it),
    rates, coordinates and wheel speeds."""
    size = model.layout.size
    xs = []
    for _ in range(count):
        x = rng.standard_normal(size) * scale
        x[0:4] = rng.standard_normal(4)
        x[0:4] *= (1.0 + 1e-3 * rng.standard_normal()) / np.linalg.norm(x[0:4])
        xs.append(x)
    return xs


def random_inputs(model, rng):
    lay = model.layout
    return Inputs(rng.standard_normal(3), rng.standard_normal(lay.n), rng.standard_normal(lay.n_wheels))


def jointed(stiff: bool, gravity: bool) -> Spacecraft:
    """Rigid hub; hinged plate P; slider S carrying a tapered beam T on a hinge; wheels."""
    members = (
        Member("P", "Bc", "plate", 4.0, U(3.0), position=(1.0, 0.5, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
               width=1.5, EI_z=U(900.0), EI_y=U(2e3), modes=Modes(y=1, z=2), damping_ratio=0.02,
               joint=Joint("hinge", (0, 0, 1), 30.0, 0.5, initial=0.1)),
        Member("S", "Bc", "beam", 2.0, U(4.0), position=(-1.0, 0.0, 0.2), axis=(-1, 0, 0), normal=(0, 0, 1),
               EI_y=U(3e3), EI_z=U(3e3), modes=Modes(z=1), joint=Joint("slider", (1, 0, 0), 200.0, 3.0)),
        Member("T", "S", "beam", 3.0, Distribution((5.0, 1.0), (0.0, 1.0)), position=(2.0, 0.0, 0.0),
               axis=(0, 1, 0), normal=(0, 0, 1), EI_y=Distribution((4e3, 1e3), (0.0, 1.0)),
               EI_z=Distribution((5e3, 2e3), (0.0, 1.0)), GJ=U(800.0), polar_inertia_per_length=U(0.2),
               modes=Modes(y=1, z=2, torsion=1), joint=Joint("hinge", (1, 0, 0), 80.0, 1.0)),
    )
    return Spacecraft("j", CentralBody(500.0, (200.0, 180.0, 150.0, 3.0, -2.0, 1.0), cm=(0.05, -0.02, 0.0)),
                      members, wheels=(Wheel("a", (1, 0, 0), 0.3, 20.0), Wheel("b", (0, 1, 1), 0.2, -5.0, "speed"),
                                       Wheel("c", (1, -1, 0.5), 0.1, 3.0)),
                      options=Options(stiffening=stiff, gravity=gravity, quadrature=6))


# stowage points of the deploying members D and F (None: at the root) and the material added to
# their lengths for the channel: "root" is today's model, "offset" puts D's stack 1.45 m from its
# root along an oblique channel (not along its axis) and F's 0.5 m behind its root along its axis
STOWAGE = {"root": (None, None, 0.0), "offset": ((0.4, -0.3, 0.5), (0.0, -0.5, 0.0), 1.5)}


def deployer(profile: Profile, stiff: bool = True, stowage: str = "root") -> Spacecraft:
    """Rigid hub with one deploying plate (2 bending modes) and one fixed-length
    deploying boom (profile disabled), plus a fixed beam; ``stowage`` a key of STOWAGE."""
    s_D, s_F, extra = STOWAGE[stowage]
    members = (
        Member("D", "Bc", "plate", 9.0 + extra, U(2.0), position=(0.0, 1.0, 0.0), axis=(0, 1, 0), normal=(0, 0, 1),
               width=1.0, EI_z=U(2e3), EI_y=U(4e3), modes=Modes(y=1, z=2), damping_ratio=0.01, deploy=profile,
               stowage=s_D),
        Member("F", "Bc", "beam", 6.0 + extra, U(1.0), position=(0.0, -1.0, 0.0), axis=(0, -1, 0),
               normal=(0, 0, 1), EI_z=U(1e3), modes=Modes(z=1),
               deploy=Profile(2.0, 6.0, 100.0, 0.0, enabled=False), stowage=s_F),
        Member("B", "Bc", "beam", 5.0, U(3.0), position=(1.0, 0.0, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
               EI_z=U(5e3), EI_y=U(5e3), modes=Modes(y=1, z=1)),
    )
    return Spacecraft("d", CentralBody(600.0, (300.0, 250.0, 280.0, 2.0, 1.0, -1.5), cm=(0.0, 0.1, 0.0)), members,
                      wheels=(Wheel("w", (0, 0, 1), 0.2, 30.0),),
                      options=Options(stiffening=stiff, gravity=True, quadrature=8))


PROFILES = {
    "deploy-constant": (Profile(3.0, 9.0, 200.0, 10.0), (5.0, 10.0, 10.5, 110.0, 209.9, 210.0, 300.0)),
    "retrieve-constant": (Profile(9.0, 3.0, 200.0, 10.0), (5.0, 10.5, 110.0, 209.9, 300.0)),
    # a = 0.002 m/s^2: cruise 0.0327 m/s, accelerating for 16.3 s
    "deploy-trapezoid": (Profile(3.0, 9.0, 200.0, 10.0, acceleration=0.002), (12.0, 26.0, 110.0, 200.0, 209.0)),
    "retrieve-trapezoid": (Profile(9.0, 3.0, 200.0, 10.0, acceleration=0.002), (12.0, 26.0, 110.0, 200.0, 209.0)),
}
