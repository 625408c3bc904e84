"""FE stage files: a small TOML schema for a free-free frame structure.

(Read here, in :mod:`flexfmu.config`, with the one schema reader; :mod:`flexfmu.fem`
stays pure numerics and imports nothing of ``config``.)

``load_stage(name_or_path)`` returns a :class:`~flexfmu.fem.structure.Structure`;
``load_stage_model`` also returns the member groups (which FE members and point
masses belong to which named component), used to describe modes by their
dominant component.  Built-in stages live in ``src/flexfmu/data/stages``
(``stage_names()``).  The schema is documented in ``docs/fem.md``.

Errors are :class:`StageError` (a :class:`~flexfmu.config.schema.ConfigError`,
so the command line reports them with exit status 2); every problem names the
file and the key, e.g. ``pmc.toml: beams[0] (truss).nodes[2]: unknown node 'X'``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Union

import numpy as np

from ..fem.plate import PlateStrip, chordwise_limit_hz, plate_strip_section
from ..fem.sections import BeamSection
from ..fem.structure import Member, Node, PointMass, Structure
from ..problems import FEMError
from .schema import (REQUIRED, BadValue, Builtins, Collector, ConfigError, Problem, Table, integer, label, number,
                     read_toml, string, table_keys, vector)

__all__ = ["StageError", "Stage", "load_stage", "load_stage_model", "stage_from_dict", "stage_names", "stage_path"]


# --------------------------------------------------------------------------- the file's tables
# Frozen dataclasses describing the tables of a stage file: the reader takes the allowed
# keys and defaults from their fields (docs/fem.md documents the same schema).

@dataclass(frozen=True)
class MeshSpec:
    """``[mesh]``: target ``element_length`` [m] of the FE elements, ``min_elements`` per member."""

    element_length: float = 5.0
    min_elements: int = 1


@dataclass(frozen=True)
class NodeSpec:
    """``[[nodes]]``: a named node at ``position`` [m] (stage frame)."""

    name: str
    position: tuple[float, float, float]


@dataclass(frozen=True)
class BeamSpec:
    """``[[beams]]``: component ``name`` of section ``section`` along the chain ``nodes``, or
    from node ``root`` along ``axis`` for ``length`` [m]; ``orientation`` the local +y side;
    ``elements`` per segment (default from the mesh)."""

    name: str
    section: str
    nodes: Optional[tuple] = None
    root: Optional[str] = None
    axis: Optional[tuple[float, float, float]] = None
    length: Optional[float] = None
    orientation: Optional[tuple[float, float, float]] = None
    elements: Optional[int] = None


@dataclass(frozen=True)
class PlateDefaults:
    """``[plate_defaults]``: ``thickness`` [m] and ``poisson_ratio`` of plates that give none."""

    thickness: Optional[float] = None
    poisson_ratio: float = 0.3


@dataclass(frozen=True)
class PlateSpec:
    """``[[plates]]``: a homogeneous panel ``name`` from node ``root`` along ``axis`` for
    ``length`` [m], ``width`` [m] across, plate ``normal``; ``mass`` [kg], out-of-plane
    rigidity ``EI_out`` [N m^2]; ``thickness`` [m] and ``poisson_ratio`` default to
    [plate_defaults]."""

    name: str
    root: str
    axis: tuple[float, float, float]
    normal: tuple[float, float, float]
    length: float
    width: float
    mass: float
    EI_out: float
    thickness: Optional[float] = None
    poisson_ratio: Optional[float] = None
    elements: Optional[int] = None


@dataclass(frozen=True)
class MassSpec:
    """``[[masses]]``: a point mass ``name`` of ``mass`` [kg] at ``node`` with ``offset`` [m] and
    ``inertia`` [kg m^2] (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) about its centre."""

    name: str
    node: str
    mass: float
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class StageFile:
    """The top level of a stage file (``sections``: ``[sections.NAME]`` tables of
    :class:`~flexfmu.fem.sections.BeamSection` fields)."""

    name: Optional[str] = None
    description: str = ""
    mesh: MeshSpec = field(default_factory=MeshSpec)
    sections: dict = field(default_factory=dict)
    nodes: tuple = ()
    beams: tuple = ()
    plates: tuple = ()
    plate_defaults: PlateDefaults = field(default_factory=PlateDefaults)
    masses: tuple = ()


TOP_KEYS = table_keys(StageFile)
SECTION_KEYS = table_keys(BeamSection)
#: defaults of a file's section beyond BeamSection's (polar_inertia may be left out: 0)
_SECTION_FILE_DEFAULTS = {"polar_inertia": 0.0}
SECTION_REQUIRED = tuple(k for k in SECTION_KEYS if k not in _SECTION_FILE_DEFAULTS
                         and BeamSection.__dataclass_fields__[k].default is REQUIRED)
_SECTION_CONV = {k: number(positive=True) for k in ("EA", "GJ", "EI_y", "EI_z")}
_SECTION_CONV.update({k: number(positive=True, allow_inf=True) for k in ("kGA_y", "kGA_z")})
_NON_NEGATIVE = number(non_negative=True)
_POSITIVE = number(positive=True)
_NAME = string(nonempty=True)
_VEC = vector(3)
_DIRECTION = vector(3, nonzero=True)


class StageError(ConfigError):
    """An invalid stage file (every problem with file and key)."""


@dataclass(frozen=True)
class Stage:
    """A loaded stage: the FE ``structure``, its ``name``, ``description``,
    source ``file``, the target ``element_length`` [m] used, and ``groups``:
    component name -> (member indices into ``structure.members``, point-mass
    indices into ``structure.point_masses``).  ``chordwise_hz`` gives, per
    plate, the first chord-wise frequency beyond which the equivalent beam is
    not valid (:func:`flexfmu.fem.plate.chordwise_limit_hz`)."""

    name: str
    description: str
    file: str
    element_length: float
    structure: Structure
    groups: dict
    chordwise_hz: dict

    @property
    def member_group(self) -> list[str]:
        """Component name of every FE member."""
        out = [""] * len(self.structure.members)
        for g, (mi, _) in self.groups.items():
            for i in mi:
                out[i] = g
        return out


# --------------------------------------------------------------------------- files
BUILTIN = Builtins("stage", "stages")


def stage_names() -> list[str]:
    """Names of the built-in stages."""
    return BUILTIN.names()


def stage_path(name: str) -> Path:
    """Path of built-in stage ``name`` (StageError if unknown)."""
    try:
        return BUILTIN.path(name)
    except ConfigError as e:
        raise StageError(e.problems) from None


def load_stage(source: Union[str, Path], *, element_length: Optional[float] = None) -> Structure:
    """The :class:`Structure` of a built-in stage name (``"pmc"``) or a stage file path.

    ``element_length`` [m] overrides the file's ``[mesh] element_length``.
    """
    return load_stage_model(source, element_length=element_length).structure


def load_stage_model(source: Union[str, Path], *, element_length: Optional[float] = None) -> Stage:
    """Like :func:`load_stage` but returns the :class:`Stage` (groups, metadata)."""
    try:
        path = BUILTIN.resolve(source)
        data = read_toml(path, "stage")
    except ConfigError as e:
        raise StageError(e.problems) from None
    return stage_from_dict(data, file=str(path), element_length=element_length)


# --------------------------------------------------------------------------- parsing
def _elements(given: Optional[int], length: float, h: float, nmin: int) -> int:
    """Elements of a segment of ``length`` [m]: as ``given``, else enough for the target size ``h``."""
    return given if given is not None else max(nmin, int(math.ceil(length / h - 1e-9)))


def _orth(axis) -> tuple:
    """A vector perpendicular to ``axis`` (for a default orientation)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    trial = np.array([0.0, 1.0, 0.0]) if abs(a[1]) < 0.9 else np.array([0.0, 0.0, 1.0])
    return tuple(trial - a * (a @ trial))


