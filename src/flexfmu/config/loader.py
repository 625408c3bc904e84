"""Read spacecraft descriptions (TOML) into :class:`~flexfmu.config.model.Spacecraft`.

This is the one module that reads description files.  The schema is
documented in ``docs/spacecraft-toml.md``.  Every problem found - unknown
keys, wrong types, missing values and the validation errors of the
dataclasses in :mod:`flexfmu.config.model` - is collected and raised as ONE
:class:`~flexfmu.problems.ConfigError` whose problems carry the file
name and the full key path, e.g. ``members[1] (B2).deploy.from``.

Overrides (the command line's ``--set NAME=VALUE``) are applied to the raw
table before the dataclasses are built, so they are validated like the file.
"""
from __future__ import annotations

import copy
import math
import re
import sys
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Union

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from ..orbit import R_EARTH
from . import members as member_kinds
from .model import (
    CENTRAL,
    ORIENTATIONS,
    CentralBeam,
    CentralBody,
    Distribution,
    Initial,
    Joint,
    Member,
    Modes,
    Options,
    OrbitSpec,
    Point,
    Profile,
    Spacecraft,
    SystemModes,
    Wheel,
    tree_problems,
)
from .schema import (FROM_FIELD, SAME, BadValue, Builtins, Collector, ConfigError, Problem, Reported, Table, boolean,
                     construct, describe, did_you_mean, integer, is_real, label, number, numbers_, override_items,
                     package_data, parse_toml, read_toml, string, table_keys, vector)

__all__ = [
    "load_spacecraft",
    "loads_spacecraft",
    "spacecraft_from_dict",
    "builtin_names",
    "builtin_path",
    "override_names",
    "DEFAULT_ORBIT_PERIOD",
]

DEFAULT_ORBIT_PERIOD = 5400.0

# ---------------------------------------------------------------------------
# allowed keys of every table (order = order in messages and docs)

# the fields of the dataclass a table describes (model.py; TOML aliases as field metadata),
# plus the keys that are another way to give a field
TOP_KEYS = table_keys(Spacecraft)
SYSTEM_MODES_KEYS = table_keys(SystemModes)
CENTRAL_KEYS = table_keys(CentralBody)
BEAM_KEYS = table_keys(CentralBeam)
MEMBER_KEYS = table_keys(Member, extra=("mass",))          # mass [kg]: a uniform mass_per_length
MODES_KEYS = table_keys(Modes)
BEAM_MODES_KEYS = ("y", "z")                                # a central beam only bends
DIST_KEYS = table_keys(Distribution)
JOINT_KEYS = table_keys(Joint)
DEPLOY_KEYS = table_keys(Profile, extra=("velocity",))     # velocity [m/s]: gives the duration
WHEEL_KEYS = table_keys(Wheel)
POINT_KEYS = table_keys(Point)
ORBIT_KEYS = table_keys(OrbitSpec)
ORBIT_SIZE_KEYS = ("period", "altitude", "a")
INITIAL_KEYS = table_keys(Initial)
OPTIONS_KEYS = table_keys(Options)

# member keys settable with ``<member>.<key>`` (tables have their own forms)
MEMBER_OVERRIDE_KEYS = tuple(k for k in MEMBER_KEYS if k not in ("name", "modes", "joint", "deploy")) + (
    "tip_y", "tip_z")
CENTRAL_OVERRIDE_KEYS = ("tip_y", "tip_z", "damping_ratio")


# ---------------------------------------------------------------------------
# built-in descriptions

def _data_dir():
    return package_data()


#: the built-in descriptions (the one resolver of config.schema; the folder is looked up at
#: each use, so that a test can point _data_dir elsewhere)
BUILTIN = Builtins("spacecraft", plural="spacecraft", root=lambda: _data_dir())


def builtin_names() -> list[str]:
    """Names of the built-in descriptions (``src/flexfmu/data/<name>.toml``)."""
    return BUILTIN.names()


def builtin_path(name: str) -> Path:
    """Path of the built-in description ``name``; ConfigError if there is none."""
    return BUILTIN.path(name)


# ---------------------------------------------------------------------------
# public entry points

def load_spacecraft(source: Union[str, Path], overrides: Optional[Mapping[str, Any]] = None) -> Spacecraft:
    """Load a spacecraft from a built-in name (e.g. ``"sfu"``) or a TOML file path.

    ``overrides`` maps override names (``pitch``, ``orbit.eccentricity``,
    ``B1.deploy.enabled``, ...) to values, strings as typed on a command line
    (parsed by :func:`~flexfmu.config.schema.parse_value`) or Python values; a sequence of
    ``(name, value)`` pairs works too, and a name given twice there is an error.
    They are applied before validation.  Raises one :class:`ConfigError`
    listing every problem; a problem of an override itself (unknown or empty
    name, empty value) is keyed ``override NAME=VALUE``.
    """
    path = BUILTIN.resolve(source)            # a built-in name, or a file path
    if isinstance(source, str) and source in builtin_names():
        data = parse_toml(BUILTIN.text(source), str(path))
    else:
        data = read_toml(path, "spacecraft")
    return _build_spacecraft(data, str(path), overrides)


