"""The environment and actuator load descriptions: what ``[[environment]]`` / ``[[actuators]]``
tables of a spacecraft file mean (issue 15: descriptions in ``config``, physics in ``loads``).

Each kind is a frozen dataclass validated at construction (its keys, units and ranges), with
``problems_in(sc, c)`` (the checks that need the rest of the spacecraft: members, default
areas), ``requests(sc)`` (the member points its physics needs, as :class:`PointRequest`) and,
for a kind with states of its own, ``aux_rows(name)`` (their declarations).  The physics of
each kind (``resolve``, ``apply``, the C layout) is its module of :mod:`flexfmu.loads`, which
imports its description from here; :mod:`flexfmu.loads.registry` pairs the two.

This module imports nothing from ``dynamics`` or ``loads``: the spacecraft description
(config.model) and the loader read it, and the dynamics read the loads' auxiliary states from
it (:func:`aux_rows`) without importing the load physics.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..orbit import R_EARTH
from ..problems import Collector, ConfigError, Problem

SOLAR_PRESSURE_1AU = 4.56e-6        # N/m^2 (solar flux 1367 W/m^2 / c)
EARTH_DIPOLE_FIELD = 3.12e-5        # T, equatorial surface strength of the Earth's dipole
STEFAN_BOLTZMANN = 5.670374419e-8       # W m^-2 K^-4
SOLAR_FLUX_1AU = 1361.0                 # W/m^2
_PHYSICAL = ("absorptivity", "radius", "thickness", "conductivity", "emissivity", "temperature", "expansion")
#: the size of a thruster's delta-v state (its absolute tolerance is atol x this) [m/s]
DV_SCALE = 1e-3


# --------------------------------------------------------------------------- checks of a description
def finite(v) -> bool:
    return isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) and math.isfinite(v)


def vec3(c: Collector, key: str, v, nonzero: bool = False) -> bool:
    """Check that v is 3 finite numbers (and not the zero vector with ``nonzero``)."""
    ok = isinstance(v, (tuple, list, np.ndarray)) and len(v) == 3 and all(finite(a) for a in v)
    if not c.check(ok, key, f"must be 3 finite numbers, got {v!r}"):
        return False
    if nonzero:
        return c.check(any(float(a) != 0.0 for a in v), key, "must not be the zero vector")
    return True


def unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def number(c: Collector, key: str, v, low: Optional[float] = None, *, strict: bool = False,
           high: Optional[float] = None, unit_text: str = "") -> bool:
    """Check that v is a finite number (>= low, or > low with ``strict``; <= high)."""
    if not c.check(finite(v), key, f"must be a finite number{unit_text}, got {v!r}"):
        return False
    if low is not None:
        ok = v > low if strict else v >= low
        if not c.check(ok, key, f"must be {'>' if strict else '>='} {low:g}{unit_text}, got {v!r}"):
            return False
    if high is not None:
        return c.check(v <= high, key, f"must be <= {high:g}{unit_text}, got {v!r}")
    return True


def from_table(cls, d, where: str, rename: dict | None = None, extra: tuple = ("kind",)):
    """An instance of the frozen dataclass ``cls`` from a TOML table ``d`` (keys as the fields,
    ``rename`` maps TOML names to field names); ConfigError with every problem under ``where``
    (unknown keys included, with the allowed ones)."""
    rename = rename or {}
    fields = [f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")]
    inverse = {v: k for k, v in rename.items()}
    allowed = sorted([inverse.get(f, f) for f in fields] + list(extra))
    if not isinstance(d, dict):
        raise ConfigError(Problem(where, f"must be a table, got {type(d).__name__}"))
    unknown = [Problem(str(k), f"unknown key {k!r}; allowed keys: {', '.join(allowed)}") for k in d
               if rename.get(k, k) not in fields]
    kw = {rename.get(k, k): (tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v)
          for k, v in d.items() if rename.get(k, k) in fields}
    try:
        obj = cls(**kw)
    except ConfigError as e:
        raise ConfigError(unknown + e.problems).located(where) from None
    if unknown:
        raise ConfigError(unknown).located(where)
    return obj


@dataclass(frozen=True)
class PointRequest:
    """A point whose B position and shape a load needs: on ``member`` at ``position`` [m] in
    that member's frame (resolved as a massless probe of the model)."""

    member: str
    position: tuple


