"""What `flexfmu simulate` imports (issue 10, the process-wall budget): only what its run needs.

Structural, not timed: a fresh interpreter runs a short simulation of a spacecraft without
loads and reports ``sys.modules``; the load descriptions and their physics, the control law,
the FE model, the FMU builders, the master, the batch runner and the optional libraries
(scipy on the C path, fmpy, matplotlib) must be absent.  The same check on a spacecraft that
has loads finds them, so the check is not blind.  The command line imports the module of the
command it runs only (``flexfmu.cli.COMMAND_MODULES``).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from flexfmu import cli

#: flexfmu modules a run without loads, controller or [system_modes] has no use for
OPTIONAL = ("flexfmu.config.environment", "flexfmu.config.loads", "flexfmu.config.control", "flexfmu.config.stages",
            "flexfmu.loads", "flexfmu.fem", "flexfmu.control", "flexfmu.closed_loop", "flexfmu.fmi", "flexfmu.cosim",
            "flexfmu.batch", "flexfmu.ssp")
#: third-party libraries the C path never needs (scipy: only the Python engine integrates with it)
LIBRARIES = ("scipy", "fmpy", "pythonfmu", "matplotlib", "pandas", "pyarrow", "h5py", "dask")

_RUN = """
import json, sys
from flexfmu import native
from flexfmu.config import spacecraft_from_dict
from flexfmu.dynamics.structure import build
from flexfmu.simulate import simulate
sc = spacecraft_from_dict(json.loads(sys.argv[1]))
model = build(sc)
res = simulate(model, sc.orbit.to_orbit(), 2.0, output_interval=1.0, loads=sc.loads)
print(json.dumps({"core": native.available(), "status": res.status, "samples": int(res.t.size),
                  "modules": sorted(sys.modules)}))
"""

#: a hub with one hinged rigid panel (the Basilisk comparison's kind of craft, smaller)
HUB_PANEL = {
    "name": "hub_panel",
    "central": {"mass": 750.0, "inertia": [900.0, 800.0, 600.0, 0.0, 0.0, 0.0]},
    "members": [{"name": "P1", "type": "rigid", "length": 9.7, "mass": 57.0, "position": [0.0, 1.5, 0.0],
                 "axis": [0.0, 1.0, 0.0], "normal": [1.0, 0.0, 0.0],
                 "joint": {"type": "hinge", "axis": [0.0, 0.0, 1.0], "stiffness": 2415.46, "initial": 0.01}}],
    "orbit": {"altitude": 500e3},
}
#: the same craft with a torque pulse ([[loads]]) and a thruster ([[actuators]], config.environment)
WITH_LOADS = {**HUB_PANEL,
              "loads": [{"torque": "x", "shape": "pulse", "start": 0.5, "duration": 1.0, "value": 0.5}],
              "actuators": [{"kind": "thruster", "thrust": 1.0, "position": [0.0, 1.0, 0.0],
                             "direction": [0.0, 0.0, 1.0]}]}


def _run(description: dict) -> dict:
    out = subprocess.run([sys.executable, "-c", _RUN, json.dumps(description)], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    return json.loads(out.splitlines()[-1])


def _loaded(modules, prefixes) -> list:
    return sorted(m for m in modules if any(m == p or m.startswith(p + ".") for p in prefixes))


def test_a_run_without_loads_imports_only_what_it_needs():
    r = _run(HUB_PANEL)
    assert r["status"] == 0 and r["samples"] == 3
    assert _loaded(r["modules"], OPTIONAL) == []
    libraries = [lib for lib in LIBRARIES if lib != "scipy" or r["core"]]      # no core: scipy integrates
    assert _loaded(r["modules"], libraries) == []
    assert _loaded(r["modules"], ("numpy.polynomial",)) == []     # the Gauss rules: dynamics.shapes.leggauss
    assert "flexfmu.simulate" in r["modules"] and "flexfmu.config.model" in r["modules"]


def test_a_run_with_loads_imports_their_descriptions_and_physics():
    """The check above is not blind: the same run with a [[loads]] pulse and a thruster loads
    the descriptions (config.loads, config.environment) and the loads' modules."""
    r = _run(WITH_LOADS)
    assert r["status"] == 0 and r["samples"] == 3
    found = _loaded(r["modules"], OPTIONAL)
    for name in ("flexfmu.config.loads", "flexfmu.config.environment", "flexfmu.loads.schedule"):
        assert name in found, found
    assert _loaded(r["modules"], ("flexfmu.fmi", "flexfmu.cosim", "flexfmu.batch", "fmpy", "matplotlib")) == []


