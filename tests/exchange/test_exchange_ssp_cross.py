"""Issue 13, cross-runs: the exported SSPs of X1 and B1 (shortened) run in OSP libcosim
(libcosimpy) and in ecos (ecospy) and agree with `flexfmu run` of the same SSP (the same
FMU files; test_exchange_ssp.py shows that run equals the scenario's) to 1e-9 of each
signal's peak; one scenario of each kind (all with FLEXFMU_CROSS_ALL=1) runs in both for
3 steps and agrees as well.  Both engines are fixed-step masters that exchange values
after all units stepped, so the flexfmu run they are compared with uses the jacobi
algorithm (the scenarios' gauss-seidel differs from it by the coupling error, see
docs/exchange.md).  The engines run in a subprocess (ssp_cross_run.py): a crash there
cannot take pytest down."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exchange_helpers import SCENARIOS
from flexfmu.ssp.export import export_ssp
from flexfmu.ssp.run import run_ssp

SCRIPT = Path(__file__).parent / "ssp_cross_run.py"
T = 60.0
SIGNALS = ["sc.pitch", "sc.roll", "sc.B1.tip", "sc.B1.length"]
CASES = [(s, e) for s in ("X1-sfu-deploy-eccentric-orbit", "B1-sfu-deploy-in-plane") for e in ("libcosim", "ecos")]


def _engine_rows(engine, *args):
    pytest.importorskip({"libcosim": "libcosimpy", "ecos": "ecospy"}[engine])
    if len(args) == 1:
        args = (str(args[0]), "1.0", str(int(T)), *SIGNALS)
    proc = subprocess.run([sys.executable, str(SCRIPT), engine, *args], capture_output=True, text=True, timeout=600)
    if proc.returncode != 0 and "cannot open shared object file" in proc.stderr:
        pytest.skip(f"{engine}'s native library cannot be loaded here: {proc.stderr.strip().splitlines()[-1]}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    rows = json.loads(line[7:])
    return np.array(rows) if len(args) != 2 else [np.array(r) for r in rows]


@pytest.mark.parametrize("scenario,engine", CASES, ids=[f"{s[:2]}-{e}" for s, e in CASES])
def test_exported_ssp_runs_in_engine_and_agrees(scenario, engine, tmp_path, fmu_dir):
    ssp = export_ssp(SCENARIOS / f"{scenario}.toml", tmp_path / "s.ssp", fmu_dir=fmu_dir).path
    rows = _engine_rows(engine, ssp)
    ref = run_ssp(ssp, {"experiment.algorithm": "jacobi"}, stop_time=T)       # the same FMU files
    assert ref.verdict == "completed"
    assert np.array_equal(rows[:, 0], ref.data["time"][1:])                 # after every 1 s step
    for i, n in enumerate(SIGNALS, start=1):
        peak = np.abs(ref.data[n]).max()
        assert peak > 0, n
        assert np.abs(rows[:, i] - ref.data[n][1:]).max() <= 1e-9 * peak, n
    assert rows[-1, 4] == pytest.approx(3.0 + 6.7 * T / 600, rel=1e-12)       # deployment 3 -> 9.7 m in 600 s


STEPS = 3
# one process per SSP and engine costs 1.5-3 s: by default one scenario per kind of system (PMC;
# SFU variant built from overrides, deploying and retrieving; with the controller; disturbed),
# X1 and B1 being run above; FLEXFMU_CROSS_ALL=1 runs every scenario of scenarios/ (2 min)
KINDS = ("A1-", "B2-", "B5-", "X2-", "X4-")
EVERY = sorted(p for p in SCENARIOS.glob("*.toml")
               if os.environ.get("FLEXFMU_CROSS_ALL") == "1" or p.name.startswith(KINDS))


@pytest.fixture(scope="module")
def every_export(tmp_path_factory, fmu_dir, ssp_fmus):
    """Every scenario exported, with flexfmu's jacobi run of the same SSP for STEPS steps."""
    from flexfmu.cosim.scenario import load_scenario

    d = tmp_path_factory.mktemp("every")
    out = {}
    for path in EVERY:
        sc = load_scenario(path)
        ssp = export_ssp(path, d / f"{path.stem}.ssp", fmu_dir=fmu_dir).path
        ref = run_ssp(ssp, {"experiment.algorithm": "jacobi"}, stop_time=STEPS * sc.step)
        out[path.stem] = (ssp, sc, ref)
    return out


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
@pytest.mark.parametrize("path", EVERY, ids=lambda p: p.stem[:3].rstrip("-"))
def test_every_scenario_export_runs_in_engine(engine, path, every_export):
    """One process per SSP: libcosim and pythonfmu keep process-wide state (one embedded Python),
    a second SSP in the same process is refused or runs with the first one's modules."""
    ssp, sc, ref = every_export[path.stem]
    names = list(ref.data.dtype.names[1:])
    rows = _engine_rows(engine, str(ssp), repr(sc.step), str(STEPS), *names)
    assert ref.verdict == "completed"
    assert rows.shape == (STEPS, len(names) + 1) and np.all(np.isfinite(rows))
    assert np.allclose(rows[:, 0], ref.data["time"][1:], rtol=1e-12, atol=0)
    # the PD controller has direct feedthrough: flexfmu's master hands its torque, computed from the
    # spacecraft's new outputs, on at once; libcosim and ecos one step later.  The first step agrees.
    feedthrough = any(f.fmu == "controller" for f in sc.fmus)
    for i, n in enumerate(names, start=1):
        if feedthrough and not n.startswith("sc."):
            continue
        col = ref.data[n][1:]
        upto = 1 if feedthrough else STEPS
        assert np.abs(rows[:upto, i] - col[:upto]).max() <= 1e-9 * max(np.abs(col).max(), 1e-300), (n, engine)
