"""Catalogue (issue 9): bad scenario files and experiment settings.

Each case edits a small valid scenario and asserts the outcome class: a ConfigError
naming the file and the key with a fragment of the message, or "legal" with the
value understood.  The time cases go through ``run_scenario`` and must be refused
before any work: no output folder, no FMU built.
"""
import math

import pytest

from flexfmu.config import ConfigError
from flexfmu.cosim.run import run_scenario
from flexfmu.cosim.scenario import load_scenario

BASE = """\
name = "cat"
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
[[fmus]]
name = "sc"
fmu = "sfu"
#SC
[[connections]]
from = "orbit.theta_dot"
to = "sc.theta_dot"
[record]
variables = ["sc.pitch"]
#RECORD
[[stop]]
variable = "sc.pitch"
limit = 1.5707963
#STOP
"""


def _scenario(tmp_path, edits=(), extra=""):
    text = BASE
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    p = tmp_path / "cat.toml"
    p.write_text(text + extra)
    return p


def _refused(p, key, fragment):
    with pytest.raises(ConfigError) as ei:
        load_scenario(p)
    msg = str(ei.value)
    assert str(p) in msg and key in msg and fragment in msg, msg
    return ei.value


ADA = "#EXPERIMENT"
# (id, edits, key, message fragment)
FILE_CASES = [
    ("adaptive-rtol-negative", [(ADA, "[experiment.adaptive]\nrtol = -1.0")], "experiment.adaptive.rtol", "[0, 1)"),
    ("adaptive-rtol-one", [(ADA, "[experiment.adaptive]\nrtol = 1.0")], "experiment.adaptive.rtol", "[0, 1)"),
    ("adaptive-atol-negative", [(ADA, "[experiment.adaptive]\natol = -1e-8")], "experiment.adaptive.atol", ">= 0"),
    ("adaptive-both-zero", [(ADA, "[experiment.adaptive]\nrtol = 0.0\natol = 0.0")], "experiment.adaptive.rtol",
     "both 0"),
    ("adaptive-rtol-string", [(ADA, "[experiment.adaptive]\nrtol = \"1e-4\"")], "experiment.adaptive.rtol",
     "must be a number, got string '1e-4'"),
    ("adaptive-rtol-nan", [(ADA, "[experiment.adaptive]\nrtol = nan")], "experiment.adaptive.rtol",
     "must be a finite number"),
    ("adaptive-min-above-max", [(ADA, "[experiment.adaptive]\nmin_ticks = 8\nmax_ticks = 4")],
     "experiment.adaptive.min_ticks", "larger than max_ticks = 4"),
    ("adaptive-max-not-power-of-two", [(ADA, "[experiment.adaptive]\nmax_ticks = 1000")],
     "experiment.adaptive.max_ticks", "power of two"),
    ("adaptive-min-not-power-of-two", [(ADA, "[experiment.adaptive]\nmin_ticks = 3")],
     "experiment.adaptive.min_ticks", "power of two"),
    ("adaptive-min-zero", [(ADA, "[experiment.adaptive]\nmin_ticks = 0")], "experiment.adaptive.min_ticks",
     "integer >= 1"),
    ("adaptive-unknown-key", [(ADA, "[experiment.adaptive]\norder = 2")], "experiment.adaptive.order",
     "unknown key"),
    ("adaptive-with-multirate", [(ADA, "[experiment.adaptive]\nrtol = 1e-4"), ("#SC", "rate = 2")],
     "fmus[1].rate", "multi-rate cannot be combined with [experiment.adaptive]"),
    ("extrapolation-3", [(ADA, "extrapolation = 3")], "experiment.extrapolation", "must be 0, 1 or 2"),
    ("extrapolation-negative", [(ADA, "extrapolation = -1")], "experiment.extrapolation", "must be 0, 1 or 2"),
    ("extrapolation-float", [(ADA, "extrapolation = 1.5")], "experiment.extrapolation", "must be 0, 1 or 2"),
    ("extrapolation-boolean", [(ADA, "extrapolation = true")], "experiment.extrapolation", "must be 0, 1 or 2"),
    ("rate-zero", [("#SC", "rate = 0")], "fmus[1].rate", "integer >= 1"),
    ("rate-fraction", [("#SC", "rate = 2.5")], "fmus[1].rate", "integer >= 1"),
    ("step-zero", [("step = 1.0", "step = 0.0")], "experiment.step", "must be > 0"),
    ("step-nan", [("step = 1.0", "step = nan")], "experiment.step", "must be a finite number"),
    ("step-inf", [("step = 1.0", "step = inf")], "experiment.step", "must be a finite number"),
    ("stop-time-negative", [("stop_time = 4.0", "stop_time = -5.0")], "experiment.stop_time", "must be > 0"),
    ("stop-time-and-orbits", [("stop_time = 4.0", "stop_time = 4.0\nstop_orbits = 0.5")], "experiment",
     "exactly one of stop_time"),
    ("step-longer-than-stop-time", [("step = 1.0", "step = 50.0")], "experiment.step",
     "longer than experiment.stop_time = 4 s"),
    ("record-interval-not-whole-steps", [("#RECORD", "interval = 1.5")], "record.interval",
     "not a whole number of communication steps"),
    ("record-interval-zero", [("#RECORD", "interval = 0.0")], "record.interval", "must be > 0"),
    ("stop-verdict-unknown", [("#STOP", 'verdict = "exploded"')], "stop[0].verdict", "tumbled, stopped"),
    ("stop-limit-zero", [("limit = 1.5707963", "limit = 0.0")], "stop[0].limit", "must be > 0"),
    ("stop-limit-nan", [("limit = 1.5707963", "limit = nan")], "stop[0].limit", "must be a finite number"),
    ("parameter-array", [("period = 5400.0", "period = [5400.0, 1.0]")], "fmus[0].parameters.period",
     "is an array"),
    ("parameter-dotted-twice", [("#SC", '[fmus.parameters]\n"B1.deploy_duration" = 5.0\nB1.deploy_duration = 6.0')],
     "fmus[1].parameters.B1.deploy_duration", "given twice"),
    ("algorithm-unknown", [(ADA, 'algorithm = "newton"')], "experiment.algorithm", "newton"),
]