def loads_spacecraft(text: str, file: str = "<string>",
                     overrides: Optional[Mapping[str, Any]] = None) -> Spacecraft:
    """Build a spacecraft from TOML ``text``; ``file`` names it in messages."""
    return _build_spacecraft(parse_toml(text, file), file, overrides)


def spacecraft_from_dict(d: Mapping[str, Any], file: str = "<dict>",
                         overrides: Optional[Mapping[str, Any]] = None) -> Spacecraft:
    """Build a spacecraft from a dict shaped like the TOML file (not modified)."""
    if not isinstance(d, Mapping):
        raise ConfigError(Problem("", f"a description must be a table (mapping), got {describe(d)}", file))
    return _build_spacecraft(copy.deepcopy(dict(d)), file, overrides)


def variant_toml(source: Union[str, Path], overrides: Mapping[str, Any], name: str) -> str:
    """TOML text of a built-in or file description with ``overrides`` applied
    and renamed ``name`` (validated; comments are not kept)."""
    from .toml_write import dumps  # lazy: the TOML writer (json), not needed to read a description
    if isinstance(source, str) and source in builtin_names():
        path, text = builtin_path(source), BUILTIN.text(source)
    else:
        path = Path(source)
        text = path.read_text(encoding="utf-8")
    raw = tomllib.loads(text)
    problems, _ = _apply_overrides(raw, overrides, str(path))
    if problems:
        raise ConfigError(problems)
    raw["name"] = name
    out = dumps(raw)
    loads_spacecraft(out, file=f"{path} + overrides")      # validate the variant
    return out


# ---------------------------------------------------------------------------
# override values and names

def override_names(members: Optional[list[str]] = None) -> list[str]:
    """The possible override names (member names as ``<member>`` unless given)."""
    ms = members if members else ["<member>"]
    out = list(INITIAL_KEYS) + ["orientation"]
    out += [f"orbit.{k}" for k in ORBIT_KEYS] + [f"options.{k}" for k in OPTIONS_KEYS]
    for m in ms:
        out += [f"{m}.{k}" for k in MEMBER_OVERRIDE_KEYS]
        out += [f"{m}.deploy.{k}" for k in DEPLOY_KEYS] + [f"{m}.joint.{k}" for k in JOINT_KEYS]
        out += [f"{m}.modes.{k}" for k in MODES_KEYS]
    out += [f"{CENTRAL}.{k}" for k in CENTRAL_OVERRIDE_KEYS]
    return out


class _BadOverride(Exception):
    pass


def _possible_names_text(member_names: list[str]) -> str:
    ms = ", ".join(member_names) if member_names else "(no members)"
    return ("possible names: " + ", ".join(INITIAL_KEYS) + ", orientation, "
            f"orbit.<{'|'.join(ORBIT_KEYS)}>, options.<{'|'.join(OPTIONS_KEYS)}>, "
            f"<member>.<{'|'.join(MEMBER_OVERRIDE_KEYS)}>, <member>.deploy.<{'|'.join(DEPLOY_KEYS)}>, "
            f"<member>.joint.<{'|'.join(JOINT_KEYS)}>, <member>.modes.<{'|'.join(MODES_KEYS)}>, "
            f"{CENTRAL}.<{'|'.join(CENTRAL_OVERRIDE_KEYS)}> (central beam); members: {ms}")


def _set(table: dict, key: str, value: Any) -> None:
    if value is None:
        table.pop(key, None)
    else:
        table[key] = value


def _subtable(parent: dict, key: str, where: str, name: str, created: list) -> dict:
    t = parent.get(key)
    if t is None:
        t = parent[key] = {}
        created.append(where)
    elif not isinstance(t, dict):
        raise _BadOverride(f"cannot apply {name!r}: {where} is not a table")
    return t


def _set_tip(table: dict, index: int, value: Any) -> None:
    tip = table.get("initial_tip")
    tip = list(tip) if isinstance(tip, (list, tuple)) and len(tip) == 2 else [0.0, 0.0]
    tip[index] = value
    table["initial_tip"] = tip


