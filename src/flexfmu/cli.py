"""The ``flexfmu`` command line.

    flexfmu simulate SPACECRAFT [--set NAME=VALUE ...] --stop-time SECONDS [--out DIR] [--overwrite] [--no-plots]
    flexfmu describe SPACECRAFT [--set NAME=VALUE ...]
    flexfmu linearize SPACECRAFT [--set ...] [--out DIR]
    flexfmu run SCENARIO [--set INSTANCE.PARAM=VALUE ...] [--out DIR] [--fmus DIR] [--stop-time SECONDS]
    flexfmu batch FILE --out DIR [--workers N] [--dask ADDRESS|local] [--force]   (docs/batches.md)
    flexfmu plot RESULTS.csv [--vars NAME ...] [--out DIR]                       (docs/plots.md)

SPACECRAFT is a built-in name (``flexfmu describe --list``) or a TOML path.
Exit codes: 0 success (warnings are printed and kept in the summary), 1 the run
failed (partial results written), 2 bad input, 130 interrupted (Ctrl-C; partial
results written), 141 the reader of stdout went away (``... | head``).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import sys
from pathlib import Path

# the rest is imported where used: a Ctrl-C during those imports is then handled by main

EXIT_CODES = {0: 0, -1: 1, -2: 130}       # simulate status -> exit code


def _overrides(pairs: list[str]) -> list[tuple[str, str]]:
    """``--set NAME=VALUE`` arguments as (name, value) pairs, in order: a list, not a
    dict, so that the loader reports a name given twice instead of keeping the last."""
    from .config import ConfigError

    out = []
    for item in pairs or []:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected NAME=VALUE")
        k, v = item.split("=", 1)
        out.append((k.strip(), v.strip()))
    return out


from .progress import Progress  # noqa: E402 - one progress for simulate, run and batch (tqdm bar on a terminal)


def _method(name: str) -> str:
    """--method, case-insensitively, as scipy spells it."""
    from .simulate import METHODS

    return {m.lower(): m for m in METHODS}.get(str(name).lower(), name)


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")      # atomic: a reader never sees half a summary
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, path)


def _simulate_loads(args, sc, model) -> tuple:
    """The spacecraft's [[loads]] and those of --loads FILE.csv (coordinates checked:
    ConfigError naming the file and column)."""
    from .loads import check_csv_coordinates, read_csv

    loads = tuple(sc.loads)
    if args.loads is not None:
        extra = read_csv(args.loads)
        check_csv_coordinates(extra, [c.name for c in model.layout.coordinates], str(args.loads))
        loads += extra
    return loads


def _simulate_control(args, sc, model, engine: str) -> tuple:
    """(ControlSpec, Controller) of the spacecraft's [control] table and --control /
    --sample-period, (None, None) without a controller; the closed loop needs the core."""
    from .closed_loop import control_for_run
    from .control import Controller

    spec = control_for_run(getattr(sc, "control", None), args.control, args.sample_period, str(args.spacecraft))
    if spec is None:
        return None, None
    if engine != "c":
        raise ValueError(f"a controller ([control] or --control) runs in the compiled core (flexfmu.closed_loop): "
                         f"--method DOP853 with --engine auto or c, got --method {args.method} --engine {args.engine}")
    return spec, Controller.of(model, spec.law(model), sc.orbit.to_orbit())


def _write_control_csv(path: Path, run) -> None:
    """control.csv: each sample instant [s] and the torque held from it [N.m]."""
    import numpy as np

    np.savetxt(path, np.column_stack([run.sample_t, run.torque]), delimiter=",", fmt="%.17g", comments="",
               header="time,torque_x,torque_y,torque_z")


def cmd_simulate(args) -> int:
    from .config import load_spacecraft
    from .dynamics.outputs import output_specs
    from .dynamics.structure import build
    from .outdir import prepare_output
    from .simulate import CsvWriter, SigintFlag, check_solver, check_times, simulate, use_core
    from .exchange.results import check_format, file_name, table_of_simulation, write as write_results

    # every argument checked before any work
    fmt = check_format(args.format) if args.format else None
    stop, dt = check_times(args.stop_time, args.interval, stop_name="--stop-time", interval_name="--interval")
    method = _method(args.method)
    check_solver(method, args.rtol, args.atol, method_name="--method", rtol_name="--rtol", atol_name="--atol",
                 resolve=False)
    engine = "c" if use_core(method, args.engine) else "python"       # --engine c without a core: refused here
    sc = load_spacecraft(args.spacecraft, overrides=_overrides(args.set))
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
            "files": ["results.csv", "simulate.json"] + ([file_name(fmt)] if fmt else []),
        }
        if spec is not None:
            from .closed_loop import control_summary

            summary["control"] = control_summary(spec, ctl)
            summary["files"].append("control.csv")
        _write_json(json_path, summary)
        res = None
        try:
            with CsvWriter(csv_path, names) as writer, SigintFlag() as stop_flag:
                kw = dict(output_interval=dt, rtol=args.rtol, atol=args.atol, progress=progress, sink=writer.write,
                          loads=loads, should_stop=stop_flag,
                          warn=lambda text: progress.message(f"flexfmu: warning: {text}"))
                if spec is None:
                    res = simulate(model, orbit, stop, method=method, engine=engine, **kw)
                else:                            # the closed loop, held torque per sample (flexfmu.closed_loop)
                    from .closed_loop import simulate_controlled

                    run = simulate_controlled(model, orbit, stop, ctl, spec.clock(), ref=spec.ref, **kw)
                    res = run.result
                    _write_control_csv(out.record("control.csv"), run)
            if fmt:                              # --format: from the recorded arrays, beside results.csv
                write_results(table_of_simulation(res, output_specs(model), {"source": sc.name, "kind": "simulate",
                              "verdict": res.verdict}), out.path, fmt, declare=out.record)
        except BaseException as e:              # an error out of the run: the summary says so
            progress.finish()
            if isinstance(e, KeyboardInterrupt):            # a second Ctrl-C
                summary.update(verdict="interrupted", status=-2, message="interrupted")
            else:
                summary.update(verdict="error", message=f"{type(e).__name__}: {e}")
            _write_json(json_path, summary)
            raise
        progress.finish()
        summary.update(
            verdict=res.verdict, status=res.status, message=res.message, warnings=res.warnings,
            t_reached=res.t_reached, samples=int(res.t.size), samples_planned=res.samples_planned,
            last_sample_time=float(res.t[-1]) if res.t.size else None, wall_time_s=round(res.wall_time, 3),
            rhs_evaluations=res.n_rhs, units=dict(zip(res.names, res.units)))
        _write_json(json_path, summary)
        plotted = [] if args.no_plots or not res.t.size else _simulate_plots(args, out, res, sc, model, orbit,
                                                                              summary)
        if plotted:
            summary["files"] += plotted
            _write_json(json_path, summary)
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
    from .plots import RunInfo, event_time, sources, write_all

    try:
        linear, notes = sources.linear_marks(model, orbit, float(res.t[-1]))
        if notes:
            summary["plot_notes"] = notes
        info = RunInfo(sc.name, res.verdict, res.message, event_time(res.verdict, res.t_reached), orbit.period)
        paths = write_all(res.t, res.names, res.y, out.path, info, summary, declare=out.record,
                          groups=sources.groups_of(sc), linear=linear, known=model.layout.names,
                          source=sources.description_text(args.spacecraft, _overrides(args.set)))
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


def cmd_describe(args) -> int:
    from .config import builtin_names, load_spacecraft

    if args.list or not args.spacecraft:
        print("\n".join(builtin_names()))
        return 0
    from .dynamics.outputs import output_specs
    from .dynamics.structure import build

    sc = load_spacecraft(args.spacecraft, overrides=_overrides(args.set))
    model = build(sc)
    print(f"{sc.name}: {sc.description}")
    total, per_member = _quadrature_points(sc, model)
    print(f"  mass {model.mass:.6g} kg, {len(sc.members)} members, {model.layout.n} generalized coordinates "
          f"(N_q = 3 + {model.layout.n}), {total}")
    if per_member:
        print(f"  quadrature points per member: {per_member}")
    print("  coordinates: " + ", ".join(model.layout.names))
    print("  outputs:")
    for o in output_specs(model):
        print(f"    {o.name:24s} [{o.unit}] {o.description}")
    return 0


def _quadrature_points(sc, model) -> tuple[str, str]:
    """(the total, the count per member) of the quadrature points of ``model``, as text.
    A deploying member's points sit at fixed fractions of its length (their masses scale
    with it), so its count holds over the whole deployment; a fixed member's count is
    the difference its own model makes to the central body's."""
    import dataclasses

    from .dynamics.structure import build

    n_static = int(model.static.m.size)
    dep = model.deploy_points
    n_dep = {d.name: int((dep.member == i).sum()) for i, d in enumerate(model.deploying)} if dep is not None else {}
    total = n_static + sum(n_dep.values())
    if n_dep:
        head = (f"{total} quadrature points ({n_static} fixed, {sum(n_dep.values())} on deploying members at fixed "
                f"fractions of their length: {total} at every instant of the deployment)")
    else:
        head = f"{total} quadrature points"
    try:                                   # a model of the central body alone, then with each member
        bare = dataclasses.replace(sc, members=(), points=(), loads=())
        base = int(build(bare).static.m.size)
        parts = [f"central body{' and beam' if getattr(sc.central, 'beam', None) is not None else ''} {base}"]
        for m in sc.members:
            if m.name in n_dep:
                d = m.deploy
                parts.append(f"{m.name} {n_dep[m.name]} (deploying {d.from_length:g} -> {d.to_length:g} m)")
            elif m.parent == "Bc":
                alone = dataclasses.replace(sc, members=(m,), points=(), loads=())
                parts.append(f"{m.name} {int(build(alone).static.m.size) - base}")
            else:                          # on another member: counted with its chain
                parts.append(f"{m.name} (on {m.parent})")
    except (ValueError, KeyError) as e:    # a description that needs all its members: the total stands
        return head, f"not counted ({e.__class__.__name__}: {str(e).splitlines()[0]})"
    return head, ", ".join(parts) if sc.members else ""