@pytest.mark.parametrize("edits, key, fragment", [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_bad_scenario_file_is_refused_naming_file_and_key(tmp_path, edits, key, fragment):
    _refused(_scenario(tmp_path, edits), key, fragment)


# legal: (id, edits, check of the loaded scenario)
LEGAL_CASES = [
    ("dotted-parameter-key-unquoted",
     [("#SC", "[fmus.parameters]\nB1.deploy_duration = 5.0\nB1.deploy_enabled = false")],
     lambda s: s.fmus[1].parameters == {"B1.deploy_duration": 5.0, "B1.deploy_enabled": False}),
    ("dotted-override-key-unquoted", [("#SC", "[fmus.overrides]\nB1.deploy.from = 9.7")],
     lambda s: s.fmus[1].overrides == {"B1.deploy.from": 9.7}),
    ("adaptive-pure-absolute-tolerance", [(ADA, "[experiment.adaptive]\nrtol = 0.0\natol = 1e-6\nmax_ticks = 64")],
     lambda s: (s.adaptive.rtol, s.adaptive.atol, s.adaptive.min_ticks, s.adaptive.max_ticks) == (0.0, 1e-6, 1, 64)),
    ("stop-verdict-stopped", [("#STOP", 'verdict = "stopped"')], lambda s: s.stop[0].verdict == "stopped"),
]


@pytest.mark.parametrize("edits, check", [c[1:] for c in LEGAL_CASES], ids=[c[0] for c in LEGAL_CASES])
def test_legal_scenario_file_is_understood(tmp_path, edits, check):
    assert check(load_scenario(_scenario(tmp_path, edits)))


# (id, edits, --stop-time, key, fragment): refused by run_scenario before any work
TIME_CASES = [
    ("stop-time-zero", [], 0.0, "--stop-time", "finite number of seconds > 0, got 0.0"),
    ("stop-time-negative", [], -5.0, "--stop-time", "> 0, got -5.0"),
    ("stop-time-inf", [], math.inf, "--stop-time", "got inf"),
    ("stop-time-nan", [], math.nan, "--stop-time", "got nan"),
    ("stop-time-string", [], "20", "--stop-time", "got '20'"),
    ("step-longer-than-override", [("step = 1.0", "step = 50.0"), ("stop_time = 4.0", "stop_time = 100.0")], 20.0,
     "experiment.step", "= 50 s is longer than the run: stop time 20 s (--stop-time)"),
    ("step-1e9-default-stop", [("step = 1.0", "step = 1e9"), ("stop_time = 4.0", "stop_orbits = 0.5")], None,
     "experiment.step", "longer than the run: stop time 2700 s (experiment.stop_orbits = 0.5 orbits of 5400 s)"),
    ("step-1e9-long-run", [("step = 1.0", "step = 1e9"), ("stop_time = 4.0", "stop_time = 1e10")], None,
     "experiment.step",
     "longer than one orbit (5400 s)"),
    ("too-many-steps", [], 1e12, "experiment.step", "= 1e+12 communication steps; at most 1e+08"),
    ("rate-longer-than-run", [("#SC", "rate = 100")], None, "fmus[1] (sc).rate",
     "its step 100 s is longer than the run (4 s"),
]


@pytest.mark.parametrize("edits, stop, key, fragment", [c[1:] for c in TIME_CASES], ids=[c[0] for c in TIME_CASES])
def test_bad_times_are_refused_before_any_work(tmp_path, edits, stop, key, fragment):
    sc = load_scenario(_scenario(tmp_path, edits))
    out, fmus = tmp_path / "out", tmp_path / "fmus"
    with pytest.raises(ConfigError) as ei:
        run_scenario(sc, out, fmu_dir=fmus, stop_time=stop)
    msg = str(ei.value)
    assert key in msg and fragment in msg, msg
    assert not out.exists() and not fmus.exists()          # nothing prepared, nothing built
