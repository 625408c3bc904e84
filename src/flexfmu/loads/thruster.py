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

from dataclasses import dataclass

import numpy as np

from ..problems import Collector
from .envbase import Accumulator, Context, Facets, PointRequest, Probes, Resolved, check_member, number, unit, vec3

KIND = "thruster"
PAR = ()
INPUTS = ("throttle",)
INPUT_META = {"throttle": ("1", "throttle u: the force is thrust x u along the thruster's direction (eq. T1)")}
# the thrust rides in the area slot of the thruster's one facet (see resolve)
FMU_PARAMETERS = (("thrust", ("facet", 6), "N", "thrust T at full throttle", "nonneg"),)


@dataclass(frozen=True)
class Thruster:
    """``thrust`` [N] at ``position`` [m] of ``member`` (its frame; default ``Bc``) along
    ``direction`` (member frame), ``throttle`` in [0, 1] while on, schedule ``on`` (pairs
    [t0, t1] [s], increasing, not overlapping; empty: always on).  ``name``: its input's
    prefix (default thruster<i>).  ``delta_v``: keep the accumulated velocity change (eq. T2)."""

    thrust: float = 0.0
    name: str = ""
    member: str = "Bc"
    position: tuple = (0.0, 0.0, 0.0)
    direction: tuple = (1.0, 0.0, 0.0)
    throttle: float = 1.0
    on: tuple = ()
    delta_v: bool = False

    def __post_init__(self):
        c = Collector()
        number(c, "thrust", self.thrust, 0.0, unit_text=" N")
        vec3(c, "position", self.position)
        vec3(c, "direction", self.direction, nonzero=True)
        number(c, "throttle", self.throttle, 0.0, high=1.0)
        c.check(isinstance(self.name, str), "name", f"must be a string, got {self.name!r}")
        c.check(isinstance(self.delta_v, bool), "delta_v", f"must be true or false, got {self.delta_v!r}")
        self._check_schedule(c)
        c.raise_if_any()
        object.__setattr__(self, "on", tuple((float(a), float(b)) for a, b in self.on))

    def _check_schedule(self, c: Collector) -> None:
        from .envbase import finite

        if not isinstance(self.on, (tuple, list)):
            c.add("on", f"must be a list of [start, end] pairs [s], got {self.on!r}")
            return
        last = -np.inf
        for i, w in enumerate(self.on):
            if not (isinstance(w, (tuple, list)) and len(w) == 2 and all(finite(v) for v in w)):
                c.add(f"on[{i}]", f"must be a pair [start, end] of finite times [s], got {w!r}")
                return
            a, b = float(w[0]), float(w[1])
            if not (0.0 <= a < b):
                c.add(f"on[{i}]", f"needs 0 <= start < end, got [{a:g}, {b:g}]")
                return
            if a < last:
                c.add(f"on[{i}]", f"starts at {a:g} s, before the previous interval ends ({last:g} s): the "
                      "intervals must be increasing and not overlap")
                return
            last = b

    def problems_in(self, sc, c: Collector) -> None:
        check_member(sc, c, self.member)

    def requests(self, sc):
        return [PointRequest(self.member, tuple(self.position)), PointRequest(self.member, (0.0, 0.0, 0.0)),
                PointRequest(self.member, tuple(unit(self.direction)))]

    def throttle_at(self, t: float) -> float:
        """The scheduled throttle at t [s] (right-continuous at the schedule's times)."""
        if not self.on:
            return float(self.throttle)
        return float(self.throttle) if any(a <= t < b for a, b in self.on) else 0.0

    def breaks(self) -> tuple:
        """The schedule's switching times [s]."""
        return tuple(v for w in self.on for v in w)


def schedule(spec: Thruster, t: float) -> np.ndarray:
    """The input (the throttle) at t [s]."""
    return np.array([spec.throttle_at(t)])


def resolve(spec: Thruster, model, probes: Probes, name: str) -> Resolved:
    rho0, Phi = probes.point(spec.member, spec.position)
    d_B = unit(probes.vector(spec.member, unit(spec.direction)))
    # one facet: the direction rides in the normal slot, the thrust in the area slot
    facets = Facets(rho0[None], Phi[None], np.array([float(spec.thrust)]), d_B[None])
    return Resolved(KIND, name, facets, np.zeros(0), INPUTS, np.array([spec.throttle_at(0.0)]), spec)


#: the size of a delta-v state (its absolute tolerance is atol x this) [m/s]
DV_SCALE = 1e-3


def aux_states(spec: Thruster, name: str) -> tuple:
    """The accumulated delta-v in N (eq. T2): '<name>.dv_x/y/z' [m/s] with ``delta_v``, else none."""
    from ..dynamics.layout import AuxState

    if not spec.delta_v:
        return ()
    return tuple(AuxState(f"{name}.dv_{a}", "m/s", f"thruster {name}: accumulated velocity change of the centre of "
                          f"mass, inertial {a} (eq. T2; not fed back into the Keplerian orbit)", DV_SCALE, name)
                 for a in "xyz")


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