def cmd_linearize(args) -> int:
    from .config import load_spacecraft
    from .dynamics.linear import linearize
    from .dynamics.structure import build

    from .outdir import OutputError

    sc = load_spacecraft(args.spacecraft, overrides=_overrides(args.set))
    out = Path(args.out)
    try:                                   # before the work
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(out, f"cannot create it: {e.strerror or e}") from None
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    lin = linearize(model, orbit)          # EquilibriumError (no equilibrium found): never a silent fallback
    from .exchange.linear_export import model_dict, write as write_linear

    _, thd, _, _, n2 = orbit.state_scalar(0.0)
    path = write_linear(model_dict(lin, model, {"spacecraft": sc.name, "t": 0.0, "theta_dot": float(thd),
                                                "mu_over_R3": float(n2),
                                                "operating_point": "gravity-gradient equilibrium (Newton)"}),
                        out, args.format)
    print("oscillation frequencies of the linear model about the gravity-gradient equilibrium:")
    for f in lin.frequencies_hz():
        print(f"  {f:.6g} Hz")
    print(f"wrote {path}: A {lin.A.shape}, B {lin.B.shape}, C {lin.C.shape}, D {lin.D.shape} "
          f"(states {', '.join(lin.state_names[:4])}{', ...' if len(lin.state_names) > 4 else ''})")
    return 0


