"""What the C-host tests of both FMI versions assert about a host run (one copy)."""
from __future__ import annotations

import subprocess


def assert_twenty_clean_runs(args: list[str]) -> None:
    """20 runs of the host with an empty environment: each exits 0 with nothing on
    stderr (every call returned OK, nothing logged), all print the same, and the
    pitch printed after 60 s of a libration started at 0.01 rad is inside (0, 0.02)."""
    outs = set()
    for _ in range(20):
        res = subprocess.run(args, capture_output=True, text=True, env={}, timeout=60)
        assert res.returncode == 0, (res.returncode, res.stderr[-2000:])
        assert res.stderr == ""
        outs.add(res.stdout)
    assert len(outs) == 1
    pitch = float(outs.pop().split()[1])
    assert 0.0 < abs(pitch) < 0.02


def assert_valgrind_clean(args: list[str]) -> None:
    """valgrind memcheck of one host run: no invalid access, no definite leak."""
    cmd = ["valgrind", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite",
           "--show-leak-kinds=definite"] + args
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-4000:]
    assert "ERROR SUMMARY: 0 errors" in res.stderr
    assert "definitely lost: 0 bytes" in res.stderr or "All heap blocks were freed" in res.stderr
