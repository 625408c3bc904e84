"""The batch plots share the run plots' conventions: figures outside pyplot, the verdict
colours in a legend outside the panels, and a title that says how many members did not
complete (in red), as a single run's title says it tumbled."""
from __future__ import annotations

from types import SimpleNamespace

import pandas as pd

import flexfmu.batch.outputs as outputs
import flexfmu.plots.style as style
from flexfmu.batch.spec import Metric


def test_batch_plot_title_counts_the_members_that_did_not_complete(tmp_path, monkeypatch):
    figs = []
    save = style.save

    def keep(fig, out_dir, name, declare=None, dpi=110):        # the figures write_plots saves, kept
        figs.append((name, fig))
        return save(fig, out_dir, name, declare, dpi)

    monkeypatch.setattr(style, "save", keep)
    spec = SimpleNamespace(name="sweep", parameter_names=["sc.kp"], random=None,
                           metrics=[Metric("pitch_peak", "sc.pitch", "peak")])
    df = pd.DataFrame({"sc.kp": [1.0, 2.0, 3.0, 4.0], "pitch_peak": [0.1, 0.2, 1.6, float("nan")],
                       "verdict": ["completed", "completed", "tumbled", "failed"]})
    written = outputs.write_plots(spec, df, tmp_path / "plots")
    assert written == ["plots/pitch_peak.png"] and (tmp_path / "plots" / "pitch_peak.png").stat().st_size > 5000
    (name, fig), = figs
    title = fig._suptitle
    assert title.get_text() == "sweep: pitch_peak \u2014 2 of 4 members not completed (1 failed, 1 tumbled)"
    assert title.get_color() == "tab:red"
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["completed", "tumbled", "failed"]
    fig.canvas.draw()
    ax = fig.axes[0]
    assert fig.legends[0].get_window_extent().x0 >= ax.get_window_extent().x1      # outside the panel