def _apply_one(raw: dict, name: str, value: Any) -> tuple[list[str], list[str]]:
    """Apply one override; return (key paths it set, key paths of tables it created)."""
    parts = name.split(".")
    created: list[str] = []
    if len(parts) == 1 and name in INITIAL_KEYS:
        _set(_subtable(raw, "initial", "initial", name, created), name, value)
        return [f"initial.{name}"], created
    if name == "orientation":
        _set(raw, "orientation", value)
        return ["orientation"], created
    if len(parts) == 2 and parts[0] == "orbit" and parts[1] in ORBIT_KEYS:
        orbit = raw.get("orbit")
        if orbit is None:
            orbit = raw["orbit"] = {"period": DEFAULT_ORBIT_PERIOD}
        elif orbit == "none":                       # free flight, as a table
            orbit = raw["orbit"] = {"type": "free"}
        elif not isinstance(orbit, dict):
            raise _BadOverride(f"cannot apply {name!r}: orbit is not a table")
        if parts[1] in ORBIT_SIZE_KEYS and value is not None:
            for k in ORBIT_SIZE_KEYS:  # the size is given one way only
                orbit.pop(k, None)
        if parts[1] == "type" and value == "free":
            orbit.clear()              # free flight has no orbit elements (switching to it drops them)
        _set(orbit, parts[1], value)
        return [name], created
    if len(parts) == 2 and parts[0] == "options" and parts[1] in OPTIONS_KEYS:
        _set(_subtable(raw, "options", "options", name, created), parts[1], value)
        return [name], created
    if parts[0] == CENTRAL:
        if len(parts) != 2 or parts[1] not in CENTRAL_OVERRIDE_KEYS:
            known = [f"{CENTRAL}.{k}" for k in CENTRAL_OVERRIDE_KEYS]
            raise _BadOverride(f"unknown override name {name!r}{did_you_mean(name, known)}; for the central "
                               "body: " + ", ".join(known))
        central = raw.get("central")
        beam = central.get("beam") if isinstance(central, dict) else None
        if not isinstance(beam, dict):
            raise _BadOverride(f"cannot apply {name!r}: the central body has no flexible beam "
                               "([central.beam])")
        if parts[1] == "damping_ratio":
            _set(beam, "damping_ratio", value)
            return ["central.beam.damping_ratio"], created
        _set_tip(beam, 0 if parts[1] == "tip_y" else 1, value)
        return ["central.beam.initial_tip"], created
    # <member>.<...>
    members = raw.get("members")
    members = members if isinstance(members, list) else []
    hits = [(i, m) for i, m in enumerate(members) if isinstance(m, dict) and m.get("name") == parts[0]]
    rest = parts[1:]
    ok = (len(rest) == 1 and rest[0] in MEMBER_OVERRIDE_KEYS) or (len(rest) == 2 and (
        (rest[0] == "deploy" and rest[1] in DEPLOY_KEYS) or (rest[0] == "joint" and rest[1] in JOINT_KEYS)
        or (rest[0] == "modes" and rest[1] in MODES_KEYS)))
    if not hits or not ok:
        names = [m.get("name") for m in members if isinstance(m, dict) and isinstance(m.get("name"), str)]
        if not hits and len(parts) > 1:
            why = f"unknown override name {name!r} (no member named {parts[0]!r})"
        else:
            why = f"unknown override name {name!r}"
        why += did_you_mean(name, override_names(names) if names else override_names(["<member>"]))
        raise _BadOverride(f"{why}; {_possible_names_text(names)}")
    paths: list[str] = []
    for i, m in hits:
        where = label("members", i, m)
        if len(rest) == 1:
            key = rest[0]
            if key in ("tip_y", "tip_z"):
                _set_tip(m, 0 if key == "tip_y" else 1, value)
                paths.append(f"{where}.initial_tip")
                continue
            if key in ("mass", "mass_per_length") and value is not None:
                m.pop("mass", None)  # an override replaces the other way of giving the mass
                m.pop("mass_per_length", None)
            _set(m, key, value)
            paths.append(f"{where}.{key}")
        else:
            table = _subtable(m, rest[0], f"{where}.{rest[0]}", name, created)
            _set(table, rest[1], value)
            paths.append(f"{where}.{rest[0]}.{rest[1]}")
    return paths, created


def _apply_overrides(raw: dict, overrides: Mapping[str, Any], file: str):
    """Apply ``overrides`` (a mapping or a sequence of (name, value) pairs) to ``raw``.
    Returns (problems, notes); a problem of an override is keyed ``override NAME=VALUE``."""
    problems: list[Problem] = []
    notes: list[tuple[str, str]] = []  # (key path, note appended to problems there)
    for name, value, shown in override_items(overrides, file, problems):
        try:
            paths, created = _apply_one(raw, name, value)
        except _BadOverride as e:
            problems.append(Problem(f"override {shown}", str(e), file))
            continue
        for p in paths:
            notes.append((p, f"set by override {shown}"))
        for p in created:
            notes.append((p, f"table created by override {shown}"))
    return problems, notes


def _annotate(p: Problem, notes: list[tuple[str, str]]) -> Problem:
    extra = [n for path, n in notes
             if p.key == path or p.key.startswith(path + ".") or p.key.startswith(path + "[")]
    if not extra:
        return p
    return Problem(p.key, f"{p.message} ({'; '.join(dict.fromkeys(extra))})", p.file)


