"""Native FMU benchmark (issue 11).  Run:  python benchmarks/bench_native_fmu.py

Through fmpy's low-level API (``FMU2Slave.fmi2DoStep`` / ``fmi2GetReal`` with preallocated
ctypes arrays: the cost of the FMU plus one ctypes call, not fmpy's list conversions):

* ``doStep``: one 1 s co-simulation step of the built-in ``sfu`` mid-deployment (the pedals
  deploy 3 -> 9.7 m over [0, 600] s; the steps timed are those from t = 300 s), median over
  repeats of 50 consecutive steps;
* ``getReal``: one fmi2GetReal of every output right after a doStep (the outputs are
  evaluated then: one right-hand side and the output formulas), timed per call;
* for reference, fmpy's high-level ``getReal`` (lists) of the same outputs, and one doStep of
  ``pmc``;
* fmpy's ``simulate_fmu`` as model exchange (CVode) on the study's B1 run (0.5 orbit, the full
  deployment), wall time.

Budgets (issue 11): doStep <= 100 us, getReal of all outputs <= 5 us.
"""
from __future__ import annotations

import ctypes
import statistics
import sys
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

from flexfmu.fmi.native_build import build_native_fmu

BUDGET_STEP_US = 100.0
BUDGET_GET_US = 5.0
REPEATS = 15


def _instance(path):
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return md, fmu


def bench(path, start: float = 300.0, block: int = 50):
    md, fmu = _instance(path)
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    vr = (ctypes.c_uint * len(outs))(*outs)
    val = (ctypes.c_double * len(outs))()
    do_step, get_real = fmu.dll.fmi2DoStep, fmu.dll.fmi2GetReal      # fmpy's declared functions, no wrapper
    c = fmu.component
    t = 0.0
    while t < start:
        do_step(c, t, 1.0, 1)
        t += 1.0
    steps, gets, lists = [], [], []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(block):
            do_step(c, t, 1.0, 1)
            t += 1.0
        steps.append((time.perf_counter() - t0) / block)
        for _ in range(block):
            do_step(c, t, 1.0, 1)
            t += 1.0
            g0 = time.perf_counter()
            get_real(c, vr, len(outs), val)
            gets.append(time.perf_counter() - g0)
        do_step(c, t, 1.0, 1)
        t += 1.0
        l0 = time.perf_counter()
        fmu.getReal(outs)
        lists.append(time.perf_counter() - l0)
    fmu.terminate()
    fmu.fmi2FreeInstance(c)
    return statistics.median(steps) * 1e6, statistics.median(gets) * 1e6, statistics.median(lists) * 1e6, len(outs)


def main() -> int:
    with tempfile.TemporaryDirectory() as d:
        sfu = build_native_fmu("sfu", d)
        pmc = build_native_fmu("pmc", d)
        step_us, get_us, list_us, n_out = bench(sfu)
        pmc_step_us, pmc_get_us, _, pmc_out = bench(pmc, start=10.0)
        print(f"sfu  doStep of 1 s at t >= 300 s (mid-deployment): {step_us:8.1f} us   "
              f"(budget {BUDGET_STEP_US:.0f} us)")
        print(f"sfu  fmi2GetReal of all {n_out} outputs after a step:  {get_us:8.2f} us   "
              f"(budget {BUDGET_GET_US:.0f} us)")
        print(f"sfu  fmpy getReal (lists) of the same outputs:       {list_us:8.2f} us")
        print(f"pmc  doStep of 1 s:                                  {pmc_step_us:8.1f} us")
        print(f"pmc  fmi2GetReal of all {pmc_out} outputs:              {pmc_get_us:8.2f} us")
        t0 = time.perf_counter()
        res = simulate_fmu(str(sfu), fmi_type="ModelExchange", stop_time=2700.0, output_interval=5.4,
                           relative_tolerance=1e-9, output=["pitch", "B1.length"])
        wall = time.perf_counter() - t0
        print(f"sfu  fmpy simulate_fmu ModelExchange (CVode, rtol 1e-9) of B1, 2700 s: {wall:.2f} s wall, "
              f"{len(res)} rows, final B1.length {res['B1.length'][-1]:.4f} m")
        ok = step_us <= BUDGET_STEP_US and get_us <= BUDGET_GET_US
        print("within budget" if ok else "OVER BUDGET")
        return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
