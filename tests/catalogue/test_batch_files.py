"""Catalogue (issue 12): bad batch files, `flexfmu batch` options and `flexfmu run --set`.

Each case asserts the outcome class: a ConfigError naming the batch file (or the scenario
file, for the scenario's own problems) and the key, with a fragment of the message, found
before any member runs; or "legal" with the value understood; or, for a member's own bad
value, the member's verdict and message while the batch goes on.  The batch files are
small (tmp_path); the cases that need FMUs use the session's (tests/conftest.py fmu_dir).
"""
import json

import pytest

from flexfmu.batch.spec import load_batch
from flexfmu.cli import main
from flexfmu.config import ConfigError

SCENARIO = """\
name = "cat-batch"
[experiment]
stop_time = 3.0
step = 1.0
[[fmus]]
name = "orbit"
fmu = "orbit"
[fmus.parameters]
period = 5400.0
[[fmus]]
name = "sc"
fmu = "sfu"
[[connections]]
from = "orbit.theta_dot"
to = "sc.theta_dot"
[[connections]]
from = "orbit.mu_over_R3"
to = "sc.mu_over_R3"
[record]
variables = ["sc.pitch", "sc.B1.tip"]
"""

OK_GRID = '[parameters.grid]\n"sc.pitch0" = [0.0, 0.01]\n'
OK_METRIC = '[metrics]\npeak = { variable = "sc.pitch", stat = "peak" }\n'


def _files(tmp_path, batch: str, scenario: str = SCENARIO):
    (tmp_path / "s.toml").write_text(scenario)
    f = tmp_path / "b.toml"
    f.write_text(batch)
    return f


def _batch(body: str, scenario_line: str = 'scenario = "s.toml"\n') -> str:
    return scenario_line + body