def check_member(sc, c: Collector, member: str, key: str = "member", deploying: str = "") -> None:
    """Problems of a load's ``member``: it must exist.  ``deploying``: why this load refuses a
    deploying member (empty: accepted, the load's physics follows the current length l(t))."""
    from .model import CENTRAL  # lazy: model.py imports this module

    if not c.check(isinstance(member, str) and bool(member), key, f"must be a member name or 'Bc', got {member!r}"):
        return
    if member == CENTRAL:
        return
    names = [m.name for m in sc.members]
    if not c.check(member in names, key, f"member {member!r} does not exist (members: {', '.join(names) or 'none'}, "
                   f"or 'Bc')"):
        return
    if deploying and sc.member(member).deploy is not None:
        c.add(key, f"{member!r} deploys: {deploying}")


def deploys(sc, member: str) -> bool:
    """True when ``member`` is a member of ``sc`` with a [deploy] table (its loads follow l(t))."""
    return isinstance(member, str) and member in [m.name for m in sc.members] and sc.member(member).deploy is not None


def member_surface(sc, member: str, facets: int, area: Optional[float], normal, position) -> tuple:
    """(point requests, areas, normal in the member frame) of a member's surface split into
    ``facets`` equal lengths along its axis (facet centres on the centreline) or, on ``Bc``,
    one facet at ``position``.  ``area`` [m^2] default: length x width of a plate.  (A deploying
    member's facets sit at fractions of the current length instead: flexfmu.loads.envbase.)"""
    from .model import CENTRAL  # lazy: model.py imports this module

    if member == CENTRAL:
        return [PointRequest(member, tuple(position))], np.array([float(area)]), normal
    m = sc.member(member)
    L = m.length
    A = float(area) if area is not None else L * m.width
    xs = (np.arange(facets) + 0.5) / facets * L
    reqs = [PointRequest(member, (float(x), 0.0, 0.0)) for x in xs]
    return reqs, np.full(facets, A / facets), normal


def surface_requests(sc, spec) -> list:
    """The probe points a flat-surface load (srp, drag: ``member``, ``facets``, ``area``,
    ``normal``, ``position``) needs: its facet centres, and the member's origin and the
    tip of its unit normal (to turn the normal into the body frame).  No points on a deploying member:
    its facets follow the current length l(t) and are resolved from the deploying member's own
    tables (flexfmu.loads.envbase.deploying_facets), not as fixed probes."""
    if deploys(sc, spec.member):
        return []
    reqs = member_surface(sc, spec.member, int(spec.facets), spec.area, spec.normal, spec.position)[0]
    return reqs + [PointRequest(spec.member, (0.0, 0.0, 0.0)), PointRequest(spec.member, tuple(unit(spec.normal)))]


def surface_problems(sc, c: Collector, member: str, area, facets, position) -> None:
    """Problems of the surface keys shared by srp and drag (a deploying member is accepted: the
    facets follow its current length)."""
    from .model import CENTRAL  # lazy: model.py imports this module

    check_member(sc, c, member)
    if area is not None:
        number(c, "area", area, 0.0, unit_text=" m^2")
    number(c, "facets", facets, 1.0)
    if finite(facets) and int(facets) != facets:
        c.add("facets", f"must be an integer, got {facets!r}")
    if member == CENTRAL:
        c.check(area is not None, "area", "is required on 'Bc' (the central body has no plate to take it from)")
        vec3(c, "position", position)
    elif isinstance(member, str) and member in [m.name for m in sc.members] and area is None:
        m = sc.member(member)
        c.check(m.type == "plate" and m.width > 0, "area",
                f"is required: {member!r} is a {m.type} without width (the default area is length x width "
                "of a plate)")


