"""Issue 13, results formats: every format reads back to the values of results.csv,
with the units and descriptions of the outputs; MAT is readable by scipy.io.loadmat
with MATLAB-valid, one-to-one variable names; a missing h5py is a clear error."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.io import loadmat

from flexfmu.cli import main
from flexfmu.exchange import fmt_h5, results
from flexfmu.exchange.matnames import is_valid, matlab_names
from flexfmu.exchange.table import ResultTable, Signal

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
AWKWARD = ["sc.pitch", "sc.B1.tip", "sc_B1_tip", "end", "2nd.value", "x" * 70, "x" * 70 + "y", "time_", "flexfmu"]


def _table():
    t = np.array([0.0, 0.1, 0.30000000000000004, 1e-300, 7.0])
    rng = np.random.default_rng(13)
    y = rng.standard_normal((t.size, len(AWKWARD))) * np.array([10.0 ** k for k in range(-4, 5)])
    y[2, 3] = -0.0
    signals = tuple(Signal(n, u, f"signal {i}: éè") for i, (n, u) in
                    enumerate(zip(AWKWARD, ["rad", "m", "m", "N.m", "", "1/s2", "ug/m", "s", "J"])))
    return ResultTable(t, y, signals, {"source": "unit-test", "verdict": "completed", "stop_time": 7.0})


@pytest.mark.parametrize("fmt", ["parquet", "mat", "h5"])
def test_every_format_reads_back_bit_for_bit(tmp_path, fmt):
    if fmt == "h5":
        pytest.importorskip("h5py")
    tab = _table()
    path = results.write(tab, tmp_path, fmt)
    assert path.name == results.FILES[fmt]
    back = results.read(path)
    assert back.names == AWKWARD and back.signals == tab.signals
    assert np.array_equal(back.t, tab.t) and np.array_equal(back.y, tab.y)
    assert np.signbit(back.y[2, 3])                         # -0.0 kept: float64 stored as it is
    assert back.attrs == tab.attrs


def test_mat_is_matlab_shaped_for_loadmat(tmp_path):
    tab = _table()
    m = loadmat(str(results.write(tab, tmp_path, "mat")))
    names = [k for k in m if not k.startswith("__")]
    variables = [str(c[0][0]) for c in m["flexfmu"][0, 0]["variables"]]
    assert sorted(names) == sorted(["time", "flexfmu"] + variables)
    assert all(is_valid(v) for v in variables) and len(set(variables)) == len(AWKWARD)
    assert variables[:5] == ["sc_pitch", "sc_B1_tip", "sc_B1_tip_2", "end_", "x2nd_value"]
    assert variables[5] == "x" * 63 and variables[6] == "x" * 61 + "_2"     # namelengthmax 63
    assert "flexfmu_2" in variables                        # the metadata struct's name is reserved
    assert m["time"].shape == (5, 1) and m["sc_B1_tip"].shape == (5, 1)   # column vectors
    assert np.array_equal(m["sc_B1_tip_2"][:, 0], tab.column("sc_B1_tip"))
    units = [str(c[0][0]) if c[0].size else "" for c in m["flexfmu"][0, 0]["units"]]
    assert units[1] == "m" and units[4] == ""


def test_matlab_names_one_to_one_and_valid():
    names = ["a.b", "a_b", "a-b", "", "_x", "for", "ä"]
    out = matlab_names(names)
    assert out == ["a_b", "a_b_2", "a_b_3", "x", "x_x", "for_", "x_"]
    assert all(is_valid(v) for v in out)


def test_units_sidecar_mismatch_is_named(tmp_path):
    (tmp_path / "results.csv").write_text("time,a,b\n0.0,1.0,2.0\n")
    (tmp_path / "results.units.csv").write_text("name,unit,description\ntime,s,t\nb,m,\na,m,\n")
    with pytest.raises(ValueError, match=r"results.units.csv: does not describe the columns of results.csv"):
        results.read(tmp_path / "results.csv")


def test_h5_without_h5py_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "h5py", None)           # import h5py -> ImportError
    with pytest.raises(fmt_h5.MissingDependency, match=r"--format h5 needs h5py, which is not installed"):
        results.check_format("h5")
    assert main(["simulate", "sfu", "--stop-time", "1", "--format", "h5", "--out", "/nonexistent/never"]) == 2


def test_parquet_without_pyarrow_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(fmt_h5.MissingDependency, match=r"--format parquet needs pyarrow, which is not installed"):
        results.check_format("parquet")


def test_unknown_format_names_the_argument():
    with pytest.raises(ValueError, match=r"--format 'xlsx' is not one of csv, parquet, mat, h5"):
        results.check_format("xlsx")


@pytest.mark.parametrize("fmt", ["csv", "parquet", "mat", "h5"])
def test_simulate_format_matches_results_csv(tmp_path, fmt, capsys):
    if fmt == "h5":
        pytest.importorskip("h5py")
    rc = main(["simulate", "sfu", "--stop-time", "4", "--interval", "0.5", "--format", fmt, "--out", str(tmp_path)])
    assert rc == 0
    summary = json.loads((tmp_path / "simulate.json").read_text())
    assert summary["files"][:3] == ["results.csv", "simulate.json", results.FILES[fmt]]
    csv_tab = results.read(tmp_path / "results.csv")                   # with the sidecar for csv
    other = results.read(tmp_path / results.FILES[fmt]) if fmt != "csv" else csv_tab
    assert np.array_equal(other.t, np.arange(0, 4.01, 0.5))
    assert np.array_equal(other.y, csv_tab.y) and other.names == csv_tab.names
    assert {s.name: s.unit for s in other.signals} == summary["units"]
    pitch = other.signals[other.names.index("pitch")]
    assert pitch.description == "libration pitch psi about the orbit normal"
    # B1 deploys 3 -> 9.7 m in 600 s at constant speed
    assert other.column("B1.length")[-1] == pytest.approx(3.0 + 6.7 * 4 / 600, rel=1e-12)
    if fmt != "csv":
        assert other.attrs == {"source": "sfu", "kind": "simulate", "verdict": "completed"}


def test_simulate_without_format_writes_no_extra_file(tmp_path):
    assert main(["simulate", "sfu", "--stop-time", "1", "--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert "results.csv" in names and not names & set(results.FILES.values())


def test_run_parquet_matches_results_csv(tmp_path, fmu_dir):
    out = tmp_path / "out"
    rc = main(["run", str(SCENARIOS / "X1-sfu-deploy-eccentric-orbit.toml"), "--stop-time", "5", "--fmus",
               str(fmu_dir), "--out", str(out), "--no-plots", "--format", "parquet"])
    assert rc == 0
    pq = results.read(out / "results.parquet")
    cs = results.read(out / "results.csv")
    assert np.array_equal(pq.t, [0, 1, 2, 3, 4, 5]) and np.array_equal(pq.y, cs.y)
    units = {s.name: s.unit for s in pq.signals}
    assert units["sc.pitch"] == "rad" and units["sc.B1.length"] == "m"
    assert all(s.description for s in pq.signals)            # from the FMU's model description
    assert pq.attrs["source"] == "X1-sfu-deploy-eccentric-orbit" and pq.attrs["verdict"] == "completed"
    manifest = json.loads((out / ".flexfmu-run.json").read_text())
    assert "results.parquet" in manifest["files"]            # --overwrite may delete it later
