"""MAT results (scipy.io.savemat, MATLAB 5 format: ``load`` in MATLAB, ``scipy.io.loadmat``):
``time`` [s] and one column vector per signal, named MATLAB-valid
(:mod:`.matnames`), plus the struct ``flexfmu`` whose fields ``variables``,
``names``, ``units`` and ``descriptions`` are cell arrays in column order
(variable -> signal name as in results.csv) and ``attrs`` the run's metadata."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .matnames import matlab_names
from .table import TIME, ResultTable, Signal

META = "flexfmu"


def _cells(items) -> np.ndarray:
    a = np.empty((len(items), 1), dtype=object)         # a column cell array in MATLAB
    for i, s in enumerate(items):
        a[i, 0] = s
    return a


def write(table: ResultTable, path: Path) -> Path:
    from scipy.io import savemat

    variables = matlab_names(table.names, reserved=(TIME, META))
    data = {TIME: table.t.reshape(-1, 1)}
    for i, v in enumerate(variables):
        data[v] = table.y[:, i].reshape(-1, 1)
    data[META] = {"variables": _cells(variables), "names": _cells(table.names),
                  "units": _cells([s.unit for s in table.signals]),
                  "descriptions": _cells([s.description for s in table.signals]),
                  "attrs": json.dumps(table.attrs)}
    savemat(str(path), data, do_compression=True, oned_as="column")
    return Path(path)


def _strings(cell) -> list[str]:
    return [str(np.asarray(c).reshape(-1)[0]) if np.asarray(c).size else "" for c in np.asarray(cell).reshape(-1)]


def read(path: Path) -> ResultTable:
    from scipy.io import loadmat

    m = loadmat(str(path))
    if META not in m or TIME not in m:
        raise ValueError(f"{path}: not a flexfmu results MAT file (no {TIME!r} or {META!r} variable)")
    meta = m[META][0, 0]
    variables, names = _strings(meta["variables"]), _strings(meta["names"])
    units, descriptions = _strings(meta["units"]), _strings(meta["descriptions"])
    t = np.asarray(m[TIME], float).reshape(-1)
    y = np.column_stack([np.asarray(m[v], float).reshape(-1) for v in variables]) if variables \
        else np.zeros((t.size, 0))
    attrs = json.loads(_strings(meta["attrs"])[0] or "{}")
    return ResultTable(t, y, tuple(Signal(n, u, d) for n, u, d in zip(names, units, descriptions)), attrs)
