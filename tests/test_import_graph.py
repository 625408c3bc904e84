"""The import graph of src/flexfmu (issue 15, "Verified by"): no cycles between packages,
the dynamics below the FMUs, the master and the command line, the command line on top.

An AST walk of every module: each ``import`` / ``from ... import`` anywhere in the file
(module level, inside functions, under ``try`` or ``if``) that names a flexfmu module is an
edge from the module's node to the target's.  A node is a subpackage (``config``,
``dynamics``, ``cli``, ...) or a top-level module (``propagate``, ``simulate``,
``control``, ...).  ``from X import name`` points at ``X.name`` when that is a module.
The root package ``flexfmu/__init__.py`` is the facade above everything (``flexfmu.run``,
``flexfmu.batch``, ``__version__``): it is no node, and ``import flexfmu`` (the FMU's
bootstrap locates the package folder with it) is no edge.  Nothing is imported: the
test reads the source.
"""
from __future__ import annotations

import ast
import collections
from pathlib import Path
from typing import NamedTuple

import pytest

import flexfmu

ROOT = Path(flexfmu.__file__).resolve().parent          # src/flexfmu

#: cycles between packages that remain, each as the set of nodes of one strongly connected
#: component, and why.  The test holds the graph's cycles equal to this set: a new cycle fails,
#: and so does a listed one that is gone (remove it here).  None remain: the load descriptions
#: live in config (config.loads, config.environment), the coordinate names of a description in
#: config.members, and the compiled core registers itself in dynamics.compiled (native imports
#: the dynamics, not the reverse).
REMAINING: set = set()

#: packages the dynamics must not import (issue 15), directly or through another package
ABOVE_DYNAMICS = ("fmi", "cosim", "cli")


class Edge(NamedTuple):
    source: str        # node
    target: str        # node
    where: str         # file:line
    text: str          # the import statement


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def is_module(name: str) -> bool:
    rel = ROOT.parent.joinpath(*name.split("."))
    return rel.with_suffix(".py").is_file() or (rel / "__init__.py").is_file()


def node_of(name: str):
    """'flexfmu.config.loader' -> 'config', 'flexfmu.propagate' -> 'propagate'; None for the
    root package and for other distributions."""
    parts = name.split(".")
    if parts[0] != "flexfmu" or len(parts) < 2:
        return None
    return parts[1]


def targets(node: ast.AST, module: str, is_package: bool) -> list[str]:
    """The flexfmu modules an import statement names (absolute dotted names)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[:len(base) - (node.level - 1)]
        origin = ".".join(base + ([node.module] if node.module else []))
    else:
        origin = node.module or ""
    subs = [f"{origin}.{a.name}" for a in node.names if is_module(f"{origin}.{a.name}")]
    return subs if len(subs) == len(node.names) else subs + [origin]


def edges() -> list[Edge]:
    out = []
    for path in sorted(ROOT.rglob("*.py")):
        module = module_name(path)
        source = node_of(module)
        if source is None:
            continue
        text = path.read_text(encoding="utf-8")
        for node in ast.walk(ast.parse(text, str(path))):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for t in targets(node, module, path.name == "__init__.py"):
                target = node_of(t)
                if target is not None and target != source:
                    out.append(Edge(source, target, f"{path.relative_to(ROOT.parent)}:{node.lineno}",
                                    ast.get_source_segment(text, node) or ast.unparse(node)))
    return out


def graph(es: list[Edge]) -> dict:
    g = collections.defaultdict(set)
    for e in es:
        g[e.source].add(e.target)
    return g


def cycles(g: dict) -> set:
    """The strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), set()

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.add(frozenset(comp))

    for v in sorted(set(g) | {w for ws in g.values() for w in ws}):
        if v not in index:
            visit(v)
    return out


def reachable(g: dict, start: str) -> dict:
    """{node: the node it was reached from} of everything ``start`` imports, directly or not."""
    seen, todo = {start: None}, [start]
    while todo:
        v = todo.pop()
        for w in sorted(g.get(v, ())):
            if w not in seen:
                seen[w] = v
                todo.append(w)
    return seen


def lines(es: list[Edge], nodes) -> str:
    """The import statements between the nodes of ``nodes``, one per line."""
    nodes = set(nodes)
    return "\n".join(f"  {e.where}: {e.source} -> {e.target}: {e.text}"
                     for e in es if e.source in nodes and e.target in nodes)


ES = edges()
G = graph(ES)


def test_the_walk_sees_module_level_and_function_local_imports():
    """The walk is not blind: known edges of both kinds are found (cli imports simulate at
    module level, cli.modes imports fem.analysis inside cmd_modes)."""
    found = {(e.source, e.target, e.where.split(":")[0]) for e in ES}
    assert ("cli", "simulate", "flexfmu/cli/simulate.py") in found
    assert ("cli", "fem", "flexfmu/cli/modes.py") in found
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == {frozenset("abc")}


