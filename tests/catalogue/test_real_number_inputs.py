"""Catalogue (issue 9 / issue 15): numbers that the five old "is a real number" copies
handled differently, now all read by flexfmu.config.schema.is_real.

Two kinds of change, both fixes:
* an integer beyond the float range (tomllib reads integers of any size, ``10**400``) raised
  OverflowError out of the readers and checkers (``float(v)``, ``math.isfinite(v)``): now a
  clear error naming file and key (or argument);
* numpy scalars (``np.float32``, ``np.int64``) given through the Python API were refused by
  the master, the run and the batch with "must be a finite number, got np.float32(1.5)":
  now legal, and a batch member's value is a Python number (the scenario takes no other).
With them, the helpers merged in the same clean-up (issue 15, "duplicates src"): the period a
replot takes from a summary (was: Infinity or true taken as a period), the one atomic file
write (outdir.replacing), the one start-value check of the run, the batch and the SSP export,
and the batch's check of its base scenario's FMUs (cosim.run.scenario_fmus).
Each case asserts the outcome class and a fragment of the message (or the value understood).
"""
import json
import math

import numpy as np
import pytest

from flexfmu.batch.runner import build_and_check
from flexfmu.batch.spec import batch_from_dict, load_batch
from flexfmu.config import ConfigError, builtin_path, load_spacecraft, loads_spacecraft
from flexfmu.cosim import Adaptive, GaussSeidel, Port, PythonUnit, StopCondition, Variable
from flexfmu.cosim.run import (START_VALUE_CAUSALITIES, experiment_time, orbit_period_of, run_scenario,
                              start_value_problem, write_json)
from flexfmu.cosim.scenario import load_scenario
from flexfmu.outdir import replacing
from flexfmu.plots.replot import _period
from flexfmu.ssp.export import SSP_CAUSALITIES

BIG = "1" + "0" * 400            # an integer TOML accepts and no float holds
TOO_BIG = "got an integer of 401 digits"

SCENARIO = """\
name = "cat-real"
[experiment]
stop_time = 4.0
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
variables = ["sc.pitch"]
[[stop]]
variable = "sc.pitch"
limit = 1.5707963
"""


def _scenario(tmp_path, old=None, new=None):
    text = SCENARIO
    if old is not None:
        assert old in text, old
        text = text.replace(old, new, 1)
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def _error(fn) -> str:
    with pytest.raises(ConfigError) as ei:
        fn()
    return str(ei.value)


# ------------------------------------------------------------------ files: an int beyond the float range
# (id, reader, key, fragment); reader(tmp_path) reads the file and returns its path's text in messages
def _scenario_reader(old, new):
    def read(tmp_path):
        p = _scenario(tmp_path, old, new)
        return str(p), lambda: load_scenario(p)
    return read


def _spacecraft_reader(old, new):
    def read(tmp_path):
        text = open(builtin_path("sfu")).read()
        assert old in text, old
        return "sfu-big.toml", lambda: loads_spacecraft(text.replace(old, new, 1), file="sfu-big.toml")
    return read


def _batch_reader(body):
    def read(tmp_path):
        _scenario(tmp_path)
        b = tmp_path / "b.toml"
        b.write_text('scenario = "s.toml"\n' + body)
        return str(b), lambda: load_batch(b)
    return read