# ---------------------------------------------------------------------------
# typed reading of tables

class _Table(Table):
    """A TOML table being read (config.schema's Table: unknown keys reported, typed values,
    ``bad`` the keys whose checks are skipped); here a converter is called as
    ``conv(value, ctx, path)``, so that a nested table reports under its key path."""

    def __init__(self, ctx: Collector, data: Any, path: str, allowed):
        """``allowed``: the keys, or the dataclass whose fields they are (a key then read
        without a default takes its field's default: the defaults live in model.py)."""
        if not isinstance(data, Mapping):
            raise BadValue(f"must be a table, got {describe(data)}")
        cls = allowed if isinstance(allowed, type) else None
        super().__init__(ctx, data, path, cls, keys=None if cls else allowed)
        self.ctx = ctx

    def get(self, k: str, conv: Callable, default: Any = FROM_FIELD, sub: Any = SAME,
            missing: str = "missing required value") -> Any:
        """Value of ``k`` converted by ``conv(value, ctx, path)``; ``default`` if
        absent (required if no default).  On a problem, records it, marks ``k``
        bad and returns ``sub`` (a stand-in so construction can go on)."""
        return super().get(k, lambda v: conv(v, self.ctx, self.key(k)), default, sub, missing)


def _typed(conv):
    """A converter of config.schema (one for every kind of file) as the loader calls it."""
    return lambda v, ctx=None, path="": conv(v)


_number, _integer, _boolean, _string, _numbers = (_typed(c) for c in (number(), integer(), boolean, string(),
                                                                      numbers_))


def _vector(n: int, what: str):
    return _typed(vector(n, what))


_vec3 = _vector(3, "[x, y, z]")
_vec2 = _vector(2, "[y, z]")
_inertia6 = _vector(6, "[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]")


def _uniform(value: float) -> Distribution:
    try:
        return Distribution.uniform(value)
    except ConfigError as e:  # a plain number: the problem is the key itself
        raise ConfigError([Problem("" if p.key == "values" else p.key, p.message) for p in e.problems]) from None


def _distribution(v, ctx: Collector, path: str) -> Distribution:
    if is_real(v):
        return _uniform(_number(v))
    if not isinstance(v, Mapping):
        raise BadValue(f"must be a number or a table {{values = [...], stations = [...]}}, got {describe(v)}")
    t = _Table(ctx, v, path, DIST_KEYS)
    values = t.get("values", _numbers)
    stations = t.get("stations", _numbers, ())
    if t.bad:
        raise Reported
    return Distribution(values, stations)


def _modes(allowed: tuple[str, ...]):
    def conv(v, ctx: Collector, path: str) -> Modes:
        t = _Table(ctx, v, path, allowed)
        kw = {k: t.get(k, _integer, 0) for k in allowed}
        if t.bad:
            raise Reported
        return Modes(**kw)
    return conv


def _joint(v, ctx: Collector, path: str) -> Joint:
    t = _Table(ctx, v, path, Joint)
    if t.data.get("type", "fixed") == "fixed" and t.has("axis"):
        ctx.add(t.key("axis"), "applies to a hinge or slider; this joint is fixed (it would be ignored)")
        t.bad.add("axis")
    kw = dict(type=t.get("type", _string), axis=t.get("axis", _vec3), stiffness=t.get("stiffness", _number),
              damping=t.get("damping", _number), initial=t.get("initial", _number),
              initial_rate=t.get("initial_rate", _number))
    obj = construct(ctx, Joint, path, kw, t.bad)
    if obj is None:
        raise Reported
    return obj


def _duration_from_velocity(ctx: Collector, t: "_Table", frm, to, acc) -> float:
    """Duration [s] of a profile given its (cruise) velocity [m/s]: |to - from| / v
    at constant velocity, |to - from| / v + v / a for the trapezoid."""
    vel = t.get("velocity", _number, sub=1.0)
    if t.has("duration"):
        ctx.add(t.key("velocity"), "give either duration or velocity, not both")
        t.bad.add("duration")
        return 1.0
    if "velocity" in t.bad or "from" in t.bad or "to" in t.bad:
        return 1.0
    if not vel > 0:
        ctx.add(t.key("velocity"), f"must be > 0, got {vel!r}")
        t.bad.add("duration")
        return 1.0
    d = abs(to - frm)
    if acc is None:
        return d / vel if d > 0 else 1.0
    if acc > 0 and vel * vel > acc * d:
        ctx.add(t.key("velocity"), f"{vel} m/s cannot be reached with acceleration {acc} m/s^2 over {d} m "
                "(needs velocity^2 <= acceleration * |to - from|)")
        t.bad.add("duration")
        return 1.0
    return d / vel + vel / acc if acc > 0 else 1.0


