"""Output folders shared by ``flexfmu simulate`` and ``flexfmu run``.

    with prepare_output("out/a1", kind="simulate", overwrite=False) as out:
        csv_path = out.record("results.csv")      # declare, then write
        ...

Before any work the folder is created, checked writable and locked, so a bad
``--out`` costs nothing and two runs never write into one folder at once.
A folder that already holds files is refused unless ``overwrite=True``, which
first deletes the previous run's files: those its manifest lists and the
known result names (and their ``.tmp`` twins, left by an interrupted atomic
write).  Files flexfmu did not write are never deleted: they make
even ``overwrite`` refuse, naming them.

The manifest ``.flexfmu-run.json`` records the kind, the command, the start
and end times, the outcome and the files written; it is rewritten
(atomically) whenever a file is declared, so after a crash it still lists
what the run wrote.  The lock ``.flexfmu.lock`` stays in the folder: removing
it on exit would let two later runs lock two different files.
"""
from __future__ import annotations

import errno
import fcntl
import json
import os
import shlex
import sys
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterator, Optional, Sequence

from .problems import ConfigError, Problem

MANIFEST = ".flexfmu-run.json"
LOCK = ".flexfmu.lock"
KINDS = ("simulate", "run")
# what simulate and run write (also before manifests existed): --overwrite may delete these
KNOWN_RESULTS = frozenset({"results.csv", "simulate.json", "summary.json", "libration.png", "tips.png"})


class OutputError(ConfigError):
    """The output folder cannot be used; the message names the folder and says why."""

    def __init__(self, path: Path | str, message: str):
        self.path = Path(path)
        self.problems = [Problem("--out", message, str(path))]
        ValueError.__init__(self, f"output folder {path}: {message}")


@contextmanager
def replacing(path) -> Iterator[Path]:
    """``with replacing(p) as tmp:`` write the file ``tmp`` (``p`` + ``.tmp``, in the same folder);
    when the block ends it is renamed over ``p`` (``os.replace``: a reader sees the old file or
    the new one, never a part) and on an error removed (``p`` untouched).  The one atomic write
    of the run, batch, SSP and report files."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def lock_exclusively(fd: int, folder: Path, busy: str, failed: str) -> None:
    """An exclusive lock, without waiting, on ``fd`` (the open lock file of ``folder``):
    OutputError ``busy`` when another process holds it, ``failed: <reason>`` on another
    failure; ``fd`` is closed when the lock is not taken."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        os.close(fd)
        if e.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise OutputError(folder, busy) from None
        raise OutputError(folder, f"{failed}: {e.strerror or e}") from None


def _blocking_ancestor(path: Path) -> Optional[Path]:
    """The nearest existing ancestor of ``path`` (or itself) that is not a folder."""
    for p in [path, *path.parents]:
        if p.exists() or p.is_symlink():
            return None if p.is_dir() else p
    return None


def _check_name(name: str) -> str:
    # plain names only: the folder's contents are judged one level deep
    if not name or "/" in name or "\\" in name or name in (".", "..", MANIFEST, LOCK, MANIFEST + ".tmp"):
        raise ValueError(f"output file name {name!r} must be a plain file name inside the folder")
    return name


