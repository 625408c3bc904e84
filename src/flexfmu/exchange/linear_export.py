"""``flexfmu linearize --format npz|mat|json``: the linear model x' = A x + B u,
y = C x + D u for MATLAB and python-control users.

Every format holds ``A``, ``B``, ``C``, ``D``; ``state_names``, ``input_names``,
``output_names`` with their units (``state_units``, ...); the operating point
``x_op`` (states) and ``u_op`` (inputs), and ``info``: the spacecraft, the time
t [s] of the operating point, the orbit rate theta_dot [rad/s] and mu/R^3
[1/s^2] there, and how the point was found.  ``control.ss(A, B, C, D,
states=..., inputs=..., outputs=...)`` takes them as they are.

The operating point is :func:`flexfmu.dynamics.linear.linearize`'s: the
gravity-gradient equilibrium of a Newton solve that raises
:class:`~flexfmu.dynamics.linear.EquilibriumError` when it finds none; there
is no fallback to an unchecked point."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .matnames import matlab_names

FORMATS = ("npz", "mat", "json")
MATRICES = ("A", "B", "C", "D")
NAMES = ("state_names", "input_names", "output_names")
UNITS = ("state_units", "input_units", "output_units")
VECTORS = ("x_op", "u_op")


def linear_units(model) -> tuple[list[str], list[str]]:
    """(state units, input units) in the order of :func:`flexfmu.dynamics.linear.state_names`
    and ``input_names``: rotations rad, translations m, and their rates; generalized
    forces N (translations) or N.m (rotations); wheel speeds rad/s, torques N.m."""
    coords = model.layout.coordinates          # each says its units (dynamics.layout.Coordinate)
    wheels = model.layout.wheel_names
    states = (["rad"] * 3 + [c.unit for c in coords] + ["rad/s"] * 3 + [c.rate_unit for c in coords]
              + ["rad/s"] * len(wheels))
    inputs = ["N.m"] * 3 + [c.force_unit for c in coords] + ["N.m"] * len(wheels)
    return states, inputs


def model_dict(lin, model, info: dict) -> dict:
    """The linear model as plain arrays, names, units and ``info`` (checked for size)."""
    su, iu = linear_units(model)
    d = {k: np.asarray(getattr(lin, k), float) for k in MATRICES + VECTORS}
    d.update(state_names=list(lin.state_names), input_names=list(lin.input_names),
             output_names=list(lin.output_names), state_units=su, input_units=iu,
             output_units=list(su) if list(lin.output_names) == list(lin.state_names) else [""] * len(lin.output_names),
             info=dict(info))
    _check(d)
    return d


def _check(d: dict) -> None:
    n, m, p = len(d["state_names"]), len(d["input_names"]), len(d["output_names"])
    want = {"A": (n, n), "B": (n, m), "C": (p, n), "D": (p, m), "x_op": (n,), "u_op": (m,)}
    for k, shape in want.items():
        if d[k].shape != shape:
            raise ValueError(f"linear model: {k} has shape {d[k].shape}, expected {shape} "
                             f"({n} states, {m} inputs, {p} outputs)")
    for k, size in (("state_units", n), ("input_units", m), ("output_units", p)):
        if len(d[k]) != size:
            raise ValueError(f"linear model: {k} has {len(d[k])} entries, expected {size}")


def file_name(fmt: str) -> str:
    if fmt not in FORMATS:
        raise ValueError(f"--format {fmt!r} is not one of {', '.join(FORMATS)}")
    return f"linear.{fmt}"


def write(d: dict, folder: Path, fmt: str) -> Path:
    """Write the model dict ``d`` (:func:`model_dict`) as ``folder/linear.<fmt>``."""
    path = Path(folder) / file_name(fmt)
    _check(d)
    if fmt == "npz":
        np.savez(path, **{k: d[k] for k in MATRICES + VECTORS},
                 **{k: np.array(d[k], dtype=str) for k in NAMES + UNITS}, info=np.array(json.dumps(d["info"])))
    elif fmt == "mat":
        from scipy.io import savemat

        cells = {k: _cells(d[k]) for k in NAMES + UNITS}
        savemat(str(path), {**{k: d[k] for k in MATRICES}, "x_op": d["x_op"].reshape(-1, 1),
                            "u_op": d["u_op"].reshape(-1, 1), **cells, "info": d["info"]}, oned_as="column")
    else:
        out = {k: d[k].tolist() for k in MATRICES + VECTORS}
        out.update({k: list(d[k]) for k in NAMES + UNITS}, info=d["info"])
        path.write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    return path


def _cells(items) -> np.ndarray:
    a = np.empty((len(items), 1), dtype=object)
    for i, s in enumerate(items):
        a[i, 0] = s
    return a


def read(path) -> dict:
    """A file written by :func:`write` back as the model dict (arrays float64, names lists)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such linear model file")
    if path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            d = {k: np.asarray(z[k], float) for k in MATRICES + VECTORS}
            d.update({k: [str(s) for s in z[k]] for k in NAMES + UNITS}, info=json.loads(str(z["info"])))
    elif path.suffix == ".mat":
        from scipy.io import loadmat

        m = loadmat(str(path), squeeze_me=False)
        d = {k: np.asarray(m[k], float) for k in MATRICES}
        d.update({k: np.asarray(m[k], float).reshape(-1) for k in VECTORS})
        d.update({k: [_text(c) for c in np.asarray(m[k]).reshape(-1)] for k in NAMES + UNITS})
        info = m["info"][0, 0]
        d["info"] = {k: _scalar(info[k]) for k in info.dtype.names}
    elif path.suffix == ".json":
        j = json.loads(path.read_text(encoding="utf-8"))
        d = {k: np.asarray(j[k], float) for k in MATRICES + VECTORS}
        d.update({k: list(j[k]) for k in NAMES + UNITS}, info=j["info"])
    else:
        raise ValueError(f"{path}: unknown linear model format (suffix .npz, .mat or .json)")
    for k in MATRICES:         # an empty B or D (no inputs) loads as (0, 0) from MAT
        if d[k].size == 0:
            rows = len(d["state_names"] if k in "AB" else d["output_names"])
            cols = len(d["state_names"] if k in "AC" else d["input_names"])
            d[k] = d[k].reshape(rows, cols)
    _check(d)
    return d


def _text(c) -> str:
    a = np.asarray(c).reshape(-1)
    return str(a[0]) if a.size else ""


def _scalar(v):
    a = np.asarray(v).reshape(-1)
    if a.size == 0:
        return ""
    x = a[0]
    return str(x) if isinstance(x, str) else x.item() if hasattr(x, "item") else x


def as_control(d: dict):
    """A python-control ``StateSpace`` of the model dict ``d`` (needs the ``control``
    package).  python-control refuses '.' in signal names, so each name is given
    MATLAB-valid (``B1.z1`` -> ``B1_z1``, ``Q[B1.z1]`` -> ``Q_B1_z1_``, :mod:`.matnames`)."""
    import control

    return control.ss(d["A"], d["B"], d["C"], d["D"], states=matlab_names(d["state_names"]),
                      inputs=matlab_names(d["input_names"]), outputs=matlab_names(d["output_names"]))