def _profile(v, ctx: Collector, path: str) -> Profile:
    t = _Table(ctx, v, path, DEPLOY_KEYS)
    frm, to = t.get("from", _number, sub=1.0), t.get("to", _number, sub=1.0)
    acc = t.get("acceleration", _number, None)
    if t.has("velocity"):
        duration = _duration_from_velocity(ctx, t, frm, to, acc)
    else:
        duration = t.get("duration", _number, sub=1.0)
    kw = dict(from_length=frm, to_length=to, duration=duration, start=t.get("start", _number, 0.0),
              acceleration=acc, enabled=t.get("enabled", _boolean, True))
    bad = set(t.bad)
    if bad & {"from", "to", "duration"}:
        bad.add("acceleration")  # its feasibility check used stand-ins
    obj = construct(ctx, Profile, path, kw, bad)
    if obj is None:
        raise Reported
    return obj


# ---------------------------------------------------------------------------
# sections

def _member(ctx: Collector, raw: Any, label: str) -> Optional[Member]:
    try:
        t = _Table(ctx, raw, label, MEMBER_KEYS)
    except BadValue as e:
        ctx.add(label, f"each [[members]] entry {e}")
        return None
    n0 = len(ctx.problems)
    length = t.get("length", _number, sub=math.inf)
    if t.has("mass") and t.has("mass_per_length"):
        ctx.add(t.key("mass"), "give either mass [kg] (uniform) or mass_per_length [kg/m], not both")
        t.bad.add("mass_per_length")
        mpl = Distribution.uniform(0.0)
    elif t.has("mass"):
        mass = t.get("mass", _number)
        mpl = Distribution.uniform(0.0)
        if mass is not None and mass < 0:
            ctx.add(t.key("mass"), f"must be >= 0, got {mass!r}")
            t.bad.add("mass")
        if "mass" in t.bad or "length" in t.bad:
            t.bad.add("mass_per_length")
        elif length > 0 and math.isfinite(length):
            mpl = Distribution.uniform(mass / length)
        else:
            t.bad.add("mass_per_length")  # the length problem is reported by Member
    else:
        mpl = t.get("mass_per_length", _distribution, sub=Distribution.uniform(0.0),
                    missing="missing required value (give mass_per_length [kg/m] or mass [kg])")
    kw = dict(
        name=t.get("name", _string, sub="_"),
        parent=t.get("parent", _string, CENTRAL),
        type=t.get("type", _string, sub="beam"),
        length=length,
        mass_per_length=mpl,
        position=t.get("position", _vec3, (0.0, 0.0, 0.0)),
        axis=t.get("axis", _vec3, (1.0, 0.0, 0.0)),
        normal=t.get("normal", _vec3, (0.0, 0.0, 1.0)),
        width=t.get("width", _number, 0.0),
        thickness=t.get("thickness", _number, 0.0),
        EI_y=t.get("EI_y", _distribution, None),
        EI_z=t.get("EI_z", _distribution, None),
        GJ=t.get("GJ", _distribution, None),
        EA=t.get("EA", _distribution, None),
        polar_inertia_per_length=t.get("polar_inertia_per_length", _distribution, None),
        modes=t.get("modes", _modes(MODES_KEYS), Modes()),
        damping_ratio=t.get("damping_ratio", _number, 0.0),
        boundary=t.get("boundary", _string, "clamped"),
        joint=t.get("joint", _joint, Joint()),
        deploy=t.get("deploy", _profile, None),
        stowage=t.get("stowage", _vec3, None),
        rigid_below=t.get("rigid_below", _number, 0.0),
        initial_modes=t.get("initial_modes", _numbers, ()),
        initial_tip=t.get("initial_tip", _vec2, (0.0, 0.0)),
        shape_functions=t.get("shape_functions", _string, "analytic"),
    )
    bad = set(t.bad)
    if bad & {"position", "length", "deploy"}:
        bad.add("stowage")  # the channel and deploying-member checks used stand-ins
    if bad & {"length", "type", "rigid_below", "mass_per_length", "joint", "stowage", "position"}:
        bad.add("deploy")  # the deployment checks used stand-ins
    if "type" in bad:
        bad |= {"width", "thickness", "modes", "initial_tip", "initial_modes"}  # checks that depend on the type
    if "length" in bad:
        bad |= {"initial_tip", "initial_modes", "rigid_below"}    # bounds relative to the length
    if "modes" in bad:
        bad |= {"initial_modes", "deploy", "EI_y", "EI_z", "GJ", "EA"}
    if bad & {"EI_y", "EI_z", "GJ", "EA", "polar_inertia_per_length", "width"}:
        bad |= {"modes", "deploy"}
    if bad & {"axis", "normal"}:
        bad |= {"axis", "normal"}
    obj = construct(ctx, Member, label, kw, bad)
    if t.has("mass"):  # the file gave the mass: name that key, not the derived mass_per_length
        mpl_key = t.key("mass_per_length")
        ctx.problems[n0:] = [Problem(t.key("mass"), p.message) if p.key == mpl_key else p
                             for p in ctx.problems[n0:]]
    return obj if len(ctx.problems) == n0 else None