@dataclass
class OutputFolder:
    """An output folder locked for one run: ``path``, and ``record`` to declare files."""

    path: Path
    kind: str
    command: str
    overwrite: bool
    files: list = field(default_factory=list)
    started: str = ""
    _fd: Optional[int] = None

    # -- entry ---------------------------------------------------------------------------------
    def open(self) -> "OutputFolder":
        self._create()
        self._lock()
        try:
            previous = self._read_manifest()
            self._check_contents(previous)
            self.started = _now()
            self._write_manifest(outcome="running")
        except BaseException:
            self._unlock()
            raise
        return self

    def _create(self) -> None:
        blocker = _blocking_ancestor(self.path)
        if blocker is not None:
            raise OutputError(self.path, f"{blocker} exists and is not a folder")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputError(self.path, f"cannot create it: {e.strerror or e}") from None

    def _lock(self) -> None:
        lock = self.path / LOCK
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as e:
            raise OutputError(self.path, f"not writable ({e.strerror or e} on {lock.name})") from None
        lock_exclusively(fd, self.path, f"another flexfmu run is writing into it (lock {lock} is held); "
                                        "wait for it to finish or choose another --out", f"cannot lock {lock}")
        self._fd = fd

    def _unlock(self) -> None:
        if self._fd is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            finally:
                os.close(self._fd)
                self._fd = None

    def _read_manifest(self) -> Optional[dict]:
        p = self.path / MANIFEST
        if not p.exists():
            return None
        try:
            data = json.loads(p.read_text())
            return data if isinstance(data, dict) and isinstance(data.get("files", []), list) else {}
        except (OSError, ValueError):
            return {}            # unreadable: treat as "no list", the known names still apply

    def _check_contents(self, previous: Optional[dict]) -> None:
        present = sorted(p.name for p in self.path.iterdir() if p.name not in (MANIFEST, LOCK, MANIFEST + ".tmp"))
        if not present:
            return
        listed = {str(f) for f in (previous or {}).get("files", [])}
        who = ""
        if previous:
            who = (f" (a previous `{previous.get('kind', '?')}` run"
                   + (f" started {previous['started']}" if previous.get("started") else "") + ")")
        if not self.overwrite:
            raise OutputError(self.path, f"already holds files{who}: {self._show(present)}; "
                                         "give --overwrite to replace them or choose another --out")
        known = listed | KNOWN_RESULTS
        # a known name's temporary twin (name.tmp) is what an atomic write interrupted leaves
        ours = [n for n in present if (n in known or (n.endswith(".tmp") and n[:-4] in known))
                and (self.path / n).is_file()]
        unknown = [n for n in present if n not in ours]
        if unknown:
            raise OutputError(self.path, f"holds files flexfmu did not write: {self._show(unknown)}; "
                                         "--overwrite deletes only a previous run's files: move these away "
                                         "or choose another --out")
        for n in ours:
            try:
                (self.path / n).unlink()
            except OSError as e:
                raise OutputError(self.path, f"cannot delete the previous run's {n}: {e.strerror or e}") from None

    def _show(self, names: Sequence[str]) -> str:
        """Names for a message, folders marked with a trailing '/'."""
        return _names([n + "/" if (self.path / n).is_dir() else n for n in names])

    def _write_manifest(self, **extra) -> None:
        data = {"kind": self.kind, "command": self.command, "started": self.started, "pid": os.getpid(),
                "files": list(self.files), **extra}
        tmp = self.path / f"{MANIFEST}.tmp"
        try:
            tmp.write_text(json.dumps(data, indent=2) + "\n")
            os.replace(tmp, self.path / MANIFEST)
        except OSError as e:
            raise OutputError(self.path, f"not writable ({e.strerror or e} on {MANIFEST})") from None

    # -- use -----------------------------------------------------------------------------------
    def record(self, name: str) -> Path:
        """Declare that this run writes ``name`` (relative to the folder); returns its path."""
        name = _check_name(name)
        if name not in self.files:
            self.files.append(name)
            self._write_manifest(outcome="running")
        return self.path / name

    def close(self, outcome: str) -> None:
        try:
            self._write_manifest(outcome=outcome, ended=_now())
        finally:
            self._unlock()


def _names(names: Sequence[str], limit: int = 6) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


class prepare_output:
    """Context manager: an :class:`OutputFolder` created, checked writable, locked and
    cleared (``overwrite``) on entry, its manifest closed and its lock released on exit.

    Raises :class:`OutputError` (a :class:`ConfigError`) on entry when the folder cannot
    be created or written, is locked by another run, or holds files (see module doc).
    """

    def __init__(self, out_dir: Path | str, kind: str = "simulate", overwrite: bool = False,
                 command: Optional[str] = None):
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        self._folder = OutputFolder(Path(out_dir), kind,
                                    command if command is not None else shlex.join(sys.argv), bool(overwrite))

    def __enter__(self) -> OutputFolder:
        return self._folder.open()

    def __exit__(self, et, ev, tb) -> bool:
        outcome = "finished" if et is None else ("interrupted" if et is KeyboardInterrupt else f"error: {et.__name__}")
        try:
            self._folder.close(outcome)
        except OutputError:
            if et is None:
                raise               # a folder that became unwritable: say so; else keep the first error
        return False
