"""Which columns of a recording a figure draws, read from their names alone.

Names are ``variable`` (``flexfmu simulate``: ``pitch``, ``B1.tip``, ``B1.z1``) or
``instance.variable`` (``flexfmu run``: ``sc.pitch``, ``sc.B1.tip``).  The member of a
tip, length or modal coordinate is the part before the variable; what precedes the
member is the instance."""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Iterable, Optional, Sequence

LIBRATION = ("pitch", "roll", "yaw")
_TIP = re.compile(r"^tip(_[xyz])?$")
_MODAL = re.compile(r"^(?!q\d)[a-z]\d+$")         # z1, y2, t1 ...; q0..q3 are the quaternion


@dataclass(frozen=True)
class Column:
    """Column ``index`` of the recording, ``name`` as recorded, split into ``instance``
    ('' in a simulate run), ``member`` ('' for a libration angle) and ``var``."""

    index: int
    name: str
    instance: str
    member: str
    var: str


def _member_column(i: int, name: str, parts: list) -> Column:
    return Column(i, name, ".".join(parts[:-2]), parts[-2], parts[-1])


def libration(names: Sequence[str]) -> list[Column]:
    out = []
    for i, n in enumerate(names):
        parts = n.split(".")
        if parts[-1] in LIBRATION:
            out.append(Column(i, n, ".".join(parts[:-1]), "", parts[-1]))
    return out


def tips(names: Sequence[str]) -> list[Column]:
    return [_member_column(i, n, n.split(".")) for i, n in enumerate(names)
            if len(n.split(".")) >= 2 and _TIP.match(n.split(".")[-1])]


def lengths(names: Sequence[str]) -> list[Column]:
    return [_member_column(i, n, n.split(".")) for i, n in enumerate(names)
            if len(n.split(".")) >= 2 and n.split(".")[-1] == "length"]


def modal(names: Sequence[str], known: Optional[Iterable[str]] = None) -> list[Column]:
    """Modal (generalized elastic) coordinates: the names in ``known`` (a model's layout,
    without instance prefix) when given, else every ``member.<letter><number>``."""
    known = set(known) if known is not None else None
    out = []
    for i, n in enumerate(names):
        parts = n.split(".")
        if known is not None:
            if len(parts) >= 2 and ".".join(parts[-2:]) in known:
                out.append(_member_column(i, n, parts))
            elif parts[-1] in known:                 # a system mode (S1): no member
                out.append(Column(i, n, ".".join(parts[:-1]), "", parts[-1]))
        elif len(parts) >= 2 and _MODAL.match(parts[-1]):
            out.append(_member_column(i, n, parts))
    return out


def instances(cols: Iterable[Column]) -> list[str]:
    seen: list[str] = []
    for c in cols:
        if c.instance not in seen:
            seen.append(c.instance)
    return seen
