"""Catalogue (issue 9): ``flexfmu simulate`` and the CLI, as a new user drives them.

Outcome classes:
- "refused": exit 2 before any work (no output folder is created), the message
  on stderr names the argument or the folder and says why;
- "legal": exit 0, the samples and the summary (simulate.json) asserted;
- "failed" / "interrupted": exit 1 / 130, the partial results a valid CSV and
  the summary's verdict, message and warnings say what happened;
- no traceback anywhere.
"""
from __future__ import annotations

import csv
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from io import StringIO

import numpy as np
import pytest

from flexfmu.cli import main
from flexfmu.progress import Progress

STIFF = "B2.EI_z=67752600000000"          # pmc's B2 (a radiator) 1e9 times stiffer: 3.18 kHz
SFU10 = ["simulate", "sfu", "--stop-time", "10", "--no-plots"]      # the plots: tests/plots


def _csv(path):
    """(header, data) of a results.csv, asserting it is a valid table: whole rows of floats,
    times increasing."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head = rows[0]
    assert head[0] == "time" and all(len(r) == len(head) for r in rows)
    data = np.array([[float(v) for v in r] for r in rows[1:]]).reshape(-1, len(head))
    assert np.all(np.diff(data[:, 0]) > 0)
    return head, data


def _summary(d):
    return json.loads((d / "simulate.json").read_text())


# --------------------------------------------------------------------------- refused before any work
# (id, arguments after "simulate", fragments of the message)
REFUSED = [
    ("stop-time-zero", ["sfu", "--stop-time", "0"], ["--stop-time must be a finite number of seconds > 0", "0.0"]),
    ("stop-time-negative", ["sfu", "--stop-time", "-5"], ["--stop-time", "> 0", "-5.0"]),
    ("stop-time-inf", ["sfu", "--stop-time", "inf"], ["--stop-time", "finite", "inf"]),
    ("stop-time-nan", ["sfu", "--stop-time", "nan"], ["--stop-time", "finite", "nan"]),
    ("stop-time-overflows-to-inf", ["sfu", "--stop-time", "1e400"], ["--stop-time", "finite", "inf"]),
    ("stop-time-absurdly-long", ["sfu", "--stop-time", "1e12"], ["--stop-time = 1e+12 s is outside", "1e+09"]),
    ("stop-time-absurdly-short", ["sfu", "--stop-time", "1e-9"], ["--stop-time = 1e-09 s is outside", "1e-06"]),
    ("interval-zero", [*SFU10[1:], "--interval", "0"], ["--interval must be a finite number of seconds > 0"]),
    ("interval-negative", [*SFU10[1:], "--interval", "-1"], ["--interval", "> 0", "-1.0"]),
    ("interval-nan", [*SFU10[1:], "--interval", "nan"], ["--interval", "finite", "nan"]),
    ("interval-inf", [*SFU10[1:], "--interval", "inf"], ["--interval", "finite", "inf"]),
    ("interval-longer-than-the-run", [*SFU10[1:], "--interval", "20"],
     ["--interval = 20 s is longer than --stop-time = 10 s"]),
    ("interval-gives-too-many-samples", [*SFU10[1:], "--interval", "1e-7"],
     ["--interval = 1e-07 s gives 1e+08 samples", "10,000,000"]),
    ("rtol-zero", [*SFU10[1:], "--rtol", "0"], ["--rtol must be a number in (0, 1)", "0.0"]),
    ("rtol-negative", [*SFU10[1:], "--rtol", "-1"], ["--rtol must be a number in (0, 1)", "-1.0"]),
    ("rtol-nan", [*SFU10[1:], "--rtol", "nan"], ["--rtol must be a number in (0, 1)", "nan"]),
    ("rtol-one-or-more", [*SFU10[1:], "--rtol", "2"], ["--rtol must be a number in (0, 1)", "2.0"]),
    ("atol-negative", [*SFU10[1:], "--atol", "-1e-9"], ["--atol must be a finite number >= 0"]),
    ("atol-inf", [*SFU10[1:], "--atol", "inf"], ["--atol must be a finite number >= 0", "inf"]),
    ("stop-time-negative-exponent", ["sfu", "--stop-time", "-1e3"], ["--stop-time", "> 0", "-1000.0"]),
    ("stop-time-minus-inf", ["sfu", "--stop-time", "-inf"], ["--stop-time", "finite", "-inf"]),
    ("unknown-method", [*SFU10[1:], "--method", "Euler"],
     ["--method 'Euler' is not one of", "DOP853", "Radau", "LSODA"]),
    ("unknown-spacecraft", ["nosuch", "--stop-time", "10"], ["nosuch", "sfu", "pmc"]),
    ("set-without-value", [*SFU10[1:], "--set", "pitch"], ["--set 'pitch': expected NAME=VALUE"]),
    ("engine-c-with-radau", [*SFU10[1:], "--method", "Radau", "--engine", "c"],
     ["engine 'c' integrates with DOP853 only", "Radau"]),
]


@pytest.mark.parametrize("args, words", [c[1:] for c in REFUSED], ids=[c[0] for c in REFUSED])
def test_refused_before_any_work(args, words, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["simulate", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexfmu: ") and "Traceback" not in err
    for w in words:
        assert w in err
    assert not out.exists()                      # refused before the folder was even created


@pytest.mark.parametrize("args, words", [
    (["sfu", "--stop-time", "ten"], ["--stop-time", "invalid float value: 'ten'"]),
    (["sfu"], ["the following arguments are required: --stop-time"]),
], ids=["stop-time-not-a-number", "stop-time-missing"])
def test_argument_syntax_exits_2_with_usage(args, words, capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", *args])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "usage: flexfmu simulate" in err
    for w in words:
        assert w in err


# --------------------------------------------------------------------------- time handling (legal)
@pytest.mark.parametrize("stop, interval, times", [
    ("10", "3", [0.0, 3.0, 6.0, 9.0, 10.0]),                # a shorter last interval keeps t = 10
    ("10", "10", [0.0, 10.0]),
    ("1", "0.1", [k * 0.1 for k in range(10)] + [1.0]),    # 10 x 0.1 = 1 within round-off: one last row, at 1
], ids=["interval-3-stop-10", "interval-equals-stop", "round-off-multiple"])
def test_sample_times_end_at_the_stop_time(stop, interval, times, tmp_path):
    assert main(["simulate", "sfu", "--stop-time", stop, "--interval", interval, "--out", str(tmp_path)]) == 0
    _, data = _csv(tmp_path / "results.csv")
    assert data[:, 0].tolist() == times                     # exact: no rounding of the grid
    s = _summary(tmp_path)
    assert s["samples"] == s["samples_planned"] == len(times) and s["last_sample_time"] == float(stop)


def test_the_short_last_interval_holds_the_state_at_the_stop_time(tmp_path):
    """--interval 3 and --interval 5 take the same solver steps: their rows at t = 10 agree."""
    a, b = tmp_path / "a", tmp_path / "b"
    assert main([*SFU10, "--interval", "3", "--out", str(a)]) == 0
    assert main([*SFU10, "--interval", "5", "--out", str(b)]) == 0
    head, da = _csv(a / "results.csv")
    _, db = _csv(b / "results.csv")
    assert da[-1, 0] == db[-1, 0] == 10.0
    i = head.index("pitch")
    assert abs(da[-1, i]) > 1e-6                           # the deployment has moved it
    assert da[-1, i] == pytest.approx(db[-1, i], rel=1e-12)
    assert da[-1, head.index("B1.length")] == pytest.approx(3.0 + 6.7 * 10 / 600, rel=1e-12)


def test_a_completed_run_says_what_it_wrote_where(tmp_path, capsys):
    plots = ["libration.png", "tips.png", "modes.png", "report.html"]
    assert main([*SFU10[:-1], "--interval", "5", "--out", str(tmp_path)]) == 0      # with the plots
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith(f"wrote {tmp_path / 'results.csv'} (3 samples to t = 10 s")
    assert f", simulate.json, {', '.join(plots)} in {tmp_path}: completed;" in last
    s = _summary(tmp_path)
    assert (s["verdict"], s["status"], s["message"], s["warnings"]) == ("completed", 0, "completed", [])
    assert s["files"] == ["results.csv", "simulate.json"] + plots and s["t_reached"] == 10.0
    assert json.loads((tmp_path / ".flexfmu-run.json").read_text())["outcome"] == "finished"


def test_a_clamped_rtol_is_a_reported_warning(tmp_path, capsys):
    assert main([*SFU10, "--interval", "5", "--rtol", "1e-20", "--out", str(tmp_path)]) == 0
    io = capsys.readouterr()
    s = _summary(tmp_path)
    assert s["message"] == "completed with 1 warning"
    assert s["warnings"] == ["rtol = 1e-20 is below the solvers' floor 100 eps; 2.22e-14 was used"]
    assert "flexfmu: warning: rtol = 1e-20 is below" in io.err
    assert "completed with 1 warning (see simulate.json)" in io.out


def test_method_names_are_case_insensitive(tmp_path):
    assert main([*SFU10, "--interval", "5", "--method", "lsoda", "--out", str(tmp_path)]) == 0
    assert _summary(tmp_path)["method"] == "LSODA"


# --------------------------------------------------------------------------- output folders through the CLI
def test_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("keep")
    assert main([*SFU10, "--out", str(f / "x")]) == 2
    err = capsys.readouterr().err
    assert f"output folder {f / 'x'}: {f} exists and is not a folder" in err
    assert f.read_text() == "keep"


def test_linearize_out_under_a_file_is_refused_before_the_work(tmp_path, capsys, monkeypatch):
    import flexfmu.dynamics.linear as lin

    monkeypatch.setattr(lin, "linearize", lambda *a, **k: pytest.fail("linearized before checking --out"))
    f = tmp_path / "afile"
    f.write_text("keep")
    assert main(["linearize", "sfu", "--out", str(f / "x")]) == 2
    assert f"flexfmu: output folder {f / 'x'}: cannot create it" in capsys.readouterr().err


def test_a_second_run_into_the_same_folder_refuses_then_overwrites(tmp_path, capsys):
    """The README quick start: `run A1` then `simulate pmc` into one folder."""
    from flexfmu.outdir import prepare_output

    with prepare_output(tmp_path, kind="run") as out:        # what `flexfmu run` leaves
        for f in ("results.csv", "summary.json", "tips.png"):
            out.record(f).write_text("old")
    assert main([*SFU10, "--interval", "5", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "already holds files (a previous `run` run" in err and "give --overwrite" in err
    assert (tmp_path / "results.csv").read_text() == "old"   # nothing touched
    assert main([*SFU10, "--interval", "5", "--out", str(tmp_path), "--overwrite"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith("."))
    assert names == ["results.csv", "simulate.json"]           # no stale summary.json, no old plot
    assert _csv(tmp_path / "results.csv")[1].shape[0] == 3


def test_overwrite_keeps_files_flexfmu_did_not_write(tmp_path, capsys):
    assert main([*SFU10, "--interval", "5", "--out", str(tmp_path)]) == 0
    (tmp_path / "notes.txt").write_text("mine")
    assert main([*SFU10, "--interval", "2", "--out", str(tmp_path), "--overwrite"]) == 2
    assert "files flexfmu did not write: notes.txt" in capsys.readouterr().err
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert _csv(tmp_path / "results.csv")[1].shape[0] == 3     # the previous results are still there


def test_a_locked_folder_refuses(tmp_path, capsys):
    from flexfmu.outdir import prepare_output

    with prepare_output(tmp_path, kind="run"):
        assert main([*SFU10, "--out", str(tmp_path), "--overwrite"]) == 2
    assert "another flexfmu run is writing into it" in capsys.readouterr().err
    assert not (tmp_path / "results.csv").exists()


# --------------------------------------------------------------------------- failures are data
def test_a_solver_failure_is_reported_with_the_partial_results(tmp_path, capsys, monkeypatch):
    """The equations fail from t = 5 s on: exit 1, verdict failed, the rows before kept."""
    import flexfmu.simulate as sim

    real = sim.derivative

    def failing(model, t, *a, **k):
        if t > 5.0:
            raise np.linalg.LinAlgError("Array must not contain infs or NaNs.")
        return real(model, t, *a, **k)

    monkeypatch.setattr(sim, "derivative", failing)               # the Python driver's equations
    assert main([*SFU10, "--interval", "1", "--engine", "python", "--out", str(tmp_path)]) == 1
    io = capsys.readouterr()
    s = _summary(tmp_path)
    assert s["verdict"] == "failed" and s["status"] == -1
    assert s["message"].startswith("integration failed at t = 5")
    assert "the equations failed" in s["message"] and "LinAlgError at t = 5" in s["message"]
    assert any("planned samples not computed" in w for w in s["warnings"])
    _, data = _csv(tmp_path / "results.csv")
    assert data[:, 0].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert "integration failed at t = 5" in io.out.splitlines()[-1] and "Traceback" not in io.err


def test_a_python_warning_in_the_equations_is_reported(tmp_path, capsys, monkeypatch):
    import warnings

    import flexfmu.simulate as sim

    real = sim.derivative

    def warning(model, t, *a, **k):
        if t > 5.0:
            warnings.warn("overflow encountered in multiply", RuntimeWarning)
        return real(model, t, *a, **k)

    monkeypatch.setattr(sim, "derivative", warning)               # the Python driver's equations
    assert main([*SFU10, "--interval", "5", "--engine", "python", "--out", str(tmp_path)]) == 0
    s = _summary(tmp_path)
    assert s["message"] == "completed with 1 warning"
    assert s["warnings"] == ["RuntimeWarning during the integration: overflow encountered in multiply"]
    assert "completed with 1 warning (see simulate.json)" in capsys.readouterr().out


# --------------------------------------------------------------------------- the Python API
@pytest.fixture(scope="module")
def sfu():
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.structure import build

    sc = load_spacecraft("sfu")
    return build(sc), sc.orbit.to_orbit()


# (id, keywords of simulate, fragment of the ValueError)
API_REFUSED = [
    ("stop-time-nan", {"stop_time": math.nan}, "stop_time must be a finite number of seconds > 0, got nan"),
    ("stop-time-a-string", {"stop_time": "10 s"}, "stop_time must be a number of seconds, got '10 s'"),
    ("interval-negative", {"output_interval": -1.0}, "output_interval must be a finite number of seconds > 0"),
    ("method-unknown", {"method": "euler"}, "method 'euler' is not one of"),
    ("atol-nan", {"atol": math.nan}, "atol must be a finite number >= 0, got nan"),
    ("x0-wrong-length", {"x0": [1.0, 0.0, 0.0, 0.0]}, "x0 must have 11 components"),
]


@pytest.mark.parametrize("kw, words", [c[1:] for c in API_REFUSED], ids=[c[0] for c in API_REFUSED])
def test_simulate_refuses_bad_arguments(sfu, kw, words):
    from flexfmu.simulate import simulate

    kw = {"stop_time": 10.0, **kw}
    with pytest.raises(ValueError) as e:
        simulate(*sfu, kw.pop("stop_time"), **kw)
    assert words in str(e.value)


def test_simulate_takes_an_ode_solver_class_and_streams_to_a_sink(sfu):
    """solve_ivp's convention for ``method``; the chunks handed to the sink are the result."""
    from scipy.integrate import RK45

    from flexfmu.simulate import simulate

    chunks = []
    res = simulate(*sfu, 10.0, output_interval=1.0, method=RK45, sink=lambda t, y: chunks.append((t, y)),
                   flush_every=0.0)
    assert res.status == 0 and len(chunks) > 1
    assert np.concatenate([c[0] for c in chunks]).tolist() == res.t.tolist() == [float(k) for k in range(11)]
    assert np.array_equal(np.vstack([c[1] for c in chunks]), res.y)


