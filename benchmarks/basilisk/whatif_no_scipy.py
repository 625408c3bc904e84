"""What-if: a flexfmu process on the C path that never imports scipy.

    /tmp/venv/bin/python whatif_no_scipy.py flexfmu_hub_panels.py --rtol 1e-9 --out w.csv

This is a measurement, not a way to run flexfmu.  It bounds the process wall that
lazy scipy imports would give (README.md, "Where the process time goes").  It runs
the script given as its first argument with ``scipy.optimize`` and
``scipy.integrate`` replaced by stubs, which raise RuntimeError if anything calls
them.  flexfmu imports both at module import (``dynamics/shapes.py``, ``simulate.py``)
but never calls them on the C path of a rigid-member model.  It also replaces the
stiffness hint (``flexfmu.propagate.stiffness_warning``), whose eigen-analysis
imports ``scipy.linalg``, with "no hint".  The results must equal a normal run
bit for bit; compare the CSVs.
"""
import runpy
import sys
import types


def _stub(name: str, attrs: list[str]) -> None:
    m = types.ModuleType(name)

    def fail(*args, **kwargs):
        raise RuntimeError(f"{name} was used: the what-if does not hold")

    for a in attrs:
        setattr(m, a, fail)
    sys.modules[name] = m


if len(sys.argv) < 2:
    sys.exit("usage: whatif_no_scipy.py SCRIPT [ARGS...]")
_stub("scipy.optimize", ["brentq", "root"])
_stub("scipy.integrate", ["BDF", "DOP853", "LSODA", "RK23", "RK45", "OdeSolver", "Radau"])
import flexfmu.propagate  # noqa: E402  (after the stubs)

flexfmu.propagate.stiffness_warning = lambda *args, **kwargs: None
sys.argv = sys.argv[1:]
runpy.run_path(sys.argv[0], run_name="__main__")
