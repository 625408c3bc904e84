"""Named state layout: the slices of the state vector, never index arithmetic.

x = [ q_OB (4) | omega_BN_B (3) | p (n) | p_dot (n) | wheel speeds (n_w) | aux (n_aux) ]

q_OB      attitude of B relative to the orbital frame, unit quaternion, scalar first
omega_BN_B  inertial angular velocity of B, B components [rad/s]
p         generalized elastic/joint coordinates (bending modes as tip deflection [m],
          torsion modes as tip twist [rad], hinge angles [rad], slider travel [m])
wheels    relative spin rate of each wheel about its axis [rad/s]
aux       the auxiliary states of the loads (flexfmu.loads: a boom's lagged thermal curvature
          [1/m], a thruster's accumulated delta-v [m/s]), each declared by its load's module
          (``aux_states``) and named '<load>.<state>'; none for a model without such loads, so
          its state is [q | omega | p | p_dot | wheels] as before
"""
from __future__ import annotations

from dataclasses import dataclass

#: coordinate kinds measured as an angle [rad] (their force is a torque [N m]); every other
#: kind is a length [m] (force [N]).  The one statement of the unit rule.
ANGULAR_KINDS = frozenset({"torsion", "hinge"})


@dataclass(frozen=True)
class Coordinate:
    """One generalized coordinate p_k: its name, member, kind and order r."""

    name: str          # e.g. "B1.z1", "Bc.y1", "P.hinge"
    member: str        # member name or "Bc"
    kind: str          # "bending_y" | "bending_z" | "torsion" | "axial" | "hinge" | "slider"
    order: int = 0     # mode number r (1-based) for shapes, 0 for joints
    symmetric: bool = True  # central free-free beam: symmetric or antisymmetric about O_c

    @property
    def angular(self) -> bool:
        """True for an angle coordinate (torsion twist, hinge angle), False for a length."""
        return self.kind in ANGULAR_KINDS

    @property
    def unit(self) -> str:
        """Unit of the coordinate: "rad" or "m"."""
        return "rad" if self.angular else "m"

    @property
    def rate_unit(self) -> str:
        """Unit of its rate: "rad/s" or "m/s"."""
        return f"{self.unit}/s"

    @property
    def force_unit(self) -> str:
        """Unit of its generalized force: "N.m" (torque) or "N"."""
        return "N.m" if self.angular else "N"


@dataclass(frozen=True)
class AuxState:
    """One auxiliary state of a load: ``name`` '<load>.<state>', ``unit``, ``description``,
    ``scale`` its physical size in ``unit`` (its absolute tolerance is atol x scale, atol the
    integrator's attitude tolerance [rad]) and ``load`` the name of the load that owns it."""

    name: str
    unit: str
    description: str
    scale: float
    load: str

    def __post_init__(self):
        if not (isinstance(self.scale, float) and self.scale > 0.0 and self.scale < float("inf")):
            raise ValueError(f"auxiliary state {self.name!r}: scale must be a finite float > 0, got {self.scale!r}")


@dataclass(frozen=True)
class StateLayout:
    """Slices of the state vector for ``n`` coordinates, ``n_wheels`` wheels and the loads'
    auxiliary states ``aux``."""

    coordinates: tuple[Coordinate, ...]
    wheel_names: tuple[str, ...] = ()
    aux_states: tuple[AuxState, ...] = ()

    @property
    def n(self) -> int:
        return len(self.coordinates)

    @property
    def n_wheels(self) -> int:
        return len(self.wheel_names)

    @property
    def n_aux(self) -> int:
        return len(self.aux_states)

    @property
    def size(self) -> int:
        return 7 + 2 * self.n + self.n_wheels + self.n_aux

    @property
    def quaternion(self) -> slice:
        return slice(0, 4)

    @property
    def omega(self) -> slice:
        return slice(4, 7)

    @property
    def p(self) -> slice:
        return slice(7, 7 + self.n)

    @property
    def p_dot(self) -> slice:
        return slice(7 + self.n, 7 + 2 * self.n)

    @property
    def wheels(self) -> slice:
        return slice(7 + 2 * self.n, 7 + 2 * self.n + self.n_wheels)

    @property
    def aux(self) -> slice:
        """The loads' auxiliary states, at the end of the state vector."""
        return slice(7 + 2 * self.n + self.n_wheels, self.size)

    def aux_slice(self, load: str) -> slice:
        """The auxiliary states of load ``load`` (consecutive, in its module's order), within x."""
        ks = [k for k, a in enumerate(self.aux_states) if a.load == load]
        if not ks:
            raise KeyError(f"load {load!r} has no auxiliary states; loads with states: "
                           f"{sorted({a.load for a in self.aux_states})}")
        start = self.aux.start
        return slice(start + ks[0], start + ks[-1] + 1)

    def index(self, name: str) -> int:
        """Position of coordinate ``name`` within p."""
        for k, c in enumerate(self.coordinates):
            if c.name == name:
                return k
        raise KeyError(f"no coordinate named {name!r}; known: {[c.name for c in self.coordinates]}")

    def of_member(self, member: str) -> list[int]:
        return [k for k, c in enumerate(self.coordinates) if c.member == member]

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.coordinates]
