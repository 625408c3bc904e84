"""Member kinds: what ``type = "..."`` of a ``[[members]]`` entry means (issue 15).

A kind is one declared :class:`MemberKind`: the elastic directions it has (its
coordinates), the cross-section keys of the spacecraft file it accepts, how its mass
spreads across the member (``section``) and along it (``stations``), and any checks of
its own.  :class:`flexfmu.config.model.Member` validates and
:mod:`flexfmu.dynamics.structure` builds coordinates, points and stiffness through
this table only, so a new member type is one :func:`register` call: in this file for a
built-in kind, or from any module (a test, a plug-in) before the spacecraft is loaded.

The physics per elastic direction (shape family, strain energy) is :data:`DIRECTIONS`'s
and the kernels'; a kind chooses among the directions and does not redefine them.
This module sits in ``config`` (not ``dynamics``) because the validation of a Member
needs it and ``config`` imports nothing from ``dynamics``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Mapping, Optional

import numpy as np

from .schema import Collector

if TYPE_CHECKING:                      # annotations only: model.py imports this module
    from .model import Member


@dataclass(frozen=True)
class Direction:
    """An elastic direction of a member: the coordinate kind (``Coordinate.kind``), the
    letter of its coordinate names (``P.y1``), the :class:`~flexfmu.config.model.Modes`
    field counting its shapes, the Member field of its rigidity [N m^2 or N], the order
    of the shape derivative in its strain energy (2 bending, 1 twist and stretch) and the
    column of the member frame (0 x, 1 y, 2 z) it displaces along (bending) or about."""

    kind: str
    tag: str
    modes: str
    stiffness: str
    derivative: int
    axis: int

    @property
    def power(self) -> int:
        """p of the stiffness K = int prop (phi^(d))^2 dxi / l^p over the fraction xi:
        p = 2 d - 1 (3 for bending, 1 for torsion and axial)."""
        return 2 * self.derivative - 1


#: every elastic direction, in state order (a member's coordinates: y, z, torsion, axial)
DIRECTIONS: tuple[Direction, ...] = (
    Direction("bending_y", "y", "y", "EI_y", 2, 1),
    Direction("bending_z", "z", "z", "EI_z", 2, 2),
    Direction("torsion", "t", "torsion", "GJ", 1, 0),
    Direction("axial", "a", "axial", "EA", 1, 0),
)
ALL_DIRECTIONS = tuple(d.kind for d in DIRECTIONS)

#: the cross-section keys of a member; a kind accepts a subset, the others are refused
SECTION_KEYS = ("width", "thickness", "polar_inertia_per_length")

Section = tuple[list, list]


def section_given(m: "Member", key: str) -> bool:
    """Whether the member's file gave the cross-section key ``key`` a value that matters:
    a finite width or thickness > 0 [m], or any polar_inertia_per_length."""
    v = getattr(m, key)
    if key == "polar_inertia_per_length":
        return v is not None
    try:
        return math.isfinite(float(v)) and float(v) > 0
    except (TypeError, ValueError):
        return False


def box_section(m: "Member", width: float, thickness: float) -> Section:
    """Lateral offsets (member frame, x = 0) and weights (summing to 1) of a member's
    cross-section points.  Across a width w and a thickness t [m] the 2-point Gauss rule
    at +-w / (2 sqrt 3), +-t / (2 sqrt 3) integrates the uniform cross-section's second
    moments exactly: sum y^2 = w^2/12, sum z^2 = t^2/12, sum y z = 0 (per kg).  Without
    either, a polar_inertia_per_length J [kg m] spreads the mass mu over 4 points at the
    radius sqrt(J / mu) (J = mu r^2 about the axis); else one point on the axis."""
    w, t = width, thickness
    if w > 0 or t > 0:
        ys = [-w / (2.0 * np.sqrt(3.0)), w / (2.0 * np.sqrt(3.0))] if w > 0 else [0.0]
        zs = [-t / (2.0 * np.sqrt(3.0)), t / (2.0 * np.sqrt(3.0))] if t > 0 else [0.0]
        offs = [np.array([0.0, y, z]) for y in ys for z in zs]
        return offs, [1.0 / len(offs)] * len(offs)
    mu = m.mass_per_length.mean()
    if m.polar_inertia_per_length is not None and mu > 0:
        r = np.sqrt(m.polar_inertia_per_length.mean() / mu)
        offs = [np.array([0.0, r, 0.0]), np.array([0.0, -r, 0.0]), np.array([0.0, 0.0, r]), np.array([0.0, 0.0, -r])]
        return offs, [0.25] * 4
    return [np.zeros(3)], [1.0]


def line_stations(m: "Member", xg: np.ndarray, wg: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Stations of a member whose mass is spread along its length: the Gauss points xg
    (fractions of ``length`` [m]) with masses mu(xg) l wg [kg]."""
    return xg, m.mass_per_length(xg) * length * wg