# --------------------------------------------------------------------------- the kinds
@dataclass(frozen=True)
class _SurfaceLoad:
    """The fields of a load on a member's flat surface (srp, drag: ``member``, its inputs'
    prefix ``name``, ``area`` [m^2], ``normal`` in the member frame, ``position`` [m] on Bc,
    ``facets``) and what it needs of the spacecraft: its member and default area checked, and
    its probe points.  On a deploying member the facets cover the deployed part [0, l(t)]:
    ``area`` (default length x width) is that of the full material length L, scaled by l(t) / L."""

    member: str = ""
    name: str = ""
    area: Optional[float] = None
    normal: tuple = (0.0, 0.0, 1.0)
    position: tuple = (0.0, 0.0, 0.0)
    facets: int = 8

    def problems_in(self, sc, c: Collector) -> None:
        """Problems that need the spacecraft (the member, the default area)."""
        surface_problems(sc, c, self.member, self.area, self.facets, self.position)

    def requests(self, sc):
        return surface_requests(sc, self)


@dataclass(frozen=True)
class SolarPressure(_SurfaceLoad):
    """SRP on ``member`` (a plate's length x width by default, or ``area`` [m^2]), split into
    ``facets`` along its axis, normal ``normal`` in the member frame (default its z, a plate's
    normal); on ``Bc`` one facet at ``position`` [m] (area required).  ``specular``,
    ``diffuse`` reflectivities (sum <= 1), ``pressure`` [N/m^2], ``sun`` the direction to the
    Sun in N, ``eclipse`` whether the cylindrical shadow of radius ``shadow_radius`` [m] applies.
    ``name``: the prefix of its FMU inputs (default srp<i>)."""

    specular: float = 0.0
    diffuse: float = 0.0
    pressure: float = SOLAR_PRESSURE_1AU
    sun: tuple = (1.0, 0.0, 0.0)
    eclipse: bool = True
    shadow_radius: float = R_EARTH

    def __post_init__(self):
        c = Collector()
        vec3(c, "normal", self.normal, nonzero=True)
        vec3(c, "sun", self.sun, nonzero=True)
        number(c, "pressure", self.pressure, 0.0, unit_text=" N/m^2")
        ok = number(c, "specular", self.specular, 0.0, high=1.0) & number(c, "diffuse", self.diffuse, 0.0, high=1.0)
        if ok:
            c.check(self.specular + self.diffuse <= 1.0, "diffuse",
                    f"specular + diffuse = {self.specular + self.diffuse:g} must be <= 1 (the rest is absorbed)")
        c.check(isinstance(self.eclipse, bool), "eclipse", f"must be true or false, got {self.eclipse!r}")
        number(c, "shadow_radius", self.shadow_radius, 0.0, unit_text=" m")
        c.check(isinstance(self.name, str), "name", f"must be a string, got {self.name!r}")
        c.raise_if_any()


@dataclass(frozen=True)
class Drag(_SurfaceLoad):
    """Drag on ``member``'s surface (``area``, ``normal``, ``facets``, ``position`` as for srp),
    ``density`` rho0 [kg/m^3] at ``reference_altitude`` h0 [m], ``scale_height`` H [m],
    ``drag_coefficient`` C_D, ``body_radius`` R0 [m].  ``name``: its inputs' prefix."""

    density: float = 0.0
    reference_altitude: float = 0.0
    scale_height: float = 1.0
    drag_coefficient: float = 2.2
    body_radius: float = R_EARTH

    def __post_init__(self):
        c = Collector()
        vec3(c, "normal", self.normal, nonzero=True)
        number(c, "density", self.density, 0.0, unit_text=" kg/m^3")
        number(c, "reference_altitude", self.reference_altitude, unit_text=" m")
        number(c, "scale_height", self.scale_height, 0.0, strict=True, unit_text=" m")
        number(c, "drag_coefficient", self.drag_coefficient, 0.0)
        number(c, "body_radius", self.body_radius, 0.0, unit_text=" m")
        c.check(isinstance(self.name, str), "name", f"must be a string, got {self.name!r}")
        c.raise_if_any()