def _central_beam(v, ctx: Collector, path: str) -> CentralBeam:
    t = _Table(ctx, v, path, CentralBeam)
    kw = dict(length=t.get("length", _number, sub=math.inf),
              mass_per_length=t.get("mass_per_length", _distribution, sub=Distribution.uniform(0.0)),
              EI_y=t.get("EI_y", _distribution), EI_z=t.get("EI_z", _distribution),
              modes=t.get("modes", _modes(BEAM_MODES_KEYS)), damping_ratio=t.get("damping_ratio", _number),
              initial_modes=t.get("initial_modes", _numbers), initial_tip=t.get("initial_tip", _vec2))
    bad = set(t.bad)
    if "modes" in bad:
        bad |= {"initial_modes", "EI_y", "EI_z"}
    if bad & {"EI_y", "EI_z"}:
        bad.add("modes")
    obj = construct(ctx, CentralBeam, path, kw, bad)
    if obj is None:
        raise Reported
    return obj


def _central(v, ctx: Collector, path: str) -> CentralBody:
    t = _Table(ctx, v, path, CentralBody)
    kw = dict(mass=t.get("mass", _number, sub=math.inf),
              inertia=t.get("inertia", _inertia6, sub=(1.0, 1.0, 1.0, 0.0, 0.0, 0.0)),
              cm=t.get("cm", _vec3), beam=t.get("beam", _central_beam))
    obj = construct(ctx, CentralBody, path, kw, t.bad)
    if obj is None:
        raise Reported
    return obj


def _wheel(ctx: Collector, raw: Any, label: str) -> Optional[Wheel]:
    try:
        t = _Table(ctx, raw, label, Wheel)
    except BadValue as e:
        ctx.add(label, f"each [[wheels]] entry {e}")
        return None
    n0 = len(ctx.problems)
    kw = dict(name=t.get("name", _string, sub="_"), axis=t.get("axis", _vec3, sub=(0.0, 0.0, 1.0)),
              inertia=t.get("inertia", _number, sub=math.inf), speed=t.get("speed", _number),
              mode=t.get("mode", _string))
    obj = construct(ctx, Wheel, label, kw, t.bad)
    return obj if len(ctx.problems) == n0 else None


def _point(ctx: Collector, raw: Any, label: str) -> Optional[Point]:
    try:
        t = _Table(ctx, raw, label, Point)
    except BadValue as e:
        ctx.add(label, f"each [[points]] entry {e}")
        return None
    n0 = len(ctx.problems)
    kw = dict(name=t.get("name", _string, sub="_"), member=t.get("member", _string),
              position=t.get("position", _vec3))
    obj = construct(ctx, Point, label, kw, t.bad)
    return obj if len(ctx.problems) == n0 else None


def _orbit(v, ctx: Collector, path: str) -> OrbitSpec:
    if isinstance(v, str):
        if v == "none":                    # free flight
            return OrbitSpec(type="free")
        ctx.add(path, f"must be a table ([orbit]) or the string \"none\" (free flight), got string {v!r}")
        raise Reported
    t = _Table(ctx, v, path, ORBIT_KEYS)
    kind = t.get("type", _string, "kepler")
    if kind == "free":
        given = [k for k in ORBIT_KEYS if k != "type" and t.has(k)]
        for k in given:                    # refused, not ignored
            ctx.add(t.key(k), "does not apply in free flight (type = \"free\" has no orbit; it would be ignored)")
        if given or t.bad:
            raise Reported
        return OrbitSpec(type="free")
    kw = {k: t.get(k, _number, None) for k in ORBIT_SIZE_KEYS}
    kw["type"] = kind
    kw["eccentricity"] = t.get("eccentricity", _number, 0.0)
    kw["true_anomaly"] = t.get("true_anomaly", _number, 0.0)
    kw["body_radius"] = t.get("body_radius", _number, R_EARTH)
    bad = set(t.bad)
    if bad & set(ORBIT_SIZE_KEYS):
        bad.add("")  # "give exactly one of period, altitude, a"
    if bad & {"eccentricity", "body_radius"}:
        kw["body_radius"] = None  # no perigee check with a stand-in
    obj = construct(ctx, OrbitSpec, path, kw, bad)
    if obj is None:
        raise Reported
    return obj


def _initial(v, ctx: Collector, path: str) -> Initial:
    t = _Table(ctx, v, path, Initial)
    obj = construct(ctx, Initial, path, {k: t.get(k, _number) for k in INITIAL_KEYS}, t.bad)
    if obj is None:
        raise Reported
    return obj