def _no_checks(c: Collector, m: "Member") -> None:
    """A kind without checks of its own."""


@dataclass(frozen=True)
class MemberKind:
    """One member type.

    ``name`` is the ``type`` of the spacecraft file; ``directions`` the elastic
    directions it may have modes in (kinds of :data:`DIRECTIONS`, none: a rigid kind
    without coordinates of its own); ``section_keys`` the keys of :data:`SECTION_KEYS`
    it accepts (the others are refused with ``refusals[key]``, a text formatted with
    ``value`` and ``type``, or a generic message); ``section(m)`` the cross-section
    points (offsets in the member frame [m], weights summing to 1); ``stations(m, xg,
    wg, length)`` the length fractions and masses [kg] of its points along the member,
    given the Gauss rule (xg, wg) on [0, 1] and the length [m]; ``checks(c, m)`` adds
    its own problems to the Collector ``c``; ``deployable`` whether it may have a
    ``[deploy]`` profile (a deploying member is a uniform line: ``line_stations``)."""

    name: str
    description: str
    directions: tuple[str, ...]
    section_keys: frozenset
    section: Callable[["Member"], Section]
    stations: Callable = line_stations
    checks: Callable[[Collector, "Member"], None] = _no_checks
    refusals: Mapping[str, str] = field(default_factory=dict)
    deployable: bool = True

    def __post_init__(self):
        c = Collector(f"member kind {self.name!r}")
        c.check(isinstance(self.name, str) and self.name.replace("_", "").isalnum(), "name",
                f"must be a non-empty identifier, got {self.name!r}")
        c.check(tuple(d for d in ALL_DIRECTIONS if d in self.directions) == tuple(self.directions), "directions",
                f"must be distinct elastic directions in the order {ALL_DIRECTIONS}, got {self.directions!r}")
        c.check(set(self.section_keys) <= set(SECTION_KEYS), "section_keys",
                f"must be a subset of {SECTION_KEYS}, got {sorted(self.section_keys)}")
        c.check(set(self.refusals) <= set(SECTION_KEYS) - set(self.section_keys), "refusals",
                f"may only word the refusal of keys the kind does not accept, got {sorted(self.refusals)}")
        for key in ("section", "stations", "checks"):
            c.check(callable(getattr(self, key)), key, f"must be callable, got {getattr(self, key)!r}")
        c.raise_if_any()

    @property
    def elastic(self) -> bool:
        """Whether the kind has elastic directions (its modes are coordinates)."""
        return bool(self.directions)

    def refusal(self, key: str, value) -> str:
        """The message refusing the cross-section key ``key`` = ``value`` on this kind."""
        text = self.refusals.get(key)
        if text is not None:
            return text.format(value=value, type=self.name)
        takers = [k.name for k in _KINDS.values() if key in k.section_keys]
        where = f"applies to {' and '.join(takers)} members only" if takers else "applies to no member type"
        return f"= {value!r} {where} (a {self.name} member does not use it)"


_KINDS: dict[str, MemberKind] = {}


def register(kind: MemberKind, replace: bool = False) -> MemberKind:
    """Add ``kind`` to the member types (ValueError if its name is taken, unless
    ``replace``); returns it."""
    if not isinstance(kind, MemberKind):
        raise TypeError(f"register: expected a MemberKind, got {type(kind).__name__}")
    if kind.name in _KINDS and not replace:
        raise ValueError(f"register: member type {kind.name!r} exists already (pass replace=True to redefine it)")
    _KINDS[kind.name] = kind
    return kind


def unregister(name: str) -> None:
    """Remove the member type ``name`` (KeyError naming the known types if there is none)."""
    if name not in _KINDS:
        raise KeyError(f"unregister: no member type {name!r} (known: {names()})")
    del _KINDS[name]


