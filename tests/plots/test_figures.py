"""The figures of a run, read back from the Figure objects the plot functions return:
panels, lines, styles, time axis, spectra, verdict titles (synthetic recordings: no run)."""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu.config import load_spacecraft
from flexfmu.plots import LinearMarks, RunInfo, plot_libration, plot_modes, plot_tips, write_run_plots
from flexfmu.plots import groups, style
from flexfmu.plots.modes import alias, peak, spectrum

PERIOD = 5400.0


def _data_lines(ax):
    """The lines of the data (not the event marker, an axvline: two points at one x)."""
    return [ln for ln in ax.get_lines() if not (len(ln.get_xdata()) == 2 and ln.get_xdata()[0] == ln.get_xdata()[1])]


def _recording(names, t, f):
    return np.column_stack([f(k, t) for k in range(len(names))])


def test_libration_one_panel_per_angle_in_degrees_and_seconds_below_005_orbit():
    t = np.linspace(0.0, 111.0, 112)                      # 0.0206 orbit: seconds below, orbits on top
    names = ["pitch", "roll", "yaw", "B1.tip"]
    Y = _recording(names, t, lambda k, t: 0.01 * (k + 1) * np.sin(t / 20))
    fig = plot_libration(t, names, Y, RunInfo("pmc", orbit_period=PERIOD))
    assert len(fig.axes) == 3 and [len(ax.get_lines()) for ax in fig.axes] == [1, 1, 1]
    assert [ax.get_ylabel() for ax in fig.axes] == ["pitch [deg]", "roll [deg]", "yaw [deg]"]
    y = fig.axes[1].get_lines()[0].get_ydata()
    assert np.max(np.abs(y)) == pytest.approx(np.degrees(0.02) * np.max(np.abs(np.sin(t / 20))))   # rad -> deg
    assert fig.axes[-1].get_xlabel() == "time [s]"
    top = fig.axes[0].child_axes[0]                          # the secondary axis: orbits
    assert top.get_xlabel() == "time [orbits]"
    assert fig._suptitle.get_text() == "pmc: libration" and fig._suptitle.get_color() == "black"


def test_libration_in_orbits_beyond_005_orbit_with_seconds_on_top():
    t = np.linspace(0.0, 2700.0, 100)
    fig = plot_libration(t, ["sc.pitch"], 0.1 * np.sin(t / 500)[:, None], RunInfo("B1", orbit_period=PERIOD))
    assert len(fig.axes) == 1
    assert fig.axes[0].get_xlabel() == "time [orbits]"
    assert fig.axes[0].get_lines()[0].get_xdata()[-1] == pytest.approx(0.5)
    assert fig.axes[0].child_axes[0].get_xlabel() == "time [s]"


def test_tumbled_run_says_so_in_the_title_with_a_marker_at_its_time():
    t = np.linspace(0.0, 164.0, 165)
    names = ["sc.pitch", "sc.roll", "sc.yaw", "sc.B1.tip", "sc.B2.tip"]
    Y = _recording(names, t, lambda k, t: (0.0096 * t if k == 0 else 1e-6 * np.sin(t)))
    info = RunInfo("B1", "tumbled", "tumbled at t = 164 s: |sc.pitch| = 1.57 > 1.5708", 164.0, PERIOD)
    for fig in (plot_libration(t, names, Y, info), plot_tips(t, names, Y, info)):
        title = fig._suptitle
        assert "TUMBLED at t = 164 s" in title.get_text() and title.get_color() == "tab:red"
        for ax in fig.axes:
            if ax.get_lines() and ax.get_ylabel() != "length [m]":
                marks = [ln for ln in ax.get_lines() if ln not in _data_lines(ax)]
                assert len(marks) == 1 and marks[0].get_xdata()[0] == pytest.approx(164.0)   # seconds axis
    completed = plot_libration(t, names, Y, RunInfo("B1", orbit_period=PERIOD))
    assert "TUMBLED" not in completed._suptitle.get_text() and all(len(_data_lines(ax)) == len(ax.get_lines())
                                                                   for ax in completed.axes)


