"""Connections between units: parsing, validation (all problems together),
algebraic-loop detection and the Gauss-Seidel order."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping

from .participants import Unit


class ConnectionError_(ValueError):
    """Invalid connections; ``problems`` lists every one."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__(f"{len(problems)} connection problem(s):\n  " + "\n  ".join(problems))


@dataclass(frozen=True)
class Port:
    instance: str
    variable: str

    @classmethod
    def parse(cls, text: str) -> "Port":
        """``instance.variable``; the instance name has no dot, the variable may."""
        inst, sep, var = text.partition(".")
        if not sep or not inst or not var:
            raise ValueError(f"{text!r} is not of the form instance.variable")
        return cls(inst, var)

    def __str__(self) -> str:
        return f"{self.instance}.{self.variable}"


@dataclass(frozen=True)
class Connection:
    src: Port
    dst: Port

    @classmethod
    def parse(cls, src: str, dst: str) -> "Connection":
        return cls(Port.parse(src), Port.parse(dst))

    def __str__(self) -> str:
        return f"{self.src} -> {self.dst}"


def validate(units: Mapping[str, Unit], connections: Iterable[Connection]) -> list[str]:
    """Every problem with the connections: missing instance or variable, wrong
    direction (output -> input), type or unit mismatch, an input fed twice."""
    problems: list[str] = []
    fed: dict[Port, Connection] = {}
    for c in connections:
        ok = True
        for end, want in ((c.src, "output"), (c.dst, "input")):
            u = units.get(end.instance)
            if u is None:
                problems.append(f"{c}: no instance named {end.instance!r} (instances: {sorted(units)})")
                ok = False
                continue
            v = u.variables.get(end.variable)
            if v is None:
                problems.append(f"{c}: {end.instance} has no variable {end.variable!r}")
                ok = False
            elif v.causality != want:
                problems.append(f"{c}: {end} is a {v.causality}, not an {want}")
                ok = False
        if not ok:
            continue
        vs = units[c.src.instance].variables[c.src.variable]
        vd = units[c.dst.instance].variables[c.dst.variable]
        if vs.type != vd.type:
            problems.append(f"{c}: type {vs.type} does not match {vd.type}")
        if vs.unit and vd.unit and vs.unit != vd.unit:
            problems.append(f"{c}: unit {vs.unit!r} does not match {vd.unit!r}")
        if c.dst in fed:
            problems.append(f"{c}: {c.dst} is already fed by {fed[c.dst].src}")
        fed[c.dst] = c
    return problems


def feedthrough(unit: Unit) -> dict[str, list[str]]:
    """output -> inputs it depends on directly (declared; unknown = all inputs).  Declared
    dependencies on anything else (states, parameters) are no feedthrough."""
    ins = unit.inputs()
    out = {}
    for name in unit.outputs():
        dep = unit.variables[name].depends_on
        out[name] = list(ins) if dep is None else [d for d in dep if d in ins]
    return out


def algebraic_loops(units: Mapping[str, Unit], connections: Iterable[Connection]) -> list[list[str]]:
    """Cycles of direct feedthrough through the connections (each a list of
    ``instance.variable``): a true algebraic loop, not a mere feedback path."""
    graph: dict[str, list[str]] = {}
    for name, u in units.items():
        for o, ins in feedthrough(u).items():
            for i in ins:
                graph.setdefault(f"{name}.{i}", []).append(f"{name}.{o}")
    for c in connections:
        graph.setdefault(str(c.src), []).append(str(c.dst))
    return [scc for scc in _sccs(graph) if len(scc) > 1 or scc[0] in graph.get(scc[0], [])]


def _sccs(graph: dict[str, list[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components (iterative)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = 0
    nodes = set(graph) | {w for ws in graph.values() for w in ws}
    for root in sorted(nodes):
        if root in index:
            continue
        work = [(root, iter(graph.get(root, [])))]
        index[root] = low[root] = counter; counter += 1
        stack.append(root); on.add(root)
        while work:
            v, it = work[-1]
            advanced = False
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter; counter += 1
                    stack.append(w); on.add(w)
                    work.append((w, iter(graph.get(w, []))))
                    advanced = True
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop(); on.discard(w); comp.append(w)
                    if w == v:
                        break
                out.append(sorted(comp))
    return out


def gauss_seidel_order(units: Mapping[str, Unit], connections: Iterable[Connection]) -> list[str]:
    """Instances in data-flow order: strongly connected groups of the instance
    graph in topological order; inside a feedback group, units without direct
    feedthrough first (they can step on old inputs), then declaration order."""
    names = list(units)
    graph = {n: [] for n in names}
    for c in connections:
        if c.src.instance != c.dst.instance:
            graph[c.src.instance].append(c.dst.instance)
    comps = _sccs(graph)            # Tarjan emits components in reverse topological order
    order: list[str] = []
    for comp in reversed(comps):
        direct = {n: any(feedthrough(units[n]).values()) for n in comp}
        order += sorted(comp, key=lambda n: (direct[n], names.index(n)))
    return order
