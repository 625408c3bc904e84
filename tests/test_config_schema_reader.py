"""The one schema reader (flexfmu.config.schema, issue 15): keys and defaults from the
dataclass fields, unknown keys with a suggestion, every problem with file and key; the
shared built-in resolver and cross-member check; no config <-> fem import cycle."""
from __future__ import annotations

import ast
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import pytest

import flexfmu
from flexfmu.config import ConfigError, Distribution, Member, Spacecraft, Wheel, spacecraft_from_dict
from flexfmu.config import loader, schema
from flexfmu.config.schema import Collector, Table, number, table_keys


@dataclass(frozen=True)
class Probe:
    """A dataclass of every kind of field the reader types by annotation."""

    name: str
    mass: float
    count: int = 3
    enabled: bool = True
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    values: tuple[float, ...] = ()
    period: Optional[float] = None
    start: float = field(default=0.5, metadata={"key": "from"})              # alias
    step: float = field(default=2.0, metadata={"table": "experiment"})       # in a sub-table
    file: Optional[str] = field(default=None, metadata={"toml": False})      # not a key

    def __post_init__(self):
        c = Collector(self)
        c.check(self.mass > 0, "mass", f"must be > 0, got {self.mass!r}")
        c.check(self.start < 1, "start", f"must be < 1, got {self.start!r}")
        c.raise_if_any()


def _read(data, file="probe.toml"):
    col = Collector(file=file)
    t = Table(col, data, "probe", Probe)
    return col, t, t.read()


def test_keys_come_from_the_fields_with_aliases_and_sub_tables():
    assert table_keys(Probe) == ("name", "mass", "count", "enabled", "axis", "values", "period", "from",
                                 "experiment")
    assert table_keys(Probe, "experiment") == ("step",)
    assert table_keys(Probe, exclude=("period",), extra=("velocity",))[-2:] == ("experiment", "velocity")


def test_defaults_and_types_come_from_the_fields():
    col, t, kw = _read({"name": "p", "mass": 2, "from": 0.25, "values": [1, 2]})
    assert not col.problems
    assert kw == {"name": "p", "mass": 2.0, "count": 3, "enabled": True, "axis": (0.0, 0.0, 1.0),
                  "values": (1.0, 2.0), "period": None, "start": 0.25}
    assert isinstance(kw["mass"], float) and t.build(kw) == Probe("p", 2.0, values=(1.0, 2.0), start=0.25)


def test_every_problem_at_once_with_file_key_and_suggestion():
    col, t, kw = _read({"name": 5, "mas": 1.0, "count": 1.5, "enabled": "yes", "axis": [1, 0],
                        "period": float("nan"), "from": "x"})
    got = {p.key: p.message for p in col.problems}
    assert all(p.file == "probe.toml" for p in col.problems)
    assert got["probe.mas"].startswith("unknown key 'mas' (did you mean 'mass'?); allowed keys: name, mass,")
    assert got["probe.mass"] == "missing required value"
    assert got["probe.name"] == "must be a string, got number 5"
    assert got["probe.count"] == "must be an integer, got number 1.5"
    assert got["probe.enabled"] == "must be true or false, got string 'yes'"
    assert got["probe.axis"] == "must be an array of 3 finite numbers, got array [1, 0]"
    assert got["probe.period"] == "must be a finite number, got nan"
    assert got["probe.from"] == "must be a number, got string 'x'"
    assert len(col.problems) == 8
    assert t.bad == {"mass", "name", "count", "enabled", "axis", "period", "from"}     # the unknown 'mas' is no value
    with pytest.raises(ConfigError) as ei:
        col.raise_if_any()
    assert str(ei.value).startswith("8 problems in probe.toml:\n  probe.toml: probe.mas: unknown key 'mas'")


def test_dataclass_problems_are_reported_at_the_toml_key_of_the_field():
    col, t, kw = _read({"name": "p", "mass": 1.0, "from": 3.0})
    assert t.build(kw) is None
    (p,) = col.problems
    assert (p.file, p.key, p.message) == ("probe.toml", "probe.from", "must be < 1, got 3.0")   # not .start