# --------------------------------------------------------------------------- stiffness
@pytest.fixture(scope="module")
def stiff_pmc():
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.structure import build

    def make(*extra):
        sc = load_spacecraft("pmc", overrides=dict(kv.split("=", 1) for kv in (STIFF, *extra)))
        return build(sc), sc.orbit.to_orbit()
    return make


@pytest.mark.parametrize("extra, method, words", [
    ((), "DOP853", ["stiff: a mode of B2.z1 (member B2) at 3.18e+03 Hz", "explicit DOP853",
                    "not excited", "--method Radau"]),
    ((), "Radau", None),                                   # implicit, unexcited: nothing to say
    (("B2.tip_z=0.001",), "Radau", ["expensive: a mode of B2.z1 (member B2) at 3.18e+03 Hz is excited",
                                    "amplitude 0.001 m", "every method must resolve it"]),
], ids=["stiff-explicit", "stiff-implicit", "stiff-and-excited"])
def test_stiffness_hint_names_the_member(stiff_pmc, extra, method, words):
    from flexfmu.simulate import stiffness_warning

    model, orbit = stiff_pmc(*extra)
    w = stiffness_warning(model, orbit, 100.0, method, rhs_cost=1e-4)
    if words is None:
        assert w is None
    else:
        for f in words:
            assert f in w


