"""Batches with the session's FMUs (tests/conftest.py fmu_dir): B1 shortened to seconds.

* a 12-member grid on 2 local workers: each member's metrics equal those computed here
  from a single `flexfmu run` with the same --set; batch.parquet and batch.csv read back;
* the same batch on `--dask local` (a LocalCluster started by the command) gives identical rows;
* failure isolation: a bad value, a tumble, a value of the wrong type and a killed worker are
  recorded, the others complete, the exit code counts the failures;
* SIGINT to a batch subprocess, then a resume that does not rerun the complete members;
* a random batch: the same members and metrics with 1 and 2 workers;
* flexfmu.run in memory.
"""
import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import flexfmu
from flexfmu.batch.spec import load_batch
from flexfmu.cli import main

B1 = Path("scenarios/B1-sfu-deploy-in-plane.toml").resolve()
B1_LENGTH_AT = 5.5          # s: B1.length = 3 + 6.7 t / duration m while deploying (linear schedule)

GRID = f"""\
scenario = "{B1}"
[set]
"experiment.stop_time" = 10.0
[parameters.grid]
"sc.B1.deploy_duration" = [300.0, 600.0, 1200.0]
"sc.pitch0" = [0.0, 0.01]
"sc.pitch_rate0" = [0.0, 1e-4]
[metrics]
pitch_peak = {{ variable = "sc.pitch", stat = "peak" }}
tip_final = {{ variable = "sc.B1.tip", stat = "final" }}
length_at = {{ variable = "sc.B1.length", stat = "at", time = {B1_LENGTH_AT} }}
pitch_min = {{ variable = "sc.pitch", stat = "min", from = 2.0 }}
"""


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def _rows(df):
    return df.drop(columns=["wall_time_s"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def grid(fmu_dir, tmp_path_factory):
    """The 12-member grid run once on 2 local workers: (batch file, batch folder, exit code)."""
    d = tmp_path_factory.mktemp("grid")
    f = _write(d, "grid.toml", GRID)
    rc = main(["batch", str(f), "--out", str(d / "out"), "--workers", "2", "--fmus", str(fmu_dir)])
    return f, d / "out", rc


def _single_run(fmu_dir, out, params):
    args = ["run", str(B1), "--set", "experiment.stop_time=10", "--fmus", str(fmu_dir), "--out", str(out),
            "--no-plots"]
    for k, v in params:
        args += ["--set", f"{k}={v!r}"]
    assert main(args) == 0
    with open(out / "results.csv", newline="") as fh:
        r = csv.reader(fh)
        names = next(r)
        table = np.array([[float(c) for c in row] for row in r])
    return {n: table[:, i] for i, n in enumerate(names)}


def test_grid_members_equal_single_runs_with_the_same_set(grid, fmu_dir, tmp_path):
    f, out, rc = grid
    assert rc == 0
    df = pd.read_parquet(out / "batch.parquet")
    assert len(df) == 12 and set(df["verdict"]) == {"completed"}
    summary = json.loads((out / "batch.json").read_text())
    assert summary["status"] == "finished" and summary["verdicts"] == {"completed": 12}
    assert summary["executor"] == "local pool, 2 worker processes"
    for m in load_batch(f).members():
        row = df.iloc[m.index]
        assert row["id"] == m.id and (out / "members" / m.id / "results.csv").is_file()
        r = _single_run(fmu_dir, tmp_path / f"single{m.index}", m.parameters)
        # the metrics as defined in docs/batches.md, computed here from the single run's results.csv
        assert row["pitch_peak"] == pytest.approx(np.abs(r["sc.pitch"]).max(), rel=1e-12, abs=0)
        assert row["tip_final"] == pytest.approx(r["sc.B1.tip"][-1], rel=1e-12, abs=0)
        assert row["length_at"] == pytest.approx(np.interp(B1_LENGTH_AT, r["time"], r["sc.B1.length"]), rel=1e-12)
        assert row["pitch_min"] == pytest.approx(r["sc.pitch"][r["time"] >= 2.0].min(), rel=1e-12, abs=0)
        duration = dict(m.parameters)["sc.B1.deploy_duration"]
        assert row["length_at"] == pytest.approx(3.0 + 6.7 * B1_LENGTH_AT / duration, rel=1e-9)
        if dict(m.parameters)["sc.pitch0"] == 0.01:
            assert row["pitch_peak"] >= 0.01             # starts at 0.01 rad


def test_the_table_reads_back_from_parquet_and_csv(grid):
    _, out, _ = grid
    pq = pd.read_parquet(out / "batch.parquet")
    from_csv = pd.read_csv(out / "batch.csv")
    assert list(pq.columns) == ["index", "id", "sc.B1.deploy_duration", "sc.pitch0", "sc.pitch_rate0", "pitch_peak",
                                "tip_final", "length_at", "pitch_min", "verdict", "message", "time_reached",
                                "wall_time_s"]
    for c in pq.columns:
        if pq[c].dtype.kind == "f":
            assert np.array_equal(pq[c].to_numpy(), from_csv[c].to_numpy(dtype=float))   # shortest round trip
        else:
            assert list(pq[c]) == list(from_csv[c])
    # each member's record holds the same values
    for row in pq.itertuples(index=False):
        rec = json.loads((out / "members" / row.id / "member.json").read_text())
        assert rec["metrics"]["pitch_peak"] == row.pitch_peak and rec["verdict"] == row.verdict
    import pyarrow.parquet as papq

    meta = json.loads(papq.read_schema(out / "batch.parquet").metadata[b"flexfmu.batch"])
    assert meta["members"] == 12 and meta["name"] == "grid"


def test_dask_local_gives_identical_rows(grid, fmu_dir, tmp_path):
    pytest.importorskip("distributed")
    f, out, _ = grid
    # in a fresh process, as a user runs it: inside this long test session (hundreds of FMU
    # instances loaded and freed before) the LocalCluster's worker processes were seen not to
    # come up (an open problem, noted in the issue); the pool then fails instead of waiting forever
    r = subprocess.run([sys.executable, "-m", "flexfmu.cli", "batch", str(f), "--out", str(tmp_path / "dask"),
                        "--workers", "2", "--dask", "local", "--fmus", str(fmu_dir), "--no-plots"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    a, b = pd.read_parquet(out / "batch.parquet"), pd.read_parquet(tmp_path / "dask" / "batch.parquet")
    pd.testing.assert_frame_equal(_rows(a), _rows(b), check_exact=True)
    assert json.loads((tmp_path / "dask" / "batch.json").read_text())["executor"].startswith("Dask LocalCluster")


def test_plots_of_metrics_against_parameters(grid):
    _, out, _ = grid
    summary = json.loads((out / "batch.json").read_text())
    assert sorted(summary["plots"]) == sorted(f"plots/{m}.png" for m in ("pitch_peak", "tip_final", "length_at",
                                                                          "pitch_min"))
    assert all((out / p).stat().st_size > 5000 for p in summary["plots"])


ISOLATION = f"""\
scenario = "{B1}"
[[parameters.zip]]
"sc.B1.deploy_duration" = [600.0, -300.0, 600.0, "abc", 600.0]
"sc.pitch_rate0" = [0.0, 0.0, 0.2, 0.0, 0.0]
"experiment.stop_time" = [10.0, 10.0, 10.0, 10.0, 2700.0]
[metrics]
pitch_peak = {{ variable = "sc.pitch", stat = "peak" }}
"""


def _kill_worker_of(folder: Path, deadline: float, done: list) -> None:
    """SIGKILL the worker process running the member in ``folder`` once its results start."""
    manifest = folder / ".flexfmu-run.json"
    while time.monotonic() < deadline:
        try:
            if (folder / "results.csv").stat().st_size > 0:
                os.kill(json.loads(manifest.read_text())["pid"], signal.SIGKILL)
                done.append(True)
                return
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.005)


def test_failed_members_are_recorded_and_the_others_complete(fmu_dir, tmp_path, capsys):
    f = _write(tmp_path, "iso.toml", ISOLATION)
    members = load_batch(f).members()
    out = tmp_path / "out"
    killed: list = []
    watcher = threading.Thread(target=_kill_worker_of, args=(out / "members" / members[4].id,
                                                              time.monotonic() + 120, killed), daemon=True)
    watcher.start()
    rc = main(["batch", str(f), "--out", str(out), "--workers", "2", "--fmus", str(fmu_dir), "--no-plots"])
    watcher.join()
    assert killed
    df = pd.read_parquet(out / "batch.parquet")
    assert list(df["verdict"]) == ["completed", "failed", "tumbled", "invalid", "crashed"]
    assert rc == 3                                          # failed + invalid + crashed
    msg = list(df["message"])
    # the refusal in the words of the native FMU (the default kind) or of the pythonfmu FMU
    assert ("parameter B1.deploy_duration = -300 s: must be > 0" in msg[1]
            or "members[0] (B1).deploy.duration: must be > 0, got -300.0" in msg[1]), msg[1]
    assert "tumbled at t = 8 s: |sc.pitch|" in msg[2]
    assert "sc.B1.deploy_duration is a Real parameter: give a number, got 'abc'" in msg[3]
    assert "(set by override sc.B1.deploy_duration='abc')" in msg[3]
    assert "killed by SIGKILL" in msg[4]
    assert df["time_reached"][0] == 10.0 and df["pitch_peak"][2] > 1.5707963
    assert np.isnan(df["pitch_peak"][1]) and np.isnan(df["pitch_peak"][3]) and np.isnan(df["pitch_peak"][4])
    # a parameter of numbers and a string is stored as text, said in the summary
    assert list(df["sc.B1.deploy_duration"]) == ["600.0", "-300.0", "600.0", "abc", "600.0"]
    summary = json.loads((out / "batch.json").read_text())
    assert summary["parameters_as_text"] == ["sc.B1.deploy_duration"]
    assert [x["index"] for x in summary["failed"]] == [1, 3, 4]
    printed = capsys.readouterr().out
    assert "crashed" in printed and "#4 " in printed and "killed by SIGKILL" in printed


SLOW = f"""\
scenario = "{B1}"
[set]
"experiment.stop_time" = 1200.0
[parameters.grid]
"sc.pitch0" = {{ start = 0.0, stop = 0.005, num = 6 }}
[metrics]
pitch_final = {{ variable = "sc.pitch", stat = "final" }}
"""


def test_an_interrupted_batch_resumes_without_rerunning_complete_members(fmu_dir, tmp_path):
    f = _write(tmp_path, "slow.toml", SLOW)
    out = tmp_path / "out"
    members = load_batch(f).members()
    cmd = [sys.executable, "-m", "flexfmu.cli", "batch", str(f), "--out", str(out), "--workers", "1",
           "--fmus", str(fmu_dir), "--no-plots"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while len(list(out.glob("members/*/member.json"))) < 2 and time.monotonic() - t0 < 120:
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    so, se = p.communicate(timeout=120)
    assert p.returncode == 130, (so, se)
    summary = json.loads((out / "batch.json").read_text())
    assert summary["status"] == "interrupted" and "INTERRUPTED" in so
    df = pd.read_parquet(out / "batch.parquet")
    done = [m for m in members if df["verdict"][m.index] == "completed"]
    assert 2 <= len(done) < 6 and "pending" in set(df["verdict"])
    stamps = {m.id: [(out / "members" / m.id / n).stat().st_mtime_ns for n in ("results.csv", "member.json")]
              for m in done}
    assert main(["batch", str(f), "--out", str(out), "--workers", "1", "--fmus", str(fmu_dir), "--no-plots"]) == 0
    for m in done:
        assert [(out / "members" / m.id / n).stat().st_mtime_ns for n in ("results.csv", "member.json")] \
            == stamps[m.id]
    summary = json.loads((out / "batch.json").read_text())
    assert summary["skipped_complete"] == len(done) and summary["run"] == 6 - len(done)
    assert summary["verdicts"] == {"completed": 6}
    final = pd.read_parquet(out / "batch.parquet")["pitch_final"]
    assert np.all(np.isfinite(final)) and final.is_unique
    # --force reruns them all
    assert main(["batch", str(f), "--out", str(out), "--workers", "1", "--fmus", str(fmu_dir), "--no-plots",
                 "--force"]) == 0
    m = done[0]
    assert (out / "members" / m.id / "member.json").stat().st_mtime_ns > stamps[m.id][1]


RANDOM = f"""\
scenario = "{B1}"
[set]
"experiment.stop_time" = 5.0
[parameters.random]
seed = 42
count = 4
method = "lhs"
"sc.pitch0" = {{ dist = "uniform", low = -0.01, high = 0.01 }}
"sc.roll0" = {{ dist = "normal", mean = 0.0, std = 0.01 }}
[metrics]
pitch_final = {{ variable = "sc.pitch", stat = "final" }}
roll_peak = {{ variable = "sc.roll", stat = "peak" }}
"""


def test_the_same_seed_gives_the_same_members_with_1_and_2_workers(fmu_dir, tmp_path):
    f = _write(tmp_path, "mc.toml", RANDOM)
    one = flexfmu.batch(f, out=tmp_path / "one", workers=1, fmus=fmu_dir)
    two = flexfmu.batch(str(f), out=tmp_path / "two", workers=2, fmus=fmu_dir)
    pd.testing.assert_frame_equal(_rows(one), _rows(two), check_exact=True)
    assert set(one["verdict"]) == {"completed"} and one["sc.pitch0"].is_unique
    assert one.attrs["batch"]["executor"] == "local pool, 1 worker process"
    assert two.attrs["batch"]["executor"] == "local pool, 2 worker processes"
    # the recorded starting angles are the drawn values
    for row in one.to_dict("records"):
        rec = json.loads((tmp_path / "one" / "members" / row["id"] / "member.json").read_text())
        assert dict(rec["parameters"])["sc.roll0"] == row["sc.roll0"]
    assert (tmp_path / "one" / "plots" / "roll_peak-hist.png").is_file()


def test_flexfmu_run_returns_arrays_in_memory_and_writes_nothing(fmu_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = flexfmu.run(str(B1), {"experiment.stop_time": 5.0, "sc.pitch0": 0.01}, fmus=fmu_dir)
    assert res.verdict == "completed" and res.path is None
    assert list(os.listdir(tmp_path)) == []
    d = res.data
    assert d.dtype.names[:3] == ("time", "sc.pitch", "sc.roll")
    assert list(d["time"]) == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert d["sc.pitch"][0] == 0.01                               # the start value set by the override
    assert res.summary["outputs"]["sc.pitch"]["final"] == d["sc.pitch"][-1]
    assert res.summary["stop_time"] == 5.0
    # "NAME=VALUE" strings, and out= writes what `flexfmu run` writes
    res2 = flexfmu.run(str(B1), ["experiment.stop_time=5", "sc.pitch0=0.01"], fmus=fmu_dir, out=tmp_path / "o")
    assert res2.path == tmp_path / "o" / "results.csv" and np.array_equal(res2.data, d)