def test_tips_one_panel_per_member_group_of_the_pmc_mirrors_in_distinct_styles():
    sc = load_spacecraft("pmc")
    names = ["Bc.tip_y", "Bc.tip_z", "B1.tip_y", "B1.tip_z"] + [f"B{i}.tip" for i in range(2, 10)]
    names += ["B2.length", "B3.length"]                         # fixed lengths: said beside the group
    t = np.linspace(0.0, 111.0, 300)
    Y = _recording(names, t, lambda k, t: 11.5 + 0 * t if k >= 12 else 1e-3 * np.sin((k + 1) * t / 10))
    fig = plot_tips(t, names, Y, RunInfo("pmc", orbit_period=PERIOD), groups.from_description(sc))
    panels = [[ln.get_label() for ln in ax.get_lines()] for ax in fig.axes]
    assert panels == [["Bc.tip_y", "Bc.tip_z"], ["B1.tip_y", "B1.tip_z"], ["B2.tip", "B3.tip"],
                      ["B4.tip", "B5.tip"], ["B6.tip", "B7.tip", "B8.tip", "B9.tip"]]
    for ax in fig.axes:                                       # every line of a panel: its own colour and style
        lines = ax.get_lines()
        assert len({ln.get_linestyle() for ln in lines}) == len(lines)
        assert len({tuple(ln.get_color()) for ln in lines}) == len(lines)
    assert "B2, B3 (11.5 m each)" in fig.axes[2].get_ylabel()
    y = fig.axes[0].get_lines()[0].get_ydata()
    assert np.max(np.abs(y)) == pytest.approx(1e3 * np.max(np.abs(Y[:, 0])))         # m -> mm


def test_tips_legend_outside_the_data_and_lengths_on_a_twin_axis_while_deploying():
    t = np.linspace(0.0, 2700.0, 500)
    names = ["B1.tip", "B2.tip", "B1.length", "B2.length"]
    L = np.clip(3.0 + 6.7 * t / 600.0, 3.0, 9.7)
    Y = np.column_stack([1e-5 * np.sin(t), -1e-5 * np.sin(t), L, L])
    fig = plot_tips(t, names, Y, RunInfo("sfu", orbit_period=PERIOD), groups.from_description(load_spacecraft("sfu")))
    assert len(fig.axes) == 2                                  # one panel (B1 and its mirror B2) + its twin
    ax, twin = fig.axes
    assert [ln.get_label() for ln in twin.get_lines()] == ["B1 length", "B2 length"]
    assert twin.get_lines()[0].get_ydata()[-1] == pytest.approx(9.7) and twin.get_ylabel() == "length [m]"
    assert ax.get_lines()[0].get_linestyle() != ax.get_lines()[1].get_linestyle()
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    assert legend.x0 > twin.get_window_extent().x1 - 1            # right of the panel and of the twin's ticks
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["B1.tip", "B2.tip", "B1 length", "B2 length"]


@pytest.mark.parametrize("n", [3, 10, 12, 20, 37])
def test_colours_never_repeat_within_a_panel(n):
    c = style.colours(n)
    assert len(c) == n and len(set(c)) == n


def test_fallback_groups_without_a_description():
    members = ["Bc", "B1"] + [f"B{i}" for i in range(2, 12)]
    comps = {"Bc": 2, "B1": 2}
    assert groups.fallback(members, comps) == [("Bc",), ("B1",), ("B2", "B3", "B4", "B5"),
                                               ("B6", "B7", "B8", "B9"), ("B10", "B11")]


def test_spectrum_of_a_sine_on_a_bin_peaks_at_its_frequency_with_its_amplitude():
    dt, n = 0.5, 1024
    t = dt * np.arange(n)
    f0 = 50 / (n * dt)                                          # exactly on bin 50
    f, amp = spectrum(0.003 * np.sin(2 * np.pi * f0 * t) + 0.1, dt)
    assert peak(f, amp) == pytest.approx(f0)
    assert amp[50] == pytest.approx(0.003, rel=1e-3)            # Hann window, amplitude-normalised


