"""``--format csv|parquet|mat|h5``: which files a results format adds beside the
streamed ``results.csv``, checking the choice before any work, writing the
recorded arrays at the end of the run, and reading any of them back.

``results.csv`` is always streamed as before (valid after a crash, read by
plots and batches); a ``--format`` adds, at the end of the run:

=========  ==========================  ==========================================
format     file                        units and descriptions
=========  ==========================  ==========================================
csv        ``results.units.csv``       the sidecar (name, unit, description)
parquet    ``results.parquet``         field metadata ``unit``, ``description``
mat        ``results.mat``             struct ``flexfmu`` (cell arrays)
h5         ``results.h5``              dataset attributes ``unit``, ``description``
=========  ==========================  ==========================================
"""
from __future__ import annotations

from pathlib import Path

from . import fmt_csv
from .table import ResultTable, Signal

FORMATS = ("csv", "parquet", "mat", "h5")
FILES = {"csv": fmt_csv.SIDECAR, "parquet": "results.parquet", "mat": "results.mat", "h5": "results.h5"}


def check_format(fmt, where: str = "--format") -> str:
    """``fmt`` if it is a known format whose library is installed; ValueError naming
    ``where`` otherwise (before any work: a missing h5py costs no run)."""
    if fmt not in FORMATS:
        raise ValueError(f"{where} {fmt!r} is not one of {', '.join(FORMATS)}")
    if fmt == "h5":
        from .fmt_h5 import require_h5py  # lazy: a writer loads when its format is asked for (flexfmu simulate's start stays lean)

        require_h5py()
    if fmt == "parquet":
        from .fmt_parquet import require_pyarrow  # lazy: a writer loads when its format is asked for (flexfmu simulate's start stays lean)

        require_pyarrow()
    return fmt


def file_name(fmt: str) -> str:
    """The file a format adds to the output folder."""
    return FILES[check_format(fmt)]


def write(table: ResultTable, folder: Path, fmt: str, declare=None) -> Path:
    """Write ``table`` into ``folder`` in ``fmt``; ``declare(name)`` (an output folder's
    ``record``) is called first so that the manifest lists the file before it exists."""
    name = file_name(fmt)
    path = Path(declare(name)) if declare is not None else Path(folder) / name
    writer = _module(fmt)
    return fmt_csv.write_sidecar(table, path) if fmt == "csv" else writer.write(table, path)


def read(path) -> ResultTable:
    """A results file of any format (by its suffix; ``.csv`` reads its sidecar when present)."""
    path = Path(path)
    fmt = {".csv": "csv", ".parquet": "parquet", ".mat": "mat", ".h5": "h5", ".hdf5": "h5"}.get(path.suffix)
    if fmt is None:
        raise ValueError(f"{path}: unknown results format (suffix .csv, .parquet, .mat or .h5)")
    if not path.is_file():
        raise ValueError(f"{path}: no such results file")
    return _module(fmt).read(path)


def _module(fmt: str):
    from . import fmt_h5, fmt_mat, fmt_parquet  # lazy: a writer loads when its format is asked for (flexfmu simulate's start stays lean)

    return {"csv": fmt_csv, "parquet": fmt_parquet, "mat": fmt_mat, "h5": fmt_h5}[fmt]


# ---------------------------------------------------------------------------------------------
# the two producers: a monolithic simulation and a co-simulation master

def table_of_simulation(res, specs, attrs=None) -> ResultTable:
    """A :class:`~flexfmu.simulate.SimulationResult` with its output specs (unit, description)."""
    by_name = {s.name: s for s in specs}
    signals = tuple(Signal(n, u or "", getattr(by_name.get(n), "description", "") or "")
                    for n, u in zip(res.names, res.units))
    return ResultTable(res.t, res.y, signals, attrs or {})


def table_of_master(master, attrs=None) -> ResultTable:
    """A master's recording; units from its units' variables, descriptions from the
    FMUs' model descriptions (none for Python units)."""
    t, Y = master.recording.arrays()
    signals = []
    for name in master.recording.names:
        inst, _, var = name.partition(".")
        unit = master.units[inst]
        v = unit.variables.get(var)
        signals.append(Signal(name, (v.unit if v is not None else "") or "", _description(unit, var)))
    return ResultTable(t, Y, tuple(signals), attrs or {})


def _description(unit, var: str) -> str:
    md = getattr(unit, "md", None)
    for v in getattr(md, "modelVariables", ()) if md is not None else ():
        if v.name == var:
            return v.description or ""
    return ""