def test_an_ordinary_run_gets_no_stiffness_hint():
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.structure import build
    from flexfmu.simulate import stiffness_warning

    sc = load_spacecraft("sfu")
    assert stiffness_warning(build(sc), sc.orbit.to_orbit(), 2700.0, "DOP853", rhs_cost=1e-4) is None


def test_radau_on_the_stiff_member_produces_every_sample(tmp_path):
    assert main(["simulate", "pmc", "--set", STIFF, "--method", "Radau", "--stop-time", "100",
                 "--interval", "10", "--out", str(tmp_path)]) == 0
    s = _summary(tmp_path)
    assert s["samples"] == 11 and s["verdict"] == "completed" and s["warnings"] == []
    head, data = _csv(tmp_path / "results.csv")
    assert data[-1, 0] == 100.0 and np.all(np.isfinite(data))


# --------------------------------------------------------------------------- Ctrl-C, pipes, progress
def _cli(*args, **kw):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "flexfmu.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, **kw)


def _wait_for(pred, timeout=60.0):
    t0 = time.monotonic()
    while not pred():
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.05)


def _assert_interrupted(p, out, rc_err):
    rc, err = rc_err
    assert rc == 130, err
    assert "Traceback" not in err and "SystemError" not in err
    s = _summary(out)
    assert s["verdict"] == "interrupted" and s["status"] == -2
    assert s["message"] == f"interrupted at t = {s['t_reached']:.6g} s"
    assert f"flexfmu: {s['message']}" in err
    head, data = _csv(out / "results.csv")
    assert data.shape[0] == s["samples"] >= 1 and data[-1, 0] <= s["t_reached"]
    assert any("planned samples not computed" in w for w in s["warnings"])
    return s


