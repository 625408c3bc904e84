"""``flexfmu linearize SPACECRAFT [--set ...] [--out DIR] [--format npz|mat|json]``: A, B, C, D
about the gravity-gradient equilibrium (docs/exchange.md)."""
from __future__ import annotations

from pathlib import Path

from ..config import load_spacecraft
from ..dynamics.structure import build
from ..exchange.linear_export import model_dict, write as write_linear
from ..outdir import OutputError
from .common import overrides


def register(sub) -> None:
    """The ``linearize`` subcommand."""
    lp = sub.add_parser("linearize", help="A, B, C, D about the gravity-gradient equilibrium")
    lp.add_argument("spacecraft")
    lp.add_argument("--set", action="append", metavar="NAME=VALUE")
    lp.add_argument("--out", default="out", metavar="DIR")
    lp.add_argument("--format", choices=("npz", "mat", "json"), default="npz",
                    help="linear.npz (default), linear.mat (MATLAB, scipy.io.loadmat) or linear.json: A, B, C, D "
                         "with state, input and output names, units and the operating point (docs/exchange.md)")
    lp.set_defaults(func=cmd_linearize)



def cmd_linearize(args) -> int:
    from ..dynamics.linear import linearize      # lazy: scipy.optimize / scipy.linalg (a fast --help)

    sc = load_spacecraft(args.spacecraft, overrides=overrides(args.set))
    out = Path(args.out)
    try:                                   # before the work
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(out, f"cannot create it: {e.strerror or e}") from None
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    lin = linearize(model, orbit)          # EquilibriumError (no equilibrium found): never a silent fallback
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
