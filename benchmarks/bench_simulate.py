"""Whole-run benchmark of the C propagator (issue 10).  Run:

    python benchmarks/bench_simulate.py [--repeat 5] [--scipy-fine]

The built-in ``sfu`` over 2700 s (half an orbit, the pedals deploying over [0, 600] s),
the equivalent of ``flexfmu simulate sfu --stop-time 2700 [--interval 0.02]``:

* ``integration``: flexfmu.simulate.simulate_native, its result's wall_time (the
  chunked C calls, samples included), and the whole call (with the Propagator's
  creation and the stiffness check);
* ``process``: the wall time of a fresh interpreter that imports flexfmu, builds the
  model and runs simulate_native (what a user waits for, startup and imports included);
* the same for today's flexfmu.simulate.simulate (scipy DOP853 over the numba
  right-hand side), measured in the same run: at the default interval always, at
  0.02 s only with --scipy-fine (it evaluates 135,001 samples in Python: minutes).

Medians of --repeat runs (a shared machine: short runs, the median discards bursts).
Budgets (issue 10): integration <= 0.15 s; whole process with --interval 0.02 <= 1.5 s.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import textwrap
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _procenv import user_env  # noqa: E402  (children run as a user's: bytecode cached)

STOP = 2700.0
FINE = 0.02
BUDGET_INTEGRATION = 0.15
BUDGET_PROCESS_FINE = 1.5

SCRIPT = textwrap.dedent("""
    import sys
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.structure import build
    sc = load_spacecraft("sfu")
    model, orbit = build(sc), sc.orbit.to_orbit()
    dt = None if sys.argv[2] == "default" else float(sys.argv[2])
    if sys.argv[1] == "native":
        from flexfmu.simulate import simulate_native
        res = simulate_native(model, orbit, {stop}, output_interval=dt)
    else:
        from flexfmu.simulate import simulate
        res = simulate(model, orbit, {stop}, output_interval=dt, engine="python")
    assert res.status == 0, res.message
    print(res.t.size, res.n_rhs)
""").format(stop=STOP)


def _median(values):
    return statistics.median(values) if values else float("nan")


def in_process(repeat: int, scipy_fine: bool) -> dict:
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.structure import build
    from flexfmu.simulate import simulate_native
    from flexfmu.simulate import simulate

    sc = load_spacecraft("sfu")
    model, orbit = build(sc), sc.orbit.to_orbit()
    simulate_native(model, orbit, 10.0)              # load the library (compiled on first use)
    out = {}
    for label, dt in (("default", None), ("fine", FINE)):
        walls, calls = [], []
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = simulate_native(model, orbit, STOP, output_interval=dt)
            calls.append(time.perf_counter() - t0)
            walls.append(res.wall_time)
        out[f"native {label}"] = (_median(walls), _median(calls), res.t.size, res.n_rhs)
    simulate(model, orbit, 10.0, engine="python")    # numba: compile or load its cache first
    for label, dt, n in (("default", None, max(1, repeat // 2)), ("fine", FINE, 1 if scipy_fine else 0)):
        walls = []
        res = None
        for _ in range(n):
            t0 = time.perf_counter()
            res = simulate(model, orbit, STOP, output_interval=dt, engine="python")
            walls.append(time.perf_counter() - t0)
        if res is not None:
            out[f"scipy {label}"] = (_median(walls), _median(walls), res.t.size, res.n_rhs)
    return out


def process(kind: str, interval: str, repeat: int) -> float:
    walls = []
    cmd = [sys.executable, "-c", SCRIPT, kind, interval]
    subprocess.run(cmd, check=True, capture_output=True, text=True, env=user_env())      # warm-up
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, text=True, env=user_env())
        walls.append(time.perf_counter() - t0)
    return _median(walls)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (median), default 5")
    ap.add_argument("--scipy-fine", action="store_true", help="also run today's path with --interval 0.02 (minutes)")
    args = ap.parse_args(argv)
    r = in_process(args.repeat, args.scipy_fine)
    print(f"sfu, stop {STOP:g} s; medians of {args.repeat} (scipy default: {max(1, args.repeat // 2)})")
    print(f"{'run':<16}{'samples':>9}{'rhs':>9}{'integration [s]':>17}{'whole call [s]':>16}")
    for k, (wall, call, samples, rhs) in r.items():
        print(f"{k:<16}{samples:>9}{rhs:>9}{wall:>17.4f}{call:>16.4f}")
    if "scipy default" in r:
        print(f"integration, default interval: C {r['native default'][0]:.4f} s vs scipy {r['scipy default'][0]:.3f} s "
              f"= {r['scipy default'][0] / r['native default'][0]:.0f}x faster")
    if "scipy fine" in r:
        print(f"integration, interval {FINE}: C {r['native fine'][0]:.3f} s vs scipy {r['scipy fine'][0]:.1f} s "
              f"= {r['scipy fine'][0] / r['native fine'][0]:.0f}x faster")
    p_def = process("native", "default", args.repeat)
    p_fine = process("native", str(FINE), args.repeat)
    p_scipy = process("scipy", "default", max(1, args.repeat // 2))
    print(f"process wall: native default {p_def:.3f} s, native --interval {FINE} {p_fine:.3f} s; "
          f"scipy default {p_scipy:.3f} s ({p_scipy / p_def:.1f}x the native)")
    ok_i = r["native default"][0] <= BUDGET_INTEGRATION
    ok_p = p_fine <= BUDGET_PROCESS_FINE
    print(f"budget integration <= {BUDGET_INTEGRATION} s: {'met' if ok_i else 'MISSED'} "
          f"({r['native default'][0]:.4f} s)")
    print(f"budget process with --interval {FINE} <= {BUDGET_PROCESS_FINE} s: {'met' if ok_p else 'MISSED'} "
          f"({p_fine:.3f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