def _sections(p: Collector, top: Table) -> tuple[dict, dict]:
    """The built sections by name, and the raw ``[sections]`` table (names with problems too)."""
    raw_sections = top.data.get("sections", {})
    if not isinstance(raw_sections, dict):
        p.add("sections", "must be a table of named sections ([sections.NAME])")
        return {}, {}
    sections = {}
    for sname, raw in raw_sections.items():
        t = Table(p, raw, f"sections.{sname}", BeamSection)
        kw = {k: t.get(k, _SECTION_CONV.get(k, _NON_NEGATIVE), _SECTION_FILE_DEFAULTS.get(k, t.default(k)))
              for k in SECTION_KEYS}
        if t.ok and not t.bad:
            try:
                sections[sname] = BeamSection(**kw)
            except FEMError as e:
                p.extend(e, t.path)
    return sections, raw_sections


def stage_from_dict(data: dict, file: str = "<dict>", *, element_length: Optional[float] = None) -> Stage:
    """Build a :class:`Stage` from a dict shaped like a stage file."""
    p = Collector(file=file)
    top = Table(p, data, "", StageFile)
    name = top.get("name", _NAME, Path(file).stem)
    description = top.get("description", string(), "")
    mesh = Table(p, top.data.get("mesh", {}), "mesh", MeshSpec)
    h = mesh.get("element_length", _POSITIVE)
    if element_length is not None:
        try:
            h = _POSITIVE(element_length)
        except BadValue:
            p.add("mesh.element_length", f"override must be a finite number > 0, got {element_length!r}")
    nmin = mesh.get("min_elements", integer(1))
    sections, raw_sections = _sections(p, top)

    nodes: list[Node] = []
    pos: dict[str, np.ndarray] = {}
    for i, raw in enumerate(top.array("nodes")):
        t = Table(p, raw, label("nodes", i, raw), NodeSpec)
        n, x = t.get("name", _NAME), t.get("position", _VEC)
        if t.bad or not t.ok:
            continue
        if n in pos:
            p.add(t.key("name"), f"duplicate node name {n!r}")
            continue
        pos[n] = np.asarray(x)
        nodes.append(Node(n, x))

    members: list[Member] = []
    masses: list[PointMass] = []
    groups: dict[str, tuple[list, list]] = {}
    chordwise: dict[str, float] = {}

    def group(gname: str, key: str):
        if gname in groups:
            p.add(f"{key}.name", f"duplicate component name {gname!r}")
        return groups.setdefault(gname, ([], []))

    def known(key: str, node) -> bool:
        if node not in pos:
            p.add(key, f"unknown node {node!r}; nodes: {', '.join(pos)}")
            return False
        return True

    def tip(root: str, axis, length: float, gname: str) -> str:
        node = f"{gname}.tip"
        x = tuple(pos[root] + np.asarray(axis) / np.linalg.norm(axis) * length)
        pos[node] = np.asarray(x)
        nodes.append(Node(node, x))
        return node

    for i, raw in enumerate(top.array("beams")):
        t = Table(p, raw, label("beams", i, raw), BeamSpec)
        key = t.path
        gname = t.get("name", _NAME)
        sname = t.get("section", _NAME)
        sec = None
        if sname is not None:
            sec = sections.get(sname)
            if sec is None and sname in raw_sections:
                continue            # the section's own problems are reported
            if sec is None:
                p.add(t.key("section"), f"unknown section {sname!r}; sections: {', '.join(raw_sections)}")
        chain = None
        if t.has("nodes") and (t.has("root") or t.has("axis") or t.has("length")):
            p.add(key, "give either nodes = [...] or root, axis and length, not both")
        elif t.has("nodes"):
            v = t.data["nodes"]
            if not (isinstance(v, list) and len(v) >= 2 and all(isinstance(x, str) for x in v)):
                p.add(t.key("nodes"), f"must be an array of at least 2 node names, got {v!r}")
            elif all([known(f"{key}.nodes[{k}]", x) for k, x in enumerate(v)]):
                chain = list(v)
        else:
            root = t.get("root", _NAME, REQUIRED)
            axis = t.get("axis", _DIRECTION, REQUIRED)
            length = t.get("length", _POSITIVE, REQUIRED)
            if root is not None and known(t.key("root"), root) and axis is not None and length and gname:
                chain = [root, tip(root, axis, length, gname)]
        orient = t.get("orientation", _DIRECTION)
        n_el = t.get("elements", integer(1), sub=1)
        if chain is None or sec is None or gname is None or "orientation" in t.bad:
            continue
        g = group(gname, key)
        for a, b in zip(chain[:-1], chain[1:]):
            d = pos[b] - pos[a]
            L = float(np.linalg.norm(d))
            if L == 0:
                p.add(t.key("nodes"), f"nodes {a!r} and {b!r} coincide")
                continue
            v = orient if orient else _orth(d)
            if np.linalg.norm(np.cross(d / L, np.asarray(v) / np.linalg.norm(v))) < 1e-8:
                p.add(t.key("orientation"), f"{v} is parallel to the segment {a!r} -> {b!r}")
                continue
            g[0].append(len(members))
            members.append(Member(a, b, sec, v, _elements(n_el, L, h, nmin)))

    pdef = Table(p, top.data.get("plate_defaults", {}), "plate_defaults", PlateDefaults)
    for i, raw in enumerate(top.array("plates")):
        t = Table(p, raw, label("plates", i, raw), PlateSpec)
        key = t.path
        gname, root = t.get("name", _NAME), t.get("root", _NAME)
        axis, normal = t.get("axis", _DIRECTION), t.get("normal", _DIRECTION)
        L, b = t.get("length", _POSITIVE), t.get("width", _POSITIVE)
        mass, EI = t.get("mass", _POSITIVE), t.get("EI_out", _POSITIVE)
        # thickness and poisson_ratio: the plate's, else [plate_defaults] (reported there)
        src = t if t.has("thickness") else pdef
        th = src.get("thickness", _POSITIVE, REQUIRED)
        src = t if t.has("poisson_ratio") else pdef
        nu = src.get("poisson_ratio", number())
        n_el = t.get("elements", integer(1), sub=1)
        ok_root = root is not None and known(t.key("root"), root)
        if axis is not None and normal is not None:
            a = np.asarray(axis) / np.linalg.norm(axis)
            nn = np.asarray(normal) / np.linalg.norm(normal)
            if abs(a @ nn) > 1e-9:
                p.add(t.key("normal"), f"must be perpendicular to axis {axis}, got {normal}")
                continue
        if None in (gname, axis, normal, L, b, th, mass, EI, nu) or not ok_root or t.bad or pdef.bad:
            continue
        if th > b:
            p.add(t.key("thickness"), f"must not exceed the width ({th} > {b})")
            continue
        # smeared homogeneous plate with the given out-of-plane EI and mass
        E = 12.0 * EI / (b * th ** 3)
        rho = mass / (L * b * th)
        try:
            strip = PlateStrip(width=b, thickness=th, youngs_modulus=E, poisson_ratio=nu, density=rho)
        except FEMError as e:
            p.extend(e, key)
            continue
        sec = plate_strip_section(strip)
        chordwise[gname] = chordwise_limit_hz(strip)
        g = group(gname, key)
        t_node = tip(root, axis, L, gname)
        v = tuple(np.cross(nn, a))               # width direction = local y
        g[0].append(len(members))
        members.append(Member(root, t_node, sec, v, _elements(n_el, L, h, nmin)))

    for i, raw in enumerate(top.array("masses")):
        t = Table(p, raw, label("masses", i, raw), MassSpec)
        key = t.path
        gname, node = t.get("name", _NAME), t.get("node", _NAME)
        m = t.get("mass", _NON_NEGATIVE)
        I6, off = t.get("inertia", vector(6)), t.get("offset", _VEC)
        if node is not None and not known(t.key("node"), node):
            continue
        if t.bad or not t.ok:
            continue
        J = ((I6[0], -I6[3], -I6[4]), (-I6[3], I6[1], -I6[5]), (-I6[4], -I6[5], I6[2]))
        try:
            pm = PointMass(node, m, J, off)
        except FEMError as e:
            p.extend(e, key)
            continue
        g = group(gname, key)
        g[1].append(len(masses))
        masses.append(pm)

    if not nodes and not p.problems:
        p.add("nodes", "a stage needs at least one [[nodes]] entry")
    p.raise_if_any(StageError)
    try:
        structure = Structure(tuple(nodes), tuple(members), point_masses=tuple(masses))
    except FEMError as e:
        raise StageError([Problem(q.key, q.message, file) for q in e.problems]) from None
    return Stage(name=name or Path(file).stem, description=description, file=file, element_length=h,
                 structure=structure, groups={k: (tuple(a), tuple(b)) for k, (a, b) in groups.items()},
                 chordwise_hz=chordwise)
