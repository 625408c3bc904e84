"""FMI 3.0 native FMU benchmark (issue 11).  Run:  python benchmarks/bench_native_fmu3.py

The FMI 3.0 twin of bench_native_fmu.py, on the built-in ``sfu`` built with
``build_native_fmu(..., fmi_version=3)``:

* from Python, through fmpy's low-level API (``fmi3DoStep`` / ``fmi3GetFloat64`` of the loaded
  library with preallocated ctypes arguments: the FMU's cost plus one ctypes call): one 1 s
  co-simulation step mid-deployment (the pedals deploy 3 -> 9.7 m over [0, 600] s; every step
  timed is inside it: t = 100 .. 510 s), median over 10 blocks of 20 consecutive steps, and one
  fmi3GetFloat64 of every output right after a step (the outputs are evaluated then), per call;
* from C, the same two figures through tests/fmi_native/fmu3_c_host.c in its bench mode
  (compiled here; no ctypes in the loop);
* fmpy's ``simulate_fmu`` as FMI 3.0 model exchange (CVode) on the study's B1 run (0.5 orbit,
  the full deployment), wall time.

Budgets (issue 11): doStep <= 100 us, one get of all outputs <= 5 us.
"""
from __future__ import annotations

import ctypes
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave

from flexfmu.fmi.native_build import build_native_fmu
from flexfmu.native import build as core_build

BUDGET_STEP_US = 100.0
BUDGET_GET_US = 5.0
REPEATS = 10
HOST = Path(__file__).resolve().parent.parent / "tests" / "fmi_native" / "fmu3_c_host.c"


def bench_python(path, start: float = 100.0, block: int = 20):
    md = read_model_description(str(path))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    fmu.instantiate()
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    vr = (ctypes.c_uint32 * len(outs))(*outs)
    val = (ctypes.c_double * len(outs))()
    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()
    refs = [ctypes.byref(f) for f in flags] + [ctypes.byref(last)]
    do_step, get = fmu.dll.fmi3DoStep, fmu.dll.fmi3GetFloat64       # fmpy's declared functions, no wrapper
    c = fmu.component
    t = 0.0
    while t < start:
        do_step(c, t, 1.0, True, *refs)
        t += 1.0
    steps, gets = [], []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(block):
            do_step(c, t, 1.0, True, *refs)
            t += 1.0
        steps.append((time.perf_counter() - t0) / block)
        for _ in range(block):
            do_step(c, t, 1.0, True, *refs)
            t += 1.0
            g0 = time.perf_counter()
            get(c, vr, len(outs), val, len(outs))
            gets.append(time.perf_counter() - g0)
    if flags[1].value:
        raise RuntimeError("the benchmark run requested termination (tumbling?)")
    fmu.terminate()
    fmu.fmi3FreeInstance(c)
    return statistics.median(steps) * 1e6, statistics.median(gets) * 1e6, len(outs)


def bench_c(path, work: Path, start: float = 100.0, steps: int = 400):
    cc = core_build.find_compiler()
    if cc is None:
        return None
    md = read_model_description(str(path))
    with zipfile.ZipFile(path) as z:
        z.extractall(work / "fmu")
    exe = work / "fmu3_c_host"
    subprocess.run(cc.split() + ["-std=c99", "-O2", "-I", str(work / "fmu" / "sources"), str(HOST), "-o", str(exe),
                                 "-ldl", "-lm"], check=True)
    lib = work / "fmu" / "binaries" / "x86_64-linux" / f"{md.coSimulation.modelIdentifier}.so"
    outs = [str(v.valueReference) for v in md.modelVariables if v.causality == "output"]
    res = subprocess.run([str(exe), str(lib), md.guid, "bench", str(steps), str(start)] + outs, capture_output=True,
                         text=True, check=True)
    words = res.stdout.split()
    return float(words[1]), float(words[3]), float(words[5]), float(words[7])


def main() -> int:
    with tempfile.TemporaryDirectory() as d:
        sfu = build_native_fmu("sfu", d, fmi_version=3)
        step_us, get_us, n_out = bench_python(sfu)
        print(f"sfu  FMI 3 doStep of 1 s t = 100..510 s (mid-deployment), ctypes: {step_us:8.1f} us   "
              f"(budget {BUDGET_STEP_US:.0f} us)")
        print(f"sfu  FMI 3 fmi3GetFloat64 of all {n_out} outputs after a step, ctypes: {get_us:6.2f} us   "
              f"(budget {BUDGET_GET_US:.0f} us)")
        c = bench_c(sfu, Path(d))
        if c is not None:
            print(f"sfu  FMI 3 from C (fmu3_c_host bench, t = 100..500 s): doStep median {c[0]:.1f} us "
                  f"(mean {c[2]:.1f}), fmi3GetFloat64 median {c[1]:.2f} us (mean {c[3]:.2f})")
        t0 = time.perf_counter()
        res = simulate_fmu(str(sfu), fmi_type="ModelExchange", stop_time=2700.0, output_interval=5.4,
                           relative_tolerance=1e-9, output=["pitch", "B1.length"])
        wall = time.perf_counter() - t0
        print(f"sfu  FMI 3 fmpy simulate_fmu ModelExchange (CVode, rtol 1e-9) of B1, 2700 s: {wall:.2f} s wall, "
              f"{len(res)} rows, final B1.length {res['B1.length'][-1]:.4f} m")
        ok = step_us <= BUDGET_STEP_US and get_us <= BUDGET_GET_US
        print("within budget" if ok else "OVER BUDGET")
        return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
