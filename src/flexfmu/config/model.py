"""Spacecraft description: frozen dataclasses validated at construction.

Units are SI throughout (m, kg, s, rad, N m^2).  Frames:

* ``B``  body (libration) frame, origin O_c on the central body B_c;
* each member has its own frame M: x along the member from its root, y and z
  the two bending directions (z is the plate normal for plates);
* a member's ``axis`` and ``normal`` are its x and z axes expressed in the
  parent's frame; ``position`` is its root in the parent's frame.

Each dataclass validates itself in ``__post_init__`` and raises one
:class:`~flexfmu.problems.ConfigError` listing every problem with the
field it concerns; :mod:`flexfmu.config.loader` prefixes file and key path.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..orbit import FREE_RADIUS, MU_EARTH, R_EARTH, FreeFlight, KeplerOrbit
from . import members as member_kinds
from ..problems import Collector, ConfigError
from .schema import is_real

CENTRAL = "Bc"
MEMBER_TYPES = member_kinds.names()          # the built-in kinds; member_kinds.register adds others
JOINT_TYPES = ("fixed", "hinge", "slider")
ORIENTATIONS = ("in-plane", "out-of-plane")

# The small-deflection range the displacement field assumes (docs/spacecraft-toml.md,
# "Small deflections"): elastic coordinates are kept to second order, so an initial
# deflection must be moderate.  A first-mode tip deflection of 0.1 l has a tip slope of
# 0.14 rad, where the linear curvature is 3 % off and a rotation kept to second order 0.3 %.
MAX_TIP_FRACTION = 0.1
"""Largest initial elastic deflection per bending (or axial) direction, as a fraction of
the member's initial length: |initial tip| and sum |initial_modes| <= 0.1 l."""
MAX_ROTATION = 0.1
"""Largest initial elastic or hinge rotation [rad]: sum |torsion initial_modes| and
|joint.initial| of a hinge <= 0.1 rad."""


def _finite(x) -> bool:
    """A finite real number (config.schema.is_real: not a string, not a bool)."""
    return is_real(x, finite=True)


def _vec3(c: Collector, key: str, v) -> bool:
    ok = isinstance(v, (tuple, list)) and len(v) == 3 and all(_finite(x) for x in v)
    return c.check(ok, key, f"must be a list of 3 finite numbers, got {v!r}")


def _finite_numbers(c: Collector, key: str, v, n: Optional[int] = None) -> bool:
    """An array (tuple) of finite numbers, of length ``n`` if given."""
    ok = isinstance(v, (tuple, list)) and (n is None or len(v) == n) and all(
        _finite(x) and not isinstance(x, bool) for x in v)
    what = f"{n} finite numbers" if n is not None else "finite numbers"
    return c.check(ok, key, f"must be an array of {what}, got {v!r}")


def _small_deflection(c: Collector, key: str, total: float, length: float, what: str, length_what: str) -> None:
    """The initial deflection ``total`` [m] within MAX_TIP_FRACTION of ``length`` [m]."""
    bound = MAX_TIP_FRACTION * length
    c.check(abs(total) <= bound, key,
            f"{what} {total:g} m exceeds the small-deflection bound |tip| <= {MAX_TIP_FRACTION:g} x {length_what} "
            f"= {bound:g} m ({length_what} {length:g} m; the second-degree displacement field assumes "
            "moderate deflections, see docs/spacecraft-toml.md)")


def _small_rotation(c: Collector, key: str, total: float, what: str) -> None:
    c.check(abs(total) <= MAX_ROTATION, key,
            f"{what} {total:g} rad exceeds the small-rotation bound {MAX_ROTATION:g} rad "
            "(rotations are kept to second order)")


def _initial_shape_problems(c: Collector, modes: "Modes", initial_modes, initial_tip, length: float,
                            length_what: str) -> None:
    """Checks shared by members and the central beam: finite values, the tip only along a
    direction with modes, not both tip and modal values, the small-deflection bounds.
    ``length`` [m] is the cantilever length the tip is measured on."""
    tip_ok = _finite_numbers(c, "initial_tip", initial_tip, 2)
    modes_ok = _finite_numbers(c, "initial_modes", initial_modes)
    counts = {"y": modes.y, "z": modes.z, "torsion": modes.torsion, "axial": modes.axial}
    if tip_ok:
        for i, d in enumerate(("y", "z")):
            tip = float(initial_tip[i])
            if tip == 0.0:
                continue
            if counts[d] == 0:
                c.add("initial_tip", f"initial_tip[{i}] = {tip:g} m along {d}, but there are no {d} modes "
                      f"(it would be ignored)")
            elif _finite(length) and length > 0:
                _small_deflection(c, "initial_tip", tip, length, f"the initial tip deflection along {d}", length_what)
        if modes_ok and initial_modes and any(float(t) != 0.0 for t in initial_tip):
            c.add("initial_tip", "give initial_tip or initial_modes, not both (initial_modes would win)")
    if modes_ok and initial_modes and len(initial_modes) == modes.total and _finite(length) and length > 0:
        k = 0
        for d in ("y", "z", "torsion", "axial"):
            vals = [abs(float(v)) for v in initial_modes[k:k + counts[d]]]
            k += counts[d]
            if not vals:
                continue
            if d == "torsion":
                _small_rotation(c, "initial_modes", sum(vals), "the initial twist (sum of |torsion modes|)")
            else:
                _small_deflection(c, "initial_modes", sum(vals), length,
                                  f"the initial {d} deflection (sum of |{d} modes|, each a tip deflection)", length_what)


