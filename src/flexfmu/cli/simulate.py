"""``flexfmu simulate SPACECRAFT --stop-time SECONDS [--out DIR] ...``: the monolithic
reference simulation (results.csv, simulate.json, the plots; docs/cli.md)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..config import load_spacecraft
from ..dynamics.outputs import output_specs
from ..dynamics.structure import build
from ..outdir import prepare_output
from ..progress import Progress
from ..simulate import METHODS, CsvWriter, SigintFlag, check_solver, check_times, simulate, use_core
from .common import overrides, write_json

EXIT_CODES = {0: 0, -1: 1, -2: 130}       # simulate status -> exit code


def register(sub) -> None:
    """The ``simulate`` subcommand."""
    sp = sub.add_parser("simulate", help="monolithic reference simulation, writes DIR/results.csv")
    sp.add_argument("spacecraft", help="built-in name or TOML path")
    sp.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="override an initial condition, deployment schedule or orbit value (repeatable)")
    sp.add_argument("--stop-time", type=float, required=True, metavar="SECONDS",
                    help="simulated time, finite and > 0")
    sp.add_argument("--out", default="out", metavar="DIR",
                    help="output folder (default out): created, checked writable and locked before the run")
    sp.add_argument("--overwrite", action="store_true",
                    help="replace the results of a previous run in DIR (files flexfmu did not write are kept: "
                         "the run refuses)")
    sp.add_argument("--interval", type=float, default=None, metavar="SECONDS",
                    help="output sample interval (default stop time / 500); the stop time is always sampled")
    sp.add_argument("--rtol", type=float, default=1e-9, help="relative tolerance (default 1e-9)")
    sp.add_argument("--atol", type=float, default=1e-12,
                    help="absolute tolerance of the quaternion (rates x 1e-2, elastic coordinates x 1e2)")
    sp.add_argument("--method", default="DOP853",
                    help="ODE solver: DOP853 (default; in the compiled core), or scipy's RK45, RK23 (explicit), "
                         "Radau, BDF, LSODA (stiff) over the Python reference equations")
    sp.add_argument("--engine", choices=("auto", "c", "python"), default="auto",
                    help="auto (default): the compiled C core for DOP853 when it is available, else the Python "
                         "reference equations with scipy's solver; c or python to insist")
    sp.add_argument("--loads", default=None, metavar="FILE.csv",
                    help="time-varying loads: header time,<target>... (torque_x, torque_y, torque_z [N m] or a "
                         "coordinate such as B1.z1), piecewise linear between rows (docs/spacecraft-toml.md)")
    sp.add_argument("--format", choices=("csv", "parquet", "mat", "h5"), default=None,
                    help="also write results.parquet / .mat / .h5 (or, for csv, the units sidecar "
                         "results.units.csv) with units and descriptions; results.csv is always written "
                         "(docs/exchange.md)")
    sp.add_argument("--no-plots", action="store_true",
                    help="write results.csv and simulate.json only: no libration.png, tips.png, modes.png, "
                         "report.html (benchmarks, batches)")
    sp.add_argument("--control", choices=("pd", "lqr", "off"), default=None,
                    help="close the loop with a PD or LQR attitude controller (the [control] table's values, else "
                         "flexfmu.control's defaults; writes control.csv), or off: ignore the [control] table")
    sp.add_argument("--sample-period", type=float, default=None, metavar="SECONDS",
                    help="the controller's sample period (torque held between samples); overrides [control]")
    sp.set_defaults(func=cmd_simulate)


def _method(name: str) -> str:
    """--method, case-insensitively, as scipy spells it."""
    return {m.lower(): m for m in METHODS}.get(str(name).lower(), name)


def _simulate_loads(args, sc, model) -> tuple:
    """The spacecraft's [[loads]] and those of --loads FILE.csv (coordinates checked:
    ConfigError naming the file and column)."""
    loads = tuple(sc.loads)
    if args.loads is not None:
        from ..loads import check_csv_coordinates, read_csv  # lazy: the load tables, only with --loads

        extra = read_csv(args.loads)
        check_csv_coordinates(extra, [c.name for c in model.layout.coordinates], str(args.loads))
        loads += extra
    return loads


def _simulate_control(args, sc, model, engine: str) -> tuple:
    """(ControlSpec, Controller) of the spacecraft's [control] table and --control /
    --sample-period, (None, None) without a controller; the closed loop needs the core."""
    if getattr(sc, "control", None) is None and args.control is None and args.sample_period is None:
        return None, None                         # no controller: do not import scipy (0.4 s of a run)
    from ..closed_loop import control_for_run  # lazy: flexfmu.control imports scipy.linalg, only with a controller
    from ..control import Controller, law_of  # lazy: scipy.linalg, only with a controller

    spec = control_for_run(getattr(sc, "control", None), args.control, args.sample_period, str(args.spacecraft))
    if spec is None:
        return None, None
    if engine != "c":
        raise ValueError(f"a controller ([control] or --control) runs in the compiled core (flexfmu.closed_loop): "
                         f"--method DOP853 with --engine auto or c, got --method {args.method} --engine {args.engine}")
    return spec, Controller.of(model, law_of(spec, model), sc.orbit.to_orbit())


def _write_control_csv(path: Path, run) -> None:
    """control.csv: each sample instant [s] and the torque held from it [N.m]."""
    np.savetxt(path, np.column_stack([run.sample_t, run.torque]), delimiter=",", fmt="%.17g", comments="",
               header="time,torque_x,torque_y,torque_z")


def cmd_simulate(args) -> int:
    # every argument checked before any work
    if args.format:
        from ..exchange import results as exchange  # lazy: the exchange writers, only with --format
    fmt = exchange.check_format(args.format) if args.format else None
    stop, dt = check_times(args.stop_time, args.interval, stop_name="--stop-time", interval_name="--interval")
    method = _method(args.method)
    check_solver(method, args.rtol, args.atol, method_name="--method", rtol_name="--rtol", atol_name="--atol",
                 resolve=False)
    engine = "c" if use_core(method, args.engine) else "python"       # --engine c without a core: refused here
    sc = load_spacecraft(args.spacecraft, overrides=overrides(args.set))
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    loads = _simulate_loads(args, sc, model)
    spec, ctl = _simulate_control(args, sc, model, engine)
    names = [s.name for s in output_specs(model)]
    progress = Progress(stop)
    with prepare_output(args.out, kind="simulate", overwrite=args.overwrite) as out:
        csv_path, json_path = out.record("results.csv"), out.record("simulate.json")
        summary = {
            "spacecraft": sc.name, "verdict": "running", "status": None, "message": "started", "warnings": [],
            "stop_time": stop, "output_interval": dt, "method": method, "engine": engine, "rtol": args.rtol,
            "atol": args.atol, "loads": [ld.target for ld in loads], "orbit_period_s": orbit.period,
            "files": ["results.csv", "simulate.json"] + ([exchange.file_name(fmt)] if fmt else []),
        }
        if spec is not None:
            from ..closed_loop import control_summary  # lazy: scipy.linalg, only with a controller

            summary["control"] = control_summary(spec, ctl)
            summary["files"].append("control.csv")
        write_json(json_path, summary)
        res = None
        try:
            with CsvWriter(csv_path, names) as writer, SigintFlag() as stop_flag:
                kw = dict(output_interval=dt, rtol=args.rtol, atol=args.atol, progress=progress, sink=writer.write,
                          loads=loads, should_stop=stop_flag,
                          warn=lambda text: progress.message(f"flexfmu: warning: {text}"))
                if spec is None:
                    res = simulate(model, orbit, stop, method=method, engine=engine, **kw)
                else:                            # the closed loop, held torque per sample (flexfmu.closed_loop)
                    from ..closed_loop import simulate_controlled  # lazy: scipy.linalg, only with a controller
                    from ..control import SampleClock  # lazy: scipy.linalg, only with a controller

                    run = simulate_controlled(model, orbit, stop, ctl, SampleClock(spec.sample_period), ref=spec.ref,
                                              **kw)
                    res = run.result
                    _write_control_csv(out.record("control.csv"), run)
            if fmt:                              # --format: from the recorded arrays, beside results.csv
                exchange.write(exchange.table_of_simulation(res, output_specs(model), {
                    "source": sc.name, "kind": "simulate", "verdict": res.verdict}), out.path, fmt, declare=out.record)
        except BaseException as e:              # an error out of the run: the summary says so
            progress.finish()
            if isinstance(e, KeyboardInterrupt):            # a second Ctrl-C
                summary.update(verdict="interrupted", status=-2, message="interrupted")
            else:
                summary.update(verdict="error", message=f"{type(e).__name__}: {e}")
            write_json(json_path, summary)
            raise
        progress.finish()
        summary.update(
            verdict=res.verdict, status=res.status, message=res.message, warnings=res.warnings,
            t_reached=res.t_reached, samples=int(res.t.size), samples_planned=res.samples_planned,
            last_sample_time=float(res.t[-1]) if res.t.size else None, wall_time_s=round(res.wall_time, 3),
            rhs_evaluations=res.n_rhs, units=dict(zip(res.names, res.units)))
        write_json(json_path, summary)
        plotted = [] if args.no_plots or not res.t.size else _simulate_plots(args, out, res, sc, model, orbit,
                                                                              summary)
        if plotted:
            summary["files"] += plotted
            write_json(json_path, summary)
    if res.status == -2:
        print(f"flexfmu: {res.message}", file=sys.stderr)
    if summary.get("plot_error"):
        print(f"flexfmu: warning: {summary['plot_error']}", file=sys.stderr)
    last = f" to t = {res.t[-1]:.6g} s" if res.t.size else ""
    note = " (see simulate.json)" if res.warnings or summary.get("plot_error") else ""
    also = "".join(f", {n}" for n in summary["files"] if n not in ("results.csv", "simulate.json"))
    print(f"wrote {csv_path} ({res.t.size} samples{last}, {len(res.names)} outputs), {json_path.name}{also} "
          f"in {out.path}: {res.message}{note}; {res.wall_time:.2f} s wall, {res.n_rhs} right-hand sides")
    return EXIT_CODES.get(res.status, 1)


def _simulate_plots(args, out, res, sc, model, orbit, summary: dict) -> list[str]:
    """libration.png, tips.png, modes.png and report.html of a finished ``simulate`` into the
    folder ``out``; their names.  A plot that fails costs nothing else: its error goes into
    the summary (``plot_error``), as for ``flexfmu run``."""
    from ..plots import RunInfo, event_time, sources, write_all  # lazy: the plots, not for --no-plots runs

    try:
        linear, notes = sources.linear_marks(model, orbit, float(res.t[-1]))
        if notes:
            summary["plot_notes"] = notes
        info = RunInfo(sc.name, res.verdict, res.message, event_time(res.verdict, res.t_reached), orbit.period)
        paths = write_all(res.t, res.names, res.y, out.path, info, summary, declare=out.record,
                          groups=sources.groups_of(sc), linear=linear, known=model.layout.names,
                          source=sources.description_text(args.spacecraft, overrides(args.set)))
    except KeyboardInterrupt:
        summary["plot_error"] = "interrupted while plotting (results complete)"
        return []
    except ImportError as e:               # matplotlib is an extra: the results stand without it
        summary["plot_error"] = f"no plots: {e} (pip install 'flexfmu[plot]', or give --no-plots)"
        return []
    except Exception as e:                 # noqa: BLE001 - plots never cost the results
        summary["plot_error"] = f"{type(e).__name__}: {e}"
        return []
    return [p.name for p in paths]
