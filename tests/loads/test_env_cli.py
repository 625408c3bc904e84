"""A spacecraft file with [[actuators]] through `flexfmu simulate` (the CLI, in process).

Rigid hub (I = 100, 200, 300 kg m^2), gravity off, spun about x at the orbit rate (the default
initial state: B aligned with O); a thruster of 0.5 N at 1 m on y along z fires over [1, 3) s:
H_x in results.csv grows by the angular impulse 0.5 N m x 2 s.  With --method Radau (the Python
engine) the run is refused with a message naming the tables, never run without them.
"""
from __future__ import annotations

import csv

import numpy as np
import pytest

from flexfmu import native
from flexfmu.cli import main

TOML = """
name = "thrust"
[central]
mass = 50.0
inertia = [100.0, 200.0, 300.0, 0.0, 0.0, 0.0]
[options]
gravity = false
[[actuators]]
kind = "thruster"
thrust = 0.5
position = [0.0, 1.0, 0.0]
direction = [0.0, 0.0, 1.0]
on = [[1.0, 3.0]]
"""


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_simulate_cli_applies_the_thruster(tmp_path, capsys):
    f = tmp_path / "thrust.toml"
    f.write_text(TOML)
    out = tmp_path / "out"
    assert main(["simulate", str(f), "--stop-time", "4", "--interval", "0.5", "--out", str(out)]) == 0
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["time"]) for r in rows])
    H_x = np.array([float(r["H_x"]) for r in rows])
    np.testing.assert_allclose(H_x - H_x[0], 0.5 * np.clip(t - 1.0, 0.0, 2.0), rtol=0, atol=1e-10)


@pytest.mark.parametrize("opts", [["--method", "Radau"], ["--engine", "python"]], ids=["radau", "python-dop853"])
def test_simulate_cli_applies_the_thruster_on_the_python_engine(tmp_path, capsys, opts):
    """The Python engine evaluates the loads' reference modules: the same angular impulse."""
    f = tmp_path / "thrust.toml"
    f.write_text(TOML)
    out = tmp_path / "out"
    assert main(["simulate", str(f), "--stop-time", "4", "--interval", "0.5", "--out", str(out), *opts]) == 0
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["time"]) for r in rows])
    H_x = np.array([float(r["H_x"]) for r in rows])
    np.testing.assert_allclose(H_x - H_x[0], 0.5 * np.clip(t - 1.0, 0.0, 2.0), rtol=0, atol=1e-8)


def test_linearize_refuses_environment_loads(tmp_path, capsys):
    f = tmp_path / "thrust.toml"
    f.write_text(TOML)
    rc = main(["linearize", str(f), "--out", str(tmp_path / "lin")])
    assert rc != 0
    err = capsys.readouterr().err
    assert "loads (flexfmu.loads.registry) are not linearized" in err
    assert "actuators[0] thruster 'thruster1'" in err           # the load, by key, kind and name
