"""Batches without FMUs: members of grid, zip, random and Latin hypercube blocks, member
ids, metrics against closed forms, and scenario overrides (`run --set`, batch [set])."""
import glob
import math

import numpy as np
import pytest

from flexfmu.batch.metrics import evaluate, member_metrics
from flexfmu.batch.spec import Metric, batch_from_dict, load_batch
from flexfmu.config import ConfigError
from flexfmu.cosim.scenario import load_scenario, scenario_from_dict, scenario_to_dict, with_overrides

B1 = "scenarios/B1-sfu-deploy-in-plane.toml"


def spec(parameters, **extra):
    return batch_from_dict({"scenario": B1, "parameters": parameters, **extra})


# ------------------------------------------------------------------------------------- members
def test_grid_is_a_cartesian_product_first_name_slowest():
    s = spec({"grid": {"sc.B1.deploy_duration": [300.0, 600.0, 1200.0], "sc.pitch0": [0.0, 0.01]}})
    ms = s.members()
    assert s.count() == len(ms) == 6
    assert [dict(m.parameters) for m in ms] == [
        {"sc.B1.deploy_duration": d, "sc.pitch0": p} for d in (300.0, 600.0, 1200.0) for p in (0.0, 0.01)]
    assert [m.index for m in ms] == list(range(6))
    assert len({m.id for m in ms}) == 6


def test_ranges_step_and_num_include_both_ends():
    s = spec({"grid": {"sc.pitch0": {"start": 0.0, "stop": 1.0, "step": 0.25},
                       "orbit.period": {"start": 5000, "stop": 5400, "step": 400}}})
    values = sorted({dict(m.parameters)["sc.pitch0"] for m in s.members()})
    assert values == [0.0, 0.25, 0.5, 0.75, 1.0]
    periods = {dict(m.parameters)["orbit.period"] for m in s.members()}
    assert periods == {5000, 5400} and all(isinstance(v, int) for v in periods)      # integers stay integers
    s = spec({"grid": {"sc.pitch0": {"start": 0.0, "stop": 0.02, "num": 3}}})
    assert [dict(m.parameters)["sc.pitch0"] for m in s.members()] == [0.0, 0.01, 0.02]
    # 0.1 is not a binary fraction: stop is kept when a whole number of steps away (to 1e-9 step)
    s = spec({"grid": {"sc.pitch0": {"start": 0.0, "stop": 0.3, "step": 0.1}}})
    assert len(s.members()) == 4


def test_zip_groups_multiply_and_keep_their_lists_side_by_side():
    s = spec({"zip": [{"sc.B1.deploy_duration": [300.0, 600.0, 900.0, 1200.0],
                       "sc.B2.deploy_duration": [300.0, 600.0, 900.0, 1200.0]},
                      {"sc.B1.deploy_from": [3.0, 9.7], "sc.B1.deploy_to": [9.7, 3.0]}]})
    ms = [dict(m.parameters) for m in s.members()]
    assert len(ms) == 8
    assert all(m["sc.B1.deploy_duration"] == m["sc.B2.deploy_duration"] for m in ms)
    assert all((m["sc.B1.deploy_from"], m["sc.B1.deploy_to"]) in ((3.0, 9.7), (9.7, 3.0)) for m in ms)
    assert ms[1] == {"sc.B1.deploy_duration": 300.0, "sc.B2.deploy_duration": 300.0,
                     "sc.B1.deploy_from": 9.7, "sc.B1.deploy_to": 3.0}


RANDOM = {"seed": 7, "count": 40,
          "sc.pitch0": {"dist": "uniform", "low": -0.01, "high": 0.02},
          "sc.roll0": {"dist": "normal", "mean": 0.0, "std": 0.01},
          "sc.yaw0": {"dist": "truncnormal", "mean": 0.0, "std": 0.01, "low": -0.005, "high": 0.015},
          "sc.B1.deploy_duration": {"dist": "choice", "values": [300.0, 600.0]}}


def _columns(s):
    ms = [dict(m.parameters) for m in s.members()]
    return {k: np.array([m[k] for m in ms]) for k in ms[0]}


