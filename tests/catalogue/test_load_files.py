"""Catalogue (issue 9): broken time-varying loads, in a spacecraft TOML ([[loads]]) and in a
``--loads FILE.csv``.

TOML cases add one [[loads]] table to the built-in sfu description (coordinates B1.z1,
B2.z1), write it to tmp_path and load it; CSV cases write a loads file and read it (then
check its coordinates against sfu's model).  Outcome class "a clear error naming file and
key": one ConfigError whose problems all carry the file, with a problem at the expected key
whose message holds the fragment, and exactly the expected number of problems.  A few
legal tables must load.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

import flexfmu
from flexfmu.config import ConfigError, load_spacecraft
from flexfmu.config.toml_write import dumps
from flexfmu.dynamics.structure import build
from flexfmu.loads import check_csv_coordinates, read_csv

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

SFU = tomllib.loads((Path(flexfmu.__file__).parent / "data" / "sfu.toml").read_text(encoding="utf-8"))
SFU_COORDINATES = ["B1.z1", "B2.z1"]

PULSE = {"torque": "x", "shape": "pulse", "start": 1.0, "duration": 2.0, "value": 0.5}

TOML_BAD = [
    ("no-target", {"shape": "step", "time": 1.0, "value": 1.0}, "loads[0]", "exactly one of 'torque'", 1),
    ("both-targets", {**PULSE, "coordinate": "B1.z1"}, "loads[0]", "exactly one of 'torque'", 1),
    ("bad-axis", {**PULSE, "torque": "w"}, "loads[0].torque", "one of x, y, z", 1),
    ("short-vector", {**PULSE, "torque": [1.0, 0.0]}, "loads[0].torque", "3-vector", 1),
    ("zero-vector", {**PULSE, "torque": [0.0, 0.0, 0.0]}, "loads[0].torque", "direction vector is zero", 1),
    ("unknown-coordinate", {"coordinate": "B1.z2", "shape": "step", "time": 0.0, "value": 1.0},
     "loads[0].coordinate", "did you mean 'B1.z1'", 1),
    ("unknown-member", {"coordinate": "B3.z1", "shape": "step", "time": 0.0, "value": 1.0},
     "loads[0].coordinate", "coordinates: B1.z1, B2.z1", 1),
    ("bad-shape", {**PULSE, "shape": "ramp"}, "loads[0].shape", "one of table, step, pulse", 1),
    ("unknown-key", {**PULSE, "colour": 3}, "loads[0].colour", "unknown key 'colour'", 1),
    ("pulse-zero-duration", {**PULSE, "duration": 0.0}, "loads[0].duration", "> 0 s", 1),
    ("pulse-negative-start", {**PULSE, "start": -1.0}, "loads[0].start", ">= 0 s", 1),
    ("pulse-nan-value", {**PULSE, "value": math.nan}, "loads[0].value", "finite number", 1),
    ("pulse-with-times", {**PULSE, "times": [0.0]}, "loads[0].times", "not used by shape 'pulse'", 1),
    ("step-with-interpolation", {"torque": "y", "shape": "step", "time": 1.0, "value": 1.0,
                                 "interpolation": "constant"}, "loads[0].interpolation", "only by 'table'", 1),
    ("step-missing-time", {"torque": "y", "shape": "step", "value": 1.0}, "loads[0].time", "finite time", 1),
    ("table-decreasing", {"torque": "z", "times": [0.0, 2.0, 1.0], "values": [0.0, 1.0, 0.0]},
     "loads[0].times", "strictly increasing: times[2] = 1.0 <= times[1] = 2.0", 1),
    ("table-repeated-time", {"torque": "z", "times": [0.0, 1.0, 1.0], "values": [0.0, 1.0, 0.0]},
     "loads[0].times", "strictly increasing", 1),
    ("table-length-mismatch", {"torque": "z", "times": [0.0, 1.0], "values": [1.0]},
     "loads[0].values", "list of 2 numbers", 1),
    ("table-inf-value", {"torque": "z", "times": [0.0, 1.0], "values": [1.0, math.inf]},
     "loads[0].values", "entries [1] are not finite", 1),
    ("table-empty", {"torque": "z", "times": [], "values": []}, "loads[0].times", "non-empty list", 1),
    ("table-bad-interpolation", {"torque": "z", "times": [0.0], "values": [1.0], "interpolation": "cubic"},
     "loads[0].interpolation", "one of constant, linear", 1),
]


def _write_sfu(tmp_path, loads) -> Path:
    d = dict(SFU)
    d["loads"] = loads
    p = tmp_path / "sfu-loads.toml"
    p.write_text(dumps(d), encoding="utf-8")
    return p


def _assert_clear(e: ConfigError, file: Path, key: str, fragment: str, count: int) -> None:
    assert all(p.file == str(file) for p in e.problems), [str(p) for p in e.problems]
    assert len(e.problems) == count, [str(p) for p in e.problems]
    assert any(p.key == key and fragment in p.message for p in e.problems), [str(p) for p in e.problems]


@pytest.mark.parametrize("table,key,fragment,count", [c[1:] for c in TOML_BAD], ids=[c[0] for c in TOML_BAD])
def test_bad_toml_load_is_named(tmp_path, table, key, fragment, count):
    p = _write_sfu(tmp_path, [table])
    with pytest.raises(ConfigError) as err:
        load_spacecraft(p)
    _assert_clear(err.value, p, key, fragment, count)


def test_second_table_is_indexed(tmp_path):
    p = _write_sfu(tmp_path, [PULSE, {**PULSE, "value": "big"}])
    with pytest.raises(ConfigError) as err:
        load_spacecraft(p)
    _assert_clear(err.value, p, "loads[1].value", "finite number", 1)


LEGAL = [
    ("pulse", PULSE),
    ("vector-step", {"torque": [0.0, 0.6, 0.8], "shape": "step", "time": 0.0, "value": -1.0}),
    ("coordinate-table", {"coordinate": "B2.z1", "times": [0.0, 10.0], "values": [0.0, 0.1]}),
    ("one-row-constant", {"torque": "y", "times": [5.0], "values": [0.2], "interpolation": "constant"}),
]


@pytest.mark.parametrize("table", [c[1] for c in LEGAL], ids=[c[0] for c in LEGAL])
def test_legal_toml_loads(tmp_path, table):
    sc = load_spacecraft(_write_sfu(tmp_path, [table]))
    assert len(sc.loads) == 1 and sc.loads[0].shape == table.get("shape", "table")


CSV_BAD = [
    ("no-time-column", "t,torque_x\n0,1\n", "line 1", "first column must be 'time'", 1),
    ("no-load-column", "time\n0\n", "line 1", "no load column", 1),
    ("bad-torque-name", "time,torque_w\n0,1\n", "line 1", "torque_x, torque_y, torque_z", 1),
    ("duplicate-column", "time,torque_x,torque_x\n0,1,1\n", "line 1", "more than once", 1),
    ("no-rows", "time,torque_x\n", "", "no data rows", 1),
    ("empty-file", "", "", "empty loads file", 1),
    ("short-row", "time,torque_x\n0,1\n1\n", "line 3", "1 cells, the header has 2", 1),
    ("not-a-number", "time,torque_x\n0,abc\n", "line 2, column torque_x", "not a finite number: 'abc'", 1),
    ("nan-cell", "time,torque_x\n0,nan\n", "line 2, column torque_x", "not a finite number", 1),
    ("decreasing-time", "time,torque_x\n0,1\n2,1\n1,0\n", "line 4, column time", "strictly increasing", 1),
    ("negative-time", "time,torque_x\n-1,1\n", "line 2, column time", ">= 0 s", 1),
    ("comment-then-bad", "# loads\ntime,torque_x\n0,1\n0,2\n", "line 4, column time", "0.0 after 0.0 (line 3)", 1),
]


@pytest.mark.parametrize("text,key,fragment,count", [c[1:] for c in CSV_BAD], ids=[c[0] for c in CSV_BAD])
def test_bad_csv_is_named(tmp_path, text, key, fragment, count):
    p = tmp_path / "loads.csv"
    p.write_text(text)
    with pytest.raises(ConfigError) as err:
        read_csv(p)
    _assert_clear(err.value, p, key, fragment, count)


def test_missing_csv_is_named(tmp_path):
    p = tmp_path / "nope.csv"
    with pytest.raises(ConfigError) as err:
        read_csv(p)
    _assert_clear(err.value, p, "", "loads file not found", 1)


@pytest.fixture(scope="module")
def sfu_names():
    from flexfmu.config import load_spacecraft as load

    return [c.name for c in build(load("sfu")).layout.coordinates]


def test_csv_unknown_coordinate_names_file_and_column(tmp_path, sfu_names):
    assert sfu_names == SFU_COORDINATES
    p = tmp_path / "loads.csv"
    p.write_text("time,torque_x,B1.z2\n0,0,1\n")
    loads = read_csv(p)
    with pytest.raises(ConfigError) as err:
        check_csv_coordinates(loads, sfu_names, str(p))
    _assert_clear(err.value, p, "column B1.z2", "did you mean 'B1.z1'", 1)


def test_legal_csv_reads(tmp_path, sfu_names):
    p = tmp_path / "loads.csv"
    p.write_text("time, torque_z ,B2.z1\n0,0,0\n1.5,2,0.1\n")
    lz, lq = read_csv(p)
    check_csv_coordinates((lz, lq), sfu_names, str(p))
    assert lz.value_at(0.75) == pytest.approx(1.0) and lq.value_at(9.0) == pytest.approx(0.1)