FILE_CASES = [
    ("scenario-step", _scenario_reader("step = 1.0", f"step = {BIG}"), "experiment.step",
     f"must be a finite number (|x| < 1.8e308), {TOO_BIG}"),
    ("scenario-stop-time", _scenario_reader("stop_time = 4.0", f"stop_time = {BIG}"), "experiment.stop_time",
     TOO_BIG),
    ("scenario-stop-limit", _scenario_reader("limit = 1.5707963", f"limit = -{BIG}"), "stop[0].limit", TOO_BIG),
    ("spacecraft-number", _spacecraft_reader("mass = 3880.7113402061855", f"mass = {BIG}"), "central.mass",
     TOO_BIG),
    ("spacecraft-vector", _spacecraft_reader("cm = [0.0, 0.0, 0.0]", f"cm = [0.0, {BIG}, 0.0]"), "central.cm",
     "must be an array of 3 finite numbers [x, y, z]"),
    ("batch-range-start", _batch_reader(f'[parameters.grid]\n"sc.pitch0" = {{start = {BIG}, stop = 1.0, num = 2}}\n'),
     'parameters.grid."sc.pitch0".start', "must be a finite number, got 1000"),
    ("batch-range-step", _batch_reader(f'[parameters.grid]\n"sc.pitch0" = {{start = 0, stop = 1, step = {BIG}}}\n'),
     'parameters.grid."sc.pitch0".step', "must be a finite non-zero number"),
    ("batch-list-value", _batch_reader(f'[parameters.grid]\n"sc.pitch0" = [0.0, {BIG}]\n'),
     'parameters.grid."sc.pitch0"[1]', "must be finite, got 1000"),
    ("batch-random-bound", _batch_reader('[parameters.random]\nseed = 1\ncount = 2\n'
                                         f'"sc.pitch0" = {{dist = "uniform", low = 0.0, high = {BIG}}}\n'),
     'parameters.random."sc.pitch0".high', "must be a finite number"),
    # finite bounds whose span overflows a float: math.floor(inf) raised OverflowError
    ("batch-range-span-overflows", _batch_reader('[parameters.grid]\n"sc.pitch0" = '
                                                 '{start = -1e308, stop = 1e308, step = 1.0}\n'),
     'parameters.grid."sc.pitch0".step', "= 1.0 gives inf values; at most 100000"),
]