def cmd_run(args) -> int:
    from .cosim.run import run_scenario
    from .cosim.scenario import load_scenario
    from .exchange.results import check_format

    fmt = check_format(args.format) if args.format else None
    if str(args.scenario).lower().endswith(".ssp"):          # an SSP file: imported (docs/exchange.md)
        from .exchange.ssp_run import run_ssp

        progress = Progress()
        res = run_ssp(args.scenario, _overrides(args.set), out_dir=args.out, progress=progress,
                      stop_time=args.stop_time, plots=not args.no_plots, overwrite=args.overwrite,
                      results_format=fmt)
    else:
        from .cosim.run import fmu_folder
        from .fmi.build import fmu_kind_of

        sc = load_scenario(args.scenario, overrides=_overrides(args.set))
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
    from .cosim.run import _times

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
    from .config import builtin_names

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


def make_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="flexfmu", description="Flexible orbiting spacecraft dynamics and FMUs")
    sub = ap.add_subparsers(dest="command", required=True)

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

    dp = sub.add_parser("describe", help="coordinates and outputs of a spacecraft")
    dp.add_argument("spacecraft", nargs="?")
    dp.add_argument("--set", action="append", metavar="NAME=VALUE")
    dp.add_argument("--list", action="store_true", help="list the built-in spacecraft")
    dp.set_defaults(func=cmd_describe)

    lp = sub.add_parser("linearize", help="A, B, C, D about the gravity-gradient equilibrium")
    lp.add_argument("spacecraft")
    lp.add_argument("--set", action="append", metavar="NAME=VALUE")
    lp.add_argument("--out", default="out", metavar="DIR")
    lp.add_argument("--format", choices=("npz", "mat", "json"), default="npz",
                    help="linear.npz (default), linear.mat (MATLAB, scipy.io.loadmat) or linear.json: A, B, C, D "
                         "with state, input and output names, units and the operating point (docs/exchange.md)")
    lp.set_defaults(func=cmd_linearize)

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
    __import__("flexfmu.fem.commands", fromlist=["add_modes_parser"]).add_modes_parser(sub)
    __import__("flexfmu.fmi.commands", fromlist=["register"]).register(sub)  # build, inspect, validate, fmu-env
    __import__("flexfmu.batch.commands", fromlist=["register"]).register(sub)  # batch
    __import__("flexfmu.plots.replot", fromlist=["register"]).register(sub)  # plot RESULTS.csv
    __import__("flexfmu.exchange.commands", fromlist=["register"]).register(sub)  # ssp export
    return ap


