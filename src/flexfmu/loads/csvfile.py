"""``--loads FILE.csv``: a table of loads, one column per target.

Format: a header ``time,<target>,...`` where each target is ``torque_x``, ``torque_y``,
``torque_z`` (N m about the B axis) or a generalized-coordinate name such as ``B1.z1``
(N or N m); then one row per time [s], strictly increasing, every cell a finite number.
Each column is piecewise linear between the rows, zero before the first row, and holds
its last value after the last row.  A jump is two rows a short time apart.  Lines
starting with ``#`` are comments.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

from ..problems import ConfigError, Problem
from .table import TORQUE_TARGETS, Load, check_coordinates


def read_csv(path) -> tuple:
    """The Loads of a CSV file (one per column, in order); ConfigError naming the file and the
    line / column of every problem (coordinate names are checked against the model later,
    by :func:`flexfmu.loads.schedule`, with key ``column <name>``)."""
    path = Path(path)
    file = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(Problem("", f"loads file not found: {path}", file)) from None
    except (IsADirectoryError, UnicodeDecodeError, OSError) as e:
        raise ConfigError(Problem("", f"cannot read the loads file: {e}", file)) from None
    rows = [(n, r) for n, r in enumerate(csv.reader(text.splitlines()), start=1)
            if r and not r[0].lstrip().startswith("#") and any(c.strip() for c in r)]
    if not rows:
        raise ConfigError(Problem("", "empty loads file: expected a header 'time,<target>,...' and rows", file))
    (hline, header), body = rows[0], rows[1:]
    header = [h.strip() for h in header]
    problems = []
    if header[0] != "time":
        problems.append(Problem(f"line {hline}", f"the first column must be 'time', got {header[0]!r}", file))
    targets = header[1:]
    if not targets:
        problems.append(Problem(f"line {hline}", "no load column after 'time' (torque_x, torque_y, torque_z "
                                "or a coordinate such as B1.z1)", file))
    for j, h in enumerate(targets):
        if not h:
            problems.append(Problem(f"line {hline}", f"column {j + 2} has an empty name", file))
        elif h.startswith("torque") and h not in TORQUE_TARGETS:
            problems.append(Problem(f"line {hline}", f"column {h!r}: a torque column is one of "
                                    f"{', '.join(TORQUE_TARGETS)}", file))
        elif targets.count(h) > 1 and targets.index(h) == j:      # once per name
            problems.append(Problem(f"line {hline}", f"column {h!r} appears more than once", file))
    if not body:
        problems.append(Problem("", "no data rows after the header", file))
    times, cols = [], [[] for _ in targets]
    for n, r in body:
        if len(r) != len(header):
            problems.append(Problem(f"line {n}", f"{len(r)} cells, the header has {len(header)}", file))
            continue
        nums = []
        for name, cell in zip(header, r):
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                problems.append(Problem(f"line {n}, column {name}", f"not a finite number: {cell.strip()!r}", file))
            nums.append(v)
        if times and math.isfinite(nums[0]) and math.isfinite(times[-1][1]) and not nums[0] > times[-1][1]:
            problems.append(Problem(f"line {n}, column time", f"times must be strictly increasing: "
                                    f"{nums[0]!r} after {times[-1][1]!r} (line {times[-1][0]})", file))
        if nums and math.isfinite(nums[0]) and nums[0] < 0:
            problems.append(Problem(f"line {n}, column time", f"times must be >= 0 s, got {nums[0]!r}", file))
        times.append((n, nums[0]))
        for c, v in zip(cols, nums[1:]):
            c.append(v)
    if problems:
        raise ConfigError(problems)
    ts = tuple(t for _, t in times)
    return tuple(Load(torque=TORQUE_TARGETS[h], times=ts, values=tuple(c), interpolation="linear")
                 if h in TORQUE_TARGETS else Load(coordinate=h, times=ts, values=tuple(c), interpolation="linear")
                 for h, c in zip(targets, cols))


def check_csv_coordinates(loads, names: list, file: str) -> None:
    """ConfigError naming ``file`` and the column for every coordinate of ``loads`` (from
    :func:`read_csv`) that is not one of the model's ``names``."""
    try:
        check_coordinates(loads, names)
    except ConfigError as e:
        by_index = {}
        for p in e.problems:                          # key 'loads[i].coordinate'
            by_index[int(p.key.split("[")[1].split("]")[0])] = p.message
        raise ConfigError([Problem(f"column {loads[i].coordinate}", m, file) for i, m in sorted(by_index.items())]) \
            from None
