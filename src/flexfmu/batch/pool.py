"""Where members run: a local pool of worker processes (the default) or Dask.

Both have one small interface: ``submit(tasks)``; ``wait(timeout)`` returns the
records of the members that finished (possibly none); ``outstanding()`` counts
members not yet returned; ``interrupt()`` drops the members not yet started and
asks the running ones to stop; ``close()``.

The local pool keeps ``workers`` long-lived processes (FMU code, once loaded,
stays warm across members), each fed one member at a time through a pipe.  A
worker that dies (a segfault in an FMU, the OOM killer) costs only its member,
recorded ``crashed`` with the signal or exit code; a new worker takes its place.
Workers ignore SIGINT while idle and take it like ``flexfmu run`` while they run
a member (the master stops after the current step: verdict ``interrupted``), so a
Ctrl-C at the terminal, which reaches the whole process group, ends every member
cleanly; ``interrupt()`` forwards SIGINT to running workers for a parent
interrupted on its own.
"""
from __future__ import annotations

import importlib
import multiprocessing
import os
import signal
import sys
import threading
import time
import uuid
from collections import deque
from multiprocessing.connection import wait as _wait_any
from typing import Callable, Optional

from .member import (MemberTask, crashed_record, release_extractions, remove_extractions_of, run_member,
                     run_member_reusing_extractions)


# What a member's run imports (the master, fmpy, the FMU slaves' flexfmu code): imported once
# before the workers are forked (or into the forkserver), so that no worker pays ~0.6 s of
# imports for its first member.  A module that cannot be imported is skipped.
WARM_MODULES = ("flexfmu.batch.member", "flexfmu.batch.metrics", "flexfmu.cosim.run", "flexfmu.outdir", "fmpy",
                "fmpy.fmi2", "pythonfmu", "scipy.integrate", "flexfmu.dynamics.structure", "flexfmu.dynamics.eom",
                "flexfmu.dynamics.outputs", "flexfmu.fmi.slavebase", "flexfmu.fmi.spacecraft_slave",
                "flexfmu.fmi.orbit_slave", "flexfmu.fmi.controller_slave")


def _preload() -> list[str]:
    done = []
    for m in WARM_MODULES:
        try:
            importlib.import_module(m)
            done.append(m)
        except Exception:  # noqa: BLE001 - an optional part (a slave's dependency) missing: the member says
            pass
    return done


def _start_method() -> str:
    """fork where it is safe (one thread, POSIX): workers start at once and share the
    parent's imports; otherwise forkserver (POSIX) or spawn."""
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1 and sys.platform != "darwin":
        return "fork"
    return "forkserver" if "forkserver" in methods else "spawn"


