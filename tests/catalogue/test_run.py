"""Catalogue (issue 9): `flexfmu run` on bad parameters and its outcomes, and bad master settings.

Scenario files are small (tmp_path), the FMUs the session's (tests/conftest.py fmu_dir),
the runs a few seconds of simulated time.  Each case asserts the outcome class: a
ConfigError naming file, key and variable before any step; or a defined verdict with
its message, the recorded rows at their true times; or a ValueError naming the setting.

Closed forms used: at pitch_rate0 = 0.05 rad/s the SFU's pitch grows by 0.05 rad/s
(nearly: 0.04999 at 1 s, 0.09997 at 2 s); its pedals deploy linearly, 3 -> 9.7 m in
600 s, so B1.length(t) = 3 + 6.7 t / 600 m.
"""
import csv
import json
import math
import os
import signal
import threading

import numpy as np
import pytest

from flexfmu.config import ConfigError
from flexfmu.cosim import Adaptive, Connection, GaussSeidel, Port, PythonUnit, StopCondition, Variable
from flexfmu.cosim.run import run_scenario
from flexfmu.cosim.scenario import load_scenario

BASE = """\
name = "cat-run"
[experiment]
stop_time = 4.0
step = 1.0
#EXPERIMENT
[[fmus]]
name = "orbit"
fmu = "orbit"
#ORBIT
[fmus.parameters]
period = 5400.0
#ORBITPAR
[[fmus]]
name = "sc"
fmu = "sfu"
#SC
[fmus.parameters]
#SCPAR
[[connections]]
from = "orbit.theta_dot"
to = "sc.theta_dot"
[[connections]]
from = "orbit.mu_over_R3"
to = "sc.mu_over_R3"
[record]
variables = ["sc.pitch", "sc.B1.length"]
#RECORD
[[stop]]
variable = "sc.pitch"
limit = 1.5707963
#STOP
"""


def _file(tmp_path, edits=()):
    text = BASE
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    p = tmp_path / "run.toml"
    p.write_text(text)
    return p


