"""Every example of README.md runs and prints something worth reading.

* Every ```python block runs as written (a fresh interpreter, in a scratch folder that
  links the repository's ``scenarios/``): exit code 0, something printed, and not a
  value that says nothing (a lone 0.0, NaN).  When the README shows the output (a
  plain ``` block right after), each of its lines but ``...`` must be printed, its
  words exactly and its numbers to 1e-3 (round-off of another CPU or BLAS is not a
  difference).
* A ```bash block runs only when the line before its fence is the marker
  ``<!-- readme-test: run -->``: each line that starts with ``flexfmu`` (with its
  ``\\`` continuations, without its ``#`` comment) in order, in one scratch folder; exit
  code 0, and a command that writes files ends with its ``wrote ...`` line.  The other
  shell blocks set up an environment (venv, pip), build every FMU or run whole batches
  and Dask clusters: what they run is tested where it is built (tests/fmi, tests/
  test_batch_*.py, tests/plots), not a second time here.
"""
from __future__ import annotations

import math
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MARKER = "<!-- readme-test: run -->"
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
WRITES = ("simulate", "linearize", "plot", "run", "build", "modes")


def blocks(text: str) -> list[dict]:
    """The fenced blocks of ``text``: language, body, line number, the marker before it."""
    out, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        m = re.match(r"^```(\w*)\s*$", lines[i])
        if m:
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            out.append({"lang": m.group(1), "body": "\n".join(lines[i + 1:j]), "line": i + 1,
                        "marked": i > 0 and lines[i - 1].strip() == MARKER})
            i = j + 1
        else:
            i += 1
    return out


def commands(body: str) -> list[str]:
    """The ``flexfmu`` command lines of a shell block, continuations joined, comments cut."""
    joined, cur = [], ""
    for ln in body.splitlines():
        cur += ln.rstrip()
        if cur.endswith("\\"):
            cur = cur[:-1] + " "
            continue
        joined.append(cur)
        cur = ""
    out = []
    for c in joined:
        c = c.strip()
        if c.startswith("flexfmu "):
            out.append(shlex.split(c, comments=True))
    return out


ALL = blocks(README.read_text(encoding="utf-8"))
PYTHON = [(b, ALL[k + 1]["body"] if k + 1 < len(ALL) and ALL[k + 1]["lang"] == "" else None)
          for k, b in enumerate(ALL) if b["lang"] == "python"]
SHELL = [b for b in ALL if b["lang"] == "bash" and b["marked"]]


@pytest.fixture
def scratch(tmp_path):
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    return tmp_path


def _run(argv, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=600,
                          env=dict(os.environ, PYTHONUNBUFFERED="1"))


def _same(expected: str, actual: str) -> bool:
    """Words equal, numbers within 1e-3 relative (1e-9 absolute)."""
    e, a = expected.split(), actual.split()
    if len(e) != len(a):
        return False
    for x, y in zip(e, a):
        nx, ny = NUMBER.fullmatch(x.strip(":;,()")), NUMBER.fullmatch(y.strip(":;,()"))
        if nx and ny:
            if not math.isclose(float(nx.group()), float(ny.group()), rel_tol=1e-3, abs_tol=1e-9):
                return False
        elif x != y:
            return False
    return True


def test_the_readme_has_the_examples_this_test_runs():
    assert len(PYTHON) >= 2 and len(SHELL) >= 1
    run = [c[1] for b in SHELL for c in commands(b["body"])]
    assert {"describe", "simulate", "linearize", "plot"} <= set(run), run      # the quick start, marked


@pytest.mark.parametrize("block, shown", PYTHON, ids=[f"python-line-{b['line']}" for b, _ in PYTHON])
def test_python_example(block, shown, scratch):
    script = scratch / "example.py"
    script.write_text(block["body"] + "\n")
    r = _run([sys.executable, str(script)], scratch)
    assert r.returncode == 0, r.stderr[-3000:]
    printed = [ln for ln in r.stdout.splitlines() if ln.strip()]
    assert printed, "the example prints nothing"
    values = [float(v) for ln in printed for v in NUMBER.findall(ln)]
    assert any(v != 0 and math.isfinite(v) for v in values), printed          # not a lone 0.0
    assert not any(ln.strip() in ("0.0", "0", "nan", "-0.0") for ln in printed), printed
    if shown is not None:
        for want in (ln for ln in shown.splitlines() if ln.strip() and "..." not in ln):
            assert any(_same(want, got) for got in printed), f"README shows {want!r}; printed:\n{r.stdout}"


@pytest.mark.parametrize("block", SHELL, ids=[f"bash-line-{b['line']}" for b in SHELL])
def test_marked_shell_block(block, scratch):
    for argv in commands(block["body"]):
        r = _run([sys.executable, "-m", "flexfmu.cli"] + argv[1:], scratch)
        assert r.returncode == 0, f"{shlex.join(argv)}: exit {r.returncode}\n{r.stderr[-3000:]}"
        out = [ln for ln in r.stdout.splitlines() if ln.strip()]
        assert out, f"{shlex.join(argv)} printed nothing"
        if argv[1] in WRITES:
            assert out[-1].startswith("wrote "), f"{shlex.join(argv)} ends with {out[-1]!r}"