@dataclass(frozen=True)
class MagneticTorque:
    """``dipole`` [A m^2] in B (the residual dipole), ``field`` B0 [T] at ``radius`` R0 [m],
    ``axis`` the dipole's unit axis in N.  ``name``: the prefix of its inputs (default
    magnetic<i>)."""

    dipole: tuple = (0.0, 0.0, 0.0)
    name: str = ""
    field: float = EARTH_DIPOLE_FIELD
    radius: float = R_EARTH
    axis: tuple = (0.0, 0.0, -1.0)

    def __post_init__(self):
        c = Collector()
        vec3(c, "dipole", self.dipole)
        vec3(c, "axis", self.axis, nonzero=True)
        number(c, "field", self.field, 0.0, unit_text=" T")
        number(c, "radius", self.radius, 0.0, strict=True, unit_text=" m")
        c.check(isinstance(self.name, str), "name", f"must be a string, got {self.name!r}")
        c.raise_if_any()

    def problems_in(self, sc, c: Collector) -> None:
        return None

    def requests(self, sc):
        return []


@dataclass(frozen=True)
class ThermalBending:
    """Quasi-static thermal bending of ``member`` (a beam or plate with bending modes): either
    ``curvature`` kappa0 [1/m] at normal incidence, or the tube's ``absorptivity`` alpha_s,
    ``radius`` r [m], ``thickness`` h [m], ``conductivity`` k [W/(m K)], ``emissivity`` eps,
    mean ``temperature`` T [K], ``expansion`` alpha_T [1/K] and ``solar_flux`` S [W/m^2]
    (eq. H1-H2).  ``sun`` the direction to the Sun in N, ``eclipse``/``shadow_radius`` as srp.
    ``lag`` tau [s] > 0: the curvature lags (eq. H4) from ``initial_curvature`` [1/m] (B, default
    the quasi-static value at the start).  Or, with the physical properties, the wall's ``density``
    rho [kg/m^3] and ``specific_heat`` c [J/(kg K)]: the lag tau = rho c h / (k h / r^2 + 4 eps sigma T^3)
    of eq. (H1) (:attr:`tau`)."""

    member: str = ""
    name: str = ""
    curvature: Optional[float] = None
    absorptivity: Optional[float] = None
    radius: Optional[float] = None
    thickness: Optional[float] = None
    conductivity: Optional[float] = None
    emissivity: Optional[float] = None
    temperature: Optional[float] = None
    expansion: Optional[float] = None
    solar_flux: float = SOLAR_FLUX_1AU
    sun: tuple = (1.0, 0.0, 0.0)
    eclipse: bool = True
    shadow_radius: float = R_EARTH
    lag: Optional[float] = None
    density: Optional[float] = None
    specific_heat: Optional[float] = None
    initial_curvature: Optional[tuple] = None

    def __post_init__(self):
        c = Collector()
        given = [k for k in _PHYSICAL if getattr(self, k) is not None]
        if self.lag is not None and number(c, "lag", self.lag, 0.0, strict=True, unit_text=" s"):
            object.__setattr__(self, "lag", float(self.lag))
        self._capacity_problems(c)
        if self.initial_curvature is not None:
            if self.lag is None and self.density is None:
                c.add("initial_curvature", "needs 'lag' (or 'density' and 'specific_heat'): the quasi-static "
                      "curvature has no state to start from")
            else:
                vec3(c, "initial_curvature", self.initial_curvature)
        if self.curvature is not None:
            number(c, "curvature", self.curvature, unit_text=" 1/m")
            for k in given:
                c.add(k, "not used with 'curvature' (give either curvature or the tube's physical properties)")
        else:
            missing = [k for k in _PHYSICAL if k not in given]
            c.check(not missing, "curvature", f"give 'curvature' [1/m] or all of {', '.join(_PHYSICAL)} "
                    f"(missing: {', '.join(missing)})")
            for k in given:
                number(c, k, getattr(self, k), 0.0, strict=k in ("radius", "thickness", "temperature"))
            for k in ("absorptivity", "emissivity"):
                if k in given and finite(getattr(self, k)):
                    c.check(getattr(self, k) <= 1.0, k, f"must be <= 1, got {getattr(self, k)!r}")
        number(c, "solar_flux", self.solar_flux, 0.0, unit_text=" W/m^2")
        vec3(c, "sun", self.sun, nonzero=True)
        c.check(isinstance(self.eclipse, bool), "eclipse", f"must be true or false, got {self.eclipse!r}")
        number(c, "shadow_radius", self.shadow_radius, 0.0, unit_text=" m")
        c.check(isinstance(self.name, str), "name", f"must be a string, got {self.name!r}")
        c.raise_if_any()

    def _capacity_problems(self, c: Collector) -> None:
        """Problems of ``density``/``specific_heat``: both or neither, > 0, with the tube's
        physical properties (their conductance divides the capacity) and not with ``lag``."""
        pair = {k: getattr(self, k) for k in ("density", "specific_heat")}
        if all(v is None for v in pair.values()):
            return
        for k, v in pair.items():
            other = "specific_heat" if k == "density" else "density"
            if v is None:
                c.add(other, f"needs '{k}' too: the thermal lag is rho c h over the conductance of eq. (H1)")
            else:
                number(c, k, v, 0.0, strict=True, unit_text=" kg/m^3" if k == "density" else " J/(kg K)")
        where = next(k for k, v in pair.items() if v is not None)
        if self.lag is not None:
            c.add(where, "not used with 'lag': give either the lag tau [s] or the wall's density and specific_heat")
        if self.curvature is not None:
            c.add(where, "needs the tube's physical properties (their conductance), not 'curvature'; or give 'lag'")

    @property
    def tau(self) -> Optional[float]:
        """The thermal lag tau [s] of eq. (H4): ``lag``, or rho c h / (k h / r^2 + 4 eps sigma T^3) of
        eq. (H1) from ``density`` and ``specific_heat``; None when quasi-static."""
        if self.lag is not None:
            return self.lag
        if self.density is None:
            return None
        return self.density * self.specific_heat * self.thickness / self._loss

    @property
    def kappa0(self) -> float:
        """kappa0 [1/m] (eq. H2)."""
        if self.curvature is not None:
            return float(self.curvature)
        return self.expansion * self.amplitude / self.radius

    @property
    def _loss(self) -> float:
        return self.conductivity * self.thickness / self.radius ** 2 + \
            4.0 * self.emissivity * STEFAN_BOLTZMANN * self.temperature ** 3

    @property
    def amplitude(self) -> float:
        """T_m* [K] at normal incidence (eq. H1, steady)."""
        return self.absorptivity * self.solar_flux / (2.0 * self._loss)

    @property
    def lagged(self) -> bool:
        """True when the curvature lags the Sun (``lag`` or the wall's capacity given: eq. H4, three states)."""
        return self.tau is not None

    def problems_in(self, sc, c: Collector) -> None:
        check_member(sc, c, self.member)
        if self.member == "Bc" or self.member not in [m.name for m in sc.members]:
            if self.member == "Bc":
                c.add("member", "thermal bending acts on a member's bending coordinates, not on 'Bc'")
            return
        m = sc.member(self.member)
        if not (m.modes.y or m.modes.z) or m.type == "rigid":
            c.add("member", f"{self.member!r} has no bending modes (thermal bending needs modes.y or modes.z)")
        elif m.shape_functions != "analytic":
            c.add("member", f"{self.member!r} uses shape_functions = {m.shape_functions!r}: thermal bending "
                  "needs the analytic shapes")

    def aux_rows(self, name: str) -> tuple:
        """The lagged curvature kappa_vec in B (eq. H4): three states '<name>.kappa_x/y/z' [1/m] as
        (name, unit, description, scale, load) rows (flexfmu.dynamics.layout.AuxState's fields),
        none when quasi-static.  Their size (tolerance scale) is kappa0."""
        if not self.lagged:
            return ()
        k0 = abs(self.kappa0)
        scale = k0 if 0.0 < k0 < float("inf") else 1.0
        return tuple((f"{name}.kappa_{a}", "1/m", f"thermal load {name}: lagged thermal curvature of "
                      f"{self.member}, body {a} (eq. H4, lag {self.tau:g} s)", float(scale), name) for a in "xyz")

    def requests(self, sc):
        if deploys(sc, self.member):        # its axis and bending directions come from the deploying tables
            return []
        L = sc.member(self.member).length
        return [PointRequest(self.member, (0.0, 0.0, 0.0)), PointRequest(self.member, (L, 0.0, 0.0))]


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
        check_member(sc, c, self.member, deploying="a thruster on a deploying member is not supported (its "
                     "'position' is fixed in the member frame, while the deployed part [0, l(t)] changes length): "
                     "mount it on 'Bc' or on a fixed-length member")

    def requests(self, sc):
        return [PointRequest(self.member, tuple(self.position)), PointRequest(self.member, (0.0, 0.0, 0.0)),
                PointRequest(self.member, tuple(unit(self.direction)))]

    def aux_rows(self, name: str) -> tuple:
        """The accumulated delta-v in N (eq. T2): '<name>.dv_x/y/z' [m/s] with ``delta_v``, else none,
        as (name, unit, description, scale, load) rows (flexfmu.dynamics.layout.AuxState's fields)."""
        if not self.delta_v:
            return ()
        return tuple((f"{name}.dv_{a}", "m/s", f"thruster {name}: accumulated velocity change of the centre of "
                      f"mass, inertial {a} (eq. T2; not fed back into the Keplerian orbit)", DV_SCALE, name)
                     for a in "xyz")

    def throttle_at(self, t: float) -> float:
        """The scheduled throttle at t [s] (right-continuous at the schedule's times)."""
        if not self.on:
            return float(self.throttle)
        return float(self.throttle) if any(a <= t < b for a, b in self.on) else 0.0

    def breaks(self) -> tuple:
        """The schedule's switching times [s]."""
        return tuple(v for w in self.on for v in w)


