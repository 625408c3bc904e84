"""Catalogue: bad input to `flexfmu plot RESULTS.csv` and to the progress setting. Each case:
the outcome class (bad input, exit 2, naming the file and what; or legal, exit 0) and a
fragment of the message."""
from __future__ import annotations

import pytest

from flexfmu.cli import main

GOOD = "time,pitch,B1.tip\n0,0.01,0\n1,0.02,1e-6\n2,0.01,-1e-6\n"

CASES = [
    # id, file text (None: no file), extra argv, exit code, fragment of stderr (or stdout for legal)
    ("missing-file", None, [], 2, "results.csv: cannot read it"),
    ("first-column-not-time", "t,pitch\n0,1\n", [], 2, "header: the first column must be 'time', got 't'"),
    ("only-time", "time\n0\n1\n", [], 2, "header: no column besides 'time'"),
    ("text-in-a-row", "time,pitch\n0,abc\n", [], 2, "rows: not a table of numbers"),
    ("ragged-row", "time,pitch\n0,1\n1,2,3\n", [], 2, "rows: not a table of numbers"),
    ("no-rows", "time,pitch\n", [], 2, "rows: no rows: nothing to plot"),
    ("vars-no-match", GOOD, ["--vars", "roll"], 2, "--vars: 'roll' matches no column"),
    ("vars-typo-suggests", GOOD, ["--vars", "pich"], 2, "did you mean pitch?"),
    ("vars-pattern-legal", GOOD, ["--vars", "B*.tip"], 0, "wrote tips.png, variables.png, report.html in "),
    ("nothing-to-draw-legal", "time,energy\n0,1\n1,1\n", [], 0, "wrote report.html in "),
]


@pytest.mark.parametrize("text, extra, code, fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_plot_input(text, extra, code, fragment, tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    csv = run / "results.csv"
    if text is not None:
        csv.write_text(text)
    assert main(["plot", str(csv), *extra]) == code
    io = capsys.readouterr()
    if code == 2:
        assert "in the results file:" in io.err and str(csv) in io.err and fragment in io.err
        assert "Traceback" not in io.err
    else:
        assert io.out.strip().splitlines()[-1].startswith(fragment)
        assert str(tmp_path / "run-plots") in io.out


def test_an_unreadable_summary_beside_the_results_is_named(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "results.csv").write_text(GOOD)
    (run / "summary.json").write_text("{not json")
    assert main(["plot", str(run / "results.csv")]) == 2
    err = capsys.readouterr().err
    assert f"{run / 'summary.json'}: unreadable JSON" in err


@pytest.mark.parametrize("value", ["x", "-1", "nan"], ids=["text", "negative", "nan"])
def test_a_bad_progress_gap_is_named(value, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("FLEXFMU_PROGRESS_GAP", value)
    assert main(["simulate", "sfu", "--stop-time", "1", "--no-plots", "--out", str(tmp_path / "o")]) == 2
    assert f"environment variable FLEXFMU_PROGRESS_GAP={value!r}: expected a number of seconds >= 0" in \
        capsys.readouterr().err
