"""A batch's table (pandas), its files (batch.parquet, batch.csv) and its plots.

One row per member, in member order: ``index``, ``id``, one column per varied
parameter (named as in the batch file), one per metric (and ``<name>_ok`` for a
metric with a limit), then ``verdict``, ``message``, ``time_reached`` [s] and
``wall_time_s`` [s].  A metric that is not defined is NaN.  A parameter whose
values mix types (a number and a string) is stored as text in both files (the
batch summary lists it).  The Parquet file's schema metadata ``flexfmu.batch``
holds the batch summary (batch.json) as JSON.
"""
from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import numpy as np

from ..config.schema import is_real
from ..outdir import replacing
from ..plots import style
from .member import plain
from .metrics import columns as metric_columns

TAIL = ("verdict", "message", "time_reached", "wall_time_s")
COLORS = {"completed": "tab:blue", "tumbled": "tab:orange", "stopped": "tab:purple", "failed": "tab:red",
          "invalid": "tab:red", "crashed": "black", "interrupted": "tab:gray", "pending": "tab:gray"}


def build_table(spec, members, records: dict):
    """The DataFrame of ``members`` (spec.Member) with their ``records`` (by index;
    a member without a record is ``pending``) and the parameter columns stored as text."""
    import pandas as pd

    mcols = metric_columns(spec.metrics)
    names = {m.name for m in spec.metrics}
    pnames = spec.parameter_names
    rows = []
    for m in members:
        rec = records.get(m.index) or {}
        values = dict(m.parameters)
        row = {"index": m.index, "id": m.id}
        row.update({n: values.get(n) for n in pnames})
        mets = rec.get("metrics") or {}
        for c in mcols:
            v = mets.get(c)
            row[c] = (math.nan if v is None else float(v)) if c in names else v      # else a limit's _ok
        row.update(verdict=rec.get("verdict", "pending"), message=rec.get("message", "not run"),
                   time_reached=_num(rec.get("time_reached")), wall_time_s=_num(rec.get("wall_time_s")))
        rows.append(row)
    df = pd.DataFrame(rows, columns=["index", "id"] + pnames + mcols + list(TAIL))
    as_text = []
    for n in pnames:
        kinds = {_kind(v) for v in df[n] if v is not None}
        if len(kinds) > 1:
            df[n] = [None if v is None else (v if isinstance(v, str) else repr(v)) for v in df[n]]
            as_text.append(n)
    for c in mcols:
        if c not in names:
            df[c] = df[c].astype("boolean")          # True, False or <NA> (the metric is not defined)
    df.attrs["parameters_as_text"] = as_text
    return df


def _kind(v) -> str:
    if isinstance(v, bool):
        return "bool"
    if is_real(v):
        return "number"
    return type(v).__name__


def _num(v):
    return math.nan if v is None else float(v)