def _positive(c: Collector, key: str, v, allow_zero: bool = False) -> bool:
    if not _finite(v):
        c.add(key, f"must be a finite number, got {v!r}")
        return False
    ok = v >= 0 if allow_zero else v > 0
    return c.check(ok, key, f"must be {'>= 0' if allow_zero else '> 0'}, got {v!r}")


@dataclass(frozen=True)
class Distribution:
    """A property along a member: uniform (one value) or piecewise linear.

    ``stations`` are fractions of the length in [0, 1], increasing, first 0 and
    last 1, one per value.  Units are those of the property it describes.
    """

    values: tuple[float, ...]
    stations: tuple[float, ...] = ()

    def __post_init__(self):
        c = Collector(self)
        vals = self.values
        if not vals or not all(_finite(v) for v in vals):
            c.add("values", f"must be finite numbers, got {vals!r}")
        elif any(v < 0 for v in vals):
            c.add("values", f"must be >= 0, got {vals!r}")
        if self.stations:
            s = self.stations
            if len(s) != len(vals):
                c.add("stations", f"needs one station per value ({len(vals)}), got {len(s)}")
            elif not all(_finite(x) for x in s) or s[0] != 0.0 or s[-1] != 1.0 or any(
                b <= a for a, b in zip(s, s[1:])
            ):
                c.add("stations", f"must increase from 0 to 1, got {s!r}")
        elif len(vals) != 1:
            c.add("stations", "a varying property needs stations (fractions of the length)")
        c.raise_if_any()

    @classmethod
    def uniform(cls, value: float) -> "Distribution":
        return cls((float(value),))

    @property
    def is_uniform(self) -> bool:
        return len(self.values) == 1 or all(v == self.values[0] for v in self.values)

    def __call__(self, xi):
        """Value at length fractions ``xi`` (array-like)."""
        if len(self.values) == 1:
            return np.full(np.shape(xi), self.values[0], dtype=float)
        return np.interp(xi, self.stations, self.values)

    def mean(self) -> float:
        if len(self.values) == 1:
            return self.values[0]
        trapezoid = getattr(np, "trapezoid", None) or np.trapz  # numpy < 2.0 has only trapz
        return float(trapezoid(self.values, self.stations))


@dataclass(frozen=True)
class Modes:
    """Number of shape functions per direction of a flexible member."""

    y: int = 0
    z: int = 0
    torsion: int = 0
    axial: int = 0

    def __post_init__(self):
        c = Collector(self)
        for k in ("y", "z", "torsion", "axial"):
            v = getattr(self, k)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0 or v > 12:
                c.add(k, f"must be an integer 0..12, got {v!r}")
        c.raise_if_any()

    @property
    def total(self) -> int:
        return self.y + self.z + self.torsion + self.axial


@dataclass(frozen=True)
class Profile:
    """Deployment (to > from) or retrieval (to < from) of a member's length.

    Constant velocity ``(to - from) / duration`` when ``acceleration`` is None;
    otherwise a trapezoidal velocity profile (continuous velocity) with that
    acceleration magnitude [m/s^2] and the cruise velocity that completes the
    change in ``duration`` [s].  Starts at ``start`` [s].
    """

    from_length: float = field(metadata={"key": "from"})     # TOML keys deploy.from, deploy.to
    to_length: float = field(metadata={"key": "to"})
    duration: float
    start: float = 0.0
    acceleration: Optional[float] = None
    enabled: bool = True

    def __post_init__(self):
        c = Collector(self)
        _positive(c, "from", self.from_length)
        _positive(c, "to", self.to_length)
        _positive(c, "duration", self.duration)
        _positive(c, "start", self.start, allow_zero=True)
        if self.acceleration is not None and _positive(c, "acceleration", self.acceleration):
            if _finite(self.duration) and self.duration > 0 and _finite(self.from_length) and _finite(self.to_length):
                dl = abs(self.to_length - self.from_length)
                # trapezoid feasible iff the change fits with a triangle profile
                t2 = self.duration * self.duration  # not ** (OverflowError for huge floats)
                if self.acceleration * t2 < 4 * dl:
                    c.add("acceleration", f"{self.acceleration:g} m/s^2 cannot change the length by {dl:.6g} m in "
                          f"{self.duration:g} s (needs >= {4 * dl / t2:.4g})")
        if not isinstance(self.enabled, bool):
            c.add("enabled", f"must be true or false, got {self.enabled!r}")
        c.raise_if_any()

    @property
    def end(self) -> float:
        return self.start + self.duration


@dataclass(frozen=True)
class Joint:
    """Joint between a member and its parent at the member's root.

    ``hinge``: rotation about ``axis`` (member frame), torsional ``stiffness``
    [N m/rad] and ``damping`` [N m s/rad]; ``slider``: translation along
    ``axis``, [N/m] and [N s/m].  ``initial`` is the initial joint coordinate
    (rad or m) and ``initial_rate`` its rate.
    """

    type: str = "fixed"
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    stiffness: float = 0.0
    damping: float = 0.0
    initial: float = 0.0
    initial_rate: float = 0.0

    def __post_init__(self):
        c = Collector(self)
        c.check(self.type in JOINT_TYPES, "type", f"must be one of {JOINT_TYPES}, got {self.type!r}")
        if _vec3(c, "axis", self.axis):
            c.check(math.hypot(*self.axis) > 0, "axis", "must not be zero")
        _positive(c, "stiffness", self.stiffness, allow_zero=True)
        _positive(c, "damping", self.damping, allow_zero=True)
        c.check(_finite(self.initial), "initial", f"must be finite, got {self.initial!r}")
        c.check(_finite(self.initial_rate), "initial_rate", f"must be finite, got {self.initial_rate!r}")
        if self.type == "fixed":
            for k in ("stiffness", "damping", "initial", "initial_rate"):
                v = getattr(self, k)
                if _finite(v) and v != 0:
                    c.add(k, f"= {v!r} applies to a hinge or slider; this joint is fixed (it would be ignored)")
        elif self.type == "hinge" and _finite(self.initial):
            _small_rotation(c, "initial", self.initial, "the initial hinge angle")
        c.raise_if_any()


