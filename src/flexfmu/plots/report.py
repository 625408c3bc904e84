"""``report.html``: one self-contained page per run (no server, no script, no file
beside it needed): the summary table, the plots embedded as base64 PNG, the output
ranges and the scenario or spacecraft description it ran."""
from __future__ import annotations

import base64
import html
import json
import math
from pathlib import Path
from typing import Callable, Optional, Sequence

from ..outdir import replacing

#: summary keys shown in the table, in this order, with their labels
ROWS = (("verdict", "verdict"), ("message", "message"), ("scenario", "scenario"), ("spacecraft", "spacecraft"),
        ("stop_time", "stop time [s]"), ("time_reached", "time reached [s]"), ("t_reached", "time reached [s]"),
        ("orbit_period_s", "orbit period [s]"), ("samples", "samples"), ("wall_time_s", "wall time [s]"),
        ("method", "method"), ("engine", "engine"), ("rtol", "rtol"), ("rhs_evaluations", "right-hand sides"),
        ("steps", "communication steps"))

_CSS = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 70em; color: #222; }
h1 { font-size: 1.4em; } h2 { font-size: 1.1em; margin-top: 1.6em; }
table { border-collapse: collapse; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } td.num { text-align: right; font-family: monospace; }
.bad { color: #b00; font-weight: bold; } .ok { color: #070; font-weight: bold; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.4em 0; }
pre { background: #f7f7f7; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
"""


def _cell(value) -> str:
    if isinstance(value, float):
        return f'<td class="num">{value:.6g}</td>' if math.isfinite(value) else f'<td class="num">{value}</td>'
    if isinstance(value, int) and not isinstance(value, bool):
        return f'<td class="num">{value}</td>'
    if isinstance(value, dict):
        value = ", ".join(f"{k} {v}" for k, v in value.items() if not isinstance(v, dict))
    return f"<td>{html.escape(str(value))}</td>"


def summary_rows(summary: dict) -> list[tuple[str, object]]:
    """(label, value) of the summary keys the table shows, in ROWS order."""
    return [(label, summary[key]) for key, label in ROWS if summary.get(key) is not None]


def render(title: str, summary: dict, plots: Sequence[Path], source: Optional[tuple] = None) -> str:
    """The page's HTML text.  ``plots``: PNG files to embed; ``source``: (heading, text)
    of the scenario or description run."""
    verdict = str(summary.get("verdict", "?"))
    cls = "ok" if verdict == "completed" else "bad"
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{html.escape(title)}: {html.escape(verdict)}</title>", f"<style>{_CSS}</style></head><body>",
             f'<h1>{html.escape(title)}: <span class="{cls}">{html.escape(verdict)}</span></h1>',
             "<h2>Summary</h2><table>"]
    parts += [f"<tr><th>{html.escape(k)}</th>{_cell(v)}</tr>" for k, v in summary_rows(summary)]
    parts.append("</table>")
    warnings = summary.get("warnings") or []
    if warnings:
        parts.append("<h2>Warnings</h2><ul>" + "".join(f"<li>{html.escape(str(w))}</li>" for w in warnings)
                     + "</ul>")
    for p in plots:
        data = base64.b64encode(Path(p).read_bytes()).decode("ascii")
        parts.append(f"<h2>{html.escape(Path(p).stem)}</h2>"
                     f'<img alt="{html.escape(Path(p).name)}" src="data:image/png;base64,{data}">')
    outputs = summary.get("outputs") or {}
    if outputs:
        parts.append(f"<h2>Outputs</h2><details><summary>min, max and final value of {len(outputs)} outputs"
                     "</summary><table><tr><th>output</th><th>min</th><th>max</th><th>final</th></tr>")
        for name, v in outputs.items():
            v = v or {}
            parts.append(f"<tr><th>{html.escape(name)}</th>"
                         + "".join(_cell(v.get(k)) if v.get(k) is not None else "<td></td>"
                                   for k in ("min", "max", "final")) + "</tr>")
        parts.append("</table></details>")
    if source is not None:
        heading, text = source
        parts.append(f"<h2>{html.escape(heading)}</h2><pre>{html.escape(text)}</pre>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_report(out_dir, title: str, summary: dict, plots: Sequence[Path], source: Optional[tuple] = None,
                 declare: Optional[Callable[[str], Path]] = None) -> Path:
    """Write ``report.html`` into ``out_dir`` (see :func:`render`); returns its path.
    Written to a temporary name and renamed: a reader never sees half a page."""
    p = declare("report.html") if declare is not None else Path(out_dir) / "report.html"
    with replacing(p) as tmp:
        tmp.write_text(render(title, json.loads(json.dumps(summary, default=str)), plots, source),
                       encoding="utf-8")
    return Path(p)