# (id, batch text, key of the problem, fragment of its message)
FILE_CASES = [
    # --- the file and its top level
    ("toml-syntax", _batch("[parameters\n"), "line 2", "TOML syntax error"),
    ("unknown-top-key", _batch("sweep = 1\n" + OK_GRID), "sweep", "unknown key 'sweep'; allowed keys: name, description"),
    ("scenario-missing", OK_GRID, "scenario", "is required: the path of the base scenario"),
    ("scenario-not-a-string", _batch(OK_GRID, "scenario = 5\n"), "scenario", "must be a path (string), got 5"),
    ("scenario-no-file", _batch(OK_GRID, 'scenario = "nope.toml"\n'), "scenario", "no scenario file"),
    ("name-empty", _batch('name = ""\n' + OK_GRID), "name", "must be a non-empty string"),
    ("description-not-a-string", _batch("description = 3\n" + OK_GRID), "description", "must be a string"),
    # --- [set]
    ("set-not-a-table", _batch('set = 5\n' + OK_GRID), "set", "must be a table of NAME = value"),
    ("set-unknown-instance", _batch('[set]\n"scx.pitch0" = 1.0\n' + OK_GRID), "set: override scx.pitch0=1.0",
     "no FMU instance named 'scx' (did you mean 'sc'?)"),
    ("set-misspelt-experiment-key", _batch('[set]\n"experiment.stoptime" = 3.0\n' + OK_GRID),
     "set: override experiment.stoptime=3.0", "did you mean 'experiment.stop_time'"),
    ("set-bad-step", _batch('[set]\n"experiment.step" = -1.0\n' + OK_GRID), "set: experiment.step",
     "must be > 0, got -1.0 (set by override experiment.step=-1.0)"),
    ("set-array-for-a-parameter", _batch('[set]\n"sc.pitch0" = [1.0]\n' + OK_GRID),
     "set: fmus[1].parameters.pitch0", "is an array; give a single boolean, number or string"),
    ("set-bare-instance", _batch('[set]\nsc = 1.0\n' + OK_GRID), "set: override sc=1.0",
     "expected INSTANCE.PARAMETER"),
    # --- blocks
    ("unknown-block", _batch('[parameters.sweep]\n"sc.pitch0" = [0.0]\n'), "parameters.sweep", "unknown block"),
    ("parameters-not-a-table", _batch("parameters = 3\n"), "parameters", "must be a table with grid, zip"),
    ("grid-not-a-list", _batch('[parameters.grid]\n"sc.pitch0" = 0.1\n'), 'parameters.grid."sc.pitch0"',
     "must be a list of values or a range table"),
    ("grid-empty-list", _batch('[parameters.grid]\n"sc.pitch0" = []\n'), 'parameters.grid."sc.pitch0"',
     "is an empty list"),
    ("grid-nested-list", _batch('[parameters.grid]\n"sc.pitch0" = [[0.0, 1.0]]\n'),
     'parameters.grid."sc.pitch0"[0]', "must be a single boolean, number or string"),
    ("grid-nan", _batch('[parameters.grid]\n"sc.pitch0" = [0.0, nan]\n'), 'parameters.grid."sc.pitch0"[1]',
     "must be finite, got nan"),
    ("grid-unknown-instance", _batch('[parameters.grid]\n"ctrl.kp_x" = [1.0]\n'), 'parameters.grid."ctrl.kp_x"',
     "no FMU instance named 'ctrl'"),
    ("grid-unknown-experiment-key", _batch('[parameters.grid]\n"experiment.stop" = [1.0]\n'),
     'parameters.grid."experiment.stop"', "unknown override name 'experiment.stop'"),
    ("range-step-and-num", _batch('[parameters.grid]\n"sc.pitch0" = {start = 0.0, stop = 1.0, step = 0.5, num = 3}\n'),
     'parameters.grid."sc.pitch0"', "give exactly one of step or num"),
    ("range-no-stop", _batch('[parameters.grid]\n"sc.pitch0" = {start = 0.0, num = 3}\n'),
     'parameters.grid."sc.pitch0".stop', "is required in a range"),
    ("range-zero-step", _batch('[parameters.grid]\n"sc.pitch0" = {start = 0.0, stop = 1.0, step = 0.0}\n'),
     'parameters.grid."sc.pitch0".step', "must be a finite non-zero number"),
    ("range-away-from-stop", _batch('[parameters.grid]\n"sc.pitch0" = {start = 1.0, stop = 0.0, step = 0.5}\n'),
     'parameters.grid."sc.pitch0".step', "goes away from stop = 0.0"),
    ("range-num-zero", _batch('[parameters.grid]\n"sc.pitch0" = {start = 0.0, stop = 1.0, num = 0}\n'),
     'parameters.grid."sc.pitch0".num', "must be an integer >= 1, got 0"),
    ("range-unknown-key", _batch('[parameters.grid]\n"sc.pitch0" = {start = 0.0, stop = 1.0, num = 2, count = 3}\n'),
     'parameters.grid."sc.pitch0".count', "unknown key 'count' in a range; allowed keys: start, stop, step, num"),
    ("range-text-start", _batch('[parameters.grid]\n"sc.pitch0" = {start = "a", stop = 1.0, num = 2}\n'),
     'parameters.grid."sc.pitch0".start', "must be a finite number, got 'a'"),
    ("range-too-fine", _batch('[parameters.grid]\n"sc.pitch0" = {start = 0.0, stop = 1.0, step = 1e-9}\n'),
     'parameters.grid."sc.pitch0".step', "at most 100000"),
    ("product-too-large", _batch('[parameters.grid]\n"sc.pitch0" = {start = 0.0, stop = 1.0, num = 400}\n'
                                 '"sc.roll0" = {start = 0.0, stop = 1.0, num = 400}\n'),
     "parameters", "160000 members; at most 100000"),
    ("zip-unequal-lengths", _batch('[parameters.zip]\n"sc.pitch0" = [0.0, 0.1]\n"sc.roll0" = [0.0, 0.1, 0.2]\n'),
     "parameters.zip", 'the lists must have one length (they go side by side), got "sc.pitch0" 2, "sc.roll0" 3'),
    ("zip-group-unequal", _batch('[[parameters.zip]]\n"sc.pitch0" = [0.0]\n[[parameters.zip]]\n'
                                 '"sc.roll0" = [0.0, 0.1]\n"sc.yaw0" = [0.0]\n'), "parameters.zip[1]",
     "must have one length"),
    ("zip-not-a-table", _batch("[parameters]\nzip = [1, 2]\n"), "parameters.zip[0]", "must be a table of NAME"),
    ("name-in-two-blocks", _batch(OK_GRID + '[parameters.zip]\n"sc.pitch0" = [0.0]\n'),
     'parameters.zip."sc.pitch0"', "is also in parameters.grid"),
    ("name-in-set-and-grid", _batch('[set]\n"sc.pitch0" = 0.1\n' + OK_GRID), 'parameters.grid."sc.pitch0"',
     "is also in [set]"),
    # --- random
    ("random-no-seed", _batch('[parameters.random]\ncount = 3\n"sc.pitch0" = {dist = "uniform", low = 0.0, high = 1.0}\n'),
     "parameters.random.seed", "is required: the seed makes the members reproducible"),
    ("random-negative-seed", _batch('[parameters.random]\nseed = -1\ncount = 3\n'
                                    '"sc.pitch0" = {dist = "uniform", low = 0.0, high = 1.0}\n'),
     "parameters.random.seed", "must be an integer >= 0, got -1"),
    ("random-no-count", _batch('[parameters.random]\nseed = 1\n"sc.pitch0" = {dist = "uniform", low = 0.0, high = 1.0}\n'),
     "parameters.random.count", "is required: the number of samples"),
    ("random-count-zero", _batch('[parameters.random]\nseed = 1\ncount = 0\n'
                                 '"sc.pitch0" = {dist = "uniform", low = 0.0, high = 1.0}\n'),
     "parameters.random.count", "must be an integer in 1..100000, got 0"),
    ("random-bad-method", _batch('[parameters.random]\nseed = 1\ncount = 2\nmethod = "sobol"\n'
                                 '"sc.pitch0" = {dist = "uniform", low = 0.0, high = 1.0}\n'),
     "parameters.random.method", "must be one of random, lhs, got 'sobol'"),
    ("random-unknown-dist", _batch('[parameters.random]\nseed = 1\ncount = 2\n"sc.pitch0" = {dist = "gamma"}\n'),
     'parameters.random."sc.pitch0".dist', "must be one of uniform, normal, truncnormal, choice"),
    ("random-missing-std", _batch('[parameters.random]\nseed = 1\ncount = 2\n"sc.pitch0" = {dist = "normal", mean = 0.0}\n'),
     'parameters.random."sc.pitch0".std', "is required for a normal distribution"),
    ("random-zero-std", _batch('[parameters.random]\nseed = 1\ncount = 2\n'
                               '"sc.pitch0" = {dist = "normal", mean = 0.0, std = 0.0}\n'),
     'parameters.random."sc.pitch0".std', "must be > 0, got 0.0"),
    ("random-low-above-high", _batch('[parameters.random]\nseed = 1\ncount = 2\n'
                                     '"sc.pitch0" = {dist = "uniform", low = 1.0, high = 0.0}\n'),
     'parameters.random."sc.pitch0".high', "must be > low = 1.0, got 0.0"),
    ("random-truncnormal-bounds", _batch('[parameters.random]\nseed = 1\ncount = 2\n"sc.pitch0" = '
                                         '{dist = "truncnormal", mean = 0.0, std = 0.1, low = 0.2, high = 0.1}\n'),
     'parameters.random."sc.pitch0".high', "must be > low = 0.2"),
    ("random-unknown-dist-key", _batch('[parameters.random]\nseed = 1\ncount = 2\n'
                                       '"sc.pitch0" = {dist = "uniform", low = 0.0, high = 1.0, mean = 0.5}\n'),
     'parameters.random."sc.pitch0".mean', "unknown key 'mean' for a uniform distribution; allowed keys: dist, low, high"),
    ("random-text-bound", _batch('[parameters.random]\nseed = 1\ncount = 2\n'
                                 '"sc.pitch0" = {dist = "uniform", low = "0", high = 1.0}\n'),
     'parameters.random."sc.pitch0".low', "must be a finite number, got '0'"),
    ("random-empty-choice", _batch('[parameters.random]\nseed = 1\ncount = 2\n"sc.pitch0" = {dist = "choice", values = []}\n'),
     'parameters.random."sc.pitch0".values', "is an empty list"),
    ("random-value-not-a-table", _batch('[parameters.random]\nseed = 1\ncount = 2\n"sc.pitch0" = 0.1\n'),
     'parameters.random."sc.pitch0"', "must be a table {dist = uniform | normal | truncnormal | choice"),
    ("random-no-distribution", _batch('[parameters.random]\nseed = 1\ncount = 2\n'), "parameters.random",
     "has no distributions"),
    ("random-plain-key", _batch('[parameters.random]\nseed = 1\ncount = 2\nfoo = 1\n'
                                '"sc.pitch0" = {dist = "uniform", low = 0.0, high = 1.0}\n'),
     "parameters.random.foo", "unknown key 'foo'; allowed keys: seed, count, method"),
    # --- metrics
    ("metrics-not-a-table", _batch("metrics = 3\n" + OK_GRID), "metrics", "must be a table of NAME"),
    ("metric-not-a-table", _batch(OK_GRID + '[metrics]\npeak = "sc.pitch"\n'), "metrics.peak", "must be a table"),
    ("metric-no-variable", _batch(OK_GRID + '[metrics]\npeak = { stat = "peak" }\n'), "metrics.peak.variable",
     'is required: "instance.variable"'),
    ("metric-variable-without-instance", _batch(OK_GRID + '[metrics]\npeak = { variable = "pitch", stat = "peak" }\n'),
     "metrics.peak.variable", "must be \"instance.variable\", got 'pitch'"),
    ("metric-unknown-stat", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch", stat = "median" }\n'),
     "metrics.m.stat", "must be one of min, max, peak, final, mean, rms, slope, at, first_crossing"),
    ("metric-no-stat", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch" }\n'), "metrics.m.stat", "is required"),
    ("metric-not-recorded", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.roll", stat = "peak" }\n'),
     "metrics.m.variable", "'sc.roll' is not recorded by the scenario; recorded: sc.pitch, sc.B1.tip"),
    ("metric-misspelt", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pich", stat = "peak" }\n'),
     "metrics.m.variable", "(did you mean 'sc.pitch'?)"),
    ("metric-at-without-time", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch", stat = "at" }\n'),
     "metrics.m.time", 'is required for stat = "at"'),
    ("metric-crossing-without-level", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch", stat = '
                                                       '"first_crossing" }\n'),
     "metrics.m.level", 'is required for stat = "first_crossing"'),
    ("metric-time-for-peak", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch", stat = "peak", time = 2.0 }\n'),
     "metrics.m.time", "applies to stat = 'at' only (this metric's stat is 'peak')"),
    ("metric-window-for-at", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch", stat = "at", time = 2.0, '
                                              'from = 1.0 }\n'), "metrics.m", 'stat = "at" takes a time, not a window'),
    ("metric-window-reversed", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch", stat = "max", from = 5.0, '
                                                'to = 2.0 }\n'), "metrics.m.to", "must be > from = 5"),
    ("metric-bad-direction", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch", stat = "first_crossing", '
                                              'level = 0.1, direction = "sideways" }\n'),
     "metrics.m.direction", "must be one of either, up, down"),
    ("metric-abs-not-boolean", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch", stat = "first_crossing", '
                                                'level = 0.1, abs = 1 }\n'), "metrics.m.abs", "must be true or false"),
    ("metric-infinite-limit", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch", stat = "peak", limit = inf }\n'),
     "metrics.m.limit", "must be a finite number, got inf"),
    ("metric-unknown-key", _batch(OK_GRID + '[metrics]\nm = { variable = "sc.pitch", stat = "peak", window = 3 }\n'),
     "metrics.m.window", "unknown key 'window'; allowed keys: variable, stat"),
    ("metric-reserved-name", _batch(OK_GRID + '[metrics]\nverdict = { variable = "sc.pitch", stat = "peak" }\n'),
     "metrics.verdict", "'verdict' is already a column"),
    ("metric-name-not-a-column", _batch(OK_GRID + '[metrics]\n"1st" = { variable = "sc.pitch", stat = "peak" }\n'),
     "metrics.1st", "a metric name is a column name"),
    ("metric-limit-column-taken", _batch(OK_GRID + '[metrics]\na = { variable = "sc.pitch", stat = "peak", limit = 1.0 }\n'
                                                   'a_ok = { variable = "sc.pitch", stat = "max" }\n'),
     "metrics.a.limit", "adds the column a_ok, which is also a metric's name"),
]


