"""A thruster: a force of fixed direction at a point of a member.

    F_B = T u d_B   at   rho = rho0 + Phi p                                          (T1)

T [N] the thrust, d_B the unit direction (given in the member frame, carried by B: the local
slope of the deformation does not turn it), u the throttle in [0, 1]: ``throttle`` while the
schedule ``on`` ([[t0, t1], ...] [s], on over [t0, t1)) is on, 0 outside it; without ``on``
the thruster is on from t = 0.  The throttle is also the input ``<name>.throttle`` (an FMU
input replaces the schedule).  Through eqs. (L1, L2) the thruster gives the torque
(rho - r_c) x F about the CM and the generalized forces Phi^T F - S^T F / M; the CM keeps its
Keplerian orbit, so the velocity increment T u dt / M is not fed back into the orbit.

With ``delta_v = true`` the thruster keeps the velocity change it has given the CM, in the
inertial frame N (the perifocal frame of flexfmu.orbit; in free flight the inertial frame):

    d(dv_N)/dt = C_NB F_B / M,   dv_N(0) = 0                                         (T2)

M the total mass: three auxiliary states '<name>.dv_x/y/z' [m/s] (flexfmu.dynamics.layout,
x[aux]) and outputs of the same names.  It is the velocity change an orbit propagator would
apply; the orbit itself stays Keplerian.

TOML: ``[[actuators]] kind = "thruster"`` with the keys of :class:`Thruster`.
"""
from __future__ import annotations

import numpy as np

from ..config.environment import DV_SCALE, Thruster  # noqa: F401  (its description, re-exported)
from ..dynamics.layout import AuxState
from .envbase import Accumulator, Context, Facets, Probes, Resolved, unit

KIND = "thruster"
PAR = ()
INPUTS = ("throttle",)
INPUT_META = {"throttle": ("1", "throttle u: the force is thrust x u along the thruster's direction (eq. T1)")}
# the thrust rides in the area slot of the thruster's one facet (see resolve)
FMU_PARAMETERS = (("thrust", ("facet", 6), "N", "thrust T at full throttle", "nonneg"),)


def schedule(spec: Thruster, t: float) -> np.ndarray:
    """The input (the throttle) at t [s]."""
    return np.array([spec.throttle_at(t)])


def resolve(spec: Thruster, model, probes: Probes, name: str) -> Resolved:
    rho0, Phi = probes.point(spec.member, spec.position)
    d_B = unit(probes.vector(spec.member, unit(spec.direction)))
    # one facet: the direction rides in the normal slot, the thrust in the area slot
    facets = Facets(rho0[None], Phi[None], np.array([float(spec.thrust)]), d_B[None])
    return Resolved(KIND, name, facets, np.zeros(0), INPUTS, np.array([spec.throttle_at(0.0)]), spec)




def aux_states(spec: Thruster, name: str) -> tuple:
    """The load's auxiliary states as AuxState declarations: the accumulated delta-v '<name>.dv_x/y/z' [m/s] (eq. T2), from
    the description's ``aux_rows`` (flexfmu.config.environment); none without them."""
    return tuple(AuxState(*row) for row in spec.aux_rows(name))


def aux_initial(res: Resolved, ctx: Context, u: np.ndarray) -> np.ndarray:
    return np.zeros(3)


def aux_derivative(res: Resolved, ctx: Context, u: np.ndarray) -> np.ndarray:
    """d(dv_N)/dt = C_NB F_B / M [m/s^2] (eq. T2)."""
    f = res.facets
    return ctx.C_BN.T @ (f.area[0] * float(u[0]) * f.normal[0]) / ctx.M


def apply(res: Resolved, ctx: Context, u: np.ndarray, acc: Accumulator) -> None:
    """Add eq. (T1) with throttle ``u[0]``."""
    f = res.facets
    acc.force(f.positions(ctx.p)[0], f.Phi[0], f.area[0] * float(u[0]) * f.normal[0])
