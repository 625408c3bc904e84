"""Native FMUs in foreign FMI importers, with no environment variables: OSP libcosim
(libcosimpy) in process, and ecos (ecospy) in process and out of process (each FMU in
its own ``proxyfmu`` process).  The native sfu + orbit FMUs give the same history in
all three, equal to flexfmu's own Jacobi master on the same FMUs (every host runs the
same fixed-step loop on the previous step's values), and the deployment reaches the
length the schedule gives.  Out of process, the pythonfmu orbit FMU silently returned
zeros (issue 11); the native one cannot."""
from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "tools" / "foreign_hosts_run.py"
E, STEPS = 0.05, 60


def _run(host: str, sc: Path, orbit: Path, env: dict, cwd: Path) -> np.ndarray:
    """The script's rows; run in ``cwd`` (ecos's proxyfmu writes logs/ into its working folder)."""
    proc = subprocess.run([sys.executable, str(SCRIPT), host, str(sc), str(orbit), str(E), str(STEPS)],
                          capture_output=True, text=True, timeout=300, env=env, cwd=cwd)
    if proc.returncode != 0 and "cannot open shared object file" in proc.stderr:     # ecos: libtbb12 (Debian)
        pytest.skip(f"{host}'s native library cannot be loaded here: {proc.stderr.strip().splitlines()[-1]}")
    assert proc.returncode == 0, f"{host}: exit {proc.returncode}\n{proc.stderr[-3000:]}"
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    return np.array(json.loads(line[7:]))


def _bare_env(extra_path: str | None = None) -> dict:
    """No LD_PRELOAD, PYTHONHOME or PYTHONPATH: what a non-Python host has."""
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    if extra_path:
        env["PATH"] = extra_path + os.pathsep + env.get("PATH", "")
    return env


@pytest.fixture(scope="module")
def jacobi_pitch(native_fmus, native_small_fmus):
    from flexfmu.cosim import Connection, FMUUnit, Jacobi

    units = {"orbit": FMUUnit("orbit", str(native_small_fmus["orbit"])), "sc": FMUUnit("sc", str(native_fmus["sfu"]))}
    conns = [Connection.parse("orbit.theta_dot", "sc.theta_dot"), Connection.parse("orbit.mu_over_R3", "sc.mu_over_R3")]
    m = Jacobi(units, conns, base_step=1.0, stop_time=float(STEPS), record=["sc.pitch"],
               start_values={"orbit": {"eccentricity": E, "period": 5400.0}})
    m.run()
    m.terminate()
    assert m.status == "finished"
    _, y = m.recording.arrays()
    return y[1:, 0]


@pytest.fixture(scope="module")
def proxyfmu_dir(tmp_path_factory):
    """ecospy's wheel installs ``proxyfmu`` without its execute bit (pip keeps no modes
    here); ecos finds it on PATH, so an executable copy goes on PATH for the test."""
    ecospy = pytest.importorskip("ecospy")
    src = Path(ecospy.__file__).parent / "binaries" / "proxyfmu"
    if not src.is_file():
        pytest.skip(f"ecospy has no proxyfmu binary at {src}")
    d = tmp_path_factory.mktemp("proxyfmu")
    dst = d / "proxyfmu"
    shutil.copy2(src, dst)
    dst.chmod(dst.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return str(d)


@pytest.mark.parametrize("host", ["libcosim", "ecos", "ecos-proxy"])
def test_native_fmus_run_alike_in_foreign_hosts(host, native_fmus, native_small_fmus, jacobi_pitch, request,
                                                tmp_path):
    pytest.importorskip("libcosimpy" if host == "libcosim" else "ecospy")
    extra = request.getfixturevalue("proxyfmu_dir") if host == "ecos-proxy" else None
    rows = _run(host, native_fmus["sfu"], native_small_fmus["orbit"], _bare_env(extra), tmp_path)
    t, pitch, length = rows[:, 0], rows[:, 1], rows[:, 2]
    np.testing.assert_allclose(t, np.arange(1, STEPS + 1), rtol=0, atol=1e-9)
    # sfu: both pedals 3 -> 9.7 m over 600 s at constant rate
    np.testing.assert_allclose(length, 3.0 + 6.7 * t / 600.0, rtol=1e-12)
    peak = np.abs(jacobi_pitch).max()
    assert peak > 1e-6                                    # a real libration, not a zero signal
    assert np.abs(pitch - jacobi_pitch).max() <= 1e-12 * peak, host
