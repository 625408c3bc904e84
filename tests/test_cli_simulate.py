"""`flexfmu simulate` and friends, run as a user runs them."""
import csv
import json

import numpy as np
import pytest

from rhs_helpers import rhs_function

from flexfmu.cli import main


def _read(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    head = rows[0]
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    return head, data


def test_simulate_sfu_writes_results(tmp_path, capsys):
    rc = main(["simulate", "sfu", "--stop-time", "60", "--interval", "5", "--out", str(tmp_path)])
    assert rc == 0
    assert str(tmp_path / "results.csv") in capsys.readouterr().out
    head, data = _read(tmp_path / "results.csv")
    assert head[:4] == ["time", "pitch", "roll", "yaw"]
    assert data[:, 0] == pytest.approx(np.arange(0, 61, 5.0))
    # constant-velocity deployment 3 -> 9.7 m in 600 s
    assert data[-1, head.index("B1.length")] == pytest.approx(3.0 + 6.7 * 60 / 600, rel=1e-12)
    # symmetric in-plane deployment excites pitch only: roll and yaw stay zero by symmetry
    assert np.abs(data[:, head.index("roll")]).max() < 1e-12
    assert np.abs(data[:, head.index("pitch")]).max() > 1e-5
    meta = json.loads((tmp_path / "simulate.json").read_text())
    assert meta["status"] == 0 and meta["units"]["pitch"] == "rad"


def test_simulate_overrides_initial_tip(tmp_path):
    rc = main(["simulate", "pmc", "--set", "Bc.tip_y=0.01", "--stop-time", "2", "--interval", "1",
               "--out", str(tmp_path)])
    assert rc == 0
    head, data = _read(tmp_path / "results.csv")
    assert data[0, head.index("Bc.tip_y")] == pytest.approx(0.01, rel=1e-12)
    assert data[0, head.index("Bc.tip_z")] == 0.0


@pytest.mark.parametrize("args, words", [
    (["simulate", "nosuch", "--stop-time", "10"], ["nosuch", "sfu", "pmc"]),
    (["simulate", "sfu", "--set", "B1.deploy.from=-1", "--stop-time", "10"], ["deploy.from", "B1"]),
    (["simulate", "sfu", "--set", "B7.length=2", "--stop-time", "10"], ["B7"]),
    (["simulate", "sfu", "--set", "pitch", "--stop-time", "10"], ["NAME=VALUE"]),
    (["simulate", "sfu", "--stop-time", "-5"], ["--stop-time", "> 0", "-5"]),
])
def test_bad_input_exits_2_naming_the_problem(args, words, tmp_path, capsys):
    rc = main(args + ["--out", str(tmp_path)])
    assert rc == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err


def test_describe_and_list(capsys):
    assert main(["describe", "--list"]) == 0
    assert set(capsys.readouterr().out.split()) >= {"sfu", "pmc"}
    assert main(["describe", "pmc"]) == 0
    out = capsys.readouterr().out
    assert "N_q = 3 + 12" in out and "Bc.y1" in out


def test_linearize_writes_matrices(tmp_path, capsys):
    assert main(["linearize", "sfu", "--out", str(tmp_path)]) == 0
    z = np.load(tmp_path / "linear.npz")
    assert z["A"].shape == (10, 10) and z["B"].shape == (10, 5)


def test_interrupted_simulation_keeps_what_it_computed(monkeypatch):
    """Ctrl-C in the middle of a run: status -2 and the samples of the chunks before it."""
    import flexfmu.simulate as sim
    from flexfmu.config import load_spacecraft
    from flexfmu.dynamics.structure import build
    from flexfmu.simulate import simulate

    sc = load_spacecraft("sfu")
    model = build(sc)
    core = rhs_function(model)              # the Python driver, on the compiled right-hand side (fast)

    def real(model_, t, *a, **k):
        return core(t, *a, **k)

    def interrupting(model_, t, *a, **k):
        if t > 300.0:
            raise KeyboardInterrupt
        return real(model_, t, *a, **k)

    monkeypatch.setattr(sim, "derivative", interrupting)
    res = simulate(model, sc.orbit.to_orbit(), 1000.0, output_interval=10.0, engine="python")
    assert res.status == -2 and "interrupted" in res.message
    # the samples of every step before the interruption (the step that crossed t = 300 s is lost)
    assert 250.0 <= res.t[-1] <= 300.0 and res.t[0] == 0.0
    assert res.t_reached <= 300.0 and res.t[-1] <= res.t_reached          # no right-hand side past 300 s succeeded
    assert res.message == f"interrupted at t = {res.t_reached:.6g} s"


def test_csv_rows_are_what_csv_writer_writes_with_shortest_repr(tmp_path):
    """The fast row writer gives byte for byte csv.writer's output of repr(float) values,
    non-finite values, -0.0, subnormals and empty chunks included (read back exactly)."""
    import io

    from flexfmu.simulate import CsvWriter

    t = np.array([0.0, 0.1, 1e-300, 2700.0])
    y = np.array([[1.0, -0.0, np.nan], [np.inf, 1e-17, 3.0], [5e-324, 2.0, 1 / 3], [0.1, 0.2, 0.3]])
    path = tmp_path / "r.csv"
    with CsvWriter(path, ["a", "b", "c"]) as w:
        w.write(t, y)
        w.write(t[:0], y[:0])
        w.write(t[:1], y[:1])
    buf = io.StringIO()
    cw = csv.writer(buf)
    cw.writerow(["time", "a", "b", "c"])
    rows = [[repr(float(ti))] + [repr(float(v)) for v in row] for ti, row in zip(t, y)]
    cw.writerows(rows + rows[:1])
    with open(path, newline="") as f:
        assert f.read() == buf.getvalue()
    back = np.genfromtxt(path, delimiter=",", skip_header=1)
    np.testing.assert_array_equal(back[:4, 1:], y)