#: the CMG's ``gimbal`` modes: the angle prescribed by its inputs, or a state driven by a rate input
GIMBAL_MODES = ("prescribed", "state")


@dataclass(frozen=True)
class ControlMomentGyro:
    """``rotor_inertia`` J [kg m^2] spinning at ``speed`` Omega [rad/s] about ``spin_axis`` a0
    (Bc frame) at gimbal angle 0, turned about ``gimbal_axis`` g (Bc frame, perpendicular to
    a0); ``gimbal_angle`` delta0 [rad] at t = 0, ``rate`` [rad/s] over the intervals ``on``
    (pairs [t0, t1] [s]; empty: always).  ``member``: only ``Bc``.

    ``gimbal``: ``"prescribed"`` (default: delta(t) from the inputs gimbal_angle, gimbal_rate,
    gimbal_epoch) or ``"state"`` (delta is the auxiliary state '<name>.gimbal_angle' [rad] from
    ``gimbal_angle``, d delta/dt = the one input '<name>.gimbal_rate', which ``rate``/``on`` drive
    in flexfmu simulate and a steering law drives in an FMU)."""

    rotor_inertia: float = 0.0
    speed: float = 0.0
    name: str = ""
    member: str = "Bc"
    gimbal_axis: tuple = (0.0, 0.0, 1.0)
    spin_axis: tuple = (1.0, 0.0, 0.0)
    gimbal_angle: float = 0.0
    rate: float = 0.0
    on: tuple = ()
    gimbal: str = "prescribed"

    def __post_init__(self):
        c = Collector()
        c.check(self.gimbal in GIMBAL_MODES, "gimbal", f"must be one of {', '.join(map(repr, GIMBAL_MODES))}, "
                f"got {self.gimbal!r}")
        number(c, "rotor_inertia", self.rotor_inertia, 0.0, unit_text=" kg m^2")
        number(c, "speed", self.speed, unit_text=" rad/s")
        number(c, "gimbal_angle", self.gimbal_angle, unit_text=" rad")
        number(c, "rate", self.rate, unit_text=" rad/s")
        ok = vec3(c, "gimbal_axis", self.gimbal_axis, nonzero=True) & vec3(c, "spin_axis", self.spin_axis,
                                                                           nonzero=True)
        if ok:
            cos = float(unit(self.gimbal_axis) @ unit(self.spin_axis))
            c.check(abs(cos) < 1e-9, "spin_axis", f"must be perpendicular to gimbal_axis (cosine {cos:.3g})")
        c.check(self.member == "Bc", "member", f"a CMG sits on the central body 'Bc', got {self.member!r}")
        c.check(isinstance(self.name, str), "name", f"must be a string, got {self.name!r}")
        Thruster._check_schedule(self, c)          # the same interval rules as a thruster's
        c.raise_if_any()
        object.__setattr__(self, "on", tuple((float(a), float(b)) for a, b in self.on))

    def problems_in(self, sc, c: Collector) -> None:
        check_member(sc, c, self.member)

    def requests(self, sc):
        return [PointRequest("Bc", (0.0, 0.0, 0.0)), PointRequest("Bc", tuple(unit(self.gimbal_axis))),
                PointRequest("Bc", tuple(unit(self.spin_axis)))]

    @property
    def gimbal_state(self) -> bool:
        """True when the gimbal angle is an auxiliary state (``gimbal = "state"``)."""
        return self.gimbal == "state"

    def aux_rows(self, name: str) -> tuple:
        """With ``gimbal = "state"`` the gimbal angle delta: one state '<name>.gimbal_angle' [rad]
        (size 1 rad) as a (name, unit, description, scale, load) row (flexfmu.dynamics.layout.AuxState's
        fields); none when prescribed."""
        if not self.gimbal_state:
            return ()
        return ((f"{name}.gimbal_angle", "rad", f"cmg {name}: gimbal angle delta, d delta/dt = the input "
                 f"{name}.gimbal_rate (eq. G4)", 1.0, name),)

    def rate_at(self, t: float) -> float:
        """The gimbal rate [rad/s] at t [s] (right-continuous)."""
        if not self.on:
            return float(self.rate)
        return float(self.rate) if any(a <= t < b for a, b in self.on) else 0.0

    def angle_at(self, t: float) -> float:
        """delta(t) [rad]: delta0 plus the rate integrated over the intervals up to t."""
        if not self.on:
            return float(self.gimbal_angle + self.rate * t)
        fired = sum(max(0.0, min(t, b) - a) for a, b in self.on if t > a)
        return float(self.gimbal_angle + self.rate * fired)

    def breaks(self) -> tuple:
        return tuple(v for w in self.on for v in w)