@dataclass(frozen=True)
class Member:
    """A member B_i (parent ``Bc``) or B_ij (parent another member).

    ``type`` names its kind in :mod:`flexfmu.config.members` (rigid, beam, plate or a
    registered one), which decides its coordinates and cross-section keys.
    ``length`` is the full length [m] (for a deploying member the whole
    material; the part not deployed is stowed inside the parent at
    ``stowage`` [m] (parent frame; None: at the root ``position``) and runs
    through a straight channel from there to the root, where it is extruded
    along the member axis, see docs/model.md).
    ``mass_per_length`` [kg/m]; ``EI_y``/``EI_z`` [N m^2] the flexural
    rigidity for deflection along member y / z; ``GJ`` [N m^2] torsional and
    ``EA`` [N] axial stiffness; ``width`` [m] of a plate or a rigid member
    (its mass spread across member y) and ``thickness`` [m] of a rigid member
    (spread across member z): a rigid member is then a uniform box with the full
    inertia m (L^2, w^2, t^2)/12; ``damping_ratio`` modal damping of its elastic
    modes.
    """

    name: str
    parent: str
    type: str
    length: float
    mass_per_length: Distribution
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    width: float = 0.0
    thickness: float = 0.0
    EI_y: Optional[Distribution] = None
    EI_z: Optional[Distribution] = None
    GJ: Optional[Distribution] = None
    EA: Optional[Distribution] = None
    polar_inertia_per_length: Optional[Distribution] = None
    modes: Modes = field(default_factory=Modes)
    damping_ratio: float = 0.0
    boundary: str = "clamped"
    joint: Joint = field(default_factory=Joint)
    deploy: Optional[Profile] = None
    rigid_below: float = 0.0
    initial_modes: tuple[float, ...] = ()
    initial_tip: tuple[float, float] = (0.0, 0.0)
    shape_functions: str = "analytic"
    stowage: Optional[tuple[float, float, float]] = None

    def _rigid_unused_problems(self, c: Collector) -> None:
        """A member without elastic coordinates would ignore its stiffness, damping, rigid_below
        and shape_functions: each one given is refused (nothing accepted and ignored)."""
        why = f"applies to flexible members only (a {self.type} member has no elastic coordinates)"
        for d in member_kinds.DIRECTIONS:
            if getattr(self, d.stiffness) is not None:
                c.add(d.stiffness, why)
        if _finite(self.damping_ratio) and self.damping_ratio != 0:
            c.add("damping_ratio", why)
        if _finite(self.rigid_below) and self.rigid_below > 0:
            c.add("rigid_below", f"{why}: it is rigid at every length")
        if self.shape_functions == "fe":
            c.add("shape_functions", why)

    def __post_init__(self):
        c = Collector(self)
        c.check(self.shape_functions in ("analytic", "fe"), "shape_functions",
                f"must be 'analytic' (uniform-beam eigenfunctions) or 'fe' (the member's own finite-element "
                f"modes), got {self.shape_functions!r}")
        if self.shape_functions == "fe" and self.deploy is not None:
            c.add("shape_functions", "'fe' shapes are for fixed-length members (a deploying member is uniform)")
        c.check(isinstance(self.name, str) and self.name.replace("_", "").isalnum(), "name",
                f"must be a non-empty identifier, got {self.name!r}")
        c.check(self.name != CENTRAL, "name", f"{CENTRAL!r} is reserved for the central body")
        kind = member_kinds.get(self.type)       # every type-dependent rule is the kind's (config/members.py)
        c.check(kind is not None, "type", f"must be one of {member_kinds.names()}, got {self.type!r}")
        _positive(c, "length", self.length)
        _positive(c, "width", self.width, allow_zero=True)
        _positive(c, "thickness", self.thickness, allow_zero=True)
        _vec3(c, "position", self.position)
        ax_ok = _vec3(c, "axis", self.axis) and c.check(math.hypot(*self.axis) > 0, "axis", "must not be zero")
        nm_ok = _vec3(c, "normal", self.normal) and c.check(math.hypot(*self.normal) > 0, "normal", "must not be zero")
        if ax_ok and nm_ok:
            a = [x / math.hypot(*self.axis) for x in self.axis]
            n = [x / math.hypot(*self.normal) for x in self.normal]
            c.check(abs(sum(p * q for p, q in zip(a, n))) < 1e-9, "normal",
                    f"must be perpendicular to axis {self.axis}, got {self.normal}")
        flexible = kind is not None and kind.elastic
        if kind is not None:
            self._kind_mode_problems(c, kind)
        for key, ncount, prop in ((d.stiffness, getattr(self.modes, d.modes), getattr(self, d.stiffness))
                                  for d in member_kinds.DIRECTIONS):
            if ncount and prop is None:
                c.add(key, f"is needed for {ncount} mode(s) in that direction")
            if prop is not None and ncount and min(prop.values) <= 0:
                c.add(key, f"must be > 0 for a flexible direction, got {prop.values}")
        # a width gives the twist inertia of a kind that twists and spreads its mass across it (a plate)
        width_twists = kind is not None and "torsion" in kind.directions and "width" in kind.section_keys
        if self.modes.torsion and not (width_twists and _finite(self.width) and self.width > 0) and not (
                self.polar_inertia_per_length is not None and max(self.polar_inertia_per_length.values) > 0):
            c.add("modes.torsion", "torsion needs a plate width > 0 or a polar_inertia_per_length > 0 "
                  "(else the twist has no inertia)")
        if kind is not None:
            for key in member_kinds.SECTION_KEYS:
                if key not in kind.section_keys and member_kinds.section_given(self, key):
                    c.add(key, kind.refusal(key, getattr(self, key)))
            kind.checks(c, self)
            if self.deploy is not None and not kind.deployable:
                c.add("deploy", f"a {self.type} member cannot deploy (a deploying member is a uniform line)")
        if flexible and self.modes.total and max(self.mass_per_length.values) <= 0:
            c.add("mass_per_length", f"a flexible member with {self.modes.total} mode(s) needs mass "
                  "(> 0; its modal mass matrix would be singular)")
        if not (0 <= self.damping_ratio < 1) if _finite(self.damping_ratio) else True:
            c.add("damping_ratio", f"must be in [0, 1), got {self.damping_ratio!r}")
        c.check(self.boundary == "clamped", "boundary",
                f"members are clamped at their root (use a joint for a hinge), got {self.boundary!r}")
        if _finite(self.rigid_below):
            c.check(self.rigid_below >= 0, "rigid_below", f"must be >= 0, got {self.rigid_below}")
            if flexible and self.deploy is None and _finite(self.length) and 0 < self.length < self.rigid_below:
                c.add("rigid_below", f"{self.rigid_below} m exceeds the member's full length {self.length} m "
                      "(the flexible model would not be valid at any length)")
        else:
            c.add("rigid_below", f"must be finite, got {self.rigid_below!r}")
        if self.initial_modes and len(self.initial_modes) != self.modes.total:
            c.add("initial_modes", f"needs {self.modes.total} values (one per mode), got {len(self.initial_modes)}")
        if kind is not None and not kind.elastic:
            if isinstance(self.initial_tip, (tuple, list)) and any(t != 0 for t in self.initial_tip):
                c.add("initial_tip", f"a {self.type} member has no elastic deflection")
            self._rigid_unused_problems(c)
        else:
            l0, what = self.length, "length"
            if self.deploy is not None and _finite(self.deploy.from_length) and self.deploy.from_length > 0:
                l0, what = self.deploy.from_length, "initial length deploy.from"
            _initial_shape_problems(c, self.modes, self.initial_modes, self.initial_tip, l0, what)
        chan = self._stowage_problems(c)
        if self.deploy is not None and _finite(self.length):
            d = self.deploy
            for key, val in (("deploy.from", d.from_length), ("deploy.to", d.to_length)):
                if chan > 0 and val > (self.length - chan) * (1 + 1e-12):
                    c.add(key, f"{val} m exceeds the member's full length {self.length} m less the "
                          f"{chan:.6g} m of it in the channel from stowage to position "
                          f"(at most {self.length - chan:.6g} m can deploy)")
                elif val > self.length * (1 + 1e-12):
                    c.add(key, f"{val} m exceeds the member's full length {self.length} m")
                if flexible and val < self.rigid_below:
                    c.add(key, f"{val} m is below the rigid minimum rigid_below = {self.rigid_below} m "
                          "(the flexible model is not valid there)")
            if not self.mass_per_length.is_uniform or any(
                    p is not None and not p.is_uniform for p in (self.EI_y, self.EI_z, self.GJ, self.EA)):
                c.add("deploy", "a deploying member must have uniform properties along its length")
            if self.joint.type != "fixed":
                c.add("deploy", "a deploying member must be fixed to its parent (no hinge or slider)")
            if self.modes.torsion or self.modes.axial:
                c.add("deploy", "a deploying member may have bending modes only")
        c.raise_if_any()

    def _kind_mode_problems(self, c: Collector, kind: "member_kinds.MemberKind") -> None:
        """Modes only in the directions the member's kind has."""
        absent = [d.modes for d in member_kinds.DIRECTIONS
                  if getattr(self.modes, d.modes) and d.kind not in kind.directions]
        if absent and not kind.elastic:
            c.add("modes", f"a {self.type} member has no modes")
        elif absent:
            c.add("modes", f"a {self.type} member has no {', '.join(absent)} modes "
                  f"(its directions: {', '.join(kind.directions)})")

    def _stowage_problems(self, c: Collector) -> float:
        """Check ``stowage`` (deploying members only, a finite 3-vector); return the
        channel length d = |position - stowage| [m] (0 without a stowage or when invalid)."""
        if self.stowage is None:
            return 0.0
        if self.deploy is None:
            c.add("stowage", "applies to deploying members only (where their stowed material sits); "
                  "this member has no [deploy] table (it would be ignored)")
            return 0.0
        if not _vec3(c, "stowage", self.stowage) or not (
                isinstance(self.position, (tuple, list)) and len(self.position) == 3
                and all(_finite(x) for x in self.position)):
            return 0.0
        d = math.dist(self.stowage, self.position)
        if not (_finite(self.length) and self.length > 0):
            return 0.0                      # the length is reported; no bound relative to it
        if d >= self.length:
            c.add("stowage", f"is {d:.6g} m from the root position, not less than the member's full length "
                  f"{self.length} m (the channel from stowage to root would hold all of the material)")
            return 0.0
        return d

    def channel_length(self) -> float:
        """d = |position - stowage| [m]: the straight channel from the stowed stack to the
        root that always holds mu d of the material (0 when stowed at the root)."""
        return 0.0 if self.stowage is None else math.dist(self.stowage, self.position)

    @property
    def flexible(self) -> bool:
        return member_kinds.kind_of(self).elastic and self.modes.total > 0

    def initial_length(self) -> float:
        """Length at t = 0 [m]: ``deploy.from`` for a member with a profile
        (a disabled profile leaves the member there, e.g. a pedal that fails to
        deploy), else the full length."""
        if self.deploy is not None:
            return self.deploy.from_length
        return self.length

    def mass(self) -> float:
        return self.mass_per_length.mean() * self.length


