"""Structure description: nodes, beam members, point masses, rigid links, supports.

Plain frozen dataclasses, validated at construction; no matrices are built
here (see :mod:`flexfmu.fem.assembly`).  All coordinates in metres, global
Cartesian axes.  Nodes are referred to by their ``label`` (``str`` or
``int``).  Every node has six DOFs, named :data:`DOF_NAMES`
(``ux, uy, uz`` [m], ``rx, ry, rz`` [rad], small rotations about the global
axes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np

from ..problems import Problems
from .elements import _inertia_array
from .sections import BeamSection

__all__ = ["DOF_NAMES", "Node", "Member", "PointMass", "RigidLink", "Support", "Structure"]

#: DOF names per node, in the order used by every 6-DOF block.
DOF_NAMES: tuple[str, ...] = ("ux", "uy", "uz", "rx", "ry", "rz")

NodeLabel = Union[str, int]


def _vector3(p: Problems, name: str, value, *, nonzero: bool = False) -> tuple[float, float, float] | None:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        p.add(name, f"must be a 3-vector of real numbers, got {value!r}")
        return None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        p.add(name, f"must be a finite 3-vector, got {value!r}")
        return None
    if nonzero and not np.any(v):
        p.add(name, "must be non-zero")
        return None
    return (float(v[0]), float(v[1]), float(v[2]))


def _label_ok(p: Problems, name: str, label) -> None:
    if isinstance(label, bool) or not isinstance(label, (str, int)):
        p.add(name, f"node labels must be str or int, got {label!r}")


@dataclass(frozen=True)
class Node:
    """A structural node: ``label`` (str or int) and ``position`` [m] (3-vector)."""

    label: NodeLabel
    position: tuple[float, float, float]

    def __post_init__(self) -> None:
        p = Problems("Node")
        _label_ok(p, "label", self.label)
        pos = _vector3(p, "position", self.position)
        p.raise_if_any()
        object.__setattr__(self, "position", pos)


@dataclass(frozen=True)
class Member:
    """A straight beam member between nodes ``node_i`` and ``node_j``.

    ``section``: :class:`BeamSection` (constant along the member);
    ``orientation``: vector [-] in the local x-y plane, +y side (see
    :func:`flexfmu.fem.elements.frame_rotation`); ``n_elements``: number of
    equal frame elements the member is meshed into (interior nodes are
    created by the assembly).
    """

    node_i: NodeLabel
    node_j: NodeLabel
    section: BeamSection
    orientation: tuple[float, float, float]
    n_elements: int = 1

    def __post_init__(self) -> None:
        p = Problems("Member")
        _label_ok(p, "node_i", self.node_i)
        _label_ok(p, "node_j", self.node_j)
        if not isinstance(self.section, BeamSection):
            p.add("section", f"must be a BeamSection, got {type(self.section).__name__}")
        v = _vector3(p, "orientation", self.orientation, nonzero=True)
        if isinstance(self.n_elements, bool) or not isinstance(self.n_elements, (int, np.integer)) \
                or self.n_elements < 1:
            p.add("n_elements", f"must be an integer >= 1, got {self.n_elements!r}")
        if not p.problems and self.node_i == self.node_j:
            p.add("node_j", f"must differ from node_i ({self.node_i!r})")
        p.raise_if_any()
        object.__setattr__(self, "orientation", v)
        object.__setattr__(self, "n_elements", int(self.n_elements))


@dataclass(frozen=True)
class PointMass:
    """Rigid lumped mass attached to ``node``.

    ``mass`` m [kg]; ``inertia`` J [kg m^2], 3 x 3 symmetric positive
    semi-definite tensor about the body's own centre of mass, global axes
    (default 0); ``offset`` [m]: centre of mass minus node position (default
    0).  Assembled with :func:`flexfmu.fem.elements.offset_point_mass_matrix`.
    """

    node: NodeLabel
    mass: float
    inertia: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 0.0),) * 3
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        p = Problems("PointMass")
        _label_ok(p, "node", self.node)
        p.non_negative("mass", self.mass)
        j = _inertia_array(self.inertia, p)
        r = _vector3(p, "offset", self.offset)
        p.raise_if_any()
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "inertia", tuple(tuple(float(x) for x in row) for row in j))
        object.__setattr__(self, "offset", r)


@dataclass(frozen=True)
class RigidLink:
    """Rigid connection: all six DOFs of ``slave`` follow ``master``.

    u_s = u_m + theta_m x (x_s - x_m), theta_s = theta_m; the slave DOFs are
    eliminated (master-slave transformation, Cook et al. 2002, Ch. 9).
    A node may be the slave of at most one link, a slave may not be a master
    and may not carry supports.
    """

    master: NodeLabel
    slave: NodeLabel

    def __post_init__(self) -> None:
        p = Problems("RigidLink")
        _label_ok(p, "master", self.master)
        _label_ok(p, "slave", self.slave)
        if not p.problems and self.master == self.slave:
            p.add("slave", f"must differ from master ({self.master!r})")
        p.raise_if_any()


@dataclass(frozen=True)
class Support:
    """Restrained (zero) DOFs of ``node``; default: clamped (all six)."""

    node: NodeLabel
    dofs: tuple[str, ...] = DOF_NAMES

    def __post_init__(self) -> None:
        p = Problems("Support")
        _label_ok(p, "node", self.node)
        dofs = (self.dofs,) if isinstance(self.dofs, str) else tuple(self.dofs)
        bad = [d for d in dofs if d not in DOF_NAMES]
        if bad:
            p.add("dofs", f"unknown DOF name(s) {bad}; expected a subset of {DOF_NAMES}")
        if not dofs:
            p.add("dofs", "must name at least one DOF")
        p.raise_if_any()
        object.__setattr__(self, "dofs", dofs)


@dataclass(frozen=True)
class Structure:
    """Complete description of a frame structure for modal analysis.

    ``nodes``: sequence of :class:`Node`; ``members``: :class:`Member`;
    ``point_masses``: :class:`PointMass`; ``rigid_links``: :class:`RigidLink`;
    ``supports``: :class:`Support` (empty = free-free).  Sequences are stored
    as tuples.  Cross-references are validated at construction and all
    problems reported in one FEMError, fields named like
    ``members[2].node_j``.
    """

    nodes: tuple[Node, ...]
    members: tuple[Member, ...] = ()
    point_masses: tuple[PointMass, ...] = ()
    rigid_links: tuple[RigidLink, ...] = ()
    supports: tuple[Support, ...] = ()

    def __post_init__(self) -> None:
        p = Problems("Structure")
        groups = (("nodes", Node), ("members", Member), ("point_masses", PointMass),
                  ("rigid_links", RigidLink), ("supports", Support))
        for name, kind in groups:
            items = getattr(self, name)
            if isinstance(items, (str, bytes)) or not hasattr(items, "__iter__"):
                p.add(name, f"must be a sequence of {kind.__name__}")
                continue
            items = tuple(items)
            object.__setattr__(self, name, items)
            for k, it in enumerate(items):
                if not isinstance(it, kind):
                    p.add(f"{name}[{k}]", f"must be a {kind.__name__}, got {type(it).__name__}")
        p.raise_if_any()
        self._check_references(p)
        p.raise_if_any()

    # -- validation of cross references ------------------------------------
    def _check_references(self, p: Problems) -> None:
        if not self.nodes:
            p.add("nodes", "must contain at least one node")
        pos: dict = {}
        for k, n in enumerate(self.nodes):
            if n.label in pos:
                p.add(f"nodes[{k}].label", f"duplicate label {n.label!r}")
            else:
                pos[n.label] = np.asarray(n.position)

        def known(name: str, label) -> bool:
            if label not in pos:
                p.add(name, f"unknown node {label!r}")
                return False
            return True

        connected: set = set()
        for k, m in enumerate(self.members):
            ok_i = known(f"members[{k}].node_i", m.node_i)
            ok_j = known(f"members[{k}].node_j", m.node_j)
            if not (ok_i and ok_j):
                continue
            connected.update((m.node_i, m.node_j))
            d = pos[m.node_j] - pos[m.node_i]
            length = float(np.linalg.norm(d))
            if length == 0.0:
                p.add(f"members[{k}]", f"zero length: nodes {m.node_i!r} and {m.node_j!r} coincide")
                continue
            v = np.asarray(m.orientation)
            if np.linalg.norm(np.cross(d / length, v / np.linalg.norm(v))) < 1e-8:
                p.add(f"members[{k}].orientation", f"{m.orientation} is parallel to the member axis")

        for k, pm in enumerate(self.point_masses):
            known(f"point_masses[{k}].node", pm.node)

        slaves: dict = {}
        masters: dict = {}
        for k, link in enumerate(self.rigid_links):
            ok_m = known(f"rigid_links[{k}].master", link.master)
            ok_s = known(f"rigid_links[{k}].slave", link.slave)
            if ok_s:
                if link.slave in slaves:
                    p.add(f"rigid_links[{k}].slave",
                          f"node {link.slave!r} is already the slave of rigid_links[{slaves[link.slave]}]")
                else:
                    slaves[link.slave] = k
            if ok_m:
                masters.setdefault(link.master, k)
            if ok_m and ok_s:
                connected.update((link.master, link.slave))
        for label, k in slaves.items():
            if label in masters:
                p.add(f"rigid_links[{masters[label]}].master",
                      f"node {label!r} is the slave of rigid_links[{k}] (chained links are not supported,"
                      " attach both slaves to the same master)")

        restrained: dict = {}
        for k, s in enumerate(self.supports):
            if not known(f"supports[{k}].node", s.node):
                continue
            if s.node in slaves:
                p.add(f"supports[{k}].node",
                      f"node {s.node!r} is the slave of rigid_links[{slaves[s.node]}] (support its master instead)")
            restrained.setdefault(s.node, set()).update(s.dofs)

        for k, n in enumerate(self.nodes):
            if n.label in pos and n.label not in connected and restrained.get(n.label, set()) != set(DOF_NAMES):
                p.add(f"nodes[{k}]", f"node {n.label!r} is not connected to any member or rigid link"
                      " (its DOFs would have no stiffness)")
