"""``flexfmu ssp export SCENARIO --out system.ssp`` (``flexfmu run system.ssp`` imports one)."""
from __future__ import annotations

from ..ssp.export import export_ssp
from .common import overrides


def cmd_ssp_export(args) -> int:
    rep = export_ssp(args.scenario, args.out, overrides=overrides(args.set), fmu_dir=args.fmus,
                     rebuild=args.rebuild, parameters=args.parameters)
    print(f"wrote {rep.path}: {len(rep.components)} components ({', '.join(rep.components)}), "
          f"{rep.connections} connections, {rep.parameters} parameter values; "
          f"SystemStructure.ssd valid against the SSP 1.0 schemas")
    return 0


def register(sub) -> None:
    """The ``ssp export`` subcommand."""
    sp = sub.add_parser("ssp", help="SSP 1.0 (System Structure and Parameterization) export; "
                                    "`flexfmu run FILE.ssp` imports one")
    ssub = sp.add_subparsers(dest="ssp_command", required=True)
    ep = ssub.add_parser("export", help="a scenario as an .ssp file: SystemStructure.ssd and the FMUs in resources/")
    ep.add_argument("scenario", help="scenario TOML file (docs/scenarios.md)")
    ep.add_argument("--out", required=True, metavar="FILE.ssp", help="the SSP file to write (replaced if it exists)")
    ep.add_argument("--set", action="append", metavar="NAME=VALUE", help="scenario override, as for `flexfmu run`")
    ep.add_argument("--fmus", default="fmus", metavar="DIR", help="where FMUs are found and missing ones built")
    ep.add_argument("--rebuild", action="store_true", help="rebuild the built-in FMUs first")
    ep.add_argument("--parameters", choices=("ssv", "inline"), default="ssv",
                    help="parameter bindings as SSV files under resources/ (default) or inline in the SSD")
    ep.set_defaults(func=cmd_ssp_export)
