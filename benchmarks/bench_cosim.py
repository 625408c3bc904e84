"""Co-simulation wall time over `flexfmu simulate`'s, B1 and A1 at equal accuracy.

Run:  python benchmarks/bench_cosim.py [--repeat N]

For each case the scenario runs through the master (orbit FMU + spacecraft FMU,
fmpy) and the same case runs monolithically (`flexfmu.simulate`, the
spacecraft's orbit replaced by the orbit FMU's period).  Reported:

* loop wall: the master's run (instantiation, initialization, every step,
  recording: summary.json ``wall_time_s``) against simulate's integration and
  output sampling at the scenario's record interval (its ``wall_time``);
* process wall: the whole `flexfmu run --no-plots` / `flexfmu simulate`
  commands (interpreter start, imports, model build, numba dispatch, writing
  results; the plots of `flexfmu run`, which simulate does not draw, are off);
* accuracy: each result's largest pitch error over the recorded samples
  against a tight reference (simulate at rtol 1e-12), relative to the peak
  |pitch|, so that "equal accuracy" is a measured statement.

Budget (issue 4): co-simulation at most 1.5x simulate's wall time.  With the native
FMUs (``--kind native``, the default, as `flexfmu run`; issue 11): B1's master run at most
0.6 s and co-simulation at most 1.2x simulate's wall time.  ``--kind python``: the
pythonfmu FMUs (`flexfmu run --python`).
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "B1": ("scenarios/B1-sfu-deploy-in-plane.toml", "sfu", {}),
    "A1": ("scenarios/A1-pmc-boom-vertical.toml", "pmc", {"Bc.tip_y": 0.01}),
}


def _pitch_csv(path: Path, column: str):
    with path.open() as f:
        rows = list(csv.reader(f))
    i = rows[0].index(column)
    return np.array([float(r[0]) for r in rows[1:]]), np.array([float(r[i]) for r in rows[1:]])


def _case(key: str, fmu_dir: Path, work: Path, kind: str = "native"):
    from flexfmu.config import load_spacecraft
    from flexfmu.cosim.run import orbit_period_of, run_scenario
    from flexfmu.cosim.scenario import load_scenario
    from flexfmu.dynamics.structure import build
    from flexfmu.orbit import MU_EARTH, KeplerOrbit
    from flexfmu.simulate import simulate

    path, craft, overrides = CASES[key]
    sc = load_scenario(ROOT / path)
    period = orbit_period_of(sc)
    stop = sc.stop_time if sc.stop_time else sc.stop_orbits * period
    interval = sc.record_interval

    out = work / key
    summary = run_scenario(sc, out, fmu_dir=fmu_dir, fmu_kind=kind, plots=False, overwrite=True).summary
    t_co, p_co = _pitch_csv(out / "results.csv", "sc.pitch")

    model = build(load_spacecraft(craft, overrides=overrides or None))
    orbit = KeplerOrbit(a=(MU_EARTH * (period / (2 * np.pi)) ** 2) ** (1 / 3), e=0.0, nu0=0.0)
    res = simulate(model, orbit, stop, output_interval=interval)
    ref = simulate(model, orbit, stop, output_interval=interval, rtol=1e-12, atol=1e-15)
    p_sim, p_ref = res.column("pitch"), ref.column("pitch")
    # common sample times (the master's last step may end on a whole tick past a fractional stop)
    i_co = np.flatnonzero(np.isin(np.round(t_co, 9), np.round(res.t, 9)))
    i_sim = np.searchsorted(np.round(res.t, 9), np.round(t_co[i_co], 9))
    assert i_co.size > 10, "co-simulation and simulate share too few sample times"
    peak = np.max(np.abs(p_ref))
    return {
        "loop_cosim_s": summary["wall_time_s"], "loop_simulate_s": res.wall_time,
        "err_cosim": float(np.max(np.abs(p_co[i_co] - p_ref[i_sim])) / peak),
        "err_simulate": float(np.max(np.abs(p_sim - p_ref)) / peak),
        "steps": summary["steps"]["accepted"], "rhs_simulate": res.n_rhs,
        "stop": stop, "interval": interval, "craft": craft, "overrides": overrides, "path": path,
    }


def _process(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "flexfmu.cli", *args], check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2, help="runs per figure; the fastest is reported")
    ap.add_argument("--kind", choices=("native", "python"), default="native",
                    help="the FMUs co-simulated (flexfmu run --native / --python; default native)")
    a = ap.parse_args()
    budget = {"native": 1.2, "python": 1.5}[a.kind]
    with tempfile.TemporaryDirectory() as td:
        work = Path(td)
        fmu_dir = ROOT / "fmus"
        for key in CASES:
            runs = [_case(key, fmu_dir, work, a.kind) for _ in range(a.repeat)]
            r = runs[0]
            lc = min(x["loop_cosim_s"] for x in runs)
            ls = min(x["loop_simulate_s"] for x in runs)
            sets = [f"--set={k}={v}" for k, v in r["overrides"].items()]
            pc = min(_process(["run", r["path"], f"--{a.kind}", "--no-plots", "--out", str(work / "p"),
                               "--overwrite"]) for _ in range(a.repeat))
            ps = min(_process(["simulate", r["craft"], *sets, "--stop-time", repr(r["stop"]),
                               "--interval", repr(r["interval"]), "--no-plots", "--out", str(work / "s"),
                               "--overwrite"])
                     for _ in range(a.repeat))
            print(f"{key} ({a.kind} FMUs): {r['steps']} communication steps; simulate {r['rhs_simulate']} "
                  "right-hand sides")
            master_budget = "  (budget 0.6 s)" if a.kind == "native" and key == "B1" else ""
            print(f"  loop wall     co-sim {lc:6.2f} s{master_budget}   simulate {ls:6.2f} s   ratio {lc / ls:4.2f}  "
                  f"(budget {budget})")
            print(f"  process wall  co-sim {pc:6.2f} s   simulate {ps:6.2f} s   ratio {pc / ps:4.2f}")
            print(f"  pitch error vs rtol 1e-12 reference, / peak: co-sim {r['err_cosim']:.1e}, "
                  f"simulate {r['err_simulate']:.1e}")
            print(json.dumps({"case": key, "kind": a.kind, "loop_cosim_s": lc, "loop_ratio": round(lc / ls, 3),
                              "process_ratio": round(pc / ps, 3)}))


if __name__ == "__main__":
    main()