def _stdout_gone() -> int:
    """The reader of stdout went away (``flexfmu describe | head -1``): no traceback,
    and stdout pointed at /dev/null so that the interpreter's last flush succeeds."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return 141                         # 128 + SIGPIPE, as for a tool the signal ended


NUMERIC_OPTIONS = ("--stop-time", "--interval", "--rtol", "--atol")
_NEGATIVE = re.compile(r"^-((\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|inf|infinity|nan)$", re.IGNORECASE)


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--atol -1e-9`` as ``--atol=-1e-9``: argparse takes a value that starts with '-' and
    is not a plain decimal for an option, and would answer "expected one argument"
    instead of the check's message."""
    out = []
    it = iter(range(len(argv)))
    for i in it:
        if argv[i] in NUMERIC_OPTIONS and i + 1 < len(argv) and _NEGATIVE.match(argv[i + 1]):
            out.append(f"{argv[i]}={argv[i + 1]}")
            next(it, None)
        else:
            out.append(argv[i])
    return out


#: the kind of file a command reads, named in its error messages
FILE_KINDS = {"simulate": "spacecraft description", "describe": "spacecraft description",
              "linearize": "spacecraft description", "modes": "spacecraft description", "build": "spacecraft description",
              "run": "scenario", "batch": "batch file", "plot": "results file"}


def _bad_input(e: Exception, argv: list) -> str:
    """The message of bad input ``e``; a ConfigError's heading names the kind of file at
    fault (the command's: spacecraft description, scenario, batch file), or the command line
    when no problem lies in a file."""
    from .config.errors import ConfigError
    from .outdir import OutputError

    if not isinstance(e, ConfigError) or isinstance(e, OutputError) or not e.problems:
        return str(e)
    command = next((a for a in argv if not a.startswith("-")), "")
    in_files = [p for p in e.problems if p.file]
    kind = FILE_KINDS.get(command, "input") if in_files else "command line"
    n = len(e.problems)
    return "\n  ".join([f"{n} problem{'s' if n != 1 else ''} in the {kind}:"] + [str(p) for p in e.problems])


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = make_parser().parse_args(_join_negative_values(argv))
        rc = args.func(args)
        sys.stdout.flush()             # here, where a closed pipe can still be reported cleanly
        return rc
    except BrokenPipeError:
        return _stdout_gone()
    except OSError as e:                # a disk full, a folder removed under a run: its message names the file
        print(f"flexfmu: {e}", file=sys.stderr)
        return 1
    except (ValueError, KeyError) as e:        # ConfigError (bad input) is a ValueError
        print(f"flexfmu: {_bad_input(e, argv)}", file=sys.stderr)
        return 2
    except RuntimeError as e:           # a unit (FMU) failed outside a run, e.g. while loading
        print(f"flexfmu: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("flexfmu: interrupted", file=sys.stderr)
        return 130
    except SystemError as e:            # numba / C code turn a KeyboardInterrupt into SystemError
        from .simulate import is_interrupt

        if not is_interrupt(e):         # a SystemError of its own: a bug, keep its traceback
            raise
        print("flexfmu: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
