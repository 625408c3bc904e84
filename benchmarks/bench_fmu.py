"""Cost of one doStep of each FMU through fmpy, split into FMI overhead and integration.
Run:  python benchmarks/bench_fmu.py

For each FMU the same sequence of doSteps (1 s for the spacecraft FMUs, the
typical communication step; 10 s for the orbit FMU) is timed twice:
through fmpy (ctypes -> pythonfmu's C++ wrapper -> the Python slave) and
calling the slave's ``do_step`` directly in Python on an identical instance.
The difference per doStep is the FMI overhead (budget 20 us).  For the orbit
FMU, whose doStep costs under a microsecond in Python, the difference is the
overhead itself; for the spacecraft FMUs it is within the run-to-run spread
of the integration (milliseconds), so the dispatch cost is also measured
directly: a getReal of one output (cached) through fmpy.

The spacecraft FMUs run on the compiled core (the slave's ``engine`` "c");
the same doSteps of ``sfu`` on the Python path (``FLEXFMU_NATIVE=0``, the
reference equations of flexfmu.dynamics.eom) are timed in a subprocess, 10
steps, for the ratio.  Every step from t = 0 is mid-deployment for sfu (3 ->
9.7 m over [0, 600] s).
"""
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from flexfmu.fmi.build import build_orbit_fmu, build_spacecraft_fmu


def _fmpy(path, steps, h, start=None):
    md = read_model_description(str(path))
    d = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t0 = time.perf_counter()
    for k in range(steps):
        fmu.doStep(k * h, h)
    dt = time.perf_counter() - t0
    vr = [v.valueReference for v in md.modelVariables if v.causality == "output"][:1]
    fmu.getReal(vr)
    t1 = time.perf_counter()
    for _ in range(2000):
        fmu.getReal(vr)
    _fmpy.get_us = (time.perf_counter() - t1) / 2000 * 1e6
    fmu.terminate()
    fmu.freeInstance()
    return dt / steps, d


def _direct(unzip_dir, steps, h):
    res = Path(unzip_dir) / "resources"
    script = [p for p in res.glob("flexfmu_*.py")][0]
    spec = importlib.util.spec_from_file_location(script.stem + "_bench", script)
    mod = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(res))
    spec.loader.exec_module(mod)
    cls = [getattr(mod, k) for k in dir(mod) if k.startswith("Flexfmu")][0]
    slave = cls(instance_name="d", resources=str(res))
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    t0 = time.perf_counter()
    for k in range(steps):
        if not slave.do_step(k * h, h):
            raise RuntimeError(f"doStep at t = {k * h} s failed")
    _direct.engine = getattr(slave, "engine", "?")
    return (time.perf_counter() - t0) / steps


def _python_path(unzip_dir, steps, h) -> float:
    """Seconds per doStep on the Python path, in a process where FLEXFMU_NATIVE=0."""
    env = dict(os.environ, FLEXFMU_NATIVE="0")
    out = subprocess.run([sys.executable, __file__, "--direct", str(unzip_dir), str(steps), str(h)], env=env,
                         check=True, capture_output=True, text=True).stdout.split()
    if out[0] != "python":
        raise RuntimeError(f"FLEXFMU_NATIVE=0: the slave ran on engine {out[0]!r}")
    return float(out[1])


def main():
    with tempfile.TemporaryDirectory() as tmp:
        cases = [(build_spacecraft_fmu("sfu", tmp), 120, 1.0), (build_spacecraft_fmu("pmc", tmp), 60, 1.0),
                 (build_orbit_fmu(tmp), 500, 10.0)]
        for path, steps, h in cases:
            _, d = _fmpy(path, steps, h)            # warm-up (compilation, caches)
            direct = _direct(d, steps, h)
            total, _ = _fmpy(path, steps, h)
            engine = f", engine {_direct.engine}" if Path(path).stem != "orbit" else ""
            print(f"{Path(path).name:10s} doStep({h:g} s): {total * 1e6:9.1f} us through fmpy, "
                  f"{direct * 1e6:9.1f} us in Python, difference {(total - direct) * 1e6:7.1f} us; "
                  f"one getReal through fmpy {_fmpy.get_us:.1f} us{engine}")
            if Path(path).stem == "sfu":
                py = _python_path(d, 10, h)
                print(f"{'':10s} the same doSteps on the Python path (FLEXFMU_NATIVE=0): {py * 1e6:9.1f} us "
                      f"in Python (x{py / direct:.0f})")


if __name__ == "__main__" and sys.argv[1:2] == ["--direct"]:       # the subprocess of _python_path
    per_step = _direct(sys.argv[2], int(sys.argv[3]), float(sys.argv[4]))
    print(_direct.engine, per_step)
elif __name__ == "__main__":
    main()