def _rows(path):
    """(header, float rows) of a results.csv; every row complete."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    assert all(len(r) == len(head) for r in body)
    return head, np.array([[float(x) for x in r] for r in body]).reshape(len(body), len(head))


def _length(t):
    return 3.0 + 6.7 * t / 600.0


# ------------------------------------------------------------------ parameters, names: refused before any step

PAR = "#SCPAR"
# (id, edits, key, message fragment)
INPUT_CASES = [
    ("real-given-boolean", [(PAR, "pitch0 = true")], "fmus[1] (sc).parameters.pitch0",
     "sc.pitch0 is a Real parameter: give a number, got True (a Boolean)"),
    ("real-given-string", [(PAR, 'pitch0 = "0.1"')], "fmus[1] (sc).parameters.pitch0",
     "sc.pitch0 is a Real parameter: give a number, got '0.1' (a str)"),
    ("real-given-nan", [(PAR, "pitch0 = nan")], "fmus[1] (sc).parameters.pitch0", "give a number (finite), got nan"),
    ("real-given-inf-orbit", [("#ORBITPAR", "eccentricity = inf")], "fmus[0] (orbit).parameters.eccentricity",
     "orbit.eccentricity is a Real parameter: give a number (finite), got inf"),
    ("orbit-period-string", [("period = 5400.0", 'period = "5400"')], "fmus[0] (orbit).parameters.period",
     "orbit.period is a Real parameter: give a number, got '5400'"),
    ("boolean-given-integer", [(PAR, "B1.deploy_enabled = 1")], "fmus[1] (sc).parameters.B1.deploy_enabled",
     "sc.B1.deploy_enabled is a Boolean parameter: give true or false, got 1 (a int)"),
    ("boolean-given-string", [(PAR, '"B1.deploy_enabled" = "false"')], "parameters.B1.deploy_enabled",
     "give true or false, got 'false' (a str)"),
    ("unknown-variable-suggests", [(PAR, "pitch00 = 0.1")], "fmus[1] (sc).parameters.pitch00",
     "has no variable 'pitch00'; did you mean pitch0"),
    ("unquoted-dotted-unknown-named-whole", [(PAR, "B1.deploy_durationx = 5.0")],
     "parameters.B1.deploy_durationx", "has no variable 'B1.deploy_durationx'; did you mean B1.deploy_duration"),
    ("output-given-a-value", [(PAR, "pitch = 0.1")], "fmus[1] (sc).parameters.pitch",
     "'pitch' is an output; only parameters and inputs take start values"),
    ("record-unknown-variable", [('["sc.pitch", "sc.B1.length"]', '["sc.pitchh"]')], "record.variables",
     "no variable 'sc.pitchh'; did you mean pitch"),
    ("stop-unknown-variable", [('variable = "sc.pitch"\nlimit', 'variable = "sc.pitchx"\nlimit')],
     "stop[0].variable", "no variable 'sc.pitchx'"),
    ("connection-to-unknown-input", [('to = "sc.theta_dot"', 'to = "sc.theta_dotx"')], "connections",
     "sc has no variable 'theta_dotx'"),
    ("connection-output-to-output", [('to = "sc.theta_dot"', 'to = "sc.pitch"')], "connections",
     "sc.pitch is a output, not an input"),
]


@pytest.mark.parametrize("edits, key, fragment", [c[1:] for c in INPUT_CASES], ids=[c[0] for c in INPUT_CASES])
def test_bad_parameters_and_names_are_refused_before_any_step(fmu_dir, tmp_path, edits, key, fragment):
    p = _file(tmp_path, edits)
    with pytest.raises(ConfigError) as ei:
        run_scenario(load_scenario(p), tmp_path / "out", fmu_dir=fmu_dir, plots=False)
    msg = str(ei.value)
    assert str(p) in msg and key in msg and fragment in msg, msg
    assert not (tmp_path / "out" / "results.csv").exists()


# ------------------------------------------------------------------ outcomes

def _run(fmu_dir, tmp_path, edits=(), stop=None, **kw):
    res = run_scenario(load_scenario(_file(tmp_path, edits)), tmp_path / "out", fmu_dir=fmu_dir, stop_time=stop,
                       plots=kw.pop("plots", False), **kw)
    head, data = _rows(res.path)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["verdict"] == res.verdict and summary["message"] == res.message
    return res, head, data, summary


TUMBLE = (PAR, "pitch_rate0 = 0.05")


def test_tumble_by_the_scenario_limit_first(fmu_dir, tmp_path):
    res, head, d, _ = _run(fmu_dir, tmp_path, [TUMBLE, ("limit = 1.5707963", "limit = 0.05")])
    assert res.verdict == "tumbled" and res.message.startswith("tumbled at t = 2 s: |sc.pitch| = 0.09")
    assert d[-1, 0] == 2.0 and abs(d[-1, 1]) > 0.05 and np.all(np.abs(d[:-1, 1]) <= 0.05)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_tumble_by_the_fmus_own_limit_first(fmu_dir, tmp_path, algorithm):
    """tumble_limit = 0.1 rad below the scenario's 1.5707963: the FMU discards the step
    to t = 3 s (pitch 0.15); the verdict is tumbled (not failed), the last row is t = 3."""
    res, head, d, s = _run(fmu_dir, tmp_path, [(PAR, "pitch_rate0 = 0.05\ntumble_limit = 0.1"),
                                               ("#EXPERIMENT", f'algorithm = "{algorithm}"')])
    assert res.verdict == "tumbled"
    assert res.message.startswith("tumbled at t = 3 s: sc: |pitch| = 0.14") and "tumble_limit = 0.1 rad" in res.message
    assert list(d[:, 0]) == [0.0, 1.0, 2.0, 3.0] and abs(d[-1, 1]) > 0.1 and abs(d[-2, 1]) <= 0.1
    assert d[-1, 2] == pytest.approx(_length(3.0), rel=1e-12)      # the row's state is that of t = 3 s
    assert s["time_reached"] == 3.0


def test_issue_case_b1_pitch_rate_tumbles_with_exit_0(fmu_dir, tmp_path):
    """The issue's case: the shipped limit 1.5707963 just below the FMU's pi/2; B1 with
    pitch_rate0 = 0.05 passes both in the step to t = 32 s: "tumbled", exit 0, and the last
    row is labelled 32 s and holds the state at 32 s."""
    from flexfmu.cli import main

    text = open("scenarios/B1-sfu-deploy-in-plane.toml").read().replace(
        'fmu = "sfu"\n', 'fmu = "sfu"\n[fmus.parameters]\npitch_rate0 = 0.05\n')
    p = tmp_path / "b1.toml"
    p.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(p), "--fmus", str(fmu_dir), "--out", str(out), "--stop-time", "40", "--no-plots"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["verdict"] == "tumbled" and s["message"].startswith("tumbled at t = 32 s")
    head, d = _rows(out / "results.csv")
    i, j = head.index("sc.pitch"), head.index("sc.B1.length")
    assert d[-1, 0] == 32.0 and abs(d[-1, i]) > math.pi / 2 and abs(d[-2, i]) < 1.5707963
    assert d[-1, j] == pytest.approx(_length(32.0), rel=1e-12)


def test_adaptive_tumble_is_found_within_a_base_step(fmu_dir, tmp_path):
    edits = [(PAR, "pitch_rate0 = 0.05\ntumble_limit = 0.1"), ("step = 1.0", "step = 0.25"),
             ("#EXPERIMENT", "[experiment.adaptive]\nrtol = 1e-6\natol = 1e-12"), ("#RECORD", "interval = 1.0")]
    res, head, d, s = _run(fmu_dir, tmp_path, edits)
    assert res.verdict == "tumbled" and "tumble_limit = 0.1 rad" in res.message
    # pitch ~ 0.05 t passes 0.1 rad just after 2 s: the tumbled row is the first base step after it
    assert list(d[:, 0]) == [0.0, 1.0, 2.0, 2.25] and abs(d[-1, 1]) > 0.1 and abs(d[-2, 1]) <= 0.1
    assert s["steps"]["rejected"] >= 1


def test_a_stop_condition_with_verdict_stopped(fmu_dir, tmp_path):
    edits = [('variable = "sc.pitch"\nlimit = 1.5707963', 'variable = "sc.B1.length"\nlimit = 3.01'),
             ("#STOP", 'verdict = "stopped"')]
    res, head, d, _ = _run(fmu_dir, tmp_path, edits)
    # B1.length = 3 + 6.7 t / 600 passes 3.01 m at 0.9 s: stopped at the first step after
    assert res.verdict == "stopped" and res.message == "stopped at t = 1 s: |sc.B1.length| = 3.01117 > 3.01"
    assert d[-1, 0] == 1.0


def test_stop_time_between_steps_ends_with_a_shorter_last_step(fmu_dir, tmp_path):
    res, head, d, s = _run(fmu_dir, tmp_path, stop=2.5)
    assert res.verdict == "completed"
    assert list(d[:, 0]) == [0.0, 1.0, 2.0, 2.5] and d[-1, 2] == pytest.approx(_length(2.5), rel=1e-12)
    assert s["time_reached"] == 2.5 and s["steps"]["accepted"] == 3
    assert any("the last communication step is 0.5 s" in w for w in s["warnings"])


def test_adaptive_stepping_records_at_the_record_interval(fmu_dir, tmp_path):
    """Eccentric orbit (the coupling signals vary), step 0.25 s, rows every 1 s: the
    steps land on every record time (cut short when needed), rows at exactly 0, 1, ..., 4 s."""
    edits = [("step = 1.0", "step = 0.25"), ("#ORBITPAR", "eccentricity = 0.01"),
             ("#EXPERIMENT", "[experiment.adaptive]\nrtol = 1e-3\natol = 1e-12"), ("#RECORD", "interval = 1.0")]
    res, head, d, s = _run(fmu_dir, tmp_path, edits)
    assert res.verdict == "completed"
    assert list(d[:, 0]) == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert s["steps"]["accepted"] < 16                     # adaptive: fewer than the 16 base steps
    assert d[:, 2] == pytest.approx(_length(d[:, 0]), rel=1e-12)


def test_multirate_last_step_cut_at_the_stop_time(fmu_dir, tmp_path):
    res, head, d, s = _run(fmu_dir, tmp_path, [("#ORBIT", "rate = 3")])
    assert res.verdict == "completed" and s["steps"]["per_unit"] == {"orbit": 2, "sc": 4}
    assert d[-1, 0] == 4.0


def test_unquoted_dotted_parameter_is_understood(fmu_dir, tmp_path):
    """B1.deploy_duration = 3 (TOML: table B1, key deploy_duration) reaches the FMU as
    "B1.deploy_duration": the pedal is fully out (deploy_to 9.7 m) at 4 s."""
    res, head, d, _ = _run(fmu_dir, tmp_path, [(PAR, "B1.deploy_duration = 3.0")])
    assert res.verdict == "completed"
    assert d[-1, 2] == pytest.approx(9.7, rel=1e-12) and d[1, 2] > _length(1.0)


def test_fmu_refusing_a_parameter_gives_failed_with_its_message(fmu_dir, tmp_path):
    res, head, d, s = _run(fmu_dir, tmp_path, [(PAR, "rtol = 2.0")])
    # "rtol = 2" (the native FMU prints C's %g) or "rtol = 2.0" (the pythonfmu FMU)
    assert res.verdict == "failed" and "rtol = 2" in res.message and "must be in (0, 1)" in res.message
    assert head == ["time", "sc.pitch", "sc.B1.length"] and d.shape[0] == 0 and s["time_reached"] is None


def test_ctrl_c_during_fmu_steps_is_a_clean_interrupt(fmu_dir, tmp_path):
    """SIGINT from another thread lands wherever the main thread is (most likely inside the
    FMU's doStep): the run ends "interrupted at t = ..." and keeps every row."""
    fired = []

    def progress(frac):
        if frac >= 0.1 and not fired:
            fired.append(threading.Timer(0.005, os.kill, (os.getpid(), signal.SIGINT)))
            fired[0].start()

    # the pythonfmu FMUs, and 590 s (inside the deployment, where _length holds): a native run of
    # 200 s ends in ~20 ms, before the signal lands on a loaded machine
    res, head, d, s = _run(fmu_dir, tmp_path, stop=590.0, progress=progress, fmu_kind="python")
    fired[0].join()
    assert res.verdict == "interrupted" and res.message.startswith("interrupted at t = ")
    t_stop = float(res.message.split("t = ")[1].split(" s")[0])
    assert 59.0 <= t_stop < 590.0 and d[-1, 0] == t_stop
    assert list(d[:, 0]) == list(np.arange(0.0, t_stop + 0.5, 1.0))
    assert d[:, 2] == pytest.approx(_length(d[:, 0]), rel=1e-12)


def test_results_are_streamed_while_the_run_goes(fmu_dir, tmp_path):
    """Half-way, results.csv on disk is already a valid CSV of the rows so far."""
    import time

    seen = []

    def progress(frac):
        if frac >= 0.5 and not seen:
            time.sleep(0.3)             # past the stream's flush interval: the next row flushes
            seen.append(None)
        elif seen and len(seen) == 1:
            seen.append(_rows(tmp_path / "out" / "results.csv"))

    res, head, d, _ = _run(fmu_dir, tmp_path, stop=8.0, progress=progress)
    mid_head, mid = seen[1]
    assert mid_head == head and list(mid[:, 0]) == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert np.array_equal(mid, d[:6])


def test_a_crash_mid_run_keeps_the_rows_so_far(fmu_dir, tmp_path, monkeypatch):
    from flexfmu.cosim.participants import FMUUnit

    original = FMUUnit.do_step

    def crashing(self, t, h):
        if t >= 3.0:
            raise MemoryError("simulated crash")
        return original(self, t, h)

    monkeypatch.setattr(FMUUnit, "do_step", crashing)
    with pytest.raises(MemoryError):
        run_scenario(load_scenario(_file(tmp_path)), tmp_path / "out", fmu_dir=fmu_dir, stop_time=10.0, plots=False)
    head, d = _rows(tmp_path / "out" / "results.csv")
    assert list(d[:, 0]) == [0.0, 1.0, 2.0, 3.0]


def test_no_plots_over_an_earlier_run_leaves_no_stale_png(fmu_dir, tmp_path):
    sc = load_scenario(_file(tmp_path))
    out = tmp_path / "out"
    run_scenario(sc, out, fmu_dir=fmu_dir, stop_time=2.0, plots=True)
    assert (out / "libration.png").stat().st_size > 1000
    manifest = json.loads((out / ".flexfmu-run.json").read_text())
    assert {"results.csv", "summary.json", "libration.png"} <= set(manifest["files"])
    with pytest.raises(ConfigError) as ei:                     # another run's files: refused ...
        run_scenario(sc, out, fmu_dir=fmu_dir, stop_time=2.0, plots=False)
    assert "already holds files" in str(ei.value)
    res = run_scenario(sc, out, fmu_dir=fmu_dir, stop_time=3.0, plots=False, overwrite=True)   # ... or replaced
    assert res.verdict == "completed" and not list(out.glob("*.png"))
    assert _rows(out / "results.csv")[1][-1, 0] == 3.0


# ------------------------------------------------------------------ master settings (Python API)

class _Gain(PythonUnit):
    def __init__(self, name):
        super().__init__(name, [Variable("u", 0, "input"), Variable("y", 1, "output"),
                                Variable("label", 2, "parameter", type="String")])

    def advance(self, t, h):
        self.values["y"] = 0.5 * self.values["u"] + 1.0


def _master(**kw):
    units = {"a": _Gain("a"), "b": _Gain("b")}
    args = dict(base_step=0.1, stop_time=1.0)
    args.update(kw)
    return GaussSeidel(units, [Connection.parse("a.y", "b.u")], **args)


# (id, factory, fragment of the ValueError)
SETTING_CASES = [
    ("adaptive-rtol-negative", lambda: Adaptive(rtol=-1.0), "rtol must be a number in [0, 1)"),
    ("adaptive-atol-nan", lambda: Adaptive(atol=math.nan), "atol must be a finite number >= 0"),
    ("adaptive-min-above-max", lambda: Adaptive(min_ticks=4, max_ticks=2), "min_ticks = 4 is larger than max_ticks"),
    ("adaptive-max-not-power-of-two", lambda: Adaptive(max_ticks=3), "max_ticks must be a power of two"),
    ("adaptive-order-zero", lambda: Adaptive(order=0), "order must be an integer in 1..4"),
    ("stop-limit-negative", lambda: StopCondition(Port.parse("a.y"), -1.0), "limit must be a finite number > 0"),
    ("stop-limit-boolean", lambda: StopCondition(Port.parse("a.y"), True), "limit must be a finite number > 0"),
    ("stop-verdict-unknown", lambda: StopCondition(Port.parse("a.y"), 1.0, "boom"), "verdict must be one of"),
    ("base-step-nan", lambda: _master(base_step=math.nan), "base_step must be a finite number [s], got nan"),
    ("stop-time-inf", lambda: _master(stop_time=math.inf), "stop_time must be a finite number [s], got inf"),
    ("stop-time-zero", lambda: _master(stop_time=0.0), "stop_time 0.0 s must be later than start_time 0.0 s"),
    ("step-longer-than-run", lambda: _master(base_step=2.0), "base_step 2.0 s is longer than the run (1.0 s)"),
    ("too-many-ticks", lambda: _master(base_step=1e-3, stop_time=1e6),
     "base steps (1000000.0 s / 0.001 s); at most 1e+08"),
    ("rate-zero", lambda: _master(rates={"b": 0}), "rates['b'] must be an integer >= 1, got 0"),
    ("rate-boolean", lambda: _master(rates={"b": True}), "rates['b'] must be an integer >= 1, got True"),
    ("extrapolation-3", lambda: _master(extrapolation=3), "extrapolation order must be 0, 1 or 2, got 3"),
    ("record-every-zero", lambda: _master(record_every=0), "record_every must be an integer number of ticks >= 1"),
    ("record-a-string", lambda: _master(record=["a.label"]), "record: a.label is a String; only numbers"),
]


@pytest.mark.parametrize("factory, fragment", [c[1:] for c in SETTING_CASES], ids=[c[0] for c in SETTING_CASES])
def test_absurd_master_settings_are_refused_with_the_bound(factory, fragment):
    with pytest.raises(ValueError) as ei:
        factory()
    assert fragment in str(ei.value), str(ei.value)
