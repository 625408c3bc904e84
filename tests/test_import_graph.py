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

Two more checks of the imports (issue 15): every function-local import is a heavy or
optional library or says why it is local (``# lazy: <why>``), and every module imports on
its own, first, in an interpreter without flexfmu loaded (no import-time cycle).
"""
from __future__ import annotations

import ast
import collections
import os
import re
import subprocess
import sys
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
CLI_DEFERRED = {"flexfmu.closed_loop", "flexfmu.control", "flexfmu.dynamics.linear", "flexfmu.fem.analysis",
                # and what `flexfmu simulate` uses only with --loads, --format or plots (its lean start, issue 10)
                "flexfmu.loads", "flexfmu.exchange", "flexfmu.exchange.results", "flexfmu.plots",
                "flexfmu.plots.sources"}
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


@pytest.mark.parametrize("module", ["flexfmu", "flexfmu.batch", "flexfmu.cosim.run", "flexfmu.plots",
                                    "flexfmu.exchange.results", "flexfmu.ssp.run"])
def test_importing_a_front_module_loads_no_heavy_library(module):
    """The modules behind flexfmu.run, flexfmu.batch, the plots, the results formats and the
    SSP import load their heavy libraries (pandas, matplotlib, Dask, h5py, lxml, ...) only when
    they use them: hoisting their other imports to module level pulled none of them in."""
    code = (f"import sys, {module}\n"
            f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY + ('distributed',)!r})))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


def test_importing_the_command_line_loads_no_heavy_library():
    code = ("import sys, flexfmu.cli\n"
            f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


# ---------------------------------------------------------------------------
# function-local imports (issue 15): module-level imports, except (a) a heavy or optional
# third-party module, or (b) an import kept local on purpose (an import-time cycle inside a
# package, a lean start of `flexfmu --help` / `flexfmu simulate`), which says why on its
# line: ``# lazy: <why>``

#: third-party modules a function may import without a comment: heavy, or optional (an extra
#: of pyproject.toml, or only there as another package's dependency: lxml comes with fmpy)
LAZY_LIBRARIES = frozenset({"scipy", "matplotlib", "fmpy", "pythonfmu", "pyarrow", "h5py", "dask", "distributed",
                            "cffi", "lxml", "pandas", "control", "libcosimpy", "ecospy"})

#: files whose function-local imports their owner (another helper of issue 15) is bringing in
#: line; the lead removes each as it is done (a listed file that is clean fails the test, so
#: that the list only shrinks)
PENDING: dict = {}

_LAZY_COMMENT = re.compile(r"#\s*lazy:\s*\S")


class LocalImport(NamedTuple):
    line: int
    text: str          # the statement as written
    ok: bool           # a heavy / optional library, or a ``# lazy: <why>`` on its line(s)


def local_imports(text: str, filename: str = "<text>") -> list[LocalImport]:
    """The imports inside function bodies (at any depth: nested functions, lambdas, classes
    in functions) of the module source ``text``; module-level ones, under ``if`` / ``try``
    or in a class body included, are not listed."""
    src_lines = text.splitlines()
    out = []

    def library_only(node) -> bool:
        if isinstance(node, ast.Import):
            return all(a.name.split(".")[0] in LAZY_LIBRARIES for a in node.names)
        return not node.level and (node.module or "").split(".")[0] in LAZY_LIBRARIES

    def visit(node, in_function: bool):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)) and in_function:
                stmt = "\n".join(src_lines[child.lineno - 1:child.end_lineno])
                ok = library_only(child) or bool(_LAZY_COMMENT.search(stmt))
                out.append(LocalImport(child.lineno, ast.get_source_segment(text, child) or ast.unparse(child), ok))
            visit(child, in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))

    visit(ast.parse(text, filename), False)
    return out


def test_the_local_import_check_tells_the_kinds_apart():
    """The checker is not blind: on a made-up module it flags exactly the local imports of
    flexfmu or the standard library without ``# lazy:``, and names their lines."""
    text = ("import os\n"                                         # 1 module level
            "try:\n    import tomllib\nexcept ImportError:\n    tomllib = None\n"   # 3 module level
            "class C:\n    import json\n"                          # 7 class body: module level
            "def f():\n"
            "    import shutil\n"                                  # 9  bad
            "    import scipy.linalg\n"                            # 10 heavy
            "    from matplotlib import pyplot\n"                  # 11 heavy
            "    from .model import X  # lazy: model imports this module\n"  # 12 lazy
            "    from .model import Y  # lazy:\n"                  # 13 a lazy without a why: bad
            "    def g():\n"
            "        from ..config import load_spacecraft\n"       # 15 nested: bad
            "    from . import (a,\n"
            "                   b)  # lazy: a cycle\n"             # 16 multi-line, comment on its last line
            "    import numpy, scipy\n")                           # 18 numpy is not heavy: bad
    found = local_imports(text)
    assert [i.line for i in found] == [9, 10, 11, 12, 13, 15, 16, 18]
    assert [i.line for i in found if not i.ok] == [9, 13, 15, 18]


def _function_local_violations() -> dict:
    """{file: [file:line: statement, ...]} of every function-local import of src/flexfmu that
    breaks the rule."""
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).as_posix()
        bad = [f"  {rel}:{i.line}: {i.text}" for i in local_imports(path.read_text(encoding="utf-8"), rel) if not i.ok]
        if bad:
            out[rel] = bad
    return out