def test_ctrl_c_keeps_the_results_and_exits_130(tmp_path):
    out = tmp_path / "o"
    p = _cli("simulate", "sfu", "--stop-time", "100000", "--interval", "10", "--out", str(out))
    csv_path = out / "results.csv"
    _wait_for(lambda: csv_path.exists() and csv_path.read_text().count("\n") >= 3)   # rows are streamed
    p.send_signal(signal.SIGINT)
    o, e = p.communicate(timeout=60)
    s = _assert_interrupted(p, out, (p.returncode, e))
    assert o.strip().splitlines()[-1].startswith(f"wrote {csv_path} (")
    assert s["samples"] >= 2


def test_ctrl_c_after_the_stiffness_warning(tmp_path):
    """The hint comes before the first step; Ctrl-C then ends the run cleanly."""
    out = tmp_path / "o"
    # the Python driver: the compiled core is fast enough that the hint (a run over ~60 s) does not fire
    p = _cli("simulate", "pmc", "--set", STIFF, "--stop-time", "100", "--interval", "10", "--engine", "python",
             "--out", str(out))
    lines = []
    for line in p.stderr:
        lines.append(line)
        if "warning: stiff" in line:
            break
    assert "B2.z1 (member B2)" in lines[-1] and "--method Radau" in lines[-1]
    p.send_signal(signal.SIGINT)
    o, e = p.communicate(timeout=60)
    s = _assert_interrupted(p, out, (p.returncode, "".join(lines) + e))
    assert s["warnings"][0].startswith("stiff: a mode of B2.z1")