_CLI = """
import json, sys
from flexfmu.cli import main
rc = main(["simulate", "sfu", "--stop-time", "1", "--interval", "0.5", "--no-plots", "--out", sys.argv[1]])
print(json.dumps({"rc": rc, "modules": sorted(sys.modules)}))
"""


def test_flexfmu_simulate_imports_no_other_command(tmp_path):
    out = subprocess.run([sys.executable, "-c", _CLI, str(tmp_path / "out")], capture_output=True, text=True,
                         check=True, timeout=120).stdout
    r = json.loads(out.splitlines()[-1])
    assert r["rc"] == 0 and (tmp_path / "out" / "results.csv").is_file()
    others = [f"flexfmu.cli.{m}" for m in cli.COMMANDS if m != "simulate"]
    assert _loaded(r["modules"], others) == []
    assert "flexfmu.cli.simulate" in r["modules"]
    assert _loaded(r["modules"], OPTIONAL) == []
    assert _loaded(r["modules"], ("fmpy", "pythonfmu", "matplotlib")) == []


@pytest.mark.parametrize("module", cli.COMMANDS)
def test_each_command_module_registers_the_commands_the_table_gives_it(module):
    sub = argparse.ArgumentParser(prog="flexfmu").add_subparsers(dest="command")
    cli.command_module(module).register(sub)
    assert sorted(sub.choices) == sorted(k for k, v in cli.COMMAND_MODULES.items() if v == module)


def test_the_full_parser_has_every_command_and_a_run_builds_its_own_only():
    def commands(ap):
        return [a for a in ap._subparsers._group_actions[0].choices]

    assert commands(cli.make_parser()) == list(cli.COMMAND_MODULES)      # the --help order
    assert set(cli.COMMAND_MODULES.values()) == set(cli.COMMANDS)
    assert commands(cli.make_parser("build")) == ["build", "inspect", "validate", "fmu-env"]
    assert commands(cli.make_parser("simulate")) == ["simulate"]
    assert commands(cli.make_parser("nosuch")) == list(cli.COMMAND_MODULES)


def test_models_and_results_compare_by_identity():
    """SystemModel and SimulationResult hold arrays, which have no value equality: they compare
    and hash by identity (a generated value == would raise on the arrays)."""
    from flexfmu.config import spacecraft_from_dict
    from flexfmu.dynamics.structure import build
    from flexfmu.simulate import simulate

    sc = spacecraft_from_dict(HUB_PANEL)
    a, b = build(sc), build(sc)
    assert a == a and a != b and len({a, b}) == 2
    r = simulate(a, sc.orbit.to_orbit(), 1.0, output_interval=0.5)
    assert r == r and r != simulate(a, sc.orbit.to_orbit(), 1.0, output_interval=0.5)


def test_without_deployment_the_modes_at_t0_stand_for_the_run():
    """stiffness_warning computes the modes once for a craft that does not deploy: they
    depend on time only through the deployed lengths.  The frequencies at t = 0 and later
    agree, and a stiff hinge still earns its warning, naming the member."""
    from flexfmu.config import spacecraft_from_dict
    from flexfmu.dynamics.structure import build
    from flexfmu.simulate import natural_frequencies, stiffness_warning

    stiff = {**HUB_PANEL, "members": [{**HUB_PANEL["members"][0],
                                       "joint": {**HUB_PANEL["members"][0]["joint"], "stiffness": 2.4e9,
                                                 "initial": 0.0}}]}     # not excited: the stability bound
    sc = spacecraft_from_dict(stiff)
    model, orbit = build(sc), sc.orbit.to_orbit()
    f0, f1 = natural_frequencies(model, orbit, 0.0), natural_frequencies(model, orbit, 300.0)
    assert [n for _, n in f0] == [n for _, n in f1] == [["P1.hinge"]]
    assert f1[0][0] == pytest.approx(f0[0][0], rel=1e-12) and f0[0][0] > 100.0        # Hz
    w = stiffness_warning(model, orbit, 2000.0, "DOP853", rhs_cost=1e-4)
    assert w is not None and w.startswith("stiff: a mode of P1.hinge (member P1)") and "DOP853" in w