#: the description class of every kind, per table: [[environment]] and [[actuators]]
#: (flexfmu.loads.registry pairs each with its physics module)
DESCRIPTIONS = {
    "environment": {"srp": SolarPressure, "drag": Drag, "magnetic": MagneticTorque, "thermal": ThermalBending},
    "actuators": {"thruster": Thruster, "cmg": ControlMomentGyro},
}


# --------------------------------------------------------------------------- a spacecraft's loads
def from_mapping(d, where: str, table: str = "environment"):
    """The description of one ``[[environment]]`` / ``[[actuators]]`` table (``kind`` picks the
    class); ConfigError with every problem under ``where`` (e.g. 'environment[0]')."""
    reg = DESCRIPTIONS[table]
    if not isinstance(d, dict):
        raise ConfigError(Problem(where, f"must be a table, got {type(d).__name__}"))
    kind = d.get("kind")
    if "kind" not in d:
        raise ConfigError(Problem("kind", f"missing: every [[{table}]] table needs a kind, one of "
                                  f"{', '.join(map(repr, reg))}")).located(where)
    if kind not in reg:
        other = [t for t, r in DESCRIPTIONS.items() if kind in r and t != table]
        hint = f" ({kind!r} belongs in [[{other[0]}]])" if other else ""
        raise ConfigError(Problem("kind", f"must be one of {', '.join(map(repr, reg))}, got {kind!r}{hint}")
                          ).located(where)
    cls = reg[kind]
    return from_table(cls, {k: v for k, v in d.items() if k != "kind"}, where)


