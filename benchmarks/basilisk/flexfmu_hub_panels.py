"""flexfmu run of hub_two_panels.toml: the counterpart of basilisk_hub_panels.py.

    /tmp/venv/bin/python flexfmu_hub_panels.py --path native --rtol 1e-9 --out flexfmu.csv

Both paths are :func:`flexfmu.simulate.simulate`, what ``flexfmu simulate``
runs: ``--path native`` is ``engine="c"`` (the compiled core, DOP853 in C,
one foreign call per chunk of 1/50 of the run; the default engine when the
core is available), ``--path scipy`` is ``engine="python"`` (scipy's DOP853
stepping the Python right-hand side).  Both take the same tolerances:
``--rtol`` and ``--atol`` (quaternion; rates x 1e-2, hinge angles and rates
x 1e2).

Writes a CSV with the same columns as basilisk_hub_panels.py (time [s], then
each panel's hinge angle [rad], then its rate [rad/s]) and prints one summary
line.  Exit status 0 on success, 1 if the integration failed, 2 on a bad
argument or description.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--toml", type=Path, default=HERE / "hub_two_panels.toml", help="flexfmu description")
    ap.add_argument("--path", choices=("native", "scipy"), default="native",
                    help="native: engine c (the C core); scipy: engine python (scipy's DOP853)")
    ap.add_argument("--rtol", type=float, default=1e-9)
    ap.add_argument("--atol", type=float, default=1e-12)
    ap.add_argument("--stop-time", type=float, default=540.0, help="[s]")
    ap.add_argument("--interval", type=float, default=0.5, help="sample interval [s]")
    ap.add_argument("--free-flight", action="store_true", help="options.gravity = false")
    ap.add_argument("--theta0", type=float, nargs="+", default=None,
                    help="initial hinge angles [rad], one per panel (default: the description's)")
    ap.add_argument("--out", type=Path, default=None, help="CSV of the hinge angles (default: none)")
    args = ap.parse_args(argv)

    from flexfmu.config import ConfigError, load_spacecraft
    from flexfmu.dynamics.structure import build

    try:
        sc = load_spacecraft(str(args.toml))
        panels = [m.name for m in sc.members]
        overrides = {}
        if args.free_flight:
            overrides["options.gravity"] = False
        if args.theta0 is not None:
            if len(args.theta0) != len(panels):
                raise ValueError(f"--theta0: {len(args.theta0)} values for {len(panels)} panels")
            overrides.update({f"{n}.joint.initial": th for n, th in zip(panels, args.theta0)})
        if overrides:
            sc = load_spacecraft(str(args.toml), overrides=overrides)
        model = build(sc)
        orbit = sc.orbit.to_orbit()
        from flexfmu.simulate import simulate
        res = simulate(model, orbit, args.stop_time, output_interval=args.interval, rtol=args.rtol,
                       atol=args.atol, engine="c" if args.path == "native" else "python")
    except (ConfigError, ValueError, OSError) as e:
        print(f"flexfmu_hub_panels: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    cols = [f"{n}.hinge" for n in panels] + [f"{n}.hinge_rate" for n in panels]
    if args.out is not None:
        np.savetxt(args.out, np.column_stack([res.t] + [res.column(c) for c in cols]), delimiter=",",
                   header=",".join(["time"] + cols), comments="", fmt="%.17g")
    print(f"flexfmu {args.path} rtol={args.rtol:g} atol={args.atol:g} "
          f"{'free flight' if args.free_flight else 'orbit+gg'}: {res.message}; {res.t.size} samples to "
          f"t = {res.t_reached:g} s, theta_end = {res.column(cols[0])[-1]:.12g} rad, "
          f"{res.n_rhs} right-hand sides, {res.wall_time:.3f} s integrating")
    return 0 if res.status == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