_BLAS = """
import json, os, sys
import flexfmu.cli
import numpy
blas = str(numpy.__config__.CONFIG["Build Dependencies"]["blas"].get("name", "")).lower()
tasks = len(os.listdir("/proc/self/task")) if os.path.isdir("/proc/self/task") else None
print(json.dumps({"env": os.environ.get("OPENBLAS_NUM_THREADS"), "openblas": "openblas" in blas, "threads": tasks}))
"""


@pytest.mark.parametrize("given, expected", [(None, "1"), ("3", "3")], ids=["default-one", "the-users-kept"])
def test_the_command_line_starts_one_blas_thread_unless_told(given, expected):
    """flexfmu.cli sets OPENBLAS_NUM_THREADS=1 before numpy is imported (its matrices are small:
    BLAS threads only cost start-up); a value the user gave is kept."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    out = subprocess.run([sys.executable, "-c", _BLAS], capture_output=True, text=True, check=True, env=env,
                         timeout=60).stdout
    r = json.loads(out.splitlines()[-1])
    assert r["env"] == expected
    if given is None and r["openblas"] and r["threads"] is not None:
        assert r["threads"] == 1                   # no BLAS thread beside the main one


_EXIT = """
import atexit, gc, json, sys
atexit.register(lambda: print(json.dumps({"frozen": gc.get_freeze_count()})))   # first in, runs last
from flexfmu import cli
rc = cli.main(["describe", "sfu"])
rc2 = cli.main(["describe", "sfu"])
print(json.dumps({"rc": [rc, rc2], "handlers": len(cli._EXIT_HANDLER), "frozen_before_exit": gc.get_freeze_count()}))
"""


def test_a_command_skips_the_exit_time_collection_with_its_work_done():
    """main() registers gc.freeze to run at exit, once: the interpreter's last cyclic collection
    (10-15 ms of a command) then skips the heap, and the exit handlers registered before still
    run after it."""
    out = subprocess.run([sys.executable, "-c", _EXIT], capture_output=True, text=True, check=True,
                         timeout=60).stdout.splitlines()
    during, at_exit = json.loads(out[-2]), json.loads(out[-1])
    assert during == {"rc": [0, 0], "handlers": 1, "frozen_before_exit": 0}
    assert at_exit["frozen"] > 1000                 # the modules' objects, frozen by the handler


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 12, 24, 48, 64])
def test_the_gauss_rule_is_numpys_and_exact(n):
    """dynamics.shapes.leggauss (numpy's algorithm without importing numpy.polynomial): the
    points and weights of numpy.polynomial.legendre.leggauss, and exact on every polynomial of
    degree <= 2n - 1 (residuals against the closed-form integrals over [-1, 1])."""
    from numpy.polynomial.legendre import leggauss as numpy_leggauss

    from flexfmu.dynamics.shapes import gauss01, leggauss

    x, w = leggauss(n)
    xr, wr = numpy_leggauss(n)
    assert np.allclose(x, xr, rtol=0, atol=4e-16) and np.allclose(w, wr, rtol=1e-13, atol=0)
    assert np.all(np.diff(x) > 0) and np.all(w > 0)
    for k in range(2 * n):
        exact = (1 - (-1) ** (k + 1)) / (k + 1)                  # int_-1^1 x^k dx
        assert abs(w @ x ** k - exact) <= 1e-14 * max(1, n / 8), k
    z, v = gauss01(n)
    assert v.sum() == pytest.approx(1.0, abs=1e-15) and np.all((z > 0) & (z < 1))


def test_the_gauss_rule_refuses_a_count_below_one():
    from flexfmu.dynamics.shapes import leggauss

    with pytest.raises(ValueError, match="n must be an integer >= 1, got 0"):
        leggauss(0)