def test_function_local_imports_are_heavy_libraries_or_say_why():
    bad = {f: v for f, v in _function_local_violations().items() if f not in PENDING}
    assert not bad, ("function-local imports that are neither a heavy/optional library "
                     f"({', '.join(sorted(LAZY_LIBRARIES))}) nor marked '# lazy: <why>' on their line:\n"
                     + "\n".join(line for v in bad.values() for line in v))


def test_the_pending_list_only_names_files_still_to_do():
    found = _function_local_violations()
    done = sorted(f"{f} ({who})" for f, who in PENDING.items() if f not in found)
    assert not done, f"files in PENDING with no function-local import left to fix, remove them there: {done}"


_COLD_IMPORT = r'''
import ast, importlib, os, sys, traceback
from pathlib import Path
root, names = Path(sys.argv[1]), sys.argv[2:]
pkg = root.name
# the third-party and standard modules the package imports at module level, loaded once here:
# what is tested is the order of flexfmu's own imports, and this keeps the test quick
for p in root.rglob("*.py"):
    for n in ast.parse(p.read_text(encoding="utf-8")).body:
        m = (n.names[0].name if isinstance(n, ast.Import) else
             n.module if isinstance(n, ast.ImportFrom) and not n.level else None)
        if m and m.split(".")[0] != pkg:
            try:
                importlib.import_module(m)
            except Exception:
                pass
assert not any(m.split(".")[0] == pkg for m in sys.modules), f"{pkg} was imported by a library"
# byte-compiled once here (into __pycache__, as an install does), not once per child
import compileall
compileall.compile_dir(str(root), quiet=2)
for name in names:
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:                       # a child with no flexfmu module loaded imports just this one
        os.close(r)
        try:
            importlib.import_module(name)
            msg = ""
        except BaseException:
            msg = traceback.format_exc()[-3000:]
        os.write(w, msg.encode())
        os._exit(0)
    os.close(w)
    chunks = []
    while True:
        c = os.read(r, 65536)
        if not c:
            break
        chunks.append(c)
    os.close(r)
    _, status = os.waitpid(pid, 0)
    err = b"".join(chunks).decode()
    if err or status:
        print(f"=== {name} (status {status})\n{err}")
'''


def package_modules() -> list[str]:
    """Every module of flexfmu by dotted name, but ``__main__`` ones (they run a command)."""
    return sorted(module_name(p) for p in ROOT.rglob("*.py") if p.stem != "__main__")


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_every_module_of_the_package_imports_on_its_own():
    """Each module imported first in an interpreter that has no flexfmu module loaded (a
    fork per module): an import-time cycle (``from .a import x`` while ``a`` is half
    initialised) or a hidden order dependency fails here, naming the module."""
    names = package_modules()
    assert "flexfmu.cosim.run" in names and "flexfmu" in names and "flexfmu.cli.__main__" not in names
    out = _cold_import(ROOT, names)
    assert out == "", "modules that do not import on their own:\n" + out


def _cold_import(root: Path, names: list[str]) -> str:
    """What the cold-import script reports for the modules ``names`` of the package at ``root``."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root.parent), os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-c", _COLD_IMPORT, str(root), *names], capture_output=True, text=True,
                       timeout=300, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stdout


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_the_cold_import_check_sees_a_cycle(tmp_path):
    """A made-up package whose two modules import a name from each other: whichever is
    imported first fails (the other is half initialised); a module outside the cycle passes."""
    pkg = tmp_path / "h6cycle"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import B\nA = 1\n")
    (pkg / "b.py").write_text("from .a import A\nB = 2\n")
    (pkg / "c.py").write_text("import json\nC = 3\n")
    out = _cold_import(pkg, ["h6cycle.a", "h6cycle.b", "h6cycle.c", "h6cycle"])
    assert "=== h6cycle.a" in out and "=== h6cycle.b" in out and "h6cycle.c" not in out, out
    assert "partially initialized module" in out, out