def test_alias_folds_a_mode_above_nyquist_into_the_spectrum():
    assert alias(0.242, 5.4) == pytest.approx(0.242 - 1 / 5.4)  # the SFU pedal at 5.4 s samples
    assert alias(0.05, 5.4) == pytest.approx(0.05)


def test_modes_time_panel_and_spectrum_with_the_linear_models_frequencies():
    dt, n = 0.25, 800
    t = dt * np.arange(n)
    f1, f2 = 40 / (n * dt), 90 / (n * dt)                      # 0.2 and 0.45 Hz, on bins
    names = ["pitch", "B1.z1", "B2.z1", "B1.tip"]
    Y = np.column_stack([0 * t, 1e-3 * np.sin(2 * np.pi * f1 * t), 2e-3 * np.sin(2 * np.pi * f2 * t), 0 * t])
    marks = [LinearMarks("linear model, t = 0 s", (1e-4, f1, f2, 3.0))]    # 1e-4: below resolution; 3 Hz: aliased
    fig = plot_modes(t, names, Y, RunInfo("sfu"), marks, known=["B1.z1", "B2.z1"])
    assert len(fig.axes) == 2
    top, fft = fig.axes
    assert [ln.get_label() for ln in top.get_lines()] == ["B1.z1", "B2.z1"]
    labels = [ln.get_label() for ln in fft.get_lines()]
    assert f"B1.z1: peak {f1:.4g} Hz" in labels and f"B2.z1: peak {f2:.4g} Hz" in labels
    peaks = [ln for ln in fft.get_lines() if ln.get_marker() == "v"]
    assert sorted(float(p.get_xdata()[0]) for p in peaks) == pytest.approx([f1, f2])
    vlines = [ln for ln in fft.get_lines() if ln.get_linestyle() in ("--", ":") and ln.get_marker() != "v"
              and len(ln.get_xdata()) == 2 and ln.get_xdata()[0] == ln.get_xdata()[1]]
    dashed = sorted(float(v.get_xdata()[0]) for v in vlines if v.get_linestyle() == "--")
    dotted = sorted(float(v.get_xdata()[0]) for v in vlines if v.get_linestyle() == ":")
    assert dashed == pytest.approx([f1, f2])                       # in range; 1e-4 Hz is below the resolution
    assert dotted == pytest.approx([alias(3.0, dt)]) and alias(3.0, dt) == pytest.approx(1.0)
    assert "above Nyquist 2 Hz" in fft.get_title(loc="left")
    assert fft.get_xlim()[1] <= 2.0                                  # the spectrum ends at Nyquist


def test_write_run_plots_writes_the_figures_it_returns(tmp_path):
    t = np.linspace(0.0, 100.0, 201)
    names = ["pitch", "roll", "yaw", "B1.z1", "B2.z1", "B1.tip", "B2.tip", "B1.length", "B2.length"]
    Y = _recording(names, t, lambda k, t: (9.7 + 0 * t) if k >= 7 else 1e-4 * np.sin(t * (k + 1) / 7))
    written = write_run_plots(t, names, Y, tmp_path, RunInfo("sfu", orbit_period=PERIOD))
    assert [w.path.name for w in written] == ["libration.png", "tips.png", "modes.png"]
    for w in written:
        assert w.path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and w.path.stat().st_size > 5000
    lib, tips, modes = (w.figure for w in written)
    assert (len(lib.axes), len(tips.axes), len(modes.axes)) == (3, 1, 2)      # constant lengths: no twin axis
    assert "9.7 m each" in tips.axes[0].get_ylabel()
    assert [len(ax.get_lines()) for ax in lib.axes] == [1, 1, 1] and len(tips.axes[0].get_lines()) == 2


def test_nothing_to_draw_gives_no_figure(tmp_path):
    t = np.linspace(0, 1, 5)
    assert write_run_plots(t, ["energy"], np.zeros((5, 1)), tmp_path, RunInfo("x")) == []
    assert list(tmp_path.iterdir()) == []


def test_run_info_refuses_a_bad_period():
    with pytest.raises(ValueError, match="orbit_period"):
        RunInfo("x", orbit_period=-1.0)
