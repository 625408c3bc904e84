"""HDF5 results (h5py, the ``h5`` extra): the dataset ``time`` [s] and one float64
dataset per signal, named as in results.csv, each with the attributes ``unit``
and ``description``; the root's attributes hold the run's metadata and
``columns``, the signal names in column order."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .table import TIME, TIME_DESCRIPTION, TIME_UNIT, ResultTable, Signal


class MissingDependency(ValueError):
    """A format whose library is not installed (bad input: exit code 2, nothing run);
    shared by the formats that need a library (h5py, pyarrow)."""


def require_h5py():
    try:
        import h5py
    except ImportError:
        raise MissingDependency("--format h5 needs h5py, which is not installed: "
                                "pip install 'flexfmu[h5]' (or pip install h5py)") from None
    return h5py


def write(table: ResultTable, path: Path) -> Path:
    h5py = require_h5py()
    bad = [n for n in table.names if "/" in n]
    if bad:                 # '/' would make HDF5 groups: the name would not read back
        raise ValueError(f"{path}: signal names with '/' cannot be HDF5 dataset names: {', '.join(bad)}")
    with h5py.File(str(path), "w") as f:
        for k, v in table.attrs.items():
            f.attrs[k] = v if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)
        f.attrs["columns"] = np.array(table.names, dtype=h5py.string_dtype())
        for name, unit, desc, col in [(TIME, TIME_UNIT, TIME_DESCRIPTION, table.t)] + [
                (s.name, s.unit, s.description, table.y[:, i]) for i, s in enumerate(table.signals)]:
            d = f.create_dataset(name, data=np.asarray(col, dtype="f8"))
            d.attrs["unit"], d.attrs["description"] = unit, desc
    return Path(path)


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def read(path: Path) -> ResultTable:
    h5py = require_h5py()
    with h5py.File(str(path), "r") as f:
        if TIME not in f or "columns" not in f.attrs:
            raise ValueError(f"{path}: not a flexfmu results HDF5 file (no {TIME!r} dataset or 'columns' attribute)")
        names = [_text(n) for n in f.attrs["columns"]]
        t = f[TIME][()]
        signals = tuple(Signal(n, _text(f[n].attrs.get("unit", "")), _text(f[n].attrs.get("description", "")))
                        for n in names)
        y = np.column_stack([f[n][()] for n in names]) if names else np.zeros((t.size, 0))
        attrs = {k: (_text(v) if isinstance(v, (bytes, str)) else v.item() if hasattr(v, "item") else v)
                 for k, v in f.attrs.items() if k != "columns"}
    return ResultTable(t, y, signals, attrs)