def test_a_closed_stdout_is_not_a_traceback():
    p = _cli("describe", "pmc")
    p.stdout.close()                          # the reader is gone before the first write
    err = p.stderr.read()
    assert p.wait(timeout=60) == 141
    assert err == ""


def test_describe_piped_into_head():
    r = subprocess.run(f"{sys.executable} -m flexfmu.cli describe pmc | head -1", shell=True,
                       capture_output=True, text=True, timeout=60)
    assert r.stdout.startswith("pmc: ") and r.stdout.count("\n") == 1
    assert r.stderr == ""


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_progress_off_a_terminal_every_10_percent_but_at_most_once_a_second():
    clock, buf = _Clock(), StringIO()
    prog = Progress(1000.0, buf, clock=clock)
    for i in range(1, 101):                   # 100 calls, 0.2 s apart: 20 s in all
        clock.t = 0.2 * i
        prog(i / 100)
    lines = buf.getvalue().splitlines()
    assert lines[0] == "flexfmu:  10 % (t = 100 s of 1000 s), 2.0 s elapsed, ~18 s to go"
    assert [int(l.split()[1]) for l in lines] == [10, 20, 30, 40, 50, 60, 70, 80, 90, 100]
    assert lines[-1] == "flexfmu: 100 % (t = 1000 s of 1000 s), 20.0 s elapsed"


