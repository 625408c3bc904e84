"""Progress on stderr, one implementation for ``simulate``, ``run`` and ``batch``.

On a terminal: a tqdm bar (redrawn at most ten times a second; a message printed
during the run goes above it).  Otherwise (a log, a pipe): one line now and then,
each complete in itself (percent, simulated time, time spent and to go), so that a
log read later or a CI job shows that the run advances:

* a run (:class:`Progress`, called with the fraction done): a line at each 10 % mark
  but at most one a second, one at least every 5 s, and one at the end (100 %);
* a batch (:class:`flexfmu.batch.progress.BatchProgress`, told of each finished member): a line per member,
  at most one a second (a failed member and the last always get theirs), and one every
  30 s while none finishes.

The time to go is the rate since the first call (time spent building or loading FMUs
before it does not count) applied to what is left (a run), or the mean
wall time per member finished in this session times the members left (a batch)."""
from __future__ import annotations

import math
import os
import sys
import time


def duration(s: float) -> str:
    """``m:ss`` or ``h:mm:ss`` of ``s`` seconds."""
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class _Reporter:
    """What both kinds share: the stream, the clock, the bar on a terminal, messages."""

    def __init__(self, stream, clock):
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.start = self.last = clock()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.bar = None

    def _make_bar(self, **kw):
        from tqdm import tqdm  # lazy: tqdm takes ~70 ms to import and only a terminal draws a bar

        # mininterval/miniters: redraw at most 10 times a second whatever the call rate
        cols, rows = self._size()
        return tqdm(file=self.stream, mininterval=0.1, miniters=1, ncols=cols, nrows=rows, leave=True,
                    disable=False, **kw)

    def _size(self) -> tuple[int, int]:
        """The terminal's (columns, lines); (100, 24) where it reports none: tqdm draws no bar on a
        pty of size 0 (a bar beyond the last line is hidden)."""
        try:
            size = os.get_terminal_size(self.stream.fileno())
            cols, rows = size.columns, size.lines
        except (AttributeError, OSError, ValueError):
            cols, rows = 0, 0
        return (cols if cols >= 40 else 100), (rows if rows > 0 else 24)

    def _line(self, text: str) -> None:
        self.stream.write(text + "\n")
        self.stream.flush()

    def message(self, text: str) -> None:
        """A line on the stream: above the bar on a terminal, in order otherwise."""
        if self.bar is not None:
            self.bar.write(text, file=self.stream)
        else:
            self._line(text)

    def finish(self) -> None:
        """Close the bar (its last state stays on the terminal); idempotent."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    @property
    def open_bar(self) -> bool:
        return self.bar is not None


#: environment variable: the least seconds between two progress lines in a log (default 1 s; 0: a
#: line at every 10 % mark; 60: a quiet CI log)
GAP_VARIABLE = "FLEXFMU_PROGRESS_GAP"


def log_gap(default: float = 1.0) -> float:
    """The least seconds between two lines in a log: FLEXFMU_PROGRESS_GAP, else ``default``.
    ValueError naming the variable for a value that is not a number >= 0."""
    text = os.environ.get(GAP_VARIABLE)
    if text is None or not text.strip():
        return default
    try:
        gap = float(text)
    except ValueError:
        gap = -1.0
    if not (gap >= 0 and math.isfinite(gap)):
        raise ValueError(f"environment variable {GAP_VARIABLE}={text!r}: expected a number of seconds >= 0")
    return gap


class Progress(_Reporter):
    """Progress of a run, called with the fraction done (0..1); ``stop_time`` [s] the
    simulated time at 1 (None: percent only).  ``min_gap`` [s] defaults to
    FLEXFMU_PROGRESS_GAP (else 1 s); the heartbeat ``every_seconds`` is never below it."""

    def __init__(self, stop_time: float | None = None, stream=None, *, every_fraction: float = 0.1,
                 every_seconds: float = 5.0, min_gap: float | None = None, clock=time.monotonic):
        super().__init__(stream, clock)
        self.stop_time = stop_time
        min_gap = log_gap() if min_gap is None else min_gap
        self.every_fraction, self.every_seconds, self.min_gap = every_fraction, max(every_seconds, min_gap), min_gap
        self.first = None                          # (clock, fraction) at the first call
        self.next_mark = every_fraction
        self.closed = False

    def __call__(self, frac: float) -> None:
        frac = min(max(float(frac), 0.0), 1.0)
        if self.first is None:                    # the rate is measured from here: the time spent before
            self.first = (self.clock(), frac)      # (building, loading FMUs) does not count in the time to go
        if self.tty:
            self._draw(frac)
            return
        now = self.clock()
        gap = now - self.last
        due = (frac >= self.next_mark - 1e-12 and gap >= self.min_gap) or gap >= self.every_seconds
        if due or (frac >= 1 and not self.closed):          # the end always gets its line
            self.closed = frac >= 1
            self.last = now
            self.next_mark = (math.floor(frac / self.every_fraction + 1e-9) + 1) * self.every_fraction
            self._line(self.text(frac, now))

    def text(self, frac: float, now: float) -> str:
        """``flexfmu:  40 % (t = 400 s of 1000 s), 8.0 s elapsed, ~12 s to go``."""
        where = f" (t = {frac * self.stop_time:.6g} s of {self.stop_time:g} s)" if self.stop_time else ""
        spent = now - self.start
        t0, f0 = self.first if self.first is not None else (self.start, 0.0)
        eta = f", ~{(now - t0) * (1 - frac) / (frac - f0):.0f} s to go" if f0 < frac < 1 else ""
        return f"flexfmu: {100 * frac:3.0f} %{where}, {spent:.1f} s elapsed{eta}"

    def _draw(self, frac: float) -> None:
        if self.closed:
            return
        if self.bar is None:
            total = float(self.stop_time) if self.stop_time else 100.0
            unit = "s" if self.stop_time else "%"
            self.bar = self._make_bar(total=total, unit=unit, desc="flexfmu",
                                      bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.6g}/{total:.6g} " + unit
                                                 + " [{elapsed}<{remaining}]")
        value = frac * self.bar.total
        self.bar.update(value - self.bar.n)
        if frac >= 1:
            self.finish()
            self.closed = True