def check_in(sc, c: Collector) -> None:
    """Problems of the spacecraft's environment and actuator descriptions that need the rest of
    it (members, default areas), keys under environment[i] / actuators[i]; duplicate names."""
    names: dict = {}
    for table in DESCRIPTIONS:
        for i, spec in enumerate(getattr(sc, table, ())):
            where = f"{table}[{i}]"
            if not isinstance(spec, tuple(DESCRIPTIONS[table].values())):
                c.add(where, f"must be one of the {table} descriptions ({', '.join(DESCRIPTIONS[table])}), got "
                      f"{type(spec).__name__}")
                continue
            sub = Collector()
            if getattr(sc, "system_modes", None) is not None and spec.requests(sc):
                sub.add("", "loads on member surfaces and points need the component-mode description (members), "
                        "not [system_modes]")
                c.problems.extend(p.located(where) for p in sub.problems)
                continue
            spec.problems_in(sc, sub)
            c.problems.extend(p.located(where) for p in sub.problems)
            nm = default_name(sc, table, i)
            if nm in names:
                c.add(f"{where}.name", f"duplicate load name {nm!r} (also {names[nm]}): their inputs would collide")
            names[nm] = where


def default_name(sc, table: str, i: int) -> str:
    """The load's ``name``, or <kind><k> (k counting the loads of that kind, from 1)."""
    specs = getattr(sc, table)
    spec = specs[i]
    if spec.name:
        return spec.name
    kind = kind_of(spec)
    k = sum(1 for s in specs[:i + 1] if kind_of(s) == kind)
    return f"{kind}{k}"


