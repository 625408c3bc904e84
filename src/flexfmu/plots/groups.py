"""Member groups: the panels of the tips figure.

From a spacecraft description, members alike (type, length, mass distribution, modes,
bending direction up to sign, deployment schedule) form one group: a member and its
mirror image share a panel, told apart by line style.  Without a description (a
results file replotted on its own), a member with two tip components gets a panel of
its own and the others are taken in order, at most ``PER_PANEL`` to a panel."""
from __future__ import annotations

from typing import Optional, Sequence

PER_PANEL = 4


def _direction(v) -> tuple:
    """A direction up to sign, rounded: (0, 0, 1) and (0, 0, -1) are the same key."""
    r = tuple(round(float(x), 6) + 0.0 for x in v)
    first = next((x for x in r if x != 0.0), 0.0)
    return tuple(-x + 0.0 for x in r) if first < 0 else r


def _key(m) -> tuple:
    d = m.deploy
    schedule = None if d is None else (d.from_length, d.to_length, d.duration, d.start, d.enabled)
    return (m.type, round(m.length, 6), repr(m.mass_per_length), m.modes, _direction(m.normal), schedule)


def from_description(sc) -> list[tuple[str, ...]]:
    """Groups of member names of the Spacecraft ``sc``, in description order; the central
    beam (``Bc``), when it bends, first and alone."""
    groups: dict = {}
    for m in sc.members:
        groups.setdefault(_key(m), []).append(m.name)
    out = [tuple(g) for g in groups.values()]
    if getattr(sc.central, "beam", None) is not None:
        out.insert(0, ("Bc",))
    return out


def fallback(members: Sequence[str], components: dict) -> list[tuple[str, ...]]:
    """Groups of ``members`` (in order) without a description; ``components[m]`` is the
    number of tip columns of member ``m``."""
    out, run = [], []
    for m in members:
        if components.get(m, 1) > 1:
            if run:
                out.append(tuple(run))
                run = []
            out.append((m,))
            continue
        run.append(m)
        if len(run) == PER_PANEL:
            out.append(tuple(run))
            run = []
    if run:
        out.append(tuple(run))
    return out


def arrange(members: Sequence[str], components: dict, described: Optional[list] = None) -> list[tuple[str, ...]]:
    """The panels for ``members``: the description's groups restricted to the members
    recorded (a recorded member the description lacks gets the fallback), else the fallback."""
    if not described:
        return fallback(members, components)
    present = set(members)
    out = [tuple(m for m in g if m in present) for g in described]
    out = [g for g in out if g]
    placed = {m for g in out for m in g}
    rest = [m for m in members if m not in placed]
    return out + fallback(rest, components)
