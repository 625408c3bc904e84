"""Run a batch: check it, build the FMUs once, skip the complete members, run the
rest (local pool or Dask), then write the table, the summary and the plots.

The batch folder ``DIR``:

* ``members/<id>/``: one folder per member (``results.csv``, ``summary.json``,
  ``member.json``; see :mod:`flexfmu.batch.member`);
* ``batch.parquet``, ``batch.csv``: one row per member (:mod:`flexfmu.batch.outputs`);
* ``batch.json``: the batch's summary (its definition, the verdict counts, the
  failed members with their messages, the executor, wall time, members per
  minute), written when the batch starts (``status`` running) and at its end;
* ``plots/``: metrics against parameters, histograms for random batches.

It is created and locked (``.flexfmu-batch.lock``) before any work: two batches
never write into one folder at once.  A folder holding anything else (a run's
results, other files) is refused, naming them.  Rerunning a batch into its
folder resumes it: members whose record is final (completed, tumbled,
stopped, failed, invalid) and whose files are all there are not run again;
``force`` reruns every member.
"""
from __future__ import annotations

import fcntl
import importlib
import os
import shlex
import signal
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Optional

from ..cosim.run import controlled_spacecraft, resolve_entry, scenario_fmus, start_value_problem
from ..cosim.scenario import with_overrides
from ..fmi.fmufile import read_description
from ..outdir import OutputError, lock_exclusively
from ..problems import ConfigError, Problem
from .member import FAILED, VERDICTS, MemberTask, is_complete, problems_text, read_record, record_invalid, \
    refresh_metrics, run_member, run_member_reusing_extractions, write_json
from .outputs import build_table, write_plots, write_table
from .pool import DaskPool, LocalPool
from .progress import BatchProgress
from .spec import BatchSpec, _q

LOCK = ".flexfmu-batch.lock"
OURS = {"batch.json", "batch.parquet", "batch.csv", "members", "plots", LOCK}
INTERRUPT_GRACE_S = 30.0          # how long running members get to stop after Ctrl-C


