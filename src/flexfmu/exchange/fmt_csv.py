"""CSV results: ``results.csv`` itself is streamed by the run (header ``time`` then the
signal names, unchanged); its units and descriptions go into the sidecar
``results.units.csv`` (columns ``name,unit,description``, one row per column of
results.csv, ``time`` first) so that the CSV every other reader parses stays as it is."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .table import TIME, TIME_DESCRIPTION, TIME_UNIT, ResultTable, Signal

SIDECAR = "results.units.csv"
HEADER = ["name", "unit", "description"]


def sidecar_path(results_csv: Path) -> Path:
    p = Path(results_csv)
    return p.with_name(p.stem + ".units.csv")


def write_sidecar(table: ResultTable, path: Path) -> Path:
    """The units sidecar of ``table`` at ``path``."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(HEADER)
        w.writerow([TIME, TIME_UNIT, TIME_DESCRIPTION])
        for s in table.signals:
            w.writerow([s.name, s.unit, s.description])
    return path


def read(path: Path) -> ResultTable:
    """results.csv (and its sidecar when present: units and descriptions) as a table;
    a sidecar that does not list the CSV's columns in order raises ValueError naming both."""
    path = Path(path)
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    if not rows or rows[0][:1] != [TIME]:
        raise ValueError(f"{path}: not a flexfmu results CSV (the header must start with {TIME!r})")
    names = rows[0][1:]
    data = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float).reshape(-1, len(names) + 1)
    meta = {n: ("", "") for n in names}
    side = sidecar_path(path)
    if side.is_file():
        with side.open(newline="", encoding="utf-8") as f:
            srows = list(csv.reader(f))
        listed = [r[0] for r in srows[1:] if r]
        if srows[:1] != [HEADER] or listed != [TIME] + names:
            raise ValueError(f"{side}: does not describe the columns of {path.name} in order "
                             f"(header {HEADER}, then rows for {[TIME] + names})")
        meta = {r[0]: (r[1], r[2]) for r in srows[2:]}
    signals = tuple(Signal(n, *meta[n]) for n in names)
    return ResultTable(data[:, 0], data[:, 1:], signals)