@pytest.mark.parametrize("method", ["random", "lhs"])
def test_random_draws_respect_their_distributions_and_the_seed(method):
    s = spec({"random": dict(RANDOM, method=method)})
    c = _columns(s)
    assert len(c["sc.pitch0"]) == 40
    assert c["sc.pitch0"].min() >= -0.01 and c["sc.pitch0"].max() < 0.02
    assert c["sc.yaw0"].min() >= -0.005 and c["sc.yaw0"].max() <= 0.015
    assert set(c["sc.B1.deploy_duration"]) == {300.0, 600.0}
    assert c["sc.roll0"].std() > 0.005 and abs(c["sc.roll0"].mean()) < 0.005     # 40 draws of N(0, 0.01)
    again = spec({"random": dict(RANDOM, method=method)})
    assert [m.id for m in again.members()] == [m.id for m in s.members()]
    other = spec({"random": dict(RANDOM, method=method, seed=8)})
    assert not set(m.id for m in other.members()) & set(m.id for m in s.members())


def test_latin_hypercube_puts_one_sample_in_each_stratum():
    s = spec({"random": {"seed": 3, "count": 10, "method": "lhs",
                         "sc.pitch0": {"dist": "uniform", "low": 0.0, "high": 1.0},
                         "sc.roll0": {"dist": "uniform", "low": 0.0, "high": 1.0}}})
    c = _columns(s)
    for k in ("sc.pitch0", "sc.roll0"):
        assert sorted(np.floor(c[k] * 10).astype(int)) == list(range(10))


def test_blocks_multiply_grid_zip_random():
    s = spec({"grid": {"sc.pitch0": [0.0, 0.01]}, "zip": {"sc.roll0": [0.0, 0.001, 0.002]},
              "random": {"seed": 1, "count": 4, "sc.yaw0": {"dist": "normal", "mean": 0.0, "std": 1e-3}}})
    ms = s.members()
    assert len(ms) == 2 * 3 * 4 == s.count()
    # the same random draws for every grid/zip point (common random numbers)
    yaws = [tuple(dict(m.parameters)["sc.yaw0"] for m in ms[k * 4:(k + 1) * 4]) for k in range(6)]
    assert len(set(yaws)) == 1


def test_member_id_covers_the_base_scenario_not_the_batch_name():
    a = spec({"grid": {"sc.pitch0": [0.0, 0.01]}}, name="one")
    b = spec({"grid": {"sc.pitch0": [0.0, 0.01]}}, name="two", description="renamed")
    c = spec({"grid": {"sc.pitch0": [0.0, 0.01]}}, set={"experiment.stop_time": 100.0})
    assert [m.id for m in a.members()] == [m.id for m in b.members()]
    assert not {m.id for m in a.members()} & {m.id for m in c.members()}
    assert len(a.members()[0].id) == 16 and int(a.members()[0].id, 16) >= 0


def test_example_batches_load():
    for path in sorted(glob.glob("scenarios/batches/*.toml")):
        s = load_batch(path)
        assert s.count() == len(s.members()) >= 8, path
        assert s.metrics, path


# ------------------------------------------------------------------------------------- metrics
T = np.linspace(0.0, 10.0, 1001)          # 0.01 s rows


def m(stat, **kw):
    return Metric("x", "sc.x", stat, **kw)


def test_metrics_of_a_sine_against_closed_forms():
    x = np.sin(T)
    assert evaluate(m("max"), T, x) == pytest.approx(1.0, abs=1e-4)          # sin peaks at pi/2, between rows
    assert evaluate(m("min"), T, x) == pytest.approx(-1.0, abs=1e-4)
    assert evaluate(m("peak"), T, -3 * x) == pytest.approx(3.0, abs=3e-4)
    assert evaluate(m("final"), T, x) == math.sin(10.0)
    assert evaluate(m("at", time=2.505), T, x) == pytest.approx(math.sin(2.505), abs=2e-5)
    # linear interpolation between rows 0.01 s apart: the crossing time to ~dt^2
    assert evaluate(m("first_crossing", level=0.5), T, x) == pytest.approx(math.asin(0.5), abs=1e-4)
    assert evaluate(m("first_crossing", level=0.5, direction="down"), T, x) == pytest.approx(
        math.pi - math.asin(0.5), abs=1e-4)
    assert evaluate(m("first_crossing", level=0.9, abs=True, start=3.0), T, x) == pytest.approx(
        math.pi + math.asin(0.9), abs=1e-4)
    assert evaluate(m("mean", start=0.0, end=2 * math.pi), T, x) == pytest.approx(0.0, abs=1e-4)
    assert evaluate(m("rms", start=0.0, end=2 * math.pi), T, x) == pytest.approx(math.sqrt(0.5), abs=1e-3)