@dataclass
class BatchResult:
    """``table`` (pandas DataFrame, one row per member), ``summary`` (batch.json),
    ``failed`` members (verdict failed, invalid or crashed), ``interrupted``, ``path``."""

    table: object
    summary: dict
    failed: int
    interrupted: bool
    path: Path


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _require_table_libraries() -> None:
    missing = []
    for mod in ("pandas", "pyarrow"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        raise RuntimeError(f"flexfmu batch needs {' and '.join(missing)} for its table: "
                           "pip install 'flexfmu[batch]'")


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def check_workers(workers) -> Optional[int]:
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(Problem("--workers", f"must be an integer >= 1, got {workers!r}"))
    return workers


# ---------------------------------------------------------------------------------------------
# the folder

class BatchFolder:
    """The batch folder, created and locked; see the module doc."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._fd = None
        if self.path.exists() and not self.path.is_dir():
            raise OutputError(self.path, "exists and is not a folder")
        self._refuse_foreign()                 # before anything is created in someone else's folder
        try:
            (self.path / "members").mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as e:
            raise OutputError(self.path, f"cannot create it or write in it: {e.strerror or e}") from None
        lock_exclusively(fd, self.path, "another flexfmu batch is writing into it (lock held); wait for it or "
                                        "choose another --out", "cannot lock it")
        self._fd = fd

    def _refuse_foreign(self) -> None:
        if not self.path.is_dir():
            return
        foreign = sorted(n for n in os.listdir(self.path)
                         if n not in OURS and not (n.endswith(".tmp") and n[:-4] in OURS))
        if foreign:
            shown = ", ".join(foreign[:6]) + (f" and {len(foreign) - 6} more" if len(foreign) > 6 else "")
            raise OutputError(self.path, f"holds files that are not a flexfmu batch's: {shown}; choose another "
                                         "--out (a batch folder holds only members/, plots/ and batch.*)")

    def member(self, member_id: str) -> Path:
        return self.path / "members" / member_id

    def close(self) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


# ---------------------------------------------------------------------------------------------
# checks that need the FMUs (before any member runs)

def _variables(path: Path) -> dict:
    md = read_description(str(path), need_co_simulation=False)
    return {v.name: v.causality for v in md.modelVariables}


def build_and_check(spec: BatchSpec, fmu_dir: Path) -> dict:
    """Build the base scenario's FMUs (once, before the members) and check every
    varied FMU parameter name and metric variable against them; the FMU paths by
    instance.  ConfigError naming the batch file and key."""
    sc = spec.scenario
    try:
        paths = scenario_fmus(sc, fmu_dir)              # a controller: for the spacecraft it measures
    except ConfigError as e:                            # the base scenario's FMUs, so named in the batch's report
        raise ConfigError([Problem(f"scenario ({p.key})", p.message, p.file) for p in e.problems]) from None
    problems = []
    variables = {name: _variables(p) for name, p in paths.items()}
    for block, names in spec.blocks():
        for n in names:
            inst, _, var = n.partition(".")
            if inst not in variables or var.startswith("overrides.") or var == "overrides":
                continue                       # experiment.*, record.*, description overrides
            why = start_value_problem(inst, paths[inst].name, var, variables[inst])
            if why:
                problems.append(Problem(f"parameters.{block}.{_q(n)}", why, spec.file))
    for m in spec.metrics:
        inst, _, var = m.variable.partition(".")
        if not sc.record and inst in variables and variables[inst].get(var) != "output":
            problems.append(Problem(f"metrics.{m.name}.variable", f"{m.variable!r} is not an output of "
                                    f"{inst} ({paths[inst].name}), so it is not recorded", spec.file))
    if problems:
        raise ConfigError(problems)
    return paths


# ---------------------------------------------------------------------------------------------
# the run

def run_batch(spec: BatchSpec, out, *, workers: Optional[int] = None, dask: Optional[str] = None,
              force: bool = False, fmus="fmus", plots: bool = True, progress=None,
              command: Optional[str] = None) -> BatchResult:
    """Run ``spec`` into the folder ``out``; ``workers`` local processes (default: the
    cores available) or, with ``dask`` ("local" or a scheduler address), on Dask;
    ``force`` reruns complete members; ``progress`` a stream for the progress (None:
    stderr; False: none).  Bad input raises ConfigError before any member runs."""
    _require_table_libraries()
    if dask:
        try:
            importlib.import_module("distributed")        # checked before any work
        except ImportError:
            raise RuntimeError("--dask needs dask.distributed: pip install 'flexfmu[dask]'") from None
    workers = check_workers(workers)
    wall0 = time.perf_counter()
    started = _now()
    members = spec.members()
    folder = BatchFolder(Path(out))
    try:
        fmu_dir = Path(fmus).resolve()
        summary = dict(_summary_head(spec, members, command, started), path=str(folder.path))
        base_paths = build_and_check(spec, fmu_dir)
        records, todo = {}, []
        mkey = spec.metrics_key()
        for m in members:
            mdir = folder.member(m.id)
            rec = None if force else read_record(mdir)
            if is_complete(mdir, rec, m.id):
                records[m.index] = refresh_metrics(mdir, dict(rec, index=m.index), spec.metrics, mkey)
            else:
                todo.append(m)
        skipped = len(records)
        show = None if progress is False else BatchProgress(len(members), skipped, stream=progress)
        tasks, variants = [], {}
        for m in todo:
            mdir = folder.member(m.id)
            try:
                sc = with_overrides(spec.scenario, m.overrides, typed=True)
                paths = _member_fmus(sc, spec.scenario, base_paths, fmu_dir, variants)
            except ConfigError as e:           # this member's input: recorded, the others go on
                records[m.index] = record_invalid(m, problems_text(e), mdir, spec.metrics, mkey, spec.name)
                if show is not None:
                    show.update(records[m.index])
                continue
            tasks.append(MemberTask(m, sc, str(mdir.resolve()), str(fmu_dir), spec.metrics, mkey, spec.name,
                                    tuple((k, str(p)) for k, p in paths.items())))
        executor, interrupted = "none (every member complete)", False
        write_json(folder.path / "batch.json", dict(summary, status="running"))      # the members start
        try:
            if tasks:
                executor, interrupted = _execute(tasks, records, workers, dask, show)
        except BaseException as e:             # noqa: BLE001 - said in batch.json, then raised on
            write_json(folder.path / "batch.json", dict(summary, status=f"error: {type(e).__name__}: {e}",
                                                        ended=_now()))
            raise
        if show is not None:
            show.finish()
        if interrupted:                        # a member that ended as the batch stopped: its record is on disk
            for m in members:
                if m.index not in records:
                    rec = read_record(folder.member(m.id))
                    if is_complete(folder.member(m.id), rec, m.id):
                        records[m.index] = dict(rec, index=m.index)
        df = build_table(spec, members, records)
        wall = time.perf_counter() - wall0
        summary = _summary_tail(summary, spec, df, records, skipped, executor, wall, interrupted)
        summary["files"] = _write_outputs(spec, df, folder.path, summary, plots)
        write_json(folder.path / "batch.json", summary)
        failed = sum(1 for r in records.values() if r.get("verdict") in FAILED)
        return BatchResult(df, summary, failed, interrupted, folder.path)
    finally:
        folder.close()


def _member_fmus(sc, base, base_paths: dict, fmu_dir: Path, built: dict) -> dict:
    """The FMU file of each instance of a member: the base scenario's, or a variant
    (the member's description overrides) built once, in this process, before any
    member starts.  Members never build or check FMUs themselves, so a batch runs on
    one set of FMU files even while flexfmu's sources change.  ConfigError for a
    member whose overrides the spacecraft refuses."""
    paths = {}
    for i, f in enumerate(sc.fmus):
        b = base.fmus[i] if i < len(base.fmus) else None
        same_craft = f.fmu != "controller" or controlled_spacecraft(base, i) == controlled_spacecraft(sc, i)
        if b is not None and (b.fmu, b.overrides) == (f.fmu, f.overrides) and same_craft and f.name in base_paths:
            paths[f.name] = base_paths[f.name]
            continue
        key = (f.fmu, repr(sorted((k, repr(v)) for k, v in f.overrides.items())),
               repr(controlled_spacecraft(sc, i)) if f.fmu == "controller" else "")     # its spacecraft's variant
        if key not in built:
            try:
                built[key] = resolve_entry(sc, i, fmu_dir)
            except ConfigError as e:
                built[key] = e
        if isinstance(built[key], ConfigError):
            raise ConfigError([Problem(f"fmus[{i}] ({f.name})" + (f".{p.key}" if p.key else ""), p.message, p.file)
                               for p in built[key].problems])
        paths[f.name] = built[key]
    return paths


def _pool(workers: Optional[int], dask: Optional[str], n_tasks: int):
    n = workers or default_workers()
    if dask:
        return DaskPool(dask, min(n, n_tasks) if dask == "local" else n, run_member)
    return LocalPool(min(n, n_tasks), run_member_reusing_extractions)


class _DeferredSigint:
    """In the main thread, the first Ctrl-C sets ``requested`` (checked between waits, so
    a record being received is never torn); the second raises KeyboardInterrupt."""

    def __init__(self):
        self.requested = False
        self._previous = None

    def __enter__(self):
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        return False


def _execute(tasks: list, records: dict, workers, dask, show) -> tuple[str, bool]:
    """Run ``tasks``, filling ``records``; (executor description, interrupted)."""
    pool = _pool(workers, dask, len(tasks))
    interrupted = False

    def take(recs):
        for rec in recs:
            records[rec["index"]] = rec
            if show is not None:
                show.update(rec)

    try:
        with _DeferredSigint() as sigint:
            try:
                pool.submit(tasks)
                while pool.outstanding() and not sigint.requested:
                    take(pool.wait(0.5))
                    if show is not None:
                        show.tick()
            except KeyboardInterrupt:          # outside the main thread: no deferral
                sigint.requested = True
            if sigint.requested:
                interrupted = True
                _say(show, "flexfmu batch: interrupted: stopping the running members (Ctrl-C again to stop now)")
                pool.interrupt()
                deadline = time.monotonic() + INTERRUPT_GRACE_S
                while pool.outstanding() and time.monotonic() < deadline:
                    take(pool.wait(0.5))
    except KeyboardInterrupt:                  # the second Ctrl-C: stop now
        pass
    finally:
        if pool.outstanding():                 # members that did not stop in time, or a second Ctrl-C
            pool.kill()
        else:
            pool.close()
    return pool.description, interrupted


def _say(show, text: str) -> None:
    if show is not None:
        show.message(text)
    else:
        print(text, file=sys.stderr)


# ---------------------------------------------------------------------------------------------
# summary and files

def _summary_head(spec: BatchSpec, members, command: Optional[str], started: str) -> dict:
    return {
        "name": spec.name, "description": spec.description, "file": spec.file, "scenario": spec.scenario.file,
        "command": command if command is not None else shlex.join(sys.argv), "started": started,
        "kind": spec.kind, "set": [[n, v] for n, v in spec.set], "parameters": spec.raw_parameters,
        "metrics": {m.name: m.as_dict() for m in spec.metrics}, "members": len(members),
        "flexfmu": _version(),
    }


def _version() -> str:
    try:
        from importlib.metadata import version  # lazy: ~15 ms to import, for the summary's one version field

        return version("flexfmu")
    except Exception:  # noqa: BLE001 - not installed as a distribution
        return "unknown"


def _summary_tail(summary: dict, spec, df, records: dict, skipped: int, executor: str, wall: float,
                  interrupted: bool) -> dict:
    rows = df.to_dict("records")
    counts = Counter(r["verdict"] for r in rows)
    failed = [{"index": int(r["index"]), "id": r["id"], "parameters": {n: r[n] for n in spec.parameter_names},
               "verdict": r["verdict"], "message": r["message"]} for r in rows if r["verdict"] in FAILED]
    done_now = sum(1 for r in rows if r["verdict"] != "pending") - skipped
    walls = [rec["wall_time_s"] for i, rec in records.items() if rec.get("wall_time_s")]
    return dict(summary, status="interrupted" if interrupted else "finished", ended=_now(),
                verdicts={v: int(counts[v]) for v in VERDICTS if counts[v]}, failed=failed,
                run=done_now, skipped_complete=skipped, executor=executor, wall_time_s=round(wall, 3),
                members_per_minute=round(60.0 * done_now / wall, 2) if wall > 0 and done_now > 0 else None,
                member_wall_time_s={"mean": round(sum(walls) / len(walls), 4) if walls else None,
                                    "max": round(max(walls), 4) if walls else None},
                parameters_as_text=df.attrs.get("parameters_as_text", []))


def _write_outputs(spec, df, path: Path, summary: dict, plots: bool) -> list[str]:
    files = write_table(df, path, summary)
    summary["plots"] = []
    if plots:
        try:
            summary["plots"] = write_plots(spec, df, path / "plots")
        except Exception as e:  # noqa: BLE001 - plots never cost the table
            summary["plot_error"] = f"{type(e).__name__}: {e}"
    return files + ["batch.json"]