def _options(system_modes: bool = False):
    def conv(v, ctx: Collector, path: str) -> Options:
        t = _Table(ctx, v, path, Options)
        kw = dict(stiffening=t.get("stiffening", _boolean, not system_modes),
                  gravity=t.get("gravity", _boolean), quadrature=t.get("quadrature", _integer))
        if system_modes and kw["stiffening"] is True:
            ctx.add(t.key("stiffening"), "the system-mode method uses a linear displacement field: "
                    "set false or leave it out")
            t.bad.add("stiffening")
        obj = construct(ctx, Options, path, kw, t.bad)
        if obj is None:
            raise Reported
        return obj
    return conv


def _system_modes(file: str):
    base = None if file.startswith("<") else Path(file).parent

    def conv(v, ctx: Collector, path: str) -> SystemModes:
        from .stages import StageError, load_stage_model, stage_names  # lazy: imports the FE model (flexfmu.fem)

        t = _Table(ctx, v, path, SystemModes)
        stage = t.get("stage", _string, sub="_")
        kw = dict(stage=stage, count=t.get("count", _integer), damping_ratio=t.get("damping_ratio", _number),
                  element_length=t.get("element_length", _number), axes=t.get("axes", _string),
                  initial_modes=t.get("initial_modes", _numbers))
        if "stage" not in t.bad and stage not in stage_names():
            cand = Path(stage)
            if not cand.is_absolute() and base is not None:
                cand = base / cand
            if not cand.is_file():
                ctx.add(t.key("stage"), f"unknown stage {stage!r}: not a built-in stage "
                        f"({', '.join(stage_names())}) and no file {str(cand)!r}")
                t.bad.add("stage")
            else:
                kw["stage"] = str(cand)
        if "stage" not in t.bad:
            try:
                load_stage_model(kw["stage"])
            except StageError as e:
                for p in e.problems:
                    ctx.add(t.key("stage"), f"stage file {p.file or kw['stage']}: "
                            f"{p.key + ': ' if p.key else ''}{p.message}")
                t.bad.add("stage")
        obj = construct(ctx, SystemModes, path, kw, t.bad)
        if obj is None:
            raise Reported
        return obj
    return conv


def _array_of_tables(ctx: Collector, top: _Table, key: str) -> list:
    return top.array(key)          # [] if absent; not an array: reported, key bad


def _tree_problems(ctx: Collector, members: list, points: list, wheels: list,
                   m_labels: list[str], p_labels: list[str], w_labels: list[str]) -> None:
    """The cross-member checks of :class:`Spacecraft` (model.tree_problems) on the raw tables,
    for a description whose sections did not all build (so Spacecraft cannot)."""
    def field(raw, k, default=None):
        if isinstance(raw, Mapping) and k not in raw:
            return default
        v = raw.get(k) if isinstance(raw, Mapping) else None
        return v if isinstance(v, str) else None

    tree_problems(ctx, [(field(m, "name"), field(m, "parent", CENTRAL)) for m in members],
                  [field(w, "name") for w in wheels], [(field(p, "name"), field(p, "member", CENTRAL)) for p in points],
                  m_labels, w_labels, p_labels)


def _loads(ctx: Collector, raw: list) -> list:
    """The [[loads]] tables as flexfmu.loads.Load (problems under 'loads[i]'); bad ones left out."""
    if not raw:
        return []
    from .loads import from_mapping as load_from_mapping  # lazy: the load descriptions, only for a craft with loads

    out = []
    for i, d in enumerate(raw):
        try:
            out.append(load_from_mapping(d, f"loads[{i}]"))
        except ConfigError as e:
            ctx.problems.extend(e.problems)
    return out


def _env_loads(ctx: Collector, top: "_Table", table: str) -> list:
    """The [[environment]] / [[actuators]] tables as load descriptions (flexfmu.config.environment;
    problems under 'environment[i]' / 'actuators[i]'); bad ones left out."""
    raw = _array_of_tables(ctx, top, table)
    if not raw:
        return []
    from .environment import from_mapping as env_from_mapping  # lazy: the load kinds, only for a craft with loads

    out = []
    for i, d in enumerate(raw):
        try:
            out.append(env_from_mapping(d, f"{table}[{i}]", table))
        except ConfigError as e:
            ctx.problems.extend(e.problems)
    return out


def _control(ctx: Collector, top: "_Table"):
    """The [control] table as a flexfmu.config.control.ControlSpec (problems under 'control'); None without it."""
    if not top.has("control"):
        return None
    from .control import control_from_mapping  # lazy: the control law's description, only with [control]

    try:
        return control_from_mapping(top.data["control"], "control")
    except ConfigError as e:
        ctx.problems.extend(e.problems)
        return None


