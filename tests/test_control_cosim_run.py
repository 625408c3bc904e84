"""Cross-code, end to end: ``flexfmu run`` of scenario X2 (orbit, sfu and controller FMUs,
Gauss-Seidel master, PD attitude hold against a 0.01 N m disturbance about x, 1 s steps)
against ``flexfmu simulate`` of the same spacecraft with a ``[control]`` table (the
controller FMU's gains, sample period 1 s) and the disturbance as ``--loads``.  On the
circular orbit the two integrate the same equations with the same held torques and the same
carried step size: they agree to round-off (measured: bitwise); the bound 1e-12 of each
signal's peak leaves room for another BLAS."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy import read_model_description

from flexfmu.cli import main
from flexfmu.config import builtin_path

ROOT = Path(__file__).resolve().parents[1]
PEDALS_FIXED = [f"{m}.deploy.{k}={v}" for m in ("B1", "B2") for k, v in (("from", 9.7), ("to", 9.7),
                                                                       ("enabled", "false"))]


def test_simulate_with_control_equals_flexfmu_run_of_the_controlled_scenario(fmu_dir, tmp_path):
    text = (ROOT / "scenarios" / "X2-sfu-attitude-hold-disturbance.toml").read_text(encoding="utf-8")
    scenario = tmp_path / "x2.toml"
    scenario.write_text(text.replace("stop_orbits = 0.12", "stop_time = 60.0"), encoding="utf-8")
    assert main(["run", str(scenario), "--python", "--fmus", str(fmu_dir), "--out", str(tmp_path / "run"),
                 "--no-plots"]) == 0
    start = {v.name: v.start for v in read_model_description(str(fmu_dir / "controller.fmu")).modelVariables}
    kp, kd = ([float(start[f"{g}_{a}"]) for a in "xyz"] for g in ("kp", "kd"))
    sc = tmp_path / "sc.toml"
    sc.write_text(builtin_path("sfu").read_text(encoding="utf-8")
                  + f'\n[control]\nkind = "pd"\nsample_period = 1.0\nkp = {kp!r}\nkd = {kd!r}\n', encoding="utf-8")
    dist = tmp_path / "dist.csv"
    dist.write_text("time,torque_x\n0,0.01\n1000,0.01\n")
    sets = [a for s in PEDALS_FIXED + ["pitch=0.05", "roll=0.02"] for a in ("--set", s)]
    assert main(["simulate", str(sc), *sets, "--loads", str(dist), "--stop-time", "60", "--interval", "1",
                 "--out", str(tmp_path / "sim"), "--no-plots"]) == 0
    run = np.genfromtxt(tmp_path / "run" / "results.csv", delimiter=",", names=True)
    sim = np.genfromtxt(tmp_path / "sim" / "results.csv", delimiter=",", names=True)
    ctl = np.loadtxt(tmp_path / "sim" / "control.csv", delimiter=",", skiprows=1)
    assert np.array_equal(run["time"], sim["time"]) and run["time"][-1] == 60.0
    for a, b in (("scpitch", "pitch"), ("scroll", "roll"), ("scyaw", "yaw"), ("scB1tip", "B1tip"),
                 ("scB2tip", "B2tip")):
        peak = np.max(np.abs(run[a]))
        assert peak > 0 and np.max(np.abs(run[a] - sim[b])) <= 1e-12 * peak, a
    u = np.column_stack([run[f"ctrltorque_{a}"][:-1] for a in "xyz"])     # recorded at each sample instant
    assert np.max(np.abs(u - ctl[:, 1:])) <= 1e-12 * np.max(np.abs(u))   # (y: round-off, of the torques' scale)
    assert abs(sim["pitch"][-1]) < 0.05                         # held against the disturbance
