"""Named state layout: the slices of the state vector, never index arithmetic.

x = [ q_OB (4) | omega_BN_B (3) | p (n) | p_dot (n) | wheel speeds (n_w) ]

q_OB      attitude of B relative to the orbital frame, unit quaternion, scalar first
omega_BN_B  inertial angular velocity of B, B components [rad/s]
p         generalized elastic/joint coordinates (bending modes as tip deflection [m],
          torsion modes as tip twist [rad], hinge angles [rad], slider travel [m])
wheels    relative spin rate of each wheel about its axis [rad/s]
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
class StateLayout:
    """Slices of the state vector for ``n`` coordinates and ``n_wheels`` wheels."""

    coordinates: tuple[Coordinate, ...]
    wheel_names: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        return len(self.coordinates)

    @property
    def n_wheels(self) -> int:
        return len(self.wheel_names)

    @property
    def size(self) -> int:
        return 7 + 2 * self.n + self.n_wheels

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
        return slice(7 + 2 * self.n, self.size)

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
