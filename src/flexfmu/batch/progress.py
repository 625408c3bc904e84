"""Progress of a batch over its members, on stderr.

On a terminal: a bar redrawn at most ten times a second, with the members done,
the failures and the time to go.  Otherwise (a log, a pipe): one line per
finished member, at most one a second (a failed member always gets its line,
and so does the last; a line every 30 s while none finishes), each with the
same figures.  The time to go is the
members still to run times the mean wall time per member finished in this
session (members skipped on resume do not count)."""
from __future__ import annotations

import sys
import time
from collections import Counter

from .member import FAILED


def _duration(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class BatchProgress:
    def __init__(self, total: int, skipped: int = 0, stream=None, clock=time.monotonic, min_gap: float = 1.0,
                 heartbeat: float = 30.0):
        self.stream = stream if stream is not None else sys.stderr
        self.total, self.skipped = total, skipped
        self.clock = clock
        self.start = self.last = clock()
        self.min_gap, self.heartbeat = min_gap, heartbeat
        self.done = 0                      # run in this session
        self.verdicts: Counter = Counter()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.open_bar = False

    def text(self) -> str:
        finished = self.skipped + self.done
        spent = self.clock() - self.start
        left = self.total - finished
        eta = f", ~{_duration(spent / self.done * left)} to go" if self.done and left else ""
        counts = ", ".join(f"{v} {n}" for v, n in sorted(self.verdicts.items()))
        skipped = f", {self.skipped} already complete" if self.skipped else ""
        return f"{finished}/{self.total} members ({counts or 'none run yet'}{skipped}), {_duration(spent)} elapsed{eta}"

    def update(self, rec: dict) -> None:
        self.done += 1
        self.verdicts[rec.get("verdict", "?")] += 1
        now = self.clock()
        last = self.skipped + self.done >= self.total
        if self.tty:
            if now - self.last >= 0.1 or last:
                self.last = now
                frac = (self.skipped + self.done) / self.total if self.total else 1.0
                bar = int(30 * frac)
                self.stream.write(f"\r[{'#' * bar}{'.' * (30 - bar)}] {self.text()}\x1b[K")
                self.open_bar = True
                self.stream.flush()
            return
        if now - self.last >= self.min_gap or last or rec.get("verdict") in FAILED:
            self.last = now
            self.stream.write(f"flexfmu batch: {self.text()}\n")
            self.stream.flush()

    def tick(self) -> None:
        """Called while members run: the bar's clock is redrawn every second; in a log, a
        line when nothing finished for ``heartbeat`` seconds (a long member)."""
        now = self.clock()
        if self.tty and now - self.last >= 1.0:
            self.last = now
            frac = (self.skipped + self.done) / self.total if self.total else 1.0
            bar = int(30 * frac)
            self.stream.write(f"\r[{'#' * bar}{'.' * (30 - bar)}] {self.text()}\x1b[K")
            self.open_bar = True
            self.stream.flush()
        elif not self.tty and now - self.last >= self.heartbeat:
            self.last = now
            self.stream.write(f"flexfmu batch: {self.text()}\n")
            self.stream.flush()

    def message(self, text: str) -> None:
        self.finish()
        self.stream.write(text + "\n")
        self.stream.flush()

    def finish(self) -> None:
        if self.open_bar:
            self.stream.write("\n")
            self.stream.flush()
            self.open_bar = False
