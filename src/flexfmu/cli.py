"""The ``flexfmu`` command line.

    flexfmu simulate SPACECRAFT [--set NAME=VALUE ...] --stop-time SECONDS [--out DIR]
    flexfmu describe SPACECRAFT [--set NAME=VALUE ...]
    flexfmu linearize SPACECRAFT [--set ...] [--out DIR]

SPACECRAFT is a built-in name (``flexfmu describe --list``) or a TOML path.
Exit codes: 0 success, 1 the run failed (partial results written), 2 bad input.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .config import ConfigError, builtin_names, load_spacecraft


def _overrides(pairs: list[str]) -> dict:
    out = {}
    for item in pairs or []:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected NAME=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _progress(frac: float) -> None:
    if sys.stderr.isatty():
        bar = int(40 * frac)
        sys.stderr.write(f"\r[{'#' * bar}{'.' * (40 - bar)}] {100 * frac:5.1f} %")
        if frac >= 1:
            sys.stderr.write("\n")
        sys.stderr.flush()


def cmd_simulate(args) -> int:
    from .dynamics.structure import build
    from .simulate import simulate

    sc = load_spacecraft(args.spacecraft, overrides=_overrides(args.set))
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    res = simulate(model, orbit, args.stop_time, output_interval=args.interval, rtol=args.rtol,
                   method=args.method, progress=_progress)
    out = Path(args.out)
    path = res.write_csv(out / "results.csv")
    summary = {
        "spacecraft": sc.name, "stop_time": args.stop_time, "status": res.status, "message": res.message,
        "wall_time_s": round(res.wall_time, 3), "rhs_evaluations": res.n_rhs, "samples": int(res.t.size),
        "units": dict(zip(res.names, res.units)),
    }
    (out / "simulate.json").write_text(json.dumps(summary, indent=2))
    print(f"wrote {path} ({res.t.size} samples, {len(res.names)} outputs; {res.message}; "
          f"{res.wall_time:.2f} s wall, {res.n_rhs} right-hand sides)")
    return 0 if res.success else 1


def cmd_describe(args) -> int:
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
    from .dynamics.linear import linearize
    from .dynamics.structure import build

    sc = load_spacecraft(args.spacecraft, overrides=_overrides(args.set))
    model = build(sc)
    lin = linearize(model, sc.orbit.to_orbit())
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lin.save(out / "linear.npz")
    print(f"wrote {out / 'linear.npz'}: A {lin.A.shape}, B {lin.B.shape}, C {lin.C.shape}")
    for f in lin.frequencies_hz():
        print(f"  {f:.6g} Hz")
    return 0


def cmd_run(args) -> int:
    from .cosim.run import run_scenario
    from .cosim.scenario import load_scenario

    sc = load_scenario(args.scenario)
    res = run_scenario(sc, args.out, fmu_dir=args.fmus, progress=_progress, rebuild=args.rebuild,
                       stop_time=args.stop_time, plots=not args.no_plots)
    print(f"wrote {res.path} and summary.json: {res.verdict}" + (f" ({res.message})" if res.message else ""))
    return 0 if res.verdict in ("completed", "tumbled") else 1


def make_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="flexfmu", description="Flexible orbiting spacecraft dynamics and FMUs")
    sub = ap.add_subparsers(dest="command", required=True)

    sp = sub.add_parser("simulate", help="monolithic reference simulation, writes DIR/results.csv")
    sp.add_argument("spacecraft", help="built-in name or TOML path")
    sp.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="override an initial condition, deployment schedule or orbit value (repeatable)")
    sp.add_argument("--stop-time", type=float, required=True, metavar="SECONDS")
    sp.add_argument("--out", default="out", metavar="DIR")
    sp.add_argument("--interval", type=float, default=None, metavar="SECONDS", help="output sample interval")
    sp.add_argument("--rtol", type=float, default=1e-9)
    sp.add_argument("--method", default="DOP853", help="scipy solve_ivp method (DOP853, Radau, LSODA, ...)")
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
    rp.add_argument("--out", default="out", metavar="DIR")
    rp.add_argument("--fmus", default="fmus", metavar="DIR", help="where FMUs are found and missing ones built")
    rp.add_argument("--rebuild", action="store_true", help="rebuild the built-in FMUs first")
    rp.add_argument("--stop-time", type=float, default=None, metavar="SECONDS", help="override (shortened runs)")
    rp.add_argument("--no-plots", action="store_true", help="write results.csv and summary.json only (batches)")
    rp.set_defaults(func=cmd_run)
    __import__("flexfmu.fem.commands", fromlist=["add_modes_parser"]).add_modes_parser(sub)
    __import__("flexfmu.fmi.commands", fromlist=["register"]).register(sub)  # build, inspect, validate, fmu-env
    return ap


def main(argv=None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as e:
        print(f"flexfmu: {e}", file=sys.stderr)
        return 2
    except (ValueError, KeyError) as e:
        print(f"flexfmu: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:           # a unit (FMU) failed outside a run, e.g. while loading
        print(f"flexfmu: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
