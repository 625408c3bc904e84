"""Catalogue (issue 9): the ``[control]`` table of a spacecraft description and ``flexfmu simulate
--control / --sample-period`` (issue 15), as a new user writes them.

Outcome classes:
- "refused": exit 2 before any work (no output folder), the message names the file and the
  key (``sc.toml: control.<key>``) or the option, and says why;
- "legal": exit 0, the summary's ``control`` and control.csv asserted.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from flexfmu.cli import main

BODY = """name = "rigid"
[central]
mass = 1000.0
inertia = [100.0, 80.0, 60.0, 0.0, 0.0, 0.0]
[initial]
pitch = 0.05
"""


def _toml(tmp_path, control: str) -> str:
    p = tmp_path / "sc.toml"
    p.write_text(BODY + control if control.startswith("[") or not control else control + BODY)  # top-level keys first
    return str(p)


# (id, the [control] table (or what replaces it), fragments of the message)
BAD_TABLES = [
    ("kind-unknown", '[control]\nkind = "pid"\nsample_period = 1.0\n',
     ["sc.toml: control.kind: must be one of 'pd', 'lqr', got 'pid'"]),
    ("kind-missing", "[control]\nsample_period = 1.0\n", ["sc.toml: control.kind: missing required value ('pd' or 'lqr')"]),
    ("sample-period-missing", '[control]\nkind = "pd"\n', ["sc.toml: control.sample_period: missing required value [s] > 0"]),
    ("sample-period-zero", '[control]\nkind = "pd"\nsample_period = 0\n', ["control.sample_period: must be > 0, got 0"]),
    ("sample-period-negative", '[control]\nkind = "lqr"\nsample_period = -2.0\n',
     ["control.sample_period: must be > 0, got -2.0"]),
    ("sample-period-a-string", '[control]\nkind = "pd"\nsample_period = "1 s"\n',
     ["control.sample_period: must be a finite number, got '1 s'"]),
    ("sample-period-inf", '[control]\nkind = "pd"\nsample_period = inf\n',
     ["control.sample_period: must be a finite number, got inf"]),
    ("kp-two-values", '[control]\nkind = "pd"\nsample_period = 1.0\nkp = [1.0, 2.0]\n',
     ["control.kp: must be 3 numbers [N.m/rad] about body x, y, z, got [1.0, 2.0]"]),
    ("kp-negative", '[control]\nkind = "pd"\nsample_period = 1.0\nkp = [1.0, -1.0, 1.0]\n',
     ["control.kp[1]: must be >= 0, got -1.0"]),
    ("kd-nan", '[control]\nkind = "pd"\nsample_period = 1.0\nkd = [nan, 1.0, 1.0]\n',
     ["control.kd[0]: must be a finite number, got nan"]),
    ("kd-a-number", '[control]\nkind = "pd"\nsample_period = 1.0\nkd = 5.0\n',
     ["control.kd: must be 3 numbers [N.m.s/rad] about body x, y, z, got 5.0"]),
    ("lqr-weight-with-pd", '[control]\nkind = "pd"\nsample_period = 1.0\nq_angle = 1e4\n',
     ["control.q_angle: not used by kind 'pd'"]),
    ("pd-gain-with-lqr", '[control]\nkind = "lqr"\nsample_period = 1.0\nkp = [1.0, 1.0, 1.0]\n',
     ["control.kp: not used by kind 'lqr'"]),
    ("r-torque-zero", '[control]\nkind = "lqr"\nsample_period = 1.0\nr_torque = 0.0\n',
     ["control.r_torque: must be > 0, got 0.0"]),
    ("q-angle-negative", '[control]\nkind = "lqr"\nsample_period = 1.0\nq_angle = -1.0\n',
     ["control.q_angle: must be >= 0, got -1.0"]),
    ("torque-max-negative", '[control]\nkind = "pd"\nsample_period = 1.0\ntorque_max = -0.1\n',
     ["control.torque_max: must be >= 0, got -0.1"]),
    ("reference-inf", '[control]\nkind = "pd"\nsample_period = 1.0\npitch_ref = inf\n',
     ["control.pitch_ref: must be a finite number, got inf"]),
    ("unknown-key-did-you-mean", '[control]\nkind = "pd"\nsample_periode = 1.0\nsample_period = 1.0\n',
     ["control.sample_periode: unknown key 'sample_periode' (did you mean 'sample_period'?)", "allowed keys: kind"]),
    ("control-not-a-table", 'control = "pd"\n', ["sc.toml: control: must be a table, got str"]),
    ("every-problem-together", '[control]\nkind = "pd"\nsample_period = 0\nkp = [1.0]\nr_torque = 1.0\n',
     ["3 problems", "control.sample_period: must be > 0", "control.kp: must be 3 numbers", "control.r_torque: not used"]),
]


@pytest.mark.parametrize("control, words", [c[1:] for c in BAD_TABLES], ids=[c[0] for c in BAD_TABLES])
def test_bad_control_table_is_refused_naming_file_and_key(control, words, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["simulate", _toml(tmp_path, control), "--stop-time", "10", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexfmu: ") and "Traceback" not in err and "spacecraft description" in err
    for w in words:
        assert w in err
    assert not out.exists()


PD1 = '[control]\nkind = "pd"\nsample_period = 1.0\n'
# (id, [control] table, options, fragments of the message)
BAD_OPTIONS = [
    ("control-without-sample-period", "", ["--control", "pd"],
     ["problem in the command line", "--sample-period: --control pd needs --sample-period SECONDS", "no [control] table"]),
    ("sample-period-without-controller", "", ["--sample-period", "1"],
     ["--sample-period: no controller", "no [control] table and no --control pd|lqr"]),
    ("control-kind-differs-from-the-table", PD1, ["--control", "lqr"],
     ["--control: lqr but the [control] table of", "kind = 'pd'", "--control off"]),
    ("sample-period-option-zero", PD1, ["--sample-period", "0"], ["--sample-period: must be > 0, got 0.0"]),
    ("sample-period-option-nan", "", ["--control", "pd", "--sample-period", "nan"],
     ["--sample-period: must be a finite number, got nan"]),
    ("control-with-a-python-method", PD1, ["--method", "Radau"],
     ["a controller ([control] or --control) runs in the compiled core", "--method Radau"]),
    ("control-with-the-python-engine", PD1, ["--engine", "python"],
     ["runs in the compiled core", "--engine python"]),
]


@pytest.mark.parametrize("control, opts, words", [c[1:] for c in BAD_OPTIONS], ids=[c[0] for c in BAD_OPTIONS])
def test_bad_control_option_is_refused_naming_the_option(control, opts, words, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["simulate", _toml(tmp_path, control), "--stop-time", "10", "--out", str(out), *opts]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexfmu: ") and "Traceback" not in err
    for w in words:
        assert w in err
    assert not out.exists()


def test_unknown_control_kind_option_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", _toml(tmp_path, ""), "--stop-time", "10", "--control", "pid"])
    assert e.value.code == 2
    assert "argument --control: invalid choice: 'pid'" in capsys.readouterr().err


# (id, [control] table, options, expected summary["control"] items, expected torque rows, |torque| bound or None)
LEGAL = [
    ("pd-saturated", PD1 + "torque_max = 0.02\n", [], {"kind": "pd", "torque_max": 0.02}, 10, 0.02),  # unsaturated: kp_x theta0 = 0.05 N m
    ("sample-period-option-overrides", PD1, ["--sample-period", "2.5"], {"sample_period": 2.5}, 4, None),
    ("lqr-from-the-table", '[control]\nkind = "lqr"\nsample_period = 5\nq_rate = 100.0\n', [],
     {"kind": "lqr", "q_rate": 100.0, "q_angle": 1e4, "rigid_only": False}, 2, None),
    ("control-off-ignores-the-table", PD1, ["--control", "off"], None, 0, None),
]


@pytest.mark.parametrize("control, opts, items, rows, bound", [c[1:] for c in LEGAL], ids=[c[0] for c in LEGAL])
def test_legal_control(control, opts, items, rows, bound, tmp_path):
    out = tmp_path / "out"
    assert main(["simulate", _toml(tmp_path, control), "--stop-time", "10", "--out", str(out), "--no-plots",
                 *opts]) == 0
    summary = json.loads((out / "simulate.json").read_text())
    assert summary["verdict"] == "completed"
    if items is None:
        assert "control" not in summary and not (out / "control.csv").exists()
        return
    assert items.items() <= summary["control"].items()
    ctl = np.loadtxt(out / "control.csv", delimiter=",", skiprows=1, ndmin=2)
    assert ctl.shape == (rows, 4)
    if bound is not None:
        assert np.max(np.abs(ctl[:, 1:])) == bound            # saturated: reached, never exceeded
