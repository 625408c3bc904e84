"""The ``flexfmu`` command line.

    flexfmu simulate SPACECRAFT [--set NAME=VALUE ...] --stop-time SECONDS [--out DIR] [--overwrite]
    flexfmu describe SPACECRAFT [--set NAME=VALUE ...]
    flexfmu linearize SPACECRAFT [--set ...] [--out DIR]
    flexfmu run SCENARIO [--set INSTANCE.PARAM=VALUE ...] [--out DIR] [--fmus DIR] [--stop-time SECONDS]
    flexfmu batch FILE --out DIR [--workers N] [--dask ADDRESS|local] [--force]   (docs/batches.md)

SPACECRAFT is a built-in name (``flexfmu describe --list``) or a TOML path.
Exit codes: 0 success (warnings are printed and kept in the summary), 1 the run
failed (partial results written), 2 bad input, 130 interrupted (Ctrl-C; partial
results written), 141 the reader of stdout went away (``... | head``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time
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


class Progress:
    """Progress of a run, called with the fraction done (0..1).

    On a terminal: a bar, redrawn at most every 0.1 s.  Otherwise (a log, a pipe):
    one line per 10 % mark but at most one a second, and one at least every 5 s,
    with the simulated time when ``stop_time`` [s] is known and the wall time."""

    def __init__(self, stop_time: float | None = None, stream=None, *, every_fraction: float = 0.1,
                 every_seconds: float = 5.0, min_gap: float = 1.0, clock=time.monotonic):
        self.stream = stream if stream is not None else sys.stderr
        self.stop_time = stop_time
        self.every_fraction, self.every_seconds, self.min_gap = every_fraction, every_seconds, min_gap
        self.clock = clock
        self.start = self.last = clock()
        self.next_mark = every_fraction
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.open_bar = False

    def __call__(self, frac: float) -> None:
        now = self.clock()
        if self.tty:
            if now - self.last >= 0.1 or frac >= 1:
                self.last = now
                bar = int(40 * frac)
                self.stream.write(f"\r[{'#' * bar}{'.' * (40 - bar)}] {100 * frac:5.1f} %")
                self.open_bar = frac < 1
                if frac >= 1:
                    self.stream.write("\n")
                self.stream.flush()
            return
        gap = now - self.last
        if (frac >= self.next_mark - 1e-12 and gap >= self.min_gap) or gap >= self.every_seconds:
            self.last = now
            self.next_mark = (math.floor(frac / self.every_fraction + 1e-9) + 1) * self.every_fraction
            where = f" (t = {frac * self.stop_time:.6g} s of {self.stop_time:g} s)" if self.stop_time else ""
            spent = now - self.start
            eta = f", ~{spent * (1 - frac) / frac:.0f} s to go" if 0 < frac < 1 else ""
            self.stream.write(f"flexfmu: {100 * frac:3.0f} %{where}, {spent:.1f} s elapsed{eta}\n")
            self.stream.flush()

    def message(self, text: str) -> None:
        """A line on the stream, after ending a bar drawn on it."""
        self.finish()
        self.stream.write(text + "\n")
        self.stream.flush()

    def finish(self) -> None:
        if self.open_bar:
            self.stream.write("\n")
            self.open_bar = False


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


def cmd_simulate(args) -> int:
    from .config import load_spacecraft
    from .dynamics.outputs import output_specs
    from .dynamics.structure import build
    from .outdir import prepare_output
    from .simulate import CsvWriter, SigintFlag, check_solver, check_times, simulate, use_core

    # every argument checked before any work
    stop, dt = check_times(args.stop_time, args.interval, stop_name="--stop-time", interval_name="--interval")
    method = _method(args.method)
    check_solver(method, args.rtol, args.atol, method_name="--method", rtol_name="--rtol", atol_name="--atol",
                 resolve=False)
    engine = "c" if use_core(method, args.engine) else "python"       # --engine c without a core: refused here
    sc = load_spacecraft(args.spacecraft, overrides=_overrides(args.set))
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    loads = _simulate_loads(args, sc, model)
    names = [s.name for s in output_specs(model)]
    progress = Progress(stop)
    with prepare_output(args.out, kind="simulate", overwrite=args.overwrite) as out:
        csv_path, json_path = out.record("results.csv"), out.record("simulate.json")
        summary = {
            "spacecraft": sc.name, "verdict": "running", "status": None, "message": "started", "warnings": [],
            "stop_time": stop, "output_interval": dt, "method": method, "engine": engine, "rtol": args.rtol,
            "atol": args.atol, "loads": [ld.target for ld in loads],
            "files": ["results.csv", "simulate.json"],
        }
        _write_json(json_path, summary)
        res = None
        try:
            with CsvWriter(csv_path, names) as writer, SigintFlag() as stop_flag:
                res = simulate(model, orbit, stop, output_interval=dt, rtol=args.rtol, atol=args.atol,
                               method=method, engine=engine, progress=progress, sink=writer.write, loads=loads,
                               should_stop=stop_flag,
                               warn=lambda text: progress.message(f"flexfmu: warning: {text}"))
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
    if res.status == -2:
        print(f"flexfmu: {res.message}", file=sys.stderr)
    last = f" to t = {res.t[-1]:.6g} s" if res.t.size else ""
    note = " (see simulate.json)" if res.warnings else ""
    print(f"wrote {csv_path} ({res.t.size} samples{last}, {len(res.names)} outputs) and {json_path}: "
          f"{res.message}{note}; {res.wall_time:.2f} s wall, {res.n_rhs} right-hand sides")
    return EXIT_CODES.get(res.status, 1)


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
    print(f"  mass {model.mass:.6g} kg, {len(sc.members)} members, {model.layout.n} generalized coordinates "
          f"(N_q = 3 + {model.layout.n}), {model.static.m.size} quadrature points")
    print("  coordinates: " + ", ".join(model.layout.names))
    print("  outputs:")
    for o in output_specs(model):
        print(f"    {o.name:24s} [{o.unit}] {o.description}")
    return 0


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
    lin = linearize(model, sc.orbit.to_orbit())
    lin.save(out / "linear.npz")
    print(f"wrote {out / 'linear.npz'}: A {lin.A.shape}, B {lin.B.shape}, C {lin.C.shape}")
    for f in lin.frequencies_hz():
        print(f"  {f:.6g} Hz")
    return 0


def cmd_run(args) -> int:
    from .cosim.run import run_scenario
    from .cosim.scenario import load_scenario

    sc = load_scenario(args.scenario, overrides=_overrides(args.set))
    progress = Progress()
    res = run_scenario(sc, args.out, fmu_dir=args.fmus, progress=progress, rebuild=args.rebuild,
                       stop_time=args.stop_time, plots=not args.no_plots, overwrite=args.overwrite)
    progress.finish()
    for w in res.summary.get("warnings", []):
        print(f"flexfmu: warning: {w}", file=sys.stderr)
    detail = f" ({res.message})" if res.message and res.message != res.verdict else ""
    print(f"wrote {res.path} and summary.json: {res.verdict}{detail}")
    if res.verdict == "interrupted":
        return 130
    return 0 if res.verdict in ("completed", "tumbled", "stopped") else 1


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
    lp.set_defaults(func=cmd_linearize)

    rp = sub.add_parser("run", help="co-simulate a scenario (FMUs + master), writes results, summary, plots")
    rp.add_argument("scenario", help="scenario TOML file (see docs/scenarios.md)")
    rp.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="override an FMU parameter (INSTANCE.PARAM), a spacecraft description override "
                         "(INSTANCE.overrides.NAME) or an experiment setting (experiment.stop_time, "
                         "experiment.step, ...); repeatable")
    rp.add_argument("--out", default="out", metavar="DIR")
    rp.add_argument("--fmus", default="fmus", metavar="DIR", help="where FMUs are found and missing ones built")
    rp.add_argument("--rebuild", action="store_true", help="rebuild the built-in FMUs first")
    rp.add_argument("--stop-time", type=float, default=None, metavar="SECONDS", help="override (shortened runs)")
    rp.add_argument("--no-plots", action="store_true", help="write results.csv and summary.json only (batches)")
    rp.add_argument("--overwrite", action="store_true",
                    help="replace the results of a previous run in DIR (files flexfmu did not write are kept: "
                         "the run refuses)")
    rp.set_defaults(func=cmd_run)
    __import__("flexfmu.fem.commands", fromlist=["add_modes_parser"]).add_modes_parser(sub)
    __import__("flexfmu.fmi.commands", fromlist=["register"]).register(sub)  # build, inspect, validate, fmu-env
    __import__("flexfmu.batch.commands", fromlist=["register"]).register(sub)  # batch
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
        print(f"flexfmu: {e}", file=sys.stderr)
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