def test_a_value_that_is_not_a_table_is_named():
    col = Collector(file="f.toml")
    t = Table(col, [1, 2], "fmus[0]", Probe)
    assert not t.ok and str(col.problems[0]) == "f.toml: fmus[0]: must be a table, got array [1, 2]"


def test_converters_keep_their_bounds_in_the_message():
    col = Collector(file="f.toml")
    t = Table(col, {"mass": -1.0, "count": 0}, "", Probe)
    t.get("mass", number(positive=True))
    t.get("count", schema.integer(1, 8))
    assert [str(p) for p in col.problems] == ["f.toml: mass: must be > 0, got -1.0",
                                              "f.toml: count: must be an integer in 1..8, got 0"]


def test_dotted_names_are_joined_and_a_name_given_twice_is_listed():
    table = {"sc.pitch0": 1, "sc": {"pitch0": 2, "B1": {"x": 3}}, "r": {"start": 0, "stop": 1}}
    flat, twice = schema.dotted(table, leaf=lambda v: "start" in v)
    assert flat == {"sc.pitch0": 1, "sc.B1.x": 3, "r": {"start": 0, "stop": 1}} and twice == ["sc.pitch0"]


def test_overrides_are_checked_the_same_way_for_every_kind_of_file():
    problems: list = []
    got = list(schema.override_items([("pitch", "0.1"), ("", "1"), ("roll", " "), ("pitch", "2"), ("v", "[1, 2]"),
                                      (3, "x"), ("a",)], "f.toml", problems))
    assert got == [("pitch", 0.1, "pitch=0.1"), ("v", [1, 2], "v=[1, 2]")]
    assert [(p.key, p.message) for p in problems] == [
        ("override =1", "empty name (expected NAME=VALUE)"),
        ("override roll= ", "empty value for 'roll' (give a value, or none for the key's default)"),
        ("override pitch=2", "'pitch' is given twice (also pitch=0.1); give each name once"),
        ("override 3=x", "an override name must be a string, got number 3"),
        ("override", "must be a (name, value) pair, got ('a',)")]
    assert all(p.file == "f.toml" for p in problems)


# --- the heading of a ConfigError says where, also for the Python API (no file)

def test_python_api_heading_names_the_dataclass_and_its_fields():
    with pytest.raises(ConfigError) as ei:
        Member("B1", "Bc", "beam", -1.0, Distribution.uniform(1.0))
    assert str(ei.value).splitlines()[0] == "1 problem in Member(name='B1', ...) (keys are its fields):"
    assert ei.value.problems[0].key == "length"
    with pytest.raises(ConfigError) as ei:
        Wheel("w", (0.0, 0.0, 1.0), -1.0, mode="spin")
    assert str(ei.value).startswith("2 problems in Wheel(name='w', ...) (keys are its fields):")


def test_file_heading_names_the_file():
    with pytest.raises(ConfigError) as ei:
        loader.loads_spacecraft('name = "x"\ncolour = 1\n[central]\nmass = 1.0\ninertia = [1, 1, 1, 0, 0, 0]\n',
                                file="craft.toml")
    assert str(ei.value).startswith("1 problem in craft.toml:\n  craft.toml: colour: unknown key 'colour'")


# --- one built-in resolver, one cross-member check

def test_one_builtin_resolver_for_spacecraft_and_stages():
    from flexfmu.config import stages

    assert isinstance(loader.BUILTIN, schema.Builtins) and isinstance(stages.BUILTIN, schema.Builtins)
    assert "sfu" in loader.builtin_names() and "pmc" in stages.stage_names()
    with pytest.raises(ConfigError, match=r"unknown built-in spacecraft 'sfv' \(and no file of that name\) "
                                          r"\(did you mean 'sfu'\?\); built-in spacecraft: "):
        loader.load_spacecraft("sfv")
    with pytest.raises(ConfigError, match=r"unknown built-in stage 'pmx'.*did you mean 'pmc'"):
        stages.load_stage("pmx")