def test_progress_off_a_terminal_at_least_every_5_seconds():
    clock, buf = _Clock(), StringIO()
    prog = Progress(None, buf, clock=clock)   # `run`: no simulated time known
    for i in range(1, 13):                    # 1 % per 1.5 s: no 10 % mark in 18 s
        clock.t = 1.5 * i
        prog(i / 1000)
    lines = buf.getvalue().splitlines()
    assert [l.split(", ")[1] for l in lines] == ["6.0 s elapsed", "12.0 s elapsed", "18.0 s elapsed"]
    assert lines[0].startswith("flexfmu:   0 %,")


class _Tty(StringIO):
    def isatty(self):
        return True


def test_progress_on_a_terminal_is_a_bar_and_a_warning_starts_a_new_line():
    clock, buf = _Clock(), _Tty()
    prog = Progress(100.0, buf, clock=clock)
    clock.t = 0.05
    prog(0.01)                                # within 0.1 s of the start: not drawn
    clock.t = 0.2
    prog(0.25)
    prog.message("flexfmu: warning: w")
    clock.t = 0.4
    prog(1.0)
    text = buf.getvalue()                     # a tqdm bar: redrawn in place with \r, closed with \n
    assert "\rflexfmu: warning: w\n" in text   # the bar cleared, the warning on a line of its own
    after = text.split("flexfmu: warning: w\n", 1)[1]
    assert " 25%|" in after and "25/100 s" in after          # the bar redrawn below the warning
    assert re.search(r"\rflexfmu: 100%\|#+\| 100/100 s \[[0-9:]+<[0-9:]+\]\n$", text)
