"""``flexfmu plot RESULTS.csv [--vars NAME ...] [--out DIR]``: the figures of a results file
again (:func:`flexfmu.plots.replot.replot`, docs/plots.md)."""
from __future__ import annotations

from pathlib import Path

from ..plots.replot import replot


def register(sub) -> None:
    """The ``plot`` subcommand."""
    pp = sub.add_parser("plot", help="replot a results file: libration, tips, modes, chosen variables, report")
    pp.add_argument("results", help="results.csv of flexfmu simulate or flexfmu run")
    pp.add_argument("--vars", nargs="+", default=(), metavar="NAME",
                    help="columns to plot (names or shell patterns, e.g. 'sc.B*.tip'): also variables.png")
    pp.add_argument("--out", default=None, metavar="DIR", help="where the plots go (default: <folder>-plots "
                                                              "beside the results' folder)")
    pp.set_defaults(func=cmd_plot)


def cmd_plot(args) -> int:
    paths = replot(Path(args.results), Path(args.out) if args.out else None, tuple(args.vars))
    folder = paths[0].parent if paths else None
    print(f"wrote {', '.join(p.name for p in paths)} in {folder}")
    return 0