SC = {"name": "t", "central": {"mass": 100.0, "inertia": [10.0, 10.0, 10.0, 0.0, 0.0, 0.0]},
      "members": [{"name": "A", "type": "rigid", "length": 1.0, "mass": 1.0},
                  {"name": "A", "parent": "Z", "type": "rigid", "length": 1.0, "mass": 1.0}],
      "wheels": [{"name": "w", "axis": [0, 0, 1], "inertia": 0.1}, {"name": "w", "axis": [0, 1, 0], "inertia": 0.1}]}


@pytest.mark.parametrize("broken", [False, True], ids=["sections-build", "a-section-fails"])
def test_cross_member_checks_are_one_function(broken):
    """The same problems whether Spacecraft checks the built members or the loader the raw
    tables (a section failed to build, so there is no Spacecraft)."""
    d = {**SC, "orbit": {"period": -1.0}} if broken else SC
    with pytest.raises(ConfigError) as ei:
        spacecraft_from_dict(d, file="t.toml")
    got = {(p.key, p.message) for p in ei.value.problems}
    assert ("members[1] (A).name", "duplicate member name 'A'") in got
    assert ("members[1] (A).parent", "parent 'Z' of 'A' does not exist (known: ['A', 'Bc'])") in got
    assert ("wheels[1] (w).name", "duplicate wheel name 'w'") in got
    assert any(k == "orbit.period" for k, _ in got) == broken


def test_cross_member_checks_in_the_python_api_are_keyed_by_field():
    sc = spacecraft_from_dict({k: v for k, v in SC.items() if k != "members" and k != "wheels"})
    with pytest.raises(ConfigError) as ei:
        Spacecraft(name="t", central=sc.central, wheels=(Wheel("w", (0.0, 0.0, 1.0), 0.1),) * 2)
    assert str(ei.value).splitlines() == ["2 problems in Spacecraft(name='t', ...) (keys are its fields):",
                                          "  wheels[0].name: duplicate wheel name 'w'",
                                          "  wheels[1].name: duplicate wheel name 'w'"]


# --- no config <-> fem import cycle

SRC = Path(flexfmu.__file__).parent


def _module_level_imports(path: Path, module: str) -> set[str]:
    """The flexfmu modules ``module`` imports when it is imported (not inside functions)."""
    def top(stmts):
        for s in stmts:
            if isinstance(s, (ast.Import, ast.ImportFrom)):
                yield s
            elif isinstance(s, (ast.If, ast.Try)):
                yield from top(s.body + s.orelse + [x for h in getattr(s, "handlers", []) for x in h.body])

    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = set()
    for s in top(ast.parse(path.read_text(encoding="utf-8")).body):
        if isinstance(s, ast.Import):
            out |= {a.name for a in s.names}
        elif s.level:
            base = package.split(".")[:len(package.split(".")) - (s.level - 1)]
            out.add(".".join(base + ([s.module] if s.module else [])))
        else:
            out.add(s.module)
    return {m for m in out if m and m.startswith("flexfmu.")}


def _package_edges() -> dict:
    edges: dict = {}
    for path in SRC.rglob("*.py"):
        parts = path.relative_to(SRC.parent).with_suffix("").parts
        module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        a = module.split(".")[1] if "." in module else ""
        for imported in _module_level_imports(path, module):
            b = imported.split(".")[1]
            if a and a != b:
                edges.setdefault((a, b), set()).add(module)
    return edges


def test_fem_does_not_import_config_at_module_level():
    edges = _package_edges()
    assert ("config", "fem") in edges             # the stage reader (config.stages) uses the FE numerics
    assert ("fem", "config") not in edges, edges.get(("fem", "config"))


def test_no_two_packages_import_each_other_at_module_level():
    edges = _package_edges()
    cycles = sorted((a, b) for a, b in edges if (b, a) in edges and a < b)
    assert not cycles, {c: (edges[c], edges[c[::-1]]) for c in cycles}


def test_importing_fem_and_its_stage_name_imports_no_config():
    code = ("import sys, flexfmu.fem, flexfmu.fem.stages, flexfmu.fem.analysis\n"
            "print(sorted(m for m in sys.modules if m.startswith('flexfmu.config')))\n"
            "from flexfmu.fem.stages import load_stage\n"
            "import flexfmu.config.stages as s\n"
            "print(load_stage is s.load_stage)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[:2] == ["[]", "True"]