@dataclass(frozen=True)
class CentralBeam:
    """Flexible part of B_c: a free-free beam along B's x axis, centred at O_c.

    Shape functions are clamped at O_c (the body frame is attached there), so
    the libration coordinates carry the rigid motion; see docs/model.md.
    """

    length: float
    mass_per_length: Distribution
    EI_y: Optional[Distribution] = None
    EI_z: Optional[Distribution] = None
    modes: Modes = field(default_factory=Modes)
    damping_ratio: float = 0.0
    initial_modes: tuple[float, ...] = ()
    initial_tip: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        c = Collector(self)
        _positive(c, "length", self.length)
        c.check(self.modes.torsion == 0 and self.modes.axial == 0, "modes",
                "the central beam has bending modes only (y, z)")
        for key, ncount, prop in (("EI_y", self.modes.y, self.EI_y), ("EI_z", self.modes.z, self.EI_z)):
            if ncount and (prop is None or min(prop.values) <= 0):
                c.add(key, f"must be given and > 0 for {ncount} mode(s)")
        if not (_finite(self.damping_ratio) and 0 <= self.damping_ratio < 1):
            c.add("damping_ratio", f"must be in [0, 1), got {self.damping_ratio!r}")
        if self.modes.total and max(self.mass_per_length.values) <= 0:
            c.add("mass_per_length", f"a flexible beam with {self.modes.total} mode(s) needs mass "
                  "(> 0; its modal mass matrix would be singular)")
        if self.initial_modes and len(self.initial_modes) != self.modes.total:
            c.add("initial_modes", f"needs {self.modes.total} values, got {len(self.initial_modes)}")
        # each half is a cantilever from O_c: the tip is at half the length
        half = self.length / 2 if _finite(self.length) else math.nan
        _initial_shape_problems(c, self.modes, self.initial_modes, self.initial_tip, half, "half-length")
        c.raise_if_any()


