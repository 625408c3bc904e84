"""One batch member: its task (sent to a worker process or a Dask worker), its run
and its record ``members/<id>/member.json``.

A member's folder holds what ``flexfmu run --no-plots`` writes (``results.csv``,
``summary.json``) and ``member.json``: id, index, parameters, verdict, message,
time reached [s], wall time [s] (the whole member: FMU loading and the run),
the metrics and the hash of the metric definitions they were computed with.

Verdicts: those of a run (completed, tumbled, stopped, failed, interrupted),
``invalid`` (the member's input was refused before any step: a value of the
wrong type, an override the spacecraft rejects) and ``crashed`` (the worker
process died, or an unexpected exception ended the member); ``pending`` in a
table of a batch interrupted before the member ran.
"""
from __future__ import annotations

import csv
import glob
import json
import math
import os
import shutil
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ..cosim.run import run_in_folder
from ..outdir import prepare_output, replacing
from ..problems import ConfigError
from .metrics import member_metrics

RECORD = "member.json"
FINAL = ("completed", "tumbled", "stopped", "failed", "invalid")     # a resumed batch does not rerun these
FAILED = ("failed", "invalid", "crashed")                            # counted by the exit code
VERDICTS = ("completed", "tumbled", "stopped", "failed", "interrupted", "invalid", "crashed", "pending")


@dataclass(frozen=True)
class MemberTask:
    """What a worker needs to run one member (picklable; paths absolute)."""

    member: object                 # spec.Member
    scenario: object               # the member's Scenario, overrides applied
    folder: str
    fmu_dir: str
    metrics: tuple
    metrics_key: str
    batch: str
    fmu_paths: tuple = ()          # ((instance, FMU file), ...) built by the parent, used as they are


def base_record(member, metrics, metrics_key: str, batch: str) -> dict:
    return {"batch": batch, "id": member.id, "index": member.index,
            "parameters": [[n, v] for n, v in member.parameters], "verdict": "pending", "message": "",
            "time_reached": None, "wall_time_s": None, "metrics": member_metrics(metrics, None),
            "metrics_key": metrics_key}


def problems_text(e: ConfigError) -> str:
    """A ConfigError's problems on one line each, without the count header."""
    return "\n".join(str(p) for p in e.problems)


# FMUs extracted once per worker (process, or thread of a Dask worker) for all its members:
# a fresh extraction (unzip, then removing ~30 folders) costs 50-150 ms per member on this
# machine's disk, as much as a short member's run.  Keyed by thread and instance (two
# instances of one FMU never share a folder) and by the file's identity.
_EXTRACTED: dict = {}
_EXTRACTED_LOCK = threading.Lock()
_PREFIX = "flexfmu_batch_fmu_"


def _unzip_dirs(task: MemberTask) -> dict:
    from fmpy import extract

    out = {}
    for inst, path in task.fmu_paths:
        st = os.stat(path)
        key = (threading.get_ident(), inst, path, st.st_mtime_ns, st.st_size)
        with _EXTRACTED_LOCK:
            known = _EXTRACTED.get(key)
        if known is None:
            known = str(extract(path, unzipdir=tempfile.mkdtemp(prefix=f"{_PREFIX}{os.getpid()}_")))
            with _EXTRACTED_LOCK:
                _EXTRACTED[key] = known
        out[inst] = known
    return out


def remove_extractions_of(pid: int) -> None:
    """Remove what a worker process that died (SIGKILL, a segfault) had extracted."""
    for d in glob.glob(os.path.join(tempfile.gettempdir(), f"{_PREFIX}{pid}_*")):
        shutil.rmtree(d, ignore_errors=True)


def release_extractions() -> None:
    """Remove the worker's extracted FMUs (a local pool worker on its way out, a Dask
    worker's teardown)."""
    with _EXTRACTED_LOCK:
        dirs = list(_EXTRACTED.values())
        _EXTRACTED.clear()
    for d in dirs:
        shutil.rmtree(d, ignore_errors=True)


def run_member_reusing_extractions(task: MemberTask) -> dict:
    """:func:`run_member` with the FMUs extracted once per worker (see release_extractions)."""
    try:
        dirs = _unzip_dirs(task)
    except Exception:  # noqa: BLE001 - the member's own extraction then says what is wrong
        dirs = None
    return run_member(task, dirs)