def test_no_import_cycles_between_packages():
    found = cycles(G)
    new = found - REMAINING
    gone = REMAINING - found
    msg = "".join(f"\nimport cycle between {', '.join(sorted(c))}:\n{lines(ES, c)}" for c in sorted(new, key=sorted))
    assert not new, msg
    assert not gone, f"cycles listed in REMAINING are gone, remove them there: {[sorted(c) for c in gone]}"


#: the layers under the load physics and the compiled core, and what each must not reach
#: (directly or through another package): the descriptions (config) below the reference
#: equations (dynamics), both below the kernel (native) and the load physics (loads)
BELOW = {"config": ("dynamics", "loads", "native"), "dynamics": ("loads", "native")}


@pytest.mark.parametrize("low", sorted(BELOW))
def test_the_descriptions_and_the_reference_stay_below_the_physics_and_the_kernel(low):
    via = reachable(G, low)
    bad = [p for p in BELOW[low] if p in via]
    assert not bad, f"{low} reaches {bad}:\n" + lines(ES, set(via))


def test_the_compiled_core_registers_itself_with_the_dynamics():
    """dynamics.linear runs on the core flexfmu.native registers in dynamics.compiled: importing
    the dynamics does not import it; the first need loads it by name (compiled.PROVIDER); with no
    provider "auto" is the reference and "c" says why."""
    import subprocess
    import sys

    code = ("import sys\n"
            "import flexfmu.dynamics.linear as L, flexfmu.dynamics.compiled as C\n"
            "from flexfmu.config import load_spacecraft\n"
            "from flexfmu.dynamics.structure import build\n"
            "print('imported:', 'flexfmu.native' in sys.modules)\n"
            "m = build(load_spacecraft('sfu'))\n"
            "C.PROVIDER = 'flexfmu.no_such_kernel'\n"
            "assert C.core_for(m, 'auto') is None and C.core_for(m, 'python') is None\n"
            "try:\n    C.core_for(m, 'c')\nexcept RuntimeError as e:\n    print('c:', e)\n"
            "try:\n    C.core_for(m, 'fast')\nexcept ValueError as e:\n    print('fast:', e)\n"
            "C.PROVIDER = 'flexfmu.native'\n"
            "core = C.core_for(m, 'auto')\n"
            "import flexfmu.native as N\n"
            "print('registered:', C._KERNEL['core'] is N.Core, isinstance(core, N.Core))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "imported: False" in out, out
    assert "c: engine 'c': the compiled core is not loaded (import flexfmu.native" in out, out
    assert "fast: engine must be 'auto', 'c' or 'python', got 'fast'" in out, out
    assert "registered: True True" in out, out


def test_dynamics_imports_nothing_from_fmi_cosim_or_cli():
    direct = [e for e in ES if e.source == "dynamics" and e.target in ABOVE_DYNAMICS]
    assert not direct, "\n" + "\n".join(f"  {e.where}: {e.text}" for e in direct)
    via = reachable(G, "dynamics")
    bad = {}
    for p in ABOVE_DYNAMICS:
        if p in via:
            chain, v = [p], p
            while via[v] is not None:
                v = via[v]
                chain.append(v)
            bad[p] = " -> ".join(reversed(chain))
    assert not bad, "the dynamics reach " + "; ".join(bad.values()) + "\n" + lines(ES, set(via))


def test_nothing_imports_the_command_line():
    into = [e for e in ES if e.target == "cli"]
    assert not into, "\n" + "\n".join(f"  {e.where}: {e.text}" for e in into)


#: the flexfmu modules the command line imports inside its functions, each because it imports a
#: heavy library at module level (scipy.linalg, scipy.optimize, scipy.sparse): `flexfmu --help`
#: and the commands that do not need them start without
CLI_DEFERRED = {"flexfmu.closed_loop", "flexfmu.control", "flexfmu.dynamics.linear", "flexfmu.fem.analysis"}
#: libraries `import flexfmu.cli` must not load (optional extras, or slow to import)
HEAVY = ("matplotlib", "fmpy", "lxml", "pyarrow", "h5py", "dask", "scipy", "pythonfmu", "pandas")


def test_the_command_line_defers_only_heavy_imports():
    local = []
    for path in sorted((ROOT / "cli").glob("*.py")):
        module = module_name(path)
        text = path.read_text(encoding="utf-8")
        for fn in ast.walk(ast.parse(text)):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for node in ast.walk(fn):
                    if isinstance(node, (ast.Import, ast.ImportFrom)):
                        for t in targets(node, module, False):
                            if t.startswith("flexfmu") and t not in CLI_DEFERRED:
                                local.append(f"  {path.relative_to(ROOT.parent)}:{node.lineno}: "
                                             f"{ast.get_source_segment(text, node)}")
    assert not local, "function-local imports that could be static:\n" + "\n".join(local)


def test_importing_the_command_line_loads_no_heavy_library():
    import subprocess
    import sys

    code = ("import sys, flexfmu.cli\n"
            f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out