def names() -> tuple[str, ...]:
    """The member types, in registration order (built-ins first)."""
    return tuple(_KINDS)


def get(name: str) -> Optional[MemberKind]:
    """The kind called ``name``, None if there is none (Member reports it)."""
    return _KINDS.get(name)


def kind_of(m: "Member") -> MemberKind:
    """The kind of a validated member (KeyError if its type was unregistered since)."""
    try:
        return _KINDS[m.type]
    except KeyError:
        raise KeyError(f"member {m.name!r}: no member type {m.type!r} (known: {names()})") from None


# --------------------------------------------------------------------------- built-in kinds
def _rigid_checks(c: Collector, m: "Member") -> None:
    """The box (width, thickness) and the polar inertia are two descriptions of the same
    cross-section: one of them."""
    if m.polar_inertia_per_length is not None and (section_given(m, "width") or section_given(m, "thickness")):
        c.add("polar_inertia_per_length", "give a rigid member's cross-section either as width/thickness "
              "or as polar_inertia_per_length, not both")


_THIN = ("= {value!r} m applies to rigid members only (a {type} is thin: "
         "its cross-section inertia is polar_inertia_per_length or a plate's width)")

register(MemberKind(
    "rigid", "a rigid line, strip or box (no coordinates of its own; it moves with its joint and parent)",
    directions=(), section_keys=frozenset(SECTION_KEYS),
    section=lambda m: box_section(m, m.width, m.thickness), checks=_rigid_checks))
register(MemberKind(
    "beam", "a flexible beam on the member axis; polar_inertia_per_length gives its rotary inertia",
    directions=ALL_DIRECTIONS, section_keys=frozenset({"polar_inertia_per_length"}),
    section=lambda m: box_section(m, 0.0, 0.0),
    refusals={"width": "= {value!r} m applies to plates only and to rigid members (a beam's cross-section has "
                       "no width; use polar_inertia_per_length for a beam's rotary inertia)",
              "thickness": _THIN}))
register(MemberKind(
    "plate", "a flexible plate strip of a width across member y (its width gives the twist inertia)",
    directions=ALL_DIRECTIONS, section_keys=frozenset({"width", "polar_inertia_per_length"}),
    section=lambda m: box_section(m, m.width, 0.0), refusals={"thickness": _THIN}))


# --------------------------------------------------------------------------- coordinates
def coordinate_rows(sc) -> list[tuple]:
    """The generalized coordinates of a component-mode spacecraft ``sc`` in state order, each
    as (name, member, kind, order, symmetric) (the fields of
    :class:`flexfmu.dynamics.layout.Coordinate`): central beam, then each member (joint
    first, then its kind's directions in :data:`DIRECTIONS` order).  From the description
    alone, so the loader can check names against them without building the model."""
    from .model import CENTRAL  # lazy: model.py imports this module

    rows: list[tuple] = []
    beam = sc.central.beam
    if beam is not None:
        for kind, cnt, tag in (("bending_y", beam.modes.y, "y"), ("bending_z", beam.modes.z, "z")):
            for i in range(cnt):
                # alternate symmetric / antisymmetric about O_c (both halves cantilevered there)
                rows.append((f"{CENTRAL}.{tag}{i + 1}", CENTRAL, kind, i // 2 + 1, i % 2 == 0))
    for m in sc.members:
        if m.joint.type == "hinge":
            rows.append((f"{m.name}.hinge", m.name, "hinge", 0, True))
        elif m.joint.type == "slider":
            rows.append((f"{m.name}.slide", m.name, "slider", 0, True))
        has = kind_of(m).directions          # none for a rigid kind
        for d in DIRECTIONS:
            if d.kind in has:
                for r in range(1, getattr(m.modes, d.modes) + 1):
                    rows.append((f"{m.name}.{d.tag}{r}", m.name, d.kind, r, True))
    return rows


def coordinate_names(sc) -> list[str]:
    """The names of ``sc``'s generalized coordinates in state order: :func:`coordinate_rows`'
    names, or S1 .. S<count> with ``[system_modes]`` (the system-mode method's coordinates)."""
    if getattr(sc, "system_modes", None) is not None:
        return [f"S{k + 1}" for k in range(sc.system_modes.count)]
    return [r[0] for r in coordinate_rows(sc)]