def _serve(conn, fn) -> None:
    """A worker's loop: a task in, its record out, until None or the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        _loop(conn, fn)
    finally:
        release_extractions()


def _loop(conn, fn) -> None:
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError, KeyboardInterrupt):
            return
        if task is None:
            return
        try:
            signal.signal(signal.SIGINT, signal.default_int_handler)
            try:
                rec = fn(task)
            finally:
                signal.signal(signal.SIGINT, signal.SIG_IGN)
        except KeyboardInterrupt:      # outside the member's own handling (a Ctrl-C as it ends)
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            rec = crashed_record(task, "interrupted")
            rec["verdict"] = "interrupted"
        except BaseException as e:     # noqa: BLE001 - fn records its own trouble; this is the last net
            rec = crashed_record(task, f"{type(e).__name__}: {e}")
        try:
            conn.send(rec)
        except (OSError, EOFError):
            return


def _death(code: Optional[int]) -> str:
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"the worker process was killed by {name} while running this member"
    return f"the worker process exited (code {code}) while running this member"


class _Worker:
    def __init__(self, ctx, fn):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, fn), daemon=True)
        self.proc.start()
        child.close()
        self.task: Optional[MemberTask] = None

    def give(self, task: MemberTask) -> None:
        self.task = task
        self.conn.send(task)

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (OSError, EOFError):
            pass


class LocalPool:
    """``workers`` processes on this machine (see the module doc)."""

    def __init__(self, workers: int, fn: Callable[[MemberTask], dict]):
        self.workers = workers
        self.description = f"local pool, {workers} worker process{'es' if workers != 1 else ''}"
        method = _start_method()
        self._ctx = multiprocessing.get_context(method)
        warm = _preload()
        if method == "forkserver":
            self._ctx.set_forkserver_preload(warm)       # takes effect when the server starts
        self._fn = fn
        self._pool = [_Worker(self._ctx, fn) for _ in range(workers)]
        self._pending: deque = deque()

    def submit(self, tasks) -> None:
        self._pending.extend(tasks)
        self._dispatch()

    def _dispatch(self) -> None:
        for w in self._pool:
            if w.task is None and self._pending:
                w.give(self._pending.popleft())

    def outstanding(self) -> int:
        return len(self._pending) + sum(w.task is not None for w in self._pool)

    def wait(self, timeout: Optional[float] = None) -> list[dict]:
        busy = [w for w in self._pool if w.task is not None]
        if not busy:
            return []
        ready = set(_wait_any([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout))
        out = []
        for w in busy:
            if w.conn in ready or w.proc.sentinel in ready:
                rec = self._collect(w)
                if rec is not None:
                    out.append(rec)
        self._dispatch()
        return out

    def _collect(self, w: _Worker) -> Optional[dict]:
        try:
            if w.conn.poll():
                rec = w.conn.recv()
                w.task = None
                return rec
        except (EOFError, OSError):
            pass
        if w.proc.is_alive():
            return None
        w.proc.join()
        rec = crashed_record(w.task, _death(w.proc.exitcode))
        remove_extractions_of(w.proc.pid)
        w.conn.close()
        self._pool[self._pool.index(w)] = _Worker(self._ctx, self._fn)
        return rec

    def interrupt(self) -> None:
        self._pending.clear()
        for w in self._pool:
            if w.task is not None and w.proc.is_alive():
                try:
                    os.kill(w.proc.pid, signal.SIGINT)
                except OSError:
                    pass

    def close(self, timeout: float = 5.0) -> None:
        for w in self._pool:
            w.stop()
        deadline = time.monotonic() + timeout
        for w in self._pool:
            w.proc.join(max(0.0, deadline - time.monotonic()))
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join()
            w.conn.close()

    def kill(self) -> None:
        for w in self._pool:
            if w.proc.is_alive():
                w.proc.kill()
        self.close(timeout=1.0)
        for w in self._pool:
            remove_extractions_of(w.proc.pid)


class DaskPool:
    """Members as tasks of a Dask distributed cluster: ``address`` ``"local"`` starts a
    LocalCluster of ``workers`` single-threaded worker processes on this machine (on
    127.0.0.1, no dashboard); otherwise the address of a running scheduler
    (``tcp://host:8786``).  The member folders and the FMU folder must be on a
    filesystem the workers share with this process."""

    def __init__(self, address: str, workers: int, fn: Callable[[MemberTask], dict]):
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError:
            raise RuntimeError("--dask needs dask.distributed: pip install 'flexfmu[dask]' "
                               "(or pip install 'dask[distributed]')") from None
        self._fn = fn
        self._cluster = None
        if address == "local":
            # a crashed member must not be retried on every worker in turn
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                             host="127.0.0.1", dashboard_address=None, silence_logs=40)
            self._client = Client(self._cluster)
            self.workers = workers
            self.description = f"Dask LocalCluster, {workers} worker process{'es' if workers != 1 else ''}"
        else:
            try:
                self._client = Client(address, timeout=30)
            except (OSError, TimeoutError) as e:
                raise RuntimeError(f"--dask {address}: cannot reach the scheduler: {e}") from None
            self.workers = len(self._client.scheduler_info().get("workers", {}))
            self.description = f"Dask scheduler {address}, {self.workers} workers"
        self._futures: dict = {}
        self._token = uuid.uuid4().hex[:8]
        self._fn = _with_release_plugin(self._client, fn)

    def submit(self, tasks) -> None:
        for t in tasks:
            fut = self._client.submit(self._fn, t, key=f"flexfmu-member-{t.member.id}-{self._token}", pure=False)
            self._futures[fut] = t

    def outstanding(self) -> int:
        return len(self._futures)

    #: members wait at most this long [s] for a cluster without any worker before the batch fails
    NO_WORKER_LIMIT = 120.0

    def _check_workers(self) -> None:
        """A cluster whose workers are all gone (or never came up) would leave the batch
        waiting forever: after NO_WORKER_LIMIT s without a worker, fail with a message."""
        n = len(self._client.scheduler_info().get("workers", {}))
        if n:
            self._no_worker_since = None
            return
        since = getattr(self, "_no_worker_since", None)
        now = time.monotonic()
        if since is None:
            self._no_worker_since = now
        elif now - since > self.NO_WORKER_LIMIT:
            raise RuntimeError(f"{self.description}: no worker for {self.NO_WORKER_LIMIT:.0f} s while "
                               f"{len(self._futures)} members wait (the workers died or never started; "
                               "see the scheduler's and workers' logs)")

    def wait(self, timeout: Optional[float] = None) -> list[dict]:
        from distributed import wait

        if not self._futures:
            return []
        try:
            done, _ = wait(list(self._futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            self._check_workers()
            return []
        out = []
        for fut in done:
            task = self._futures.pop(fut)
            if fut.status == "finished":
                out.append(fut.result())
            elif fut.status == "cancelled":
                rec = crashed_record(task, "cancelled")
                rec["verdict"] = "interrupted"
                out.append(rec)
            else:
                e = fut.exception()
                out.append(crashed_record(task, f"{type(e).__name__}: {e}"))
        return out

    def interrupt(self) -> None:
        """Members not started are cancelled; a running one runs to its end (Dask
        cannot stop a running task) unless the LocalCluster is closed under it."""
        waiting = [f for f in self._futures if f.status == "pending"]
        if waiting:
            self._client.cancel(waiting)

    def close(self, timeout: float = 5.0) -> None:
        try:
            self._client.close(timeout=timeout)
        finally:
            if self._cluster is not None:
                self._cluster.close(timeout=timeout)

    def kill(self) -> None:
        self._futures.clear()
        self.close(timeout=2.0)


def _with_release_plugin(client, fn):
    """The member function for Dask: extracting each FMU once per worker thread when a
    worker plugin can remove the extractions at the worker's teardown, else ``fn``."""
    if fn is not run_member:
        return fn
    try:
        from distributed.diagnostics.plugin import WorkerPlugin
    except ImportError:  # pragma: no cover - very old distributed
        return fn

    class ReleaseExtractions(WorkerPlugin):
        name = "flexfmu-release-extractions"

        def teardown(self, worker):
            from flexfmu.batch.member import release_extractions  # lazy: runs in the Dask worker (plugin pickled by value)

            release_extractions()

    try:
        register = getattr(client, "register_plugin", None) or client.register_worker_plugin
        register(ReleaseExtractions())
    except Exception:  # noqa: BLE001 - no plugin: one extraction per member, as a single run
        return fn
    return run_member_reusing_extractions
