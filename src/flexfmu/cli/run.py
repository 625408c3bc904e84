"""``flexfmu run SCENARIO [--set INSTANCE.PARAM=VALUE ...] [--out DIR] [--fmus DIR]``: a
co-simulation of a scenario TOML (docs/scenarios.md) or an SSP file (docs/exchange.md)."""
from __future__ import annotations

import sys
from pathlib import Path

from ..config import builtin_names
from ..cosim.run import _times, fmu_folder, run_scenario
from ..cosim.scenario import load_scenario
from ..exchange.results import check_format
from ..ssp.run import run_ssp
from ..fmi.build import fmu_kind_of
from ..progress import Progress
from .common import overrides


def register(sub) -> None:
    """The ``run`` subcommand."""
    rp = sub.add_parser("run", help="co-simulate a scenario (FMUs + master), writes results, summary, plots")
    rp.add_argument("scenario", help="scenario TOML file (see docs/scenarios.md) or an SSP file (.ssp, "
                                     "docs/exchange.md)")
    rp.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="override an FMU parameter (INSTANCE.PARAM), a spacecraft description override "
                         "(INSTANCE.overrides.NAME) or an experiment setting (experiment.stop_time, "
                         "experiment.step, ...); repeatable")
    rp.add_argument("--out", default="out", metavar="DIR")
    rp.add_argument("--fmus", default="fmus", metavar="DIR", help="where FMUs are found and missing ones built")
    rp.add_argument("--rebuild", action="store_true", help="rebuild the built-in FMUs first")
    kp = rp.add_mutually_exclusive_group()
    kp.add_argument("--native", dest="fmu_kind", action="store_const", const="native", default=None,
                    help="run the native FMUs (compiled C, in DIR/native/; the default when a C compiler is present)")
    kp.add_argument("--python", dest="fmu_kind", action="store_const", const="python",
                    help="run the pythonfmu FMUs instead (in DIR)")
    rp.add_argument("--stop-time", type=float, default=None, metavar="SECONDS", help="override (shortened runs)")
    rp.add_argument("--no-plots", action="store_true", help="write results.csv and summary.json only (batches)")
    rp.add_argument("--overwrite", action="store_true",
                    help="replace the results of a previous run in DIR (files flexfmu did not write are kept: "
                         "the run refuses)")
    rp.add_argument("--format", choices=("csv", "parquet", "mat", "h5"), default=None,
                    help="also write results.parquet / .mat / .h5 (or, for csv, the units sidecar "
                         "results.units.csv) with units and descriptions (docs/exchange.md)")
    rp.set_defaults(func=cmd_run)


def cmd_run(args) -> int:
    fmt = check_format(args.format) if args.format else None
    if str(args.scenario).lower().endswith(".ssp"):          # an SSP file: imported (docs/exchange.md)
        progress = Progress()
        res = run_ssp(args.scenario, overrides(args.set), out_dir=args.out, progress=progress,
                      stop_time=args.stop_time, plots=not args.no_plots, overwrite=args.overwrite,
                      results_format=fmt)
    else:
        sc = load_scenario(args.scenario, overrides=overrides(args.set))
        progress = Progress(_run_stop_time(sc, args.stop_time))
        kind = fmu_kind_of(args.fmu_kind)          # native unless --python (or no C compiler: said)
        folder = fmu_folder(args.fmus, kind)
        before = _fmu_files(folder)
        _say_missing_fmus(sc, folder, args.rebuild)
        res = run_scenario(sc, args.out, fmu_dir=args.fmus, progress=progress, rebuild=args.rebuild,
                           stop_time=args.stop_time, plots=not args.no_plots, overwrite=args.overwrite,
                           results_format=fmt, fmu_kind=kind)
        built = sorted(n for n, m in _fmu_files(folder).items() if before.get(n) != m)
        if built:
            res.summary.setdefault("notes", []).append(f"built {', '.join(built)} into {folder}")
    progress.finish()
    for w in res.summary.get("warnings", []) + ([res.summary["plot_error"]] if res.summary.get("plot_error") else []):
        print(f"flexfmu: warning: {w}", file=sys.stderr)
    print(_run_line(res))
    if res.verdict == "interrupted":
        return 130
    return 0 if res.verdict in ("completed", "tumbled", "stopped") else 1


def _run_stop_time(sc, stop_time):
    """The run's stop time [s] for the progress lines (None when it cannot be told yet:
    the run itself then reports the problem)."""
    try:
        return _times(sc, stop_time)[1]
    except ValueError:
        return None


def _fmu_files(folder) -> dict:
    """{name: (mtime, size)} of the FMUs in ``folder`` (empty when it does not exist)."""
    d = Path(folder)
    return {p.name: (p.stat().st_mtime_ns, p.stat().st_size) for p in d.glob("*.fmu")} if d.is_dir() else {}


def _say_missing_fmus(sc, folder, rebuild: bool) -> None:
    """A line on stderr before the FMUs of built-in names that are missing in ``folder`` are
    built there (a run without --fmus builds into ./fmus: never silently)."""
    names = set(builtin_names()) | {"orbit", "controller"}
    wanted = sorted({f"{f.fmu.replace('-', '_')}.fmu" for f in sc.fmus if f.fmu in names and not f.overrides})
    missing = wanted if rebuild else [n for n in wanted if not (Path(folder) / n).is_file()]
    if missing:
        why = "--rebuild" if rebuild else "missing"
        print(f"flexfmu: building {', '.join(missing)} into {folder}/ ({why}; --fmus DIR to use another folder)",
              file=sys.stderr)


def _run_line(res) -> str:
    """The last line of ``flexfmu run``: the files written, where, and the verdict with its
    message (said once: never "completed (completed)")."""
    folder = Path(res.path).parent if res.path else None
    known = ("results.csv", "summary.json", "results.parquet", "results.mat", "results.h5", "results.units.csv",
             "libration.png", "tips.png", "modes.png", "report.html")
    files = [n for n in known if folder is not None and (folder / n).is_file()]
    msg = str(res.message or "")
    outcome = msg if msg.startswith(res.verdict) else (f"{res.verdict}: {msg}" if msg else res.verdict)
    notes = "".join(f"; {n}" for n in res.summary.get("notes", []))
    return f"wrote {', '.join(files)} in {folder}: {outcome}{notes}"
