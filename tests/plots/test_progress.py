"""flexfmu.progress: the tqdm bar on a terminal (a real pty), the lines in a log, for runs
and batches."""
from __future__ import annotations

import os
import pty
import select
from io import StringIO

import pytest

from flexfmu.batch.progress import BatchProgress
from flexfmu.progress import Progress, log_gap


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _read_all(fd: int) -> str:
    out = b""
    while select.select([fd], [], [], 0.2)[0]:
        try:
            chunk = os.read(fd, 65536)
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    return out.decode("utf-8", "replace")


def test_a_bar_on_a_pty_even_one_that_reports_no_size():
    master, slave = pty.openpty()                 # a fresh pty reports 0 columns, 0 lines
    try:
        with os.fdopen(slave, "w", encoding="utf-8", closefd=True) as term:
            assert term.isatty() and os.get_terminal_size(term.fileno()).columns == 0
            p = Progress(2700.0, term)
            for k in range(11):
                p(k / 10)
            p.finish()
            text = _read_all(master)
    finally:
        os.close(master)
    assert "\rflexfmu: 100%|" + "\u2588" * 10 in text and "| 2700/2700 s [" in text
    assert text.count("\n") == 1 and text.endswith("\n")      # redrawn in place (\r), closed with one newline


def test_batch_lines_in_a_log_count_verdicts_and_time_to_go():
    clock, buf = _Clock(), StringIO()
    b = BatchProgress(4, skipped=1, stream=buf, clock=clock, min_gap=1.0)
    clock.t = 10.0
    b.update({"verdict": "completed"})
    clock.t = 10.5
    b.update({"verdict": "failed"})               # within a second, but a failure: its line
    clock.t = 10.7
    b.update({"verdict": "completed"})            # the last: its line
    lines = buf.getvalue().splitlines()
    assert lines == ["flexfmu batch: 2/4 members (completed 1, 1 already complete), 0:10 elapsed, ~0:20 to go",
                     "flexfmu batch: 3/4 members (completed 1, failed 1, 1 already complete), 0:10 elapsed, "
                     "~0:05 to go",
                     "flexfmu batch: 4/4 members (completed 2, failed 1, 1 already complete), 0:11 elapsed"]


def test_a_batch_bar_on_a_terminal_counts_members():
    class Tty(StringIO):
        def isatty(self):
            return True

    buf = Tty()
    b = BatchProgress(3, stream=buf)
    for v in ("completed", "tumbled", "completed"):
        b.update({"verdict": v})
    b.finish()
    text = buf.getvalue()
    assert "3/3 members" in text and "completed 2, tumbled 1" in text and text.endswith("\n")


def test_the_gap_between_log_lines_from_the_environment(monkeypatch):
    monkeypatch.setenv("FLEXFMU_PROGRESS_GAP", "0")
    clock, buf = _Clock(), StringIO()
    p = Progress(100.0, buf, clock=clock)
    for k in range(1, 101):
        clock.t = 0.01 * k                          # 1 s in all: with the default gap, one line
        p(k / 100)
    assert [int(ln.split()[1]) for ln in buf.getvalue().splitlines()] == list(range(10, 101, 10))
    monkeypatch.setenv("FLEXFMU_PROGRESS_GAP", "60")
    assert log_gap() == 60.0 and Progress(1.0, StringIO()).every_seconds == 60.0
    monkeypatch.setenv("FLEXFMU_PROGRESS_GAP", "soon")
    with pytest.raises(ValueError, match="FLEXFMU_PROGRESS_GAP='soon'"):
        log_gap()


def test_the_time_to_go_leaves_out_the_time_before_the_first_report():
    clock, buf = _Clock(), StringIO()
    p = Progress(100.0, buf, clock=clock, min_gap=0.0)
    clock.t = 30.0                                  # 30 s building FMUs before the run reports
    p(0.0)
    clock.t = 32.0
    p(0.1)                                          # 2 s for 10 %: 18 s to go, not 288 s
    assert buf.getvalue().splitlines()[-1] == "flexfmu:  10 % (t = 10 s of 100 s), 32.0 s elapsed, ~18 s to go"