@pytest.mark.parametrize("text, key, fragment", [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_bad_batch_file_is_refused_naming_file_and_key(tmp_path, text, key, fragment):
    f = _files(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_batch(f)
    hits = [p for p in e.value.problems if p.key == key]
    assert hits, [str(p) for p in e.value.problems]
    assert any(fragment in p.message for p in hits), [str(p) for p in hits]
    assert all(p.file == str(f) for p in hits)


def test_the_scenario_s_own_problems_name_the_scenario_file(tmp_path):
    f = _files(tmp_path, _batch(OK_GRID), SCENARIO.replace("step = 1.0", "stepp = 1.0"))
    with pytest.raises(ConfigError) as e:
        load_batch(f)
    p = next(p for p in e.value.problems if p.key == "scenario (experiment.stepp)")
    assert "unknown key" in p.message and p.file == str(tmp_path / "s.toml")


def test_every_problem_is_reported_at_once(tmp_path):
    f = _files(tmp_path, _batch('sweep = 1\n[parameters.grid]\n"sc.pitch0" = []\n'
                                '[metrics]\nm = { variable = "sc.roll", stat = "median" }\n'))
    with pytest.raises(ConfigError) as e:
        load_batch(f)
    assert {"sweep", 'parameters.grid."sc.pitch0"', "metrics.m.stat"} <= {p.key for p in e.value.problems}


# (id, batch text, check of the spec)
LEGAL_CASES = [
    ("dotted-names-unquoted", _batch('[parameters.grid]\nsc.pitch0 = [0.0, 0.01]\nsc.B1.deploy_duration = [300.0]\n'),
     lambda s: s.parameter_names == ["sc.pitch0", "sc.B1.deploy_duration"] and s.count() == 2),
    ("range-unquoted-dotted", _batch("[parameters.grid]\nsc.pitch0 = {start = 0.0, stop = 0.02, num = 3}\n"),
     lambda s: [dict(m.parameters)["sc.pitch0"] for m in s.members()] == [0.0, 0.01, 0.02]),
    ("random-unquoted-dotted", _batch('[parameters.random]\nseed = 1\ncount = 3\n'
                                      'sc.pitch0 = {dist = "choice", values = [0.0, 0.5]}\n'),
     lambda s: s.parameter_names == ["sc.pitch0"] and s.count() == 3),
    ("no-parameters-one-member", _batch(OK_METRIC), lambda s: s.count() == 1 and s.members()[0].parameters == ()),
    ("description-override-name", _batch('[parameters.grid]\n"sc.overrides.orientation" = ["in-plane"]\n'),
     lambda s: s.parameter_names == ["sc.overrides.orientation"]),
    ("experiment-varied", _batch('[parameters.grid]\n"experiment.stop_time" = [2.0, 3.0]\n'),
     lambda s: s.count() == 2),
    ("set-replaces-stop", _batch('[set]\n"experiment.stop_orbits" = 0.001\n' + OK_GRID),
     lambda s: s.scenario.stop_orbits == 0.001 and s.scenario.stop_time is None),
    ("text-value-is-not-parsed", _batch('[parameters.grid]\n"sc.pitch0" = ["0.5"]\n'),
     lambda s: s.members()[0].parameters == (("sc.pitch0", "0.5"),)),
]


@pytest.mark.parametrize("text, check", [c[1:] for c in LEGAL_CASES], ids=[c[0] for c in LEGAL_CASES])
def test_legal_batch_file_is_understood(tmp_path, text, check):
    assert check(load_batch(_files(tmp_path, text)))


# ------------------------------------------------------------------------------ with FMUs, through the CLI
def _cli(capsys, *args):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


# (id, batch text, extra arguments, fragment of stderr)
CLI_CASES = [
    ("unknown-fmu-variable", _batch('[parameters.grid]\n"sc.pich0" = [0.0]\n'), [],
     "b.toml: parameters.grid.\"sc.pich0\": sc (sfu.fmu) has no variable 'pich0'; did you mean pitch0"),
    ("output-is-not-a-parameter", _batch('[parameters.grid]\n"sc.pitch" = [0.0]\n'), [],
     "parameters.grid.\"sc.pitch\": 'pitch' is an output; only parameters and inputs take start values"),
    ("workers-zero", _batch(OK_GRID), ["--workers", "0"], "--workers: must be an integer >= 1, got 0"),
    ("out-missing", _batch(OK_GRID), [None], "--out: is required"),
]


@pytest.mark.parametrize("text, extra, fragment", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_bad_batch_is_refused_before_any_member_runs(fmu_dir, tmp_path, capsys, text, extra, fragment):
    f = _files(tmp_path, text)
    out = tmp_path / "out"
    args = ["batch", f, "--fmus", fmu_dir] + ([] if extra == [None] else ["--out", out] + extra)
    rc, _, err = _cli(capsys, *args)
    assert rc == 2 and fragment in err, err
    assert not (out / "batch.parquet").exists() and not list(out.glob("members/*"))


def test_metric_of_an_output_that_is_not_recorded(fmu_dir, tmp_path, capsys):
    scenario = SCENARIO.replace('variables = ["sc.pitch", "sc.B1.tip"]', 'variables = "outputs"')
    f = _files(tmp_path, _batch(OK_GRID + '[metrics]\nm = { variable = "sc.nope", stat = "peak" }\n'), scenario)
    rc, _, err = _cli(capsys, "batch", f, "--out", tmp_path / "out", "--fmus", fmu_dir)
    assert rc == 2 and "metrics.m.variable: 'sc.nope' is not an output of sc (sfu.fmu)" in err


def test_a_folder_of_other_files_is_refused(fmu_dir, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    rc, _, err = _cli(capsys, "batch", _files(tmp_path, _batch(OK_GRID)), "--out", out, "--fmus", fmu_dir)
    assert rc == 2 and "holds files that are not a flexfmu batch's: notes.txt" in err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]           # nothing created in it


def test_a_member_whose_description_override_is_refused_is_invalid(fmu_dir, tmp_path, capsys):
    """A bad value in one member is that member's verdict; the batch still writes its table."""
    f = _files(tmp_path, _batch('[parameters.grid]\n"sc.overrides.orientation" = ["sideways"]\n' + OK_METRIC))
    rc, out, _ = _cli(capsys, "batch", f, "--out", tmp_path / "out", "--fmus", fmu_dir, "--no-plots")
    assert rc == 1 and "invalid" in out
    rows = json.loads((tmp_path / "out" / "batch.json").read_text())["failed"]
    assert rows[0]["verdict"] == "invalid"
    assert ("fmus[1] (sc).overrides: orientation: must be one of ('in-plane', 'out-of-plane'), got 'sideways'"
            in rows[0]["message"])


# ------------------------------------------------------------------------------ flexfmu run --set
B1 = "scenarios/B1-sfu-deploy-in-plane.toml"

# (id, --set arguments, fragment of stderr); exit code 2, before any step
SET_CASES = [
    ("no-equals", ["sc.pitch0"], "--set 'sc.pitch0': expected NAME=VALUE"),
    ("unknown-instance", ["scx.pitch0=1"],
     "override scx.pitch0=1: unknown override name 'scx.pitch0': no FMU instance named 'scx' (did you mean 'sc'?)"),
    ("bare-instance", ["sc=1"], "override sc=1: unknown override name 'sc': expected INSTANCE.PARAMETER"),
    ("unknown-experiment-key", ["experiment.stoptime=3"], "did you mean 'experiment.stop_time'"),
    ("unknown-record-key", ["record.every=3"], "override record.every=3: unknown override name 'record.every'"),
    ("given-twice", ["sc.pitch0=0.1", "sc.pitch0=0.2"], "'sc.pitch0' is given twice (also sc.pitch0=0.1)"),
    ("empty-value", ["sc.pitch0="], "override sc.pitch0=: empty value for 'sc.pitch0'"),
    ("empty-name", ["=1"], "override =1: empty name (expected NAME=VALUE)"),
    ("bad-step", ["experiment.step=0"], "experiment.step: must be > 0, got 0 (set by override experiment.step=0)"),
    ("step-longer-than-run", ["experiment.stop_time=0.5"],
     "(set by override experiment.stop_time=0.5)"),
    ("too-many-steps", ["experiment.stop_orbits=1e6"], "at most 1e+08 (set by override experiment.stop_orbits=1e6)"),
    ("record-interval-off-grid", ["record.interval=0.3"],
     "record.interval: 0.3 s is not a whole number of communication steps (1.0 s) (set by override "
     "record.interval=0.3)"),
    ("array-for-a-parameter", ["sc.pitch0=[1, 2]"], "is an array; give a single boolean, number or string"),
    ("unknown-parameter", ["sc.pich0=0.1"],
     "fmus[1] (sc).parameters.pich0: sc (sfu.fmu) has no variable 'pich0'; did you mean pitch0"),
    ("unknown-parameter-names-the-set", ["sc.pich0=0.1"], "(set by override sc.pich0=0.1)"),
    ("text-for-a-number", ["sc.pitch0=abc"],
     "sc.pitch0 is a Real parameter: give a number, got 'abc' (a str) (set by override sc.pitch0=abc)"),
    ("number-for-a-boolean", ["sc.B1.deploy_enabled=1"], "give true or false, got 1"),
    ("output-for-a-parameter", ["sc.pitch=0.1"], "'pitch' is an output; only parameters and inputs take start values"),
    ("bad-description-override", ["sc.overrides.orientation=sideways"],
     "fmus[1] (sc).overrides: orientation: must be one of ('in-plane', 'out-of-plane'), got 'sideways' "
     "(set by override sc.overrides.orientation=sideways)"),
    ("unknown-description-override", ["sc.overrides.B1.deploy.duraton=5"],
     "did you mean 'B1.deploy.duration'"),
]


@pytest.mark.parametrize("sets, fragment", [c[1:] for c in SET_CASES], ids=[c[0] for c in SET_CASES])
def test_bad_run_set_is_refused_naming_the_override(fmu_dir, tmp_path, capsys, sets, fragment):
    args = ["run", B1, "--fmus", fmu_dir, "--out", tmp_path / "o", "--no-plots"]
    for s in sets:
        args += ["--set", s]
    rc, _, err = _cli(capsys, *args)
    assert rc == 2 and fragment in err, err
    assert not (tmp_path / "o" / "results.csv").exists()


def test_run_set_overrides_parameters_and_the_stop_time(fmu_dir, tmp_path, capsys):
    rc, out, _ = _cli(capsys, "run", B1, "--fmus", fmu_dir, "--out", tmp_path / "o", "--no-plots",
                      "--set", "experiment.stop_time=3", "--set", "sc.pitch0=0.01", "--set", "orbit.period=none")
    assert rc == 0 and "completed" in out
    lines = (tmp_path / "o" / "results.csv").read_text().splitlines()
    head = lines[0].split(",")
    first, last = lines[1].split(","), lines[-1].split(",")
    assert float(first[head.index("sc.pitch")]) == 0.01 and float(last[0]) == 3.0 and len(lines) == 5
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["stop_time"] == 3.0 and s["verdict"] == "completed"