def test_slope_mean_and_windows_of_a_line_are_exact():
    x = 3.0 * T + 1.0
    assert evaluate(m("slope"), T, x) == pytest.approx(3.0, rel=1e-12)
    assert evaluate(m("mean"), T, x) == pytest.approx(16.0, rel=1e-12)
    assert evaluate(m("max", end=5.0), T, x) == pytest.approx(16.0, rel=1e-12)
    assert evaluate(m("min", start=5.0), T, x) == pytest.approx(16.0, rel=1e-12)


def test_undefined_metrics_are_nan():
    x = np.sin(T)
    assert math.isnan(evaluate(m("at", time=10.5), T, x))                   # after a run that stopped early
    assert math.isnan(evaluate(m("first_crossing", level=2.0), T, x))        # never crossed
    assert math.isnan(evaluate(m("max", start=20.0), T, x))                  # empty window
    assert math.isnan(evaluate(m("slope", start=10.0), T, x))                # one row


def test_member_metrics_of_a_member_without_data_and_limits():
    ms = [Metric("p", "sc.pitch", "peak", limit=0.5), Metric("f", "sc.pitch", "final")]
    assert all(math.isnan(v) for k, v in member_metrics(ms, None).items() if k != "p_ok")
    assert member_metrics(ms, None)["p_ok"] is None
    data = np.zeros(3, dtype=[("time", "f8"), ("sc.pitch", "f8")])
    data["time"], data["sc.pitch"] = [0, 1, 2], [0.0, -0.7, 0.2]
    assert member_metrics(ms, data) == {"p": 0.7, "p_ok": False, "f": 0.2}


# ------------------------------------------------------------------------------------- overrides
def test_every_scenario_reads_back_from_its_dict():
    for path in sorted(glob.glob("scenarios/*.toml")):
        sc = load_scenario(path)
        assert scenario_from_dict(scenario_to_dict(sc), file=sc.file) == sc, path


def test_overrides_set_parameters_experiment_and_description_overrides():
    sc = load_scenario(B1, overrides=[("experiment.stop_time", "300"), ("sc.pitch0", "0.01"),
                                      ("sc.B1.deploy_enabled", "false"), ("sc.overrides.orientation", "out-of-plane"),
                                      ("orbit.period", "none")])
    assert sc.stop_time == 300.0 and sc.stop_orbits is None          # stop_time replaces stop_orbits
    assert sc.fmus[1].parameters == {"pitch0": 0.01, "B1.deploy_enabled": False}
    assert sc.fmus[1].overrides == {"orientation": "out-of-plane"}
    assert "period" not in sc.fmus[0].parameters                      # none: the FMU's default
    more = with_overrides(sc, {"sc.pitch0": 0.02})
    assert more.fmus[1].parameters["pitch0"] == 0.02 and more.stop_time == 300.0


def test_a_bad_value_is_reported_at_its_key_with_the_override():
    with pytest.raises(ConfigError) as e:
        load_scenario(B1, overrides=[("experiment.step", "-1"), ("record.interval", "0.3")])
    keys = {p.key: p.message for p in e.value.problems}
    assert "(set by override experiment.step=-1)" in keys["experiment.step"]
    assert all(p.file == B1 for p in e.value.problems)


def test_a_problem_found_later_names_the_override_too():
    from flexfmu.cosim.run import _times

    with pytest.raises(ConfigError, match=r"experiment.step: = 1 s is longer than experiment.stop_time = 0.5 s "
                                          r"\(set by override experiment.stop_time=0.5\)"):
        load_scenario(B1, overrides={"experiment.stop_time": 0.5})
    sc = load_scenario(B1, overrides={"experiment.stop_orbits": 1e6})      # found when the run starts
    with pytest.raises(ConfigError, match=r"communication steps; at most 1e\+08.*"
                                          r"\(set by override experiment.stop_orbits=1000000.0\)"):
        _times(sc, None)
