"""`flexfmu run`: spacecraft + orbit FMUs through the master against `flexfmu simulate`."""
import json

import numpy as np
import pytest

from flexfmu.cli import main
from flexfmu.config import load_spacecraft
from flexfmu.cosim.run import run_scenario
from flexfmu.cosim.scenario import load_scenario
from flexfmu.dynamics.structure import build
from flexfmu.simulate import simulate


def test_b1_cosimulation_matches_simulate(fmu_dir, tmp_path):
    sc = load_scenario("scenarios/B1-sfu-deploy-in-plane.toml")
    res = run_scenario(sc, tmp_path, fmu_dir=fmu_dir, stop_time=120.0)
    assert res.verdict == "completed"
    data = np.genfromtxt(res.path, delimiter=",", names=True)
    craft = load_spacecraft("sfu")
    ref = simulate(build(craft), craft.orbit.to_orbit(), 120.0, output_interval=1.0)
    pitch_ref = ref.column("pitch")
    assert data["time"] == pytest.approx(ref.t)
    # the orbit FMU's rates are constant on a circular orbit: the coupling is exact, so only
    # the integrator tolerances (rtol 1e-9) separate the two
    assert np.abs(data["scpitch"] - pitch_ref).max() <= 1e-6 * np.abs(pitch_ref).max()
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["verdict"] == "completed" and s["steps"]["accepted"] == 120
    assert (tmp_path / "libration.png").stat().st_size > 1000 and (tmp_path / "tips.png").is_file()


def test_missing_variable_fails_before_any_step(fmu_dir, tmp_path):
    text = open("scenarios/B1-sfu-deploy-in-plane.toml").read().replace('to = "sc.theta_dot"', 'to = "sc.theta_dotx"')
    p = tmp_path / "bad.toml"
    p.write_text(text)
    rc = main(["run", str(p), "--fmus", str(fmu_dir), "--out", str(tmp_path / "o")])
    assert rc == 2
    assert not (tmp_path / "o" / "results.csv").exists()


def test_tumbling_stop_condition(fmu_dir, tmp_path):
    text = open("scenarios/B1-sfu-deploy-in-plane.toml").read().replace("limit = 1.5707963", "limit = 0.05")
    p = tmp_path / "t.toml"
    p.write_text(text)
    res = run_scenario(load_scenario(p), tmp_path / "o", fmu_dir=fmu_dir, stop_time=600.0)
    assert res.verdict == "tumbled" and "sc.pitch" in res.message
    data = np.genfromtxt(res.path, delimiter=",", names=True)
    assert abs(data["scpitch"][-1]) > 0.05 and np.all(np.abs(data["scpitch"][:-1]) <= 0.05)
