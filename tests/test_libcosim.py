"""The FMUs run in an independent importer: OSP libcosim (libcosimpy) loads the
spacecraft and orbit FMUs, connected, on an eccentric orbit; its result matches
flexfmu's Jacobi master on the same FMUs (same algorithm: a fixed-step loop
on the previous step's values) and the monolithic reference within the
coupling error."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("libcosimpy")

from flexfmu.config import load_spacecraft
from flexfmu.cosim import Connection, FMUUnit, Jacobi
from flexfmu.dynamics.structure import build
from flexfmu.orbit import KeplerOrbit
from flexfmu.simulate import simulate

SCRIPT = Path(__file__).parent / "tools" / "foreign_hosts_run.py"
E, STEPS = 0.05, 120


def test_libcosim_runs_the_fmus_and_agrees(fmu_dir):
    proc = subprocess.run([sys.executable, str(SCRIPT), "libcosim", str(fmu_dir / "sfu.fmu"), str(fmu_dir / "orbit.fmu"),
                           str(E), str(STEPS)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = [l for l in proc.stdout.splitlines() if l.startswith("RESULT ")][-1]
    lc = np.array(json.loads(line[7:]))
    t, pitch_lc, length_lc = lc[:, 0], lc[:, 1], lc[:, 2]
    assert length_lc[-1] == pytest.approx(3.0 + 6.7 * STEPS / 600.0, rel=1e-12)   # 1 s steps, not 1 ns

    units = {"orbit": FMUUnit("orbit", str(fmu_dir / "orbit.fmu")), "sc": FMUUnit("sc", str(fmu_dir / "sfu.fmu"))}
    conns = [Connection.parse("orbit.theta_dot", "sc.theta_dot"), Connection.parse("orbit.mu_over_R3", "sc.mu_over_R3")]
    m = Jacobi(units, conns, base_step=1.0, stop_time=float(STEPS), record=["sc.pitch"],
               start_values={"orbit": {"eccentricity": E, "period": 5400.0}})
    m.run()
    m.terminate()
    assert m.status == "finished"
    tj, yj = m.recording.arrays()
    pitch_j = yj[1:, 0]
    peak = np.abs(pitch_j).max()
    assert np.abs(pitch_lc - pitch_j).max() <= 1e-6 * peak

    sc = load_spacecraft("sfu")
    ref = simulate(build(sc), KeplerOrbit.from_period(5400.0, e=E), float(STEPS), output_interval=1.0)
    err = np.abs(pitch_lc - ref.column("pitch")[1:]).max()
    assert err <= 1e-3 * peak               # zero-order hold of the orbit rates over 1 s steps
