"""The plots, report and terminal output of the commands: `simulate` (with and without
--no-plots), `run` of a tumbling spacecraft, `plot RESULTS.csv`, `describe`, `linearize`,
and the progress lines of a piped run."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexfmu.plots as plots
from flexfmu.cli import main

ROOT = Path(__file__).resolve().parents[2]
B1 = ROOT / "scenarios" / "B1-sfu-deploy-in-plane.toml"


@pytest.fixture
def figures(monkeypatch):
    """The (path, figure) pairs every write_run_plots call of the test wrote, by file name."""
    seen = {}
    real = plots.write_run_plots

    def capture(*a, **kw):
        written = real(*a, **kw)
        seen.update({w.path.name: w for w in written})
        return written

    monkeypatch.setattr(plots, "write_run_plots", capture)
    return seen


def _last_line(text: str) -> str:
    return text.strip().splitlines()[-1]


def test_simulate_writes_the_three_figures_and_the_report(tmp_path, capsys, figures):
    out = tmp_path / "sfu"
    assert main(["simulate", "sfu", "--set", "pitch=0.01", "--stop-time", "60", "--interval", "0.25",
                 "--out", str(out)]) == 0
    line = _last_line(capsys.readouterr().out)
    assert line.startswith(f"wrote {out / 'results.csv'} (241 samples to t = 60 s")
    assert "simulate.json, libration.png, tips.png, modes.png, report.html in " + str(out) in line
    summary = json.loads((out / "simulate.json").read_text())
    assert summary["files"][2:] == ["libration.png", "tips.png", "modes.png", "report.html"]
    assert "plot_error" not in summary
    lib, tips, modes = (figures[n].figure for n in ("libration.png", "tips.png", "modes.png"))
    assert all((out / n).read_bytes()[:4] == b"\x89PNG" for n in ("libration.png", "tips.png", "modes.png"))
    assert len(lib.axes) == 3 and [len(ax.get_lines()) for ax in lib.axes] == [1, 1, 1]
    pitch = lib.axes[0].get_lines()[0].get_ydata()
    assert pitch[0] == pytest.approx(np.degrees(0.01))                 # the initial pitch, in degrees
    assert lib.axes[-1].get_xlabel() == "time [s]"                    # 60 s < 0.05 orbit
    # B1 and its mirror B2 in one panel, the deploying lengths (3 m + 6.7 m / 600 s x t) on its twin
    assert len(tips.axes) == 2
    assert [ln.get_label() for ln in tips.axes[0].get_lines()] == ["B1.tip", "B2.tip"]
    L = tips.axes[1].get_lines()[0].get_ydata()
    assert L[0] == pytest.approx(3.0) and L[-1] == pytest.approx(3.0 + 6.7 * 60 / 600)
    # modes: B1.z1, B2.z1 against time; their spectra with the linear model's frequencies marked
    assert len(modes.axes) == 2 and len(modes.axes[0].get_lines()) == 2
    labels = [ln.get_label() for ln in modes.axes[1].get_lines()]
    assert "linear model, t = 0 s" in labels and "linear model, t = 60 s" in labels
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 3 and "sfu: <span class=\"ok\">completed</span>" in html
    assert "spacecraft description (sfu.toml)" in html and "#   pitch = 0.01" in html


def test_simulate_no_plots_writes_results_and_summary_only(tmp_path, capsys):
    out = tmp_path / "np"
    assert main(["simulate", "sfu", "--stop-time", "10", "--no-plots", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["results.csv", "simulate.json"]
    assert " simulate.json in " in _last_line(capsys.readouterr().out)


def test_a_tumbling_run_says_so_in_every_title_and_the_report(fmu_dir, tmp_path, capsys, figures):
    out = tmp_path / "tumble"
    rc = main(["run", str(B1), "--set", "sc.pitch_rate0=0.01", "--stop-time", "400", "--fmus", str(fmu_dir),
               "--python", "--out", str(out)])          # the session's pythonfmu FMUs: nothing to build
    assert rc == 0                                         # a tumble is a verdict, not an error
    summary = json.loads((out / "summary.json").read_text())
    assert summary["verdict"] == "tumbled"
    t_end = summary["time_reached"]
    assert 150 < t_end < 180                               # pitch 0.01 rad/s reaches 90 deg near 157 s
    for name in ("libration.png", "tips.png"):
        fig = figures[name].figure
        assert f"TUMBLED at t = {t_end:.6g} s" in fig._suptitle.get_text()
        marks = [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_label().startswith("tumbled at")]
        assert marks and marks[0].get_xdata()[0] == pytest.approx(t_end)      # seconds axis (< 0.05 orbit)
    line = _last_line(capsys.readouterr().out)
    assert line == (f"wrote results.csv, summary.json, libration.png, tips.png, report.html in {out}: "
                    f"{summary['message']}")
    assert "(tumbled" not in line                          # the verdict once, not "tumbled (tumbled ...)"
    html = (out / "report.html").read_text()
    assert '<span class="bad">tumbled</span>' in html and "B1-sfu-deploy-in-plane.toml" in html


def test_plot_replots_a_results_file_with_chosen_variables(tmp_path, capsys, figures):
    out = tmp_path / "s"
    assert main(["simulate", "sfu", "--stop-time", "30", "--no-plots", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["plot", str(out / "results.csv"), "--vars", "B*.length", "pitch"]) == 0
    dest = tmp_path / "s-plots"
    assert _last_line(capsys.readouterr().out) == f"wrote libration.png, variables.png, report.html in {dest}"
    assert [len(ax.get_lines()) for ax in figures["libration.png"].figure.axes] == [1]
    assert (dest / "variables.png").stat().st_size > 5000
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["results.csv", "simulate.json"]


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "sfu", "--set", "pitch", "--stop-time", "1"], "1 problem in the command line:\n  --set 'pitch'"),
    (["simulate", "sfu", "--set", "nosuch=1", "--stop-time", "1"], "1 problem in the spacecraft description:"),
    (["run", str(B1), "--set", "experiment.nosuch=1", "--stop-time", "1"], "in the scenario:"),
], ids=["simulate-bad-set", "simulate-unknown-override", "run-unknown-experiment-key"])
def test_error_headings_name_the_kind_of_input(argv, fragment, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "in the description" not in err


def test_describe_counts_quadrature_points_per_member_and_over_a_deployment(capsys):
    assert main(["describe", "sfu"]) == 0
    out = capsys.readouterr().out
    assert "49 quadrature points (1 fixed, 48 on deploying members" in out
    assert "quadrature points per member: central body 1, B1 24 (deploying 3 -> 9.7 m), B2 24" in out
    assert main(["describe", "pmc"]) == 0
    out = capsys.readouterr().out
    total = int(re.search(r"(\d+) quadrature points", out).group(1))
    per = re.search(r"quadrature points per member: (.*)", out).group(1)
    counts = [int(x) for x in re.findall(r" (\d+)(?:,|$)", per)]
    assert len(counts) == 10 and sum(counts) == total == 229        # the parts add up to the model's


def test_linearize_ends_with_the_file_it_wrote(tmp_path, capsys):
    assert main(["linearize", "sfu", "--out", str(tmp_path)]) == 0
    line = _last_line(capsys.readouterr().out)
    assert line.startswith(f"wrote {tmp_path / 'linear.npz'}: A (10, 10)")
    assert (tmp_path / "linear.npz").is_file()


def test_progress_lines_in_a_piped_run(tmp_path):
    """stderr a pipe: whole lines, each with percent, simulated time and time spent; the time to
    go on all but the last.  FLEXFMU_PROGRESS_GAP=0: a line at every 10 % mark."""
    env = dict(os.environ, FLEXFMU_PROGRESS_GAP="0")
    r = subprocess.run([sys.executable, "-m", "flexfmu.cli", "simulate", "sfu", "--stop-time", "40", "--no-plots",
                        "--out", str(tmp_path / "p")], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("flexfmu: ") and "%" in ln]
    pat = re.compile(r"^flexfmu: +(\d+) % \(t = ([0-9.e+-]+) s of 40 s\), [0-9.]+ s elapsed(, ~\d+ s to go)?$")
    assert all(pat.match(ln) for ln in lines), lines
    marks = [int(pat.match(ln).group(1)) for ln in lines]
    assert [m for m in marks if m % 10 == 0][-10:] == list(range(10, 101, 10))
    assert all(pat.match(ln).group(3) for ln in lines[:-1]) and pat.match(lines[-1]).group(3) is None
    assert float(pat.match(lines[0]).group(2)) == pytest.approx(40 * marks[0] / 100, rel=0.05)
    assert "\r" not in r.stderr                           # no bar drawn into a pipe
