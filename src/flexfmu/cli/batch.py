"""``flexfmu batch FILE --out DIR [--workers N] [--dask ADDRESS|local] [--force]``.

Exit codes: 0 every member ran (completed, tumbled or stopped); 1 to 100 that
many members failed (verdict failed, invalid or crashed; 100 means 100 or more:
batch.json lists them all); 2 also for bad input (the batch file, an option, the
folder), found before any member runs: then nothing runs, stderr carries the
problems and the table is not written (the final verdict table on stdout and a
new batch.json tell a batch that ran); 130 interrupted (Ctrl-C: the members that
finished are kept, the table lists the others as pending, and the same command
resumes).
"""
from __future__ import annotations

import sys

from ..batch.runner import check_workers, run_batch
from ..batch.spec import load_batch
from ..problems import ConfigError, Problem

MAX_EXIT_FAILED = 100


def register(sub) -> None:
    """The ``batch`` subcommand."""
    bp = sub.add_parser("batch", help="run a batch of scenario variants (sweep, Monte Carlo) on a local pool or Dask",
                        description="Run the members of a batch file (docs/batches.md) and write DIR/batch.parquet, "
                                    "DIR/batch.csv, DIR/batch.json, DIR/plots/ and DIR/members/<id>/.")
    bp.add_argument("file", help="batch TOML file")
    bp.add_argument("--out", metavar="DIR", help="batch folder (required unless --dry-run); rerunning into it "
                                                 "resumes the batch")
    bp.add_argument("--workers", type=int, default=None, metavar="N",
                    help="worker processes (default: the cores available; with --dask local, its workers)")
    bp.add_argument("--dask", metavar="ADDRESS", default=None,
                    help="run on Dask: 'local' starts a LocalCluster, else a scheduler address (tcp://host:8786)")
    bp.add_argument("--force", action="store_true", help="rerun the members that are already complete")
    bp.add_argument("--fmus", default="fmus", metavar="DIR", help="where FMUs are found and missing ones built")
    bp.add_argument("--no-plots", action="store_true", help="no plots (the table and the summary only)")
    bp.add_argument("--dry-run", action="store_true", help="list the members (index, id, parameters) and exit")
    bp.set_defaults(func=cmd_batch)


def cmd_batch(args) -> int:
    spec = load_batch(args.file)
    check_workers(args.workers)
    if args.dry_run:
        return _list(spec)
    if not args.out:
        raise ConfigError(Problem("--out", "is required: the batch folder (DIR/members/<id>/, DIR/batch.parquet)"))
    if args.dask and args.dask != "local" and args.workers is not None:
        print("flexfmu batch: note: --workers is ignored with a Dask scheduler address (its workers run the "
              "members)", file=sys.stderr)
    res = run_batch(spec, args.out, workers=args.workers, dask=args.dask, force=args.force, fmus=args.fmus,
                    plots=not args.no_plots)
    print(verdict_table(res.summary))
    if res.interrupted:
        return 130
    return min(res.failed, MAX_EXIT_FAILED)


def _list(spec) -> int:
    members = spec.members()
    print(f"{spec.name}: {len(members)} members ({spec.kind})")
    for m in members:
        print(f"  #{m.index:<4d} {m.id}  {m.label()}")
    return 0


def _lines(text: str, indent: str, count: int = 3, width: int = 150) -> list[str]:
    """The first ``count`` lines of a message, each cut at ``width`` characters."""
    lines = [ln.strip() for ln in (text or "").strip().splitlines() if ln.strip()]
    out = [indent + (ln if len(ln) <= width else ln[:width - 3] + "...") for ln in lines[:count]]
    if len(lines) > count:
        out.append(f"{indent}... ({len(lines) - count} more lines in batch.json)")
    return out


def verdict_table(summary: dict) -> str:
    """The final report: counts by verdict, the failed members, the files."""
    out = [f"batch {summary['name']}: {summary['members']} members, {summary['run']} run now, "
           f"{summary['skipped_complete']} already complete; {summary['wall_time_s']:.1f} s wall "
           f"({summary['executor']})" + (" -- INTERRUPTED" if summary["status"] == "interrupted" else "")]
    out.append(f"  {'verdict':<12s} members")
    for v, n in summary["verdicts"].items():
        out.append(f"  {v:<12s} {n:>7d}")
    if summary["failed"]:
        out.append("failed members:")
        for f in summary["failed"][:20]:
            params = ", ".join(f"{k}={v!r}" for k, v in f["parameters"].items())
            out.append(f"  #{f['index']} {f['id']} ({params}): {f['verdict']}")
            out += _lines(f["message"], "      ")
        if len(summary["failed"]) > 20:
            out.append(f"  ... and {len(summary['failed']) - 20} more (batch.json)")
    files = summary.get("files", []) + ([f"plots/ ({len(summary['plots'])} plots)"] if summary.get("plots") else [])
    if summary.get("plot_error"):
        files.append(f"no plots: {summary['plot_error']}")
    out.append(f"wrote {', '.join(files)} in {summary.get('path', '')}".rstrip())
    return "\n".join(out)