@dataclass(frozen=True)
class CentralBody:
    """B_c: rigid part (mass [kg], centre of mass ``cm`` [m] and inertia about
    it [kg m^2] in B, as Ixx, Iyy, Izz, Ixy, Ixz, Iyz) plus an optional
    flexible free-free ``beam``."""

    mass: float
    inertia: tuple[float, float, float, float, float, float]
    cm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    beam: Optional[CentralBeam] = None

    def __post_init__(self):
        c = Collector(self)
        _positive(c, "mass", self.mass)
        _vec3(c, "cm", self.cm)
        I = self.inertia
        if not (isinstance(I, (tuple, list)) and len(I) == 6 and all(_finite(x) for x in I)):
            c.add("inertia", f"must be 6 finite numbers [Ixx, Iyy, Izz, Ixy, Ixz, Iyz], got {I!r}")
        else:
            J = np.array([[I[0], -I[3], -I[4]], [-I[3], I[1], -I[5]], [-I[4], -I[5], I[2]]])
            ev = np.linalg.eigvalsh(J)
            if ev[0] < -1e-9 * max(1.0, abs(ev[-1])):
                c.add("inertia", f"is not positive semi-definite (principal values {ev})")
            elif min(I[0] + I[1] - I[2], I[1] + I[2] - I[0], I[0] + I[2] - I[1]) < -1e-9 * max(I[:3]):
                c.add("inertia", "violates the triangle inequality of principal moments")
        c.raise_if_any()

    def inertia_matrix(self):
        I = self.inertia
        return np.array([[I[0], -I[3], -I[4]], [-I[3], I[1], -I[5]], [-I[4], -I[5], I[2]]], dtype=float)


@dataclass(frozen=True)
class Wheel:
    """Momentum/reaction wheel on B_c: fixed ``axis`` (B), spin inertia
    ``inertia`` [kg m^2], initial relative spin ``speed`` [rad/s].  ``mode`` is
    ``torque`` (motor torque is the input, speed a state) or ``speed`` (the
    spin rate is the input)."""

    name: str
    axis: tuple[float, float, float]
    inertia: float
    speed: float = 0.0
    mode: str = "torque"

    def __post_init__(self):
        c = Collector(self)
        c.check(isinstance(self.name, str) and self.name.replace("_", "").isalnum(), "name",
                f"must be an identifier, got {self.name!r}")
        if _vec3(c, "axis", self.axis):
            c.check(math.hypot(*self.axis) > 0, "axis", "must not be zero")
        _positive(c, "inertia", self.inertia)
        c.check(_finite(self.speed), "speed", f"must be finite, got {self.speed!r}")
        c.check(self.mode in ("torque", "speed"), "mode", f"must be 'torque' or 'speed', got {self.mode!r}")
        c.raise_if_any()


@dataclass(frozen=True)
class Point:
    """A named point whose acceleration is reported: on ``member`` (``Bc`` or
    a member name) at ``position`` [m] in that member's frame."""

    name: str
    member: str = CENTRAL
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        c = Collector(self)
        c.check(isinstance(self.name, str) and self.name.replace("_", "").isalnum(), "name",
                f"must be an identifier, got {self.name!r}")
        _vec3(c, "position", self.position)
        c.raise_if_any()