@pytest.mark.parametrize("reader, key, fragment", [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_an_int_beyond_the_float_range_in_a_file_is_a_clear_error(tmp_path, reader, key, fragment):
    file, read = reader(tmp_path)
    msg = _error(read)
    assert file in msg and key in msg and fragment in msg, msg


def test_an_orbit_period_beyond_the_float_range_is_a_parameter_problem(fmu_dir, tmp_path):
    """orbit_period_of skipped it (was: OverflowError in math.isfinite) and the parameter
    check names it before any step."""
    p = _scenario(tmp_path, "period = 5400.0", f"period = {BIG}")
    sc = load_scenario(p)
    assert orbit_period_of(sc) == pytest.approx(5400.0, rel=1e-6)      # the sfu's own orbit, not the parameter
    msg = _error(lambda: run_scenario(sc, tmp_path / "out", fmu_dir=fmu_dir, plots=False))
    assert str(p) in msg and "fmus[0] (orbit).parameters.period" in msg
    assert "orbit.period is a Real parameter: give a number (finite), got 1000" in msg, msg
    assert not (tmp_path / "out" / "results.csv").exists()


# ------------------------------------------------------------------ the Python API: numpy scalars and huge ints
class Clock(PythonUnit):
    """An output ``t`` [s], the time at the end of the last step."""

    def __init__(self):
        super().__init__("C", [Variable("t", 0, "output", unit="s")])
        self.values["t"] = 0.0

    def advance(self, t, h):
        self.values["t"] = t + h


# (id, build, expected: a callable checking the built object, or (exception, fragment))
API_CASES = [
    ("stop-limit-numpy-float32", lambda: StopCondition(Port("C", "t"), np.float32(1.5)),
     lambda s: s.limit == 1.5),
    ("stop-limit-numpy-int64", lambda: StopCondition(Port("C", "t"), np.int64(2)), lambda s: s.limit == 2),
    ("stop-limit-int-beyond-float", lambda: StopCondition(Port("C", "t"), int(BIG)),
     (ValueError, "stop condition on C.t: limit must be a finite number > 0")),
    ("stop-limit-bool", lambda: StopCondition(Port("C", "t"), True),
     (ValueError, "limit must be a finite number > 0, got True")),
    ("adaptive-rtol-numpy-float32", lambda: Adaptive(rtol=np.float32(1e-3)),
     lambda a: a.rtol == pytest.approx(1e-3, rel=1e-6)),
    ("adaptive-atol-int-beyond-float", lambda: Adaptive(atol=int(BIG)),
     (ValueError, "adaptive stepping: atol must be a finite number >= 0")),
    ("adaptive-rtol-numpy-nan", lambda: Adaptive(rtol=np.float64("nan")),
     (ValueError, "rtol must be a number in [0, 1), got")),
    ("master-base-step-numpy-float32",
     lambda: GaussSeidel({"C": Clock()}, [], base_step=np.float32(0.5), stop_time=np.int64(2), record=["C.t"]),
     lambda m: (m.base_step, m.stop_time, m.end_tick) == (0.5, 2.0, 4)),
    ("master-stop-time-int-beyond-float",
     lambda: GaussSeidel({"C": Clock()}, [], base_step=0.5, stop_time=int(BIG)),
     (ValueError, "stop_time must be a finite number [s], got 1000")),
]


@pytest.mark.parametrize("build, expected", [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES])
def test_master_settings_of_any_real_type(build, expected):
    if callable(expected):
        assert expected(build())
    else:
        exc, fragment = expected
        with pytest.raises(exc) as ei:
            build()
        assert fragment in str(ei.value), str(ei.value)


def test_a_numpy_base_step_runs_to_the_stop_time():
    m = GaussSeidel({"C": Clock()}, [], base_step=np.float32(0.5), stop_time=np.int64(2), record=["C.t"])
    m.run()
    assert m.t == 2.0 and m.units["C"].values["t"] == 2.0


# (id, stop_time, expected stop time [s] or a fragment of the --stop-time problem)
STOP_TIME_CASES = [
    ("numpy-float32", np.float32(2.5), 2.5),
    ("numpy-int64", np.int64(3), 3.0),
    ("int-beyond-float", int(BIG), "--stop-time: must be a finite number of seconds > 0, got 1000"),
    ("inf", float("inf"), "--stop-time: must be a finite number of seconds > 0, got inf"),
    ("bool", True, "--stop-time: must be a finite number of seconds > 0, got True"),
]


@pytest.mark.parametrize("stop, expected", [c[1:] for c in STOP_TIME_CASES], ids=[c[0] for c in STOP_TIME_CASES])
def test_the_stop_time_override_of_any_real_type(tmp_path, stop, expected):
    sc = load_scenario(_scenario(tmp_path))
    if isinstance(expected, float):
        T = experiment_time(sc, stop_time=stop, period=5400.0)
        assert T == expected and type(T) is float
    else:
        assert expected in _error(lambda: experiment_time(sc, stop_time=stop, period=5400.0))


# (id, grid entry, the members' values: Python numbers of these types)
B1 = "scenarios/B1-sfu-deploy-in-plane.toml"
BATCH_VALUE_CASES = [
    ("range-num-1-numpy-start", {"start": np.float32(0.5), "stop": 1.0, "num": 1}, [0.5], float),
    ("range-numpy-ints-stay-ints", {"start": np.int64(5000), "stop": 5400, "step": np.int64(400)}, [5000, 5400],
     int),
    ("range-numpy-floats", {"start": np.float64(0.0), "stop": np.float32(0.5), "step": 0.25}, [0.0, 0.25, 0.5],
     float),
    ("list-numpy-values", [np.float32(0.25), np.int64(2)], [0.25, 2], (float, int)),
]


@pytest.mark.parametrize("entry, values, types", [c[1:] for c in BATCH_VALUE_CASES],
                         ids=[c[0] for c in BATCH_VALUE_CASES])
def test_batch_values_of_numpy_type_become_python_numbers(entry, values, types):
    s = batch_from_dict({"scenario": B1, "parameters": {"grid": {"orbit.period": entry}}})
    got = [dict(m.parameters)["orbit.period"] for m in s.members()]
    assert got == values
    assert all(type(v) in (types if isinstance(types, tuple) else (types,)) for v in got), [type(v) for v in got]


def test_a_numpy_nan_in_a_batch_list_is_refused():
    """Was: only Python floats were checked, np.float32('nan') reached the scenario."""
    msg = _error(lambda: batch_from_dict({"scenario": B1, "parameters": {
        "grid": {"sc.pitch0": [np.float32(0.0), np.float32("nan")]}}}))
    assert 'parameters.grid."sc.pitch0"[1]: must be finite, got np.float32(nan)' in msg, msg


# ------------------------------------------------------------------ `flexfmu plot`: the period a summary records
# (id, summary's orbit_period_s, the period [s] the replot uses: the summary's when a finite number > 0, else
# the built-in spacecraft's; JSON may hold Infinity or a boolean: those were taken as periods inf and 1 s)
PERIOD_CASES = [
    ("number", 5000, 5000.0),
    ("float", 5400.5, 5400.5),
    ("infinity", float("inf"), "sfu"),
    ("boolean", True, "sfu"),
    ("string", "5400", "sfu"),
    ("zero", 0.0, "sfu"),
]


@pytest.mark.parametrize("recorded, expected", [c[1:] for c in PERIOD_CASES], ids=[c[0] for c in PERIOD_CASES])
def test_the_replot_takes_only_a_finite_recorded_period(recorded, expected):
    got = _period({"orbit_period_s": recorded, "spacecraft": "sfu"})
    if expected == "sfu":
        assert got == load_spacecraft("sfu").orbit.to_orbit().period and math.isfinite(got)
    else:
        assert got == expected and type(got) is float


def test_the_run_summary_is_written_atomically(tmp_path):
    """cosim.run.write_json (the run's and the SSP run's summary.json): a temporary file
    renamed over the old one; no temporary file is left."""
    p = tmp_path / "summary.json"
    p.write_text("old")
    write_json(p, {"verdict": "completed", "time_reached": 2.5})
    assert json.loads(p.read_text()) == {"verdict": "completed", "time_reached": 2.5}
    assert sorted(x.name for x in tmp_path.iterdir()) == ["summary.json"]


def test_an_interrupted_atomic_write_leaves_the_old_file_and_no_temporary(tmp_path):
    p = tmp_path / "batch.csv"
    p.write_text("old")
    with pytest.raises(RuntimeError, match="disk full"):
        with replacing(p) as tmp:
            tmp.write_text("half")
            raise RuntimeError("disk full")
    assert p.read_text() == "old" and sorted(x.name for x in tmp_path.iterdir()) == ["batch.csv"]


# ------------------------------------------------------------------ one start-value check (run, batch, SSP export)
CAUSALITY = {"pitch0": "parameter", "theta_dot": "input", "pitch": "output", "mass": "calculatedParameter"}
# (id, name, allowed causalities, problem fragment or None: legal)
START_VALUE_CASES = [
    ("parameter", "pitch0", START_VALUE_CAUSALITIES, None),
    ("input", "theta_dot", START_VALUE_CAUSALITIES, None),
    ("calculated-parameter-in-a-run", "mass", START_VALUE_CAUSALITIES, None),
    ("calculated-parameter-in-an-ssp", "mass", SSP_CAUSALITIES,
     "'mass' is a calculatedParameter; only parameters and inputs take start values"),
    ("output", "pitch", START_VALUE_CAUSALITIES, "'pitch' is an output; only parameters and inputs take start values"),
    ("misspelt", "pich0", START_VALUE_CAUSALITIES, "sc (sfu.fmu) has no variable 'pich0'; did you mean pitch0, pitch?"),
    ("far-off", "zzz", SSP_CAUSALITIES, "sc (sfu.fmu) has no variable 'zzz'"),
]


@pytest.mark.parametrize("name, allowed, fragment", [c[1:] for c in START_VALUE_CASES],
                         ids=[c[0] for c in START_VALUE_CASES])
def test_start_value_problem(name, allowed, fragment):
    why = start_value_problem("sc", "sfu.fmu", name, CAUSALITY, allowed=allowed)
    if fragment is None:
        assert why is None
    else:
        assert why is not None and fragment in why, why
        assert "did you mean" not in why or name == "pich0"


def test_a_batch_names_its_base_scenarios_fmu_that_cannot_be_found(fmu_dir, tmp_path):
    (tmp_path / "s.toml").write_text(SCENARIO.replace('fmu = "sfu"', 'fmu = "missing.fmu"'))
    spec = batch_from_dict({"scenario": "s.toml", "parameters": {"grid": {"sc.pitch0": [0.0]}}},
                           file=str(tmp_path / "b.toml"), base_dir=tmp_path)
    msg = _error(lambda: build_and_check(spec, fmu_dir))
    assert f"{tmp_path / 's.toml'}: scenario (fmus[1] (sc)): no FMU file" in msg, msg