def _load_coordinates(ctx: Collector, spacecraft: Spacecraft) -> None:
    """Unknown coordinates of the loads (key 'loads[i].coordinate', with a did-you-mean): the
    coordinate names come from the description (config.members.coordinate_names, the names
    the built model gives them), checked only when a load names one."""
    if not any(ld.coordinate is not None for ld in spacecraft.loads):
        return
    from .loads import check_coordinates  # lazy: the load descriptions, only for a craft with loads

    names = member_kinds.coordinate_names(spacecraft)
    try:
        check_coordinates(spacecraft.loads, names)
    except ConfigError as e:
        ctx.problems.extend(e.problems)


_INDEXED = re.compile(r"^(members|wheels|points)\[(\d+)\]")


def _build_spacecraft(raw: Any, file: str, overrides: Optional[Mapping[str, Any]]) -> Spacecraft:
    notes: list[tuple[str, str]] = []
    problems: list[Problem] = []
    if not isinstance(raw, dict):
        raise ConfigError(Problem("", f"a description must be a table, got {describe(raw)}", file))
    if overrides:
        problems, notes = _apply_overrides(raw, overrides, file)

    ctx = Collector()
    top = _Table(ctx, raw, "", TOP_KEYS)
    default_name = "spacecraft" if file.startswith("<") else Path(file).stem
    name = top.get("name", _string, default_name)
    description = top.get("description", _string, "")
    orientation = top.get("orientation", _string, "in-plane")
    system_modes = top.get("system_modes", _system_modes(file), None)
    if top.has("system_modes"):
        central = top.get("central", _central, None)
        if top.has("central"):
            ctx.add("central", "not allowed with [system_modes] (the FE stage describes the whole structure)")
        for k in ("members", "points"):
            if top.has(k):
                ctx.add(k, "not allowed with [system_modes] (the FE stage describes the whole structure)")
    else:
        central = top.get("central", _central, missing="missing required table [central] (mass, inertia)")

    raw_members = _array_of_tables(ctx, top, "members")
    raw_wheels = _array_of_tables(ctx, top, "wheels")
    raw_points = _array_of_tables(ctx, top, "points")
    m_labels = [label("members", i, m) for i, m in enumerate(raw_members)]
    w_labels = [label("wheels", i, w) for i, w in enumerate(raw_wheels)]
    p_labels = [label("points", i, p) for i, p in enumerate(raw_points)]
    members = [_member(ctx, m, m_labels[i]) for i, m in enumerate(raw_members)]
    wheels = [_wheel(ctx, w, w_labels[i]) for i, w in enumerate(raw_wheels)]
    points = [_point(ctx, p, p_labels[i]) for i, p in enumerate(raw_points)]

    if top.has("orbit"):
        orbit = top.get("orbit", _orbit)
    else:
        orbit = OrbitSpec(period=DEFAULT_ORBIT_PERIOD, body_radius=R_EARTH)
    loads = _loads(ctx, _array_of_tables(ctx, top, "loads"))
    environment = _env_loads(ctx, top, "environment")
    actuators = _env_loads(ctx, top, "actuators")
    control = _control(ctx, top)
    initial = top.get("initial", _initial, Initial())
    options = top.get("options", _options(top.has("system_modes")), Options(stiffening=not top.has("system_modes")))

    spacecraft = None
    parts = [central if system_modes is None else system_modes, orbit, initial, options,
             *members, *wheels, *points]
    if not ctx.problems and not problems and any(x is None for x in parts):  # pragma: no cover
        ctx.add("", "internal error: a section could not be built but no problem was recorded")
    if not ctx.problems and not problems:
        try:
            spacecraft = Spacecraft(name=name, central=central, members=tuple(members), wheels=tuple(wheels),
                                    points=tuple(points), orbit=orbit, initial=initial, options=options,
                                    orientation=orientation, description=description,
                                    system_modes=system_modes, loads=tuple(loads),
                                    environment=tuple(environment), actuators=tuple(actuators),
                                    control=control)
            _load_coordinates(ctx, spacecraft)
        except ConfigError as e:
            labels = {"members": m_labels, "wheels": w_labels, "points": p_labels}

            def relabel(key: str) -> str:
                m = _INDEXED.match(key)
                if not m:
                    return key
                return labels[m.group(1)][int(m.group(2))] + key[m.end():]

            ctx.problems.extend(Problem(relabel(p.key), p.message) for p in e.problems)
    else:
        if orientation is not None and orientation not in ORIENTATIONS:
            ctx.add("orientation", f"must be one of {ORIENTATIONS}, got {orientation!r}")
        _tree_problems(ctx, raw_members, raw_points, raw_wheels, m_labels, p_labels, w_labels)

    problems = problems + [p.located("", file) for p in ctx.problems]
    if problems:
        raise ConfigError([_annotate(p, notes) for p in problems])
    assert spacecraft is not None
    return spacecraft
