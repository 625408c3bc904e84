"""Parquet results (pyarrow): one float64 column per signal after ``time``, the
column names as in results.csv; each field's metadata holds ``unit`` and
``description``, the schema metadata ``flexfmu`` the run's attrs (JSON)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .fmt_h5 import MissingDependency
from .table import TIME, TIME_DESCRIPTION, TIME_UNIT, ResultTable, Signal

KEY = b"flexfmu"


def require_pyarrow():
    try:
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        raise MissingDependency("--format parquet needs pyarrow, which is not installed: "
                                "pip install 'flexfmu[parquet]' (or pip install pyarrow)") from None


def _field(pa, name: str, unit: str, description: str):
    return pa.field(name, pa.float64(), nullable=False,
                    metadata={b"unit": unit.encode(), b"description": description.encode()})


def write(table: ResultTable, path: Path) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    fields = [_field(pa, TIME, TIME_UNIT, TIME_DESCRIPTION)] + [_field(pa, s.name, s.unit, s.description)
                                                               for s in table.signals]
    schema = pa.schema(fields, metadata={KEY: json.dumps(table.attrs).encode()})
    arrays = [pa.array(table.t, pa.float64())] + [pa.array(table.y[:, i], pa.float64())
                                                  for i in range(len(table.signals))]
    pq.write_table(pa.Table.from_arrays(arrays, schema=schema), str(path))
    return Path(path)


def read(path: Path) -> ResultTable:
    import pyarrow.parquet as pq

    tab = pq.read_table(str(path))
    names = tab.schema.names
    if names[:1] != [TIME]:
        raise ValueError(f"{path}: not a flexfmu results file (the first column must be {TIME!r})")
    signals = []
    for f in list(tab.schema)[1:]:
        md = f.metadata or {}
        signals.append(Signal(f.name, md.get(b"unit", b"").decode(), md.get(b"description", b"").decode()))
    attrs = json.loads((tab.schema.metadata or {}).get(KEY, b"{}"))
    t = tab.column(TIME).to_numpy()
    y = np.column_stack([tab.column(i).to_numpy() for i in range(1, len(names))]) if len(names) > 1 \
        else np.zeros((t.size, 0))
    return ResultTable(t, y, tuple(signals), attrs)
