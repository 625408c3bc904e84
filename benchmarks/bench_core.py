"""Physics-core benchmark.  Run:  python benchmarks/bench_core.py

Measures, on this machine:
  * one right-hand-side evaluation of the built-in `pmc` and `sfu` models
    (median of 7 repeats, mid-deployment state for sfu) through the compiled
    core (flexfmu.native.Core.derivative: copies + one ctypes call) and through
    the reference flexfmu.dynamics.eom.derivative (the Python path, used when
    the core is not available), in the same run;
  * wall time of `flexfmu simulate sfu --stop-time 2700` (0.5 orbit, in-plane
    symmetric deployment 3 -> 9.7 m in 600 s) and of the same with
    `--interval 0.02`, end to end as a user runs it (bytecode cached:
    _procenv.py), and
    of the bare interpreter importing flexfmu.cli (what dominates a short run).
Budgets (issue 10): one right-hand side sfu <= 2 us, pmc <= 10 us in C
(benchmarks/bench_native.py also times the C loop alone); simulate <= 1 s,
with --interval 0.02 <= 1.5 s.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from flexfmu import native
from flexfmu.config import load_spacecraft
from flexfmu.dynamics.eom import Inputs, derivative
from flexfmu.dynamics.structure import build
from flexfmu.propagate import initial_state

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _procenv import user_env  # noqa: E402  (children run as a user's: bytecode cached)


def _median_us(fn, calls: int, repeats: int = 7) -> float:
    fn()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        runs.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(runs)


def rhs_times(name: str, t: float) -> tuple[float, float, float, int, int]:
    """(C us, eom us, max |C - eom| / max |eom|, n, quadrature points) of one right-hand side."""
    sc = load_spacecraft(name)
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    x = initial_state(model, orbit)
    lay = model.layout
    rng = np.random.default_rng(0)
    x[lay.p] += 1e-3 * rng.standard_normal(lay.n)
    x[lay.p_dot] += 1e-4 * rng.standard_normal(lay.n)
    u = Inputs.zero(model)
    _, thd, _, _, n2 = orbit.state_scalar(t)
    core = native.Core(model)
    ref, _ = derivative(model, t, x, u, thd, n2)
    got, _ = core.derivative(t, x, u, thd, n2)
    diff = float(np.abs(got - ref).max() / np.abs(ref).max())
    c_us = _median_us(lambda: core.derivative(t, x, u, thd, n2), 2000)
    py_us = _median_us(lambda: derivative(model, t, x, u, thd, n2), 50)
    npts = model.static.m.size + (model.deploy_points.xi.size if model.deploying else 0)
    return c_us, py_us, diff, lay.n, npts


def wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=user_env())
    return time.perf_counter() - t0


def main() -> None:
    if not native.available():
        sys.exit(f"the compiled core is not available: {native.unavailable_reason()}")
    for name, t, budget in (("pmc", 0.0, 10.0), ("sfu", 300.0, 2.0)):
        c_us, py_us, diff, n, npts = rhs_times(name, t)
        print(f"rhs {name:4s}: C {c_us:6.2f} us, reference eom {py_us:7.1f} us (x{py_us / c_us:.0f}) per evaluation "
              f"(n = {n} coordinates, {npts} quadrature points; budget {budget:g} us in C); "
              f"max |C - eom| / max |eom| = {diff:.1e}")
    def simulate_wall(*extra: str) -> float:
        with tempfile.TemporaryDirectory() as d:          # a new folder per run: simulate keeps old results
            return wall([sys.executable, "-m", "flexfmu.cli", "simulate", "sfu", "--stop-time", "2700",
                         "--no-plots", "--out", d, *extra])

    simulate_wall()                                       # warm-up: the bytecode cache, the core's compile
    runs = [simulate_wall() for _ in range(5)]
    fine = [simulate_wall("--interval", "0.02") for _ in range(3)]
    imports = [wall([sys.executable, "-c", "import flexfmu.cli"]) for _ in range(3)]
    print(f"simulate sfu 0.5 orbit deployment: {statistics.median(runs):.2f} s wall (median of 5; budget 1 s); "
          f"with --interval 0.02 (135,001 rows of results.csv): {statistics.median(fine):.2f} s (median of 3; "
          f"budget 1.5 s); interpreter + import flexfmu.cli alone: {statistics.median(imports):.2f} s")

if __name__ == "__main__":
    main()