@dataclass(frozen=True)
class OrbitSpec:
    """Keplerian orbit about the Earth (gravitational parameter MU_EARTH):
    ``period`` [s] or ``altitude`` [m] above the Earth's equatorial radius
    (circular) or semi-major axis ``a`` [m]; ``eccentricity``; ``true_anomaly``
    at t = 0 [rad].  ``body_radius`` [m] is the central body's surface: the
    perigee radius a (1 - e) must lie above it.  None (the default of the
    dataclass) skips that check, a bare point-mass field such as the short test
    orbits; description files default to the Earth's R_EARTH = 6378137 m.

    ``type = "free"``: free flight (``orbit = "none"`` in a file): no orbit and no
    gravity gradient, the reference frame O inertial (the orbital frame frozen at
    t = 0), so the libration angles are relative to inertial space; no other key
    applies (docs/model.md "Free flight")."""

    period: Optional[float] = None
    altitude: Optional[float] = None
    a: Optional[float] = None
    eccentricity: float = 0.0
    true_anomaly: float = 0.0
    body_radius: Optional[float] = None
    type: str = "kepler"

    def __post_init__(self):
        c = Collector(self)
        if self.type == "free":
            for k in ("period", "altitude", "a", "body_radius"):
                if getattr(self, k) is not None:
                    c.add(k, f"= {getattr(self, k)!r} does not apply in free flight (type = 'free' has no orbit; "
                          "it would be ignored)")
            for k in ("eccentricity", "true_anomaly"):
                if getattr(self, k) != 0.0:
                    c.add(k, f"= {getattr(self, k)!r} does not apply in free flight (type = 'free' has no orbit; "
                          "it would be ignored)")
            c.raise_if_any()
            return
        c.check(self.type == "kepler", "type", f"must be 'kepler' (an orbit) or 'free' (free flight), got {self.type!r}")
        given = [k for k in ("period", "altitude", "a") if getattr(self, k) is not None]
        if len(given) != 1:
            c.add("", f"give exactly one of period, altitude, a (got {given or 'none'})")
        sizes_ok = all([_positive(c, k, getattr(self, k)) for k in given])
        e_ok = _finite(self.eccentricity) and 0 <= self.eccentricity < 1
        if not e_ok:
            c.add("eccentricity", f"must satisfy 0 <= e < 1, got {self.eccentricity!r}")
        c.check(_finite(self.true_anomaly), "true_anomaly", f"must be finite, got {self.true_anomaly!r}")
        body_ok = self.body_radius is None or _positive(c, "body_radius", self.body_radius, allow_zero=True)
        if body_ok and sizes_ok and e_ok and len(given) == 1:
            rp = self.semi_major_axis() * (1 - self.eccentricity)
            if not math.isfinite(rp):
                c.add(given[0], f"= {getattr(self, given[0])!r} gives a semi-major axis beyond double precision")
            elif self.body_radius is not None and not rp > self.body_radius:
                ecc = f", e = {self.eccentricity:g}" if self.eccentricity else ""
                c.add(given[0], f"the perigee radius a (1 - e) = {rp:.6g} m (a = {self.semi_major_axis():.6g} m{ecc}) "
                      f"is not above the central body's radius {self.body_radius:.9g} m: the orbit passes through "
                      "the body" + (" (the Earth's; set orbit.body_radius to change it)"
                                    if self.body_radius == R_EARTH else ""))
        c.raise_if_any()

    @property
    def free(self) -> bool:
        """True for free flight (no orbit)."""
        return self.type == "free"

    def semi_major_axis(self) -> float:
        """a [m] from whichever of period, altitude, a is given (free flight: the fixed
        distance flexfmu.orbit.FREE_RADIUS)."""
        if self.free:
            return FREE_RADIUS
        if self.period is not None:
            x = self.period / (2 * math.pi)
            return (MU_EARTH * x * x) ** (1 / 3)       # x * x, not x ** 2: inf, not OverflowError
        if self.altitude is not None:
            return R_EARTH + self.altitude
        return self.a

    def to_orbit(self):
        if self.free:
            return FreeFlight.inertial()

        return KeplerOrbit(a=self.semi_major_axis(), e=self.eccentricity, nu0=self.true_anomaly)


@dataclass(frozen=True)
class Initial:
    """Initial libration (rad) relative to the orbital frame and its rates
    (rad/s, Euler-angle rates of the pitch-roll-yaw sequence)."""

    pitch: float = 0.0
    roll: float = 0.0
    yaw: float = 0.0
    pitch_rate: float = 0.0
    roll_rate: float = 0.0
    yaw_rate: float = 0.0

    def __post_init__(self):
        c = Collector(self)
        for k in ("pitch", "roll", "yaw", "pitch_rate", "roll_rate", "yaw_rate"):
            c.check(_finite(getattr(self, k)), k, f"must be finite, got {getattr(self, k)!r}")
        c.raise_if_any()


@dataclass(frozen=True)
class Options:
    """Model switches: ``stiffening`` (second-degree displacement field:
    foreshortening and geometric stiffening), ``gravity`` (gravity gradient),
    ``quadrature`` Gauss points per member length."""

    stiffening: bool = True
    gravity: bool = True
    quadrature: int = 12

    def __post_init__(self):
        c = Collector(self)
        c.check(isinstance(self.stiffening, bool), "stiffening", "must be true or false")
        c.check(isinstance(self.gravity, bool), "gravity", "must be true or false")
        c.check(isinstance(self.quadrature, int) and 4 <= self.quadrature <= 64, "quadrature",
                f"must be an integer 4..64, got {self.quadrature!r}")
        c.raise_if_any()


SYSTEM_MODE_AXES = ("structure", "principal")