def write_table(df, out: Path, summary: dict) -> list[str]:
    """batch.parquet and batch.csv, each written to a temporary file and renamed."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[b"flexfmu.batch"] = json.dumps(plain(summary)).encode()
    table = table.replace_schema_metadata(meta)
    with replacing(out / "batch.parquet") as tmp:
        pq.write_table(table, tmp)
    with replacing(out / "batch.csv") as tmp:
        df.to_csv(tmp, index=False)
    return ["batch.parquet", "batch.csv"]


# ---------------------------------------------------------------------------------------------
# plots

def _numeric(values) -> bool:
    return all(is_real(v) for v in values if v is not None)


def write_plots(spec, df, folder: Path) -> list[str]:
    """``plots/<metric>.png``: each metric against each varied parameter (one panel per
    parameter, three to a row; points coloured by verdict, a parameter of text or booleans as
    categories; a metric's limit as a dashed line); ``plots/<metric>-hist.png`` for a batch
    with random parameters.
    Returns the paths written (relative to the batch folder)."""
    folder.mkdir(exist_ok=True)
    for old in folder.glob("*.png"):           # only this run's plots stay
        old.unlink()
    written = []
    params = [n for n in spec.parameter_names if df[n].nunique(dropna=True) > 1]
    for m in spec.metrics:
        y = df[m.name].to_numpy(dtype=float)
        if params and not all(math.isnan(v) for v in y):
            ncols = min(3, len(params))
            nrows = -(-len(params) // ncols)
            fig = style.new_figure(4.2 * ncols + 1.2, 3.4 * nrows + 0.4)
            axes = fig.subplots(nrows, ncols, squeeze=False)
            for ax in axes.flat[len(params):]:
                ax.set_visible(False)
            for ax, p in zip(axes.flat, params):
                _scatter(ax, df, p, y)
                if m.limit is not None and _near(m.limit, y):
                    ax.axhline(m.limit, color="tab:red", lw=1, ls="--", label=f"limit {m.limit:g}")
                if _numeric(list(df[p])):
                    _few_ticks(ax)
                ax.set_xlabel(p)
                ax.set_ylabel(f"{m.name}\n({m.stat} of {m.variable})")
                ax.grid(alpha=0.3)
            _legend(fig, df)
            _title(fig, f"{spec.name}: {m.name}", df)
            style.save(fig, folder, f"{m.name}.png", dpi=90)
            written.append(f"plots/{m.name}.png")
        finite = y[~(y != y)]
        if spec.random is not None and finite.size:
            fig = style.new_figure(5, 3.6)
            ax = fig.subplots()
            ax.hist(finite, bins=max(5, min(40, int(math.sqrt(finite.size)) + 1)), color="tab:blue", alpha=0.8)
            title = f"{spec.name}: {finite.size} of {len(y)} members"
            if m.limit is not None:
                title += f"; {int((finite <= m.limit).sum())} within the limit {m.limit:g}"
                if _near(m.limit, finite):        # else the bars would shrink to lines
                    ax.axvline(m.limit, color="tab:red", lw=1, ls="--")
            _few_ticks(ax)
            ax.set_xlabel(f"{m.name} ({m.stat} of {m.variable})")
            ax.set_ylabel("members")
            ax.set_title(title, fontsize=9)
            ax.grid(alpha=0.3)
            _title(fig, f"{spec.name}: {m.name}", df)
            style.save(fig, folder, f"{m.name}-hist.png", dpi=90)
            written.append(f"plots/{m.name}-hist.png")
    return written


def _few_ticks(ax) -> None:
    """At most 5 x ticks, slanted: values of many digits (a narrow spread) stay readable."""
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.tick_params(axis="x", labelsize=8, labelrotation=20)


def _near(value: float, y) -> bool:
    """Whether ``value`` lies within the finite values' range widened by half of it (a
    line drawn there leaves the data readable)."""
    f = np.asarray(y, dtype=float)
    f = f[np.isfinite(f)]
    if not f.size:
        return False
    lo, hi = float(f.min()), float(f.max())
    pad = 0.5 * ((hi - lo) or abs(hi) or 1.0)
    return lo - pad <= value <= hi + pad


def _scatter(ax, df, p, y) -> None:
    values = list(df[p])
    if _numeric(values):
        x = [math.nan if v is None else float(v) for v in values]
    else:
        cats = sorted({repr(v) if not isinstance(v, str) else v for v in values if v is not None})
        pos = {c: i for i, c in enumerate(cats)}
        x = [math.nan if v is None else pos[v if isinstance(v, str) else repr(v)] for v in values]
        ax.set_xticks(range(len(cats)), cats, rotation=30, fontsize=8)
    colors = [COLORS.get(v, "tab:gray") for v in df["verdict"]]
    ax.scatter(x, y, c=colors, s=22, alpha=0.85)


def _legend(fig, df) -> None:
    """The verdicts' colours, outside the panels (right of them), when there is more than one."""
    from matplotlib.lines import Line2D

    present = [v for v in COLORS if v in set(df["verdict"])]
    if len(present) > 1:
        handles = [Line2D([], [], marker="o", ls="", color=COLORS[v], label=v) for v in present]
        fig.legend(handles=handles, loc="outside right upper", fontsize=7, frameon=False)


def _title(fig, text: str, df) -> None:
    """The figure's title; as for a single run's plots, in red with the count when members did
    not complete (failed, tumbled, ...)."""
    verdicts = list(df["verdict"])
    bad = [v for v in verdicts if v != "completed"]
    if bad:
        counts = ", ".join(f"{n} {v}" for v, n in sorted(Counter(bad).items()))
        text += f" \u2014 {len(bad)} of {len(verdicts)} members not completed ({counts})"
    fig.suptitle(text, fontsize=10, color="tab:red" if bad else "black")