def run_member(task: MemberTask, unzip_dirs: Optional[dict] = None) -> dict:
    """Run one member into its folder and return its record (also written as
    member.json).  Never raises for the member's own trouble: bad input is
    ``invalid``, an FMU error ``failed``, anything unexpected ``crashed``.
    ``unzip_dirs``: instance -> a folder where its FMU is already extracted."""
    t0 = time.perf_counter()
    rec = base_record(task.member, task.metrics, task.metrics_key, task.batch)
    try:
        with prepare_output(task.folder, kind="run", overwrite=True,
                            command=f"flexfmu batch {task.batch}: member {task.member.id}") as out:
            try:
                res = run_in_folder(task.scenario, out, task.fmu_dir, plots=False, fmu_paths=dict(task.fmu_paths),
                                    unzip_dirs=unzip_dirs)
                rec.update(verdict=res.verdict, message=res.message, time_reached=res.summary.get("time_reached"),
                           metrics=member_metrics(task.metrics, res.data))
            except ConfigError as e:
                rec.update(verdict="invalid", message=problems_text(e))
            except KeyboardInterrupt:          # before or after the master's own handling
                rec.update(verdict="interrupted", message="interrupted before the run's verdict")
            rec["wall_time_s"] = round(time.perf_counter() - t0, 4)
            rec["files"] = sorted(set(out.files) | {RECORD})
            write_json(out.record(RECORD), rec)
    except KeyboardInterrupt:
        rec.update(verdict="interrupted", message="interrupted")
    except Exception as e:                     # noqa: BLE001 - the batch goes on; the message says what
        rec.update(verdict="crashed", message=f"{type(e).__name__}: {e}")
    if rec["wall_time_s"] is None:
        rec["wall_time_s"] = round(time.perf_counter() - t0, 4)
    return rec


def record_invalid(member, message: str, folder: Path, metrics, metrics_key: str, batch: str) -> dict:
    """The record of a member refused before it could be given to a worker (its overrides
    do not apply, its variant FMU cannot be built), written to its folder."""
    rec = base_record(member, metrics, metrics_key, batch)
    rec.update(verdict="invalid", message=message, wall_time_s=0.0)
    with prepare_output(folder, kind="run", overwrite=True,
                        command=f"flexfmu batch {batch}: member {member.id}") as out:
        rec["files"] = [RECORD]
        write_json(out.record(RECORD), rec)
    return rec


def crashed_record(task: MemberTask, message: str) -> dict:
    rec = base_record(task.member, task.metrics, task.metrics_key, task.batch)
    rec.update(verdict="crashed", message=message)
    return rec


def read_record(folder: Path) -> Optional[dict]:
    """member.json of a folder, or None when absent or unreadable (then the member reruns)."""
    try:
        rec = json.loads((Path(folder) / RECORD).read_text())
    except (OSError, ValueError):
        return None
    return rec if isinstance(rec, dict) else None


def is_complete(folder: Path, rec: Optional[dict], member_id: str) -> bool:
    """A member whose results are complete: a final verdict in member.json and, for a
    member that ran, its results.csv and summary.json."""
    if not rec or rec.get("id") != member_id or rec.get("verdict") not in FINAL:
        return False
    if rec["verdict"] == "invalid":
        return True
    return all((Path(folder) / n).is_file() for n in ("results.csv", "summary.json"))


def read_results(path: Path):
    """results.csv as a structured array (``time`` then ``instance.variable`` fields)."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        names = next(reader)
        rows = [[float(c) for c in r] for r in reader if r]
    data = np.zeros(len(rows), dtype=[(n, "f8") for n in names])
    if rows:
        table = np.array(rows, dtype=float)
        for i, n in enumerate(names):
            data[n] = table[:, i]
    return data


def refresh_metrics(folder: Path, rec: dict, metrics, metrics_key: str) -> dict:
    """A complete member's record with its metrics recomputed from results.csv when the
    metric definitions changed since it ran (no rerun needed)."""
    if rec.get("metrics_key") == metrics_key:
        return rec
    data = None
    if rec.get("verdict") != "invalid":
        try:
            data = read_results(Path(folder) / "results.csv")
        except (OSError, ValueError, StopIteration):
            data = None
    rec = dict(rec, metrics=member_metrics(metrics, data), metrics_key=metrics_key)
    write_json(Path(folder) / RECORD, rec)
    return rec


def write_json(path: Path, data: dict) -> None:
    """Atomically: a reader (a resumed batch) never sees half a record."""
    with replacing(path) as tmp:
        tmp.write_text(json.dumps(plain(data), indent=2, allow_nan=False) + "\n")


def plain(v):
    """``v`` as strict JSON values: numpy scalars as Python ones, NaN and infinities as
    None (a metric that is not defined), tuples as lists."""
    item = getattr(v, "item", None)
    if callable(item) and not isinstance(v, (dict, list, tuple, str)):
        v = item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {str(k): plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return str(v)
