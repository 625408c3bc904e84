"""``flexfmu describe SPACECRAFT [--set NAME=VALUE ...]`` (``--list``: the built-in names):
mass, coordinates, quadrature points and outputs of a spacecraft description."""
from __future__ import annotations

import dataclasses

from ..config import builtin_names, load_spacecraft
from ..dynamics.outputs import output_specs
from ..dynamics.structure import build
from .common import overrides


def register(sub) -> None:
    """The ``describe`` subcommand."""
    dp = sub.add_parser("describe", help="coordinates and outputs of a spacecraft")
    dp.add_argument("spacecraft", nargs="?")
    dp.add_argument("--set", action="append", metavar="NAME=VALUE")
    dp.add_argument("--list", action="store_true", help="list the built-in spacecraft")
    dp.set_defaults(func=cmd_describe)



def cmd_describe(args) -> int:
    if args.list or not args.spacecraft:
        print("\n".join(builtin_names()))
        return 0
    sc = load_spacecraft(args.spacecraft, overrides=overrides(args.set))
    model = build(sc)
    print(f"{sc.name}: {sc.description}")
    total, per_member = _quadrature_points(sc, model)
    print(f"  mass {model.mass:.6g} kg, {len(sc.members)} members, {model.layout.n} generalized coordinates "
          f"(N_q = 3 + {model.layout.n}), {total}")
    if per_member:
        print(f"  quadrature points per member: {per_member}")
    print("  coordinates: " + ", ".join(model.layout.names))
    print("  outputs:")
    for o in output_specs(model):
        print(f"    {o.name:24s} [{o.unit}] {o.description}")
    return 0


def _quadrature_points(sc, model) -> tuple[str, str]:
    """(the total, the count per member) of the quadrature points of ``model``, as text.
    A deploying member's points sit at fixed fractions of its length (their masses scale
    with it), so its count holds over the whole deployment; a fixed member's count is
    the difference its own model makes to the central body's."""
    n_static = int(model.static.m.size)
    dep = model.deploy_points
    n_dep = {d.name: int((dep.member == i).sum()) for i, d in enumerate(model.deploying)} if dep is not None else {}
    total = n_static + sum(n_dep.values())
    if n_dep:
        head = (f"{total} quadrature points ({n_static} fixed, {sum(n_dep.values())} on deploying members at fixed "
                f"fractions of their length: {total} at every instant of the deployment)")
    else:
        head = f"{total} quadrature points"
    try:                                   # a model of the central body alone, then with each member
        bare = dataclasses.replace(sc, members=(), points=(), loads=())
        base = int(build(bare).static.m.size)
        parts = [f"central body{' and beam' if getattr(sc.central, 'beam', None) is not None else ''} {base}"]
        for m in sc.members:
            if m.name in n_dep:
                d = m.deploy
                parts.append(f"{m.name} {n_dep[m.name]} (deploying {d.from_length:g} -> {d.to_length:g} m)")
            elif m.parent == "Bc":
                alone = dataclasses.replace(sc, members=(m,), points=(), loads=())
                parts.append(f"{m.name} {int(build(alone).static.m.size) - base}")
            else:                          # on another member: counted with its chain
                parts.append(f"{m.name} (on {m.parent})")
    except (ValueError, KeyError) as e:    # a description that needs all its members: the total stands
        return head, f"not counted ({e.__class__.__name__}: {str(e).splitlines()[0]})"
    return head, ", ".join(parts) if sc.members else ""