@dataclass(frozen=True)
class SystemModes:
    """The system-mode method: the structure is a finite-element ``stage``
    (built-in stage name or stage file path, see docs/fem.md) described by its
    first ``count`` elastic system modes (N_q = 3 + count), each with modal
    ``damping_ratio``.  ``element_length`` [m] overrides the stage's mesh;
    ``axes`` chooses B: the structure's axes or the principal axes, origin at
    the undeformed centre of mass; ``initial_modes`` the initial modal
    coordinates (peak nodal translation [m] of each mode)."""

    stage: str
    count: int = 20
    damping_ratio: float = 0.0
    element_length: Optional[float] = None
    axes: str = "structure"
    initial_modes: tuple[float, ...] = ()

    def __post_init__(self):
        c = Collector(self)
        c.check(isinstance(self.stage, str) and bool(self.stage), "stage",
                f"must be a built-in stage name or a stage file path, got {self.stage!r}")
        c.check(isinstance(self.count, int) and not isinstance(self.count, bool) and 1 <= self.count <= 200,
                "count", f"must be an integer 1..200, got {self.count!r}")
        if not (_finite(self.damping_ratio) and 0 <= self.damping_ratio < 1):
            c.add("damping_ratio", f"must be in [0, 1), got {self.damping_ratio!r}")
        if self.element_length is not None:
            _positive(c, "element_length", self.element_length)
        c.check(self.axes in SYSTEM_MODE_AXES, "axes", f"must be one of {SYSTEM_MODE_AXES}, got {self.axes!r}")
        if _finite_numbers(c, "initial_modes", self.initial_modes) and self.initial_modes and isinstance(
                self.count, int) and len(self.initial_modes) != self.count:
            c.add("initial_modes", f"needs {self.count} values (one per mode), got {len(self.initial_modes)}")
        c.raise_if_any()


def tree_problems(c: Collector, members, wheels, points, member_keys=None, wheel_keys=None,
                  point_keys=None) -> None:
    """The cross-member checks on names, one function for the dataclasses (Spacecraft) and
    the loader (raw tables of a description whose sections did not all build): duplicate
    member, wheel and point names, a parent or a point's member that does not exist.
    ``members``: (name, parent) per member; ``wheels``: names; ``points``: (name, member);
    a None is a value already reported (skipped).  Keys ``members[i]...`` unless the
    ``*_keys`` (one per entry, e.g. ``members[0] (B1)``) are given."""
    mk = member_keys or [f"members[{i}]" for i in range(len(members))]
    wk = wheel_keys or [f"wheels[{i}]" for i in range(len(wheels))]
    pk = point_keys or [f"points[{i}]" for i in range(len(points))]
    known = {n for n, _ in members if n is not None} | {CENTRAL}
    seen: set[str] = set()
    for i, (n, _) in enumerate(members):
        if n is not None and n in seen:
            c.add(f"{mk[i]}.name", f"duplicate member name {n!r}")
        seen.add(n)
    for i, (n, parent) in enumerate(members):
        if parent is not None and parent not in known:
            c.add(f"{mk[i]}.parent", f"parent {parent!r} of {n!r} does not exist (known: {sorted(known)})")
    for i, n in enumerate(wheels):
        if n is not None and wheels.count(n) > 1:
            c.add(f"{wk[i]}.name", f"duplicate wheel name {n!r}")
    names = [n for n, _ in points]
    for i, (n, member) in enumerate(points):
        if n is not None and names.count(n) > 1:
            c.add(f"{pk[i]}.name", f"duplicate point name {n!r} (its outputs would collide)")
        if member is not None and member not in known:
            c.add(f"{pk[i]}.member", f"member {member!r} does not exist")


