"""Progress of a batch over its members, on stderr: a line per finished member or a bar,
built on the reporter of single runs (:mod:`flexfmu.progress`)."""
from __future__ import annotations

import time
from collections import Counter

from ..progress import _Reporter, duration, log_gap
from .member import FAILED

__all__ = ["BatchProgress"]


class BatchProgress(_Reporter):
    """Progress of a batch of ``total`` members, ``skipped`` of them complete before."""

    def __init__(self, total: int, skipped: int = 0, stream=None, clock=time.monotonic, min_gap: float | None = None,
                 heartbeat: float = 30.0):
        super().__init__(stream, clock)
        self.total, self.skipped = total, skipped
        min_gap = log_gap() if min_gap is None else min_gap
        self.min_gap, self.heartbeat = min_gap, max(heartbeat, min_gap)
        self.done = 0                      # run in this session
        self.verdicts: Counter = Counter()

    def counts(self) -> str:
        counts = ", ".join(f"{v} {n}" for v, n in sorted(self.verdicts.items()))
        skipped = f", {self.skipped} already complete" if self.skipped else ""
        return f"{counts or 'none run yet'}{skipped}"

    def text(self) -> str:
        finished = self.skipped + self.done
        spent = self.clock() - self.start
        left = self.total - finished
        eta = f", ~{duration(spent / self.done * left)} to go" if self.done and left else ""
        return f"{finished}/{self.total} members ({self.counts()}), {duration(spent)} elapsed{eta}"

    def _draw(self) -> None:
        if self.bar is None:
            self.bar = self._make_bar(total=self.total, initial=self.skipped, unit="member", desc="flexfmu batch",
                                      bar_format="{desc}: {percentage:3.0f}%|{bar}| {n}/{total} members "
                                                 "[{elapsed}<{remaining}{postfix}]")
        self.bar.set_postfix_str(self.counts(), refresh=False)
        self.bar.update(self.skipped + self.done - self.bar.n)

    def update(self, rec: dict) -> None:
        """One member finished with record ``rec`` (its ``verdict``)."""
        self.done += 1
        self.verdicts[rec.get("verdict", "?")] += 1
        if self.tty:
            self._draw()
            return
        now = self.clock()
        last = self.skipped + self.done >= self.total
        if now - self.last >= self.min_gap or last or rec.get("verdict") in FAILED:
            self.last = now
            self._line(f"flexfmu batch: {self.text()}")

    def tick(self) -> None:
        """Called while members run: the bar's clock is redrawn; in a log, a line when
        nothing finished for ``heartbeat`` seconds (a long member)."""
        now = self.clock()
        if self.tty:
            if self.bar is None:
                self._draw()
            elif now - self.last >= 1.0:
                self.last = now
                self.bar.refresh()
        elif now - self.last >= self.heartbeat:
            self.last = now
            self._line(f"flexfmu batch: {self.text()}")
