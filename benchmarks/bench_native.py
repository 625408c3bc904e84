"""Compiled core benchmark (issue 10).  Run:  python benchmarks/bench_native.py

One right-hand-side evaluation of the built-in ``sfu`` (mid-deployment,
t = 300 s) and ``pmc`` (and ``pmc-system``) models, median of 15 repeats:

* ``C loop``: fc_rhs called in a C loop (fc_rhs_repeat), the cost an
  integrator running in C sees;
* ``C via Python``: flexfmu.native.Core.derivative (copies + one ctypes call);
* ``eom``: the reference flexfmu.dynamics.eom.derivative (the Python path,
  which runs when the core is not available), measured in the same run.

One output sample (every output of flexfmu.dynamics.outputs, H and energies
included): ``C loop`` fc_outputs called in a C loop (fc_outputs_repeat: what a
sample costs inside the integration loop of flexfmu simulate), ``C via Python``
Core.outputs, and the reference evaluate_outputs.

Budgets (issue 10): sfu <= 2 us, pmc <= 10 us per right-hand side; one output
sample <= 5 us.
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from flexfmu import native
from flexfmu.config import load_spacecraft
from flexfmu.dynamics.eom import Inputs, derivative
from flexfmu.dynamics.outputs import evaluate_outputs
from flexfmu.dynamics.structure import build
from flexfmu.propagate import initial_state

BUDGET_US = {"sfu": 2.0, "pmc": 10.0}


REPEATS = 15          # short repeats, so that a burst of load on the shared machine spoils few of them


def _median_us(fn, calls: int, repeats: int = REPEATS) -> float:
    fn()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        runs.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(runs)


def _c_loop_us(core: native.Core, calls: int, repeats: int = REPEATS) -> float:
    lib = core._lib
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        lib.fc_rhs_repeat(core._call_addr, calls)
        runs.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(runs)


def _c_loop_outputs_us(core: native.Core, calls: int, repeats: int = REPEATS) -> float:
    """Median [us] of one fc_outputs in a C loop, for the call record Core.outputs last set."""
    lib = core._lib
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        lib.fc_outputs_repeat(core._call_addr, core._y_addr, calls)
        runs.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(runs)


def case(name: str, t: float):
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
    slow = name == "pmc-system"          # the reference takes many milliseconds there
    c_loop = _c_loop_us(core, 5000)
    c_py = _median_us(lambda: core.derivative(t, x, u, thd, n2), 2000)
    py = _median_us(lambda: derivative(model, t, x, u, thd, n2), 3 if slow else 50)
    out_c = _median_us(lambda: core.outputs(t, x, u, thd, n2), 2000)
    out_loop = _c_loop_outputs_us(core, 2000)          # the record Core.outputs set: this state and inputs
    out_py = _median_us(lambda: evaluate_outputs(model, t, x, u, thd, n2), 5 if slow else 200)
    npts = model.static.m.size + (model.deploy_points.xi.size if model.deploying else 0)
    return dict(name=name, n=lay.n, points=npts, groups=core.block.groups, c_loop=c_loop, c_py=c_py, eom=py,
                diff=diff, out_c=out_c, out_loop=out_loop, out_py=out_py)


def main() -> None:
    for name, t in (("sfu", 300.0), ("pmc", 0.0), ("pmc-system", 0.0)):
        r = case(name, t)
        budget = BUDGET_US.get(name)
        btxt = f"; budget {budget:g} us" if budget else ""
        print(f"rhs {name:10s} n = {r['n']:2d}, {r['points']:4d} points: C loop {r['c_loop']:7.2f} us, "
              f"C via Python {r['c_py']:7.2f} us, reference eom {r['eom']:8.1f} us "
              f"(x{r['eom'] / r['c_loop']:.0f} C loop, x{r['eom'] / r['c_py']:.0f} via Python){btxt}; "
              f"max |C - eom| / max |eom| = {r['diff']:.1e}")
        print(f"    output sample: C loop {r['out_loop']:7.2f} us, C via Python {r['out_c']:7.2f} us, reference "
              f"evaluate_outputs {r['out_py']:9.1f} us (x{r['out_py'] / r['out_loop']:.0f} C loop, "
              f"x{r['out_py'] / r['out_c']:.0f} via Python); budget 5 us")


if __name__ == "__main__":
    main()
