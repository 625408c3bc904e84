"""``modes.png``: the modal (generalized elastic) coordinates against time, and their
amplitude spectra with each coordinate's spectral peak marked beside the linear
model's oscillation frequencies (:mod:`flexfmu.dynamics.linear`)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Optional, Sequence

import numpy as np

from . import columns, style

#: fewest samples for a spectrum worth drawing
MIN_SAMPLES = 16


@dataclass(frozen=True)
class LinearMarks:
    """Oscillation frequencies [Hz] of a linear model, drawn as vertical lines labelled ``label``."""

    label: str
    frequencies_hz: tuple

    def __post_init__(self):
        f = np.asarray(self.frequencies_hz, dtype=float)
        if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f <= 0):
            raise ValueError(f"LinearMarks {self.label!r}: frequencies must be finite and > 0 [Hz], got {f}")


def uniform(t: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray]:
    """(dt [s], y on a uniform grid from t[0] with the median step): the samples as they
    are when already uniform (to 1e-6 of the step), else linearly interpolated."""
    t = np.asarray(t, dtype=float)
    dt = float(np.median(np.diff(t)))
    if np.all(np.abs(np.diff(t) - dt) <= 1e-6 * dt):
        return dt, y
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
    return dt, np.column_stack([np.interp(grid, t, y[:, k]) for k in range(y.shape[1])])


def spectrum(y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies [Hz], one-sided amplitude [units of y]) of ``y`` sampled every ``dt`` [s],
    mean removed, Hann window (amplitude of a sine of amplitude a at a bin: ~a)."""
    y = np.asarray(y, dtype=float) - np.mean(y)
    w = np.hanning(y.size)
    amp = 2.0 * np.abs(np.fft.rfft(y * w)) / np.sum(w)
    return np.fft.rfftfreq(y.size, dt), amp


def peak(f: np.ndarray, amp: np.ndarray) -> Optional[float]:
    """The frequency [Hz] of the largest amplitude above the zero bin; None when flat zero."""
    if amp.size < 2 or not np.any(amp[1:] > 0):
        return None
    return float(f[1 + int(np.argmax(amp[1:]))])


def plot_modes(t: np.ndarray, names: Sequence[str], Y: np.ndarray, info: style.RunInfo,
               linear: Iterable[LinearMarks] = (), known: Optional[Iterable[str]] = None):
    """The modes figure: modal coordinates (m, plotted in mm; torsion in mrad) against time,
    and with at least MIN_SAMPLES samples their spectra, each with its peak marked (a
    triangle) and the ``linear`` frequencies within the spectrum's range as vertical
    lines.  ``known`` are the model's coordinate names (else read from the names).
    None when no modal coordinate is recorded."""
    cols = columns.modal(names, known)
    if not cols or not np.size(t):
        return None
    t_end = float(t[-1])
    axis = style.time_axis(t_end, info.orbit_period)
    with_fft = np.size(t) >= MIN_SAMPLES
    fig = style.new_figure(8.4, 6.4 if with_fft else 3.4)
    axes = fig.subplots(2 if with_fft else 1, 1, squeeze=False)[:, 0]
    ax = axes[0]
    sty = style.styles(len(cols))
    for (colour, ls), c in zip(sty, cols):
        ax.plot(axis.x(t), 1e3 * Y[:, c.index], lw=1.0, color=colour, ls=ls, label=c.name)
    style.floor_range(ax, 1e3 * Y[:, [c.index for c in cols]].ravel(), 1e-4)
    style.mark_event([ax], info, axis, t_end)
    ax.set_xlabel(axis.label)
    ax.set_ylabel("modal coordinate [mm]")
    ax.grid(alpha=0.3)
    style.secondary_time(ax, axis)
    style.legend_outside(ax, ncol=1 if len(cols) <= 12 else 2)
    if with_fft:
        _spectra(axes[1], t, Y[:, [c.index for c in cols]], cols, sty, linear)
    style.title(fig, info, "modal coordinates", t_end)
    return fig


def alias(f_hz: float, dt: float) -> float:
    """Where a frequency ``f_hz`` [Hz] appears in the spectrum of samples every ``dt`` [s]:
    folded into [0, Nyquist]."""
    fs = 1.0 / dt
    r = f_hz % fs
    return min(r, fs - r)


def _spectra(ax, t, Yc, cols, sty, linear) -> None:
    dt, Yu = uniform(t, Yc)
    f_nyq = 0.5 / dt
    f_low = 1.0 / (dt * Yu.shape[0])                 # the resolution: slower motion is not resolved
    interesting, top = [], 0.0
    for k, ((colour, ls), c) in enumerate(zip(sty, cols)):
        f, amp = spectrum(Yu[:, k], dt)
        shown = np.where(amp > 0, 1e3 * amp, np.nan)            # log axis: a zero bin is left out
        fp = peak(f, amp)
        label = f"{c.name}: peak {fp:.4g} Hz" if fp is not None else f"{c.name}: no motion"
        ax.plot(f[1:], shown[1:], lw=0.9, color=colour, ls=ls, label=label)
        if fp is not None:
            a = 1e3 * amp[1 + int(np.argmax(amp[1:]))]
            ax.plot([fp], [a], ls="", marker="v", ms=6, color=colour, label="_nolegend_")
            interesting.append(fp)
            top = max(top, a)
    above = []
    for j, marks in enumerate(linear):
        inside = [x for x in marks.frequencies_hz if f_low <= x <= f_nyq]
        for i, fr in enumerate(inside):
            ax.axvline(fr, color="black" if j == 0 else "0.45", ls="--", lw=0.9,
                       label=marks.label if i == 0 else "_nolegend_")
        interesting += inside
        folded = [alias(x, dt) for x in marks.frequencies_hz if x > f_nyq]
        for i, fa in enumerate(folded):           # where a mode above Nyquist shows up: not a new mode
            ax.axvline(fa, color="black" if j == 0 else "0.45", ls=":", lw=0.9,
                       label=f"{marks.label}, aliased" if i == 0 else "_nolegend_")
        interesting += folded
        above += [x for x in marks.frequencies_hz if x > f_nyq]
    ax.set_yscale("log")
    if top > 0:
        ax.set_ylim(bottom=top * 1e-7)             # the structure's peaks, not the round-off floor
    ax.set_xlim(0.0, min(f_nyq, 2.5 * max(interesting)) if interesting else f_nyq)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("amplitude [mm]")
    head = "spectra (peak: \u25bc); linear model: dashed"
    if above:
        head += (f"; above Nyquist {f_nyq:.3g} Hz (samples every {dt:.3g} s), dotted where aliased: "
                 + ", ".join(f"{x:.3g}" for x in sorted(set(above))[:6]) + (" ..." if len(set(above)) > 6 else "")
                 + " Hz")
    ax.set_title(head, fontsize=8, loc="left")
    ax.grid(alpha=0.3)
    style.legend_outside(ax, ncol=1 if len(cols) <= 12 else 2)