def kind_of(spec) -> str:
    """The kind name of a load description ('srp', 'thruster', ...); TypeError for anything else."""
    for table in DESCRIPTIONS.values():
        for kind, cls in table.items():
            if isinstance(spec, cls):
                return kind
    raise TypeError(f"not a load description: {type(spec).__name__}")


def aux_rows(sc) -> tuple:
    """Every auxiliary state of ``sc``'s loads, in load order ([[environment]] then [[actuators]]),
    as (name, unit, description, scale, load) rows (flexfmu.dynamics.layout.AuxState's fields):
    the ``aux`` block of its state layout (empty without such loads)."""
    out = []
    descs = tuple(c for table in DESCRIPTIONS.values() for c in table.values())
    for table in DESCRIPTIONS:
        for i, spec in enumerate(getattr(sc, table, ())):
            if isinstance(spec, descs) and hasattr(spec, "aux_rows"):       # anything else: check_in
                out += spec.aux_rows(default_name(sc, table, i))
    return tuple(out)


def describe_loads(sc) -> str:
    """'environment[0] srp 'solar', actuators[0] thruster 'thruster1'': every load of ``sc`` by table
    key, kind and name (for messages that refuse them)."""
    return ", ".join(f"{table}[{i}] {kind_of(s)} {default_name(sc, table, i)!r}"
                     for table in DESCRIPTIONS for i, s in enumerate(getattr(sc, table, ())))
