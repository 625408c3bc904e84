"""Scenario batches: parameter sweeps (grid, zip) and Monte Carlo (random, Latin
hypercube) over a base scenario, run on a local process pool or on Dask, with
one table of metrics per batch.  Format and outputs: docs/batches.md.

The package is callable: ``flexfmu.batch(FILE, out=DIR)`` runs a batch file and
returns a pandas DataFrame of its members::

    import flexfmu
    df = flexfmu.batch("scenarios/batches/b1-deploy-retrieve.toml", out="out/b1-sweep", workers=2)
    print(df[["sc.B1.deploy_duration", "pitch_peak", "verdict"]])

Importing it loads none of the table libraries (pandas, pyarrow), matplotlib or Dask:
they are imported when a batch runs (tests/test_import_graph.py holds this).
"""
from __future__ import annotations

import sys
import tempfile
import types

from ..cosim.run import default_fmu_dir
from .runner import run_batch
from .spec import BatchSpec, batch_from_dict, load_batch


def run(source, out=None, *, workers=None, dask=None, force=False, fmus=None, plots=None, progress=False):
    """Run a batch and return its members as a pandas DataFrame (one row per member:
    ``index``, ``id``, the parameters, the metrics, ``verdict``, ``message``,
    ``time_reached`` [s], ``wall_time_s`` [s]); ``df.attrs["batch"]`` is the batch
    summary (batch.json) and ``df.attrs["path"]`` the batch folder.

    ``source``: a batch TOML path, a dict shaped like one (its ``scenario`` path
    relative to the working folder, or a Scenario), or a BatchSpec.  ``out``: the
    batch folder (resumed when it holds this batch); None runs in a temporary
    folder removed afterwards (the table is all that stays).  ``workers`` local
    processes (default: the cores available) or ``dask`` ("local", or a scheduler
    address such as "tcp://host:8786").  ``fmus``: the FMU folder (default
    flexfmu.cosim.run.default_fmu_dir()).  ``plots`` (default: when ``out`` is
    given).  ``progress``: a stream for the progress, or False.

    Raises ConfigError (bad input, before any member runs) and KeyboardInterrupt
    after a Ctrl-C (the members so far and the table are written to ``out``)."""
    if isinstance(source, BatchSpec):
        spec = source
    elif isinstance(source, dict):
        spec = batch_from_dict(source)
    else:
        spec = load_batch(source)
    fmu_dir = default_fmu_dir() if fmus is None else fmus
    kw = dict(workers=workers, dask=dask, force=force, fmus=fmu_dir, progress=progress, command="flexfmu.batch()")
    if out is None:
        with tempfile.TemporaryDirectory(prefix="flexfmu-batch-") as d:
            res = run_batch(spec, d, plots=bool(plots), **kw)
        res.table.attrs["path"] = None
    else:
        res = run_batch(spec, out, plots=True if plots is None else bool(plots), **kw)
        res.table.attrs["path"] = str(res.path)
    res.table.attrs["batch"] = res.summary
    if res.interrupted:
        raise KeyboardInterrupt
    return res.table


def load(path):
    """Read and validate a batch file (a BatchSpec; ``.members()`` lists the members)."""
    return load_batch(path)


class _CallableModule(types.ModuleType):
    """``flexfmu.batch(...)`` is :func:`run`, whether or not a submodule was imported."""

    def __call__(self, *args, **kwargs):
        return run(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