@dataclass(frozen=True)
class Spacecraft:
    """A tree of members on a central body, with orbit, initial state and options.

    ``orientation`` mounts the structure in the body frame: ``in-plane``
    (identity) or ``out-of-plane`` (the structure rolled 90 deg about the local
    horizontal, so the structure's local-vertical axis lies along the orbit
    normal); libration angles are measured from that nominal attitude.
    ``loads``: time-varying torques on the central body and generalized forces
    (:class:`flexfmu.loads.Load`), applied by ``flexfmu simulate``.
    """

    name: str
    central: Optional[CentralBody] = None
    members: tuple[Member, ...] = ()
    wheels: tuple[Wheel, ...] = ()
    points: tuple[Point, ...] = ()
    orbit: OrbitSpec = field(default_factory=lambda: OrbitSpec(period=5400.0))
    initial: Initial = field(default_factory=Initial)
    options: Options = field(default_factory=Options)
    orientation: str = "in-plane"
    description: str = ""
    system_modes: Optional[SystemModes] = None
    loads: tuple = ()
    environment: tuple = ()     # [[environment]]: config.environment DESCRIPTIONS (srp, drag, ...)
    actuators: tuple = ()       # [[actuators]]: config.environment DESCRIPTIONS (thruster, cmg)
    control: Optional[object] = None   # [control]: flexfmu.config.control.ControlSpec, the law of flexfmu simulate

    def __post_init__(self):
        c = Collector(self)
        if self.control is not None:
            from .control import ControlSpec  # lazy: the [control] description, only for a craft with one

            c.check(isinstance(self.control, ControlSpec), "control",
                    f"must be a flexfmu.config.control.ControlSpec or None, got {type(self.control).__name__}")

        object.__setattr__(self, "loads", tuple(self.loads))
        if self.loads:
            from .loads import Load  # lazy: the [[loads]] descriptions, only for a craft with loads

            for i, ld in enumerate(self.loads):
                c.check(isinstance(ld, Load), f"loads[{i}]", f"must be a flexfmu.loads.Load, got {type(ld).__name__}")
        c.check(self.orientation in ORIENTATIONS, "orientation",
                f"must be one of {ORIENTATIONS}, got {self.orientation!r}")
        if self.system_modes is None:
            c.check(self.central is not None, "central", "missing required table [central] (mass, inertia)")
        else:
            c.check(self.central is None, "central",
                    "not allowed with [system_modes] (the FE stage describes the whole structure)")
            c.check(not self.members, "members", "not allowed with [system_modes]")
            c.check(not self.points, "points", "not supported with [system_modes]")
            c.check(self.orientation == "in-plane", "orientation", "must be 'in-plane' with [system_modes]")
            c.check(not self.options.stiffening, "options.stiffening",
                    "the system-mode method uses a linear displacement field: set false (the default)")
        tree_problems(c, [(m.name, m.parent) for m in self.members], [w.name for w in self.wheels],
                      [(p.name, p.member) for p in self.points])
        known = {m.name for m in self.members} | {CENTRAL}
        by_name = {m.name: m for m in self.members}
        for i, m in enumerate(self.members):
            if m.parent not in known:
                continue                                  # reported by tree_problems
            # cycle check: walk up the tree
            cur, hops = m, 0
            while cur.parent != CENTRAL and cur.parent in by_name and hops <= len(self.members):
                cur, hops = by_name[cur.parent], hops + 1
            if hops > len(self.members):
                c.add(f"members[{i}].parent", f"{m.name!r} is part of a cycle of parents")
            if m.deploy is not None and m.parent != CENTRAL:
                c.add(f"members[{i}].deploy", "only members on the central body may deploy")
            if m.deploy is not None and self.central is not None and self.central.beam is not None:
                c.add(f"members[{i}].deploy", "deployment from a flexible central body is not supported")
        for i, m in enumerate(self.members):
            if m.deploy is not None and any(o.parent == m.name for o in self.members):
                c.add(f"members[{i}].deploy", f"a deploying member cannot carry members ({m.name!r} does)")
        for i, m in enumerate(self.members):
            if self._hangs_from_central(m, by_name):      # else: reported above (no parent, cycle)
                self._on_elastic_line(c, f"members[{i}].position", m.parent, m.position, by_name)
        for i, p in enumerate(self.points):
            if p.member not in known:
                pass                                      # reported by tree_problems
            elif p.member in by_name and by_name[p.member].deploy is not None:
                c.add(f"points[{i}].member", f"{p.member!r} deploys: points on a deploying member are not "
                      "supported (their geometry would stay at the initial length)")
            elif p.member == CENTRAL or self._hangs_from_central(by_name[p.member], by_name):
                self._on_elastic_line(c, f"points[{i}].position", p.member, p.position, by_name)
        if self.environment or self.actuators:      # environment and actuator loads (config.environment)
            from .environment import check_in as check_loads_in  # lazy: the load kinds, only for a craft with loads

            object.__setattr__(self, "environment", tuple(self.environment))
            object.__setattr__(self, "actuators", tuple(self.actuators))
            check_loads_in(self, c)
        c.raise_if_any()

    @staticmethod
    def _hangs_from_central(m: Member, by_name: dict) -> bool:
        cur, hops = m, 0
        while cur.parent != CENTRAL:
            if cur.parent not in by_name or hops > len(by_name):
                return False
            cur, hops = by_name[cur.parent], hops + 1
        return True

    def _on_elastic_line(self, c: Collector, key: str, parent: str, position, by_name: dict) -> None:
        """A position [m] in a flexible parent's frame must lie along its elastic line
        (0 <= x <= length on a member, |x| <= length / 2 on the central beam): the
        kinematics would otherwise silently clamp it to the nearest end."""
        if not (isinstance(position, (tuple, list)) and len(position) == 3 and _finite(position[0])):
            return
        x = float(position[0])
        if parent == CENTRAL:
            beam = self.central.beam if self.central is not None else None
            if beam is not None and abs(x) > beam.length / 2 * (1 + 1e-9):
                c.add(key, f"x = {x:g} m is off the central beam (|x| <= length / 2 = {beam.length / 2:g} m)")
            return
        m = by_name.get(parent)
        if m is not None and m.flexible and m.deploy is None and not (
                -1e-9 * m.length <= x <= m.length * (1 + 1e-9)):
            c.add(key, f"x = {x:g} m is off member {parent!r} (0 <= x <= its length {m.length:g} m)")

    def member(self, name: str) -> Member:
        for m in self.members:
            if m.name == name:
                return m
        raise KeyError(f"no member named {name!r} in spacecraft {self.name!r}")

    def total_mass(self) -> float:
        if self.central is None:
            from .stages import load_stage  # lazy: config.stages imports the FE model; only [system_modes]

            return _stage_mass(load_stage(self.system_modes.stage))
        beam = self.central.beam
        mb = beam.mass_per_length.mean() * beam.length if beam else 0.0
        return self.central.mass + mb + sum(m.mass() for m in self.members)


def _stage_mass(structure) -> float:
    total = sum(pm.mass for pm in structure.point_masses)
    pos = {n.label: np.asarray(n.position) for n in structure.nodes}
    for m in structure.members:
        total += m.section.mass_per_length * float(np.linalg.norm(pos[m.node_j] - pos[m.node_i]))
    return float(total)


__all__ = [
    "SystemModes", "SYSTEM_MODE_AXES",
    "CENTRAL", "ConfigError", "Distribution", "Modes", "Profile", "Joint", "Member", "CentralBeam",
    "CentralBody", "Wheel", "Point", "OrbitSpec", "Initial", "Options", "Spacecraft", "tree_problems",
]
