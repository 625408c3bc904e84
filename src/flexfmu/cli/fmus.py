"""``flexfmu build | inspect | validate | fmu-env`` (registered by :func:`register`).

    flexfmu build [SPACECRAFT ...] [--out DIR] [--no-orbit] [--python] [--fmi 3]
                                                              one FMU per configuration (default: all built-in)
                                                              + orbit.fmu (+ controller.fmu with sfu); native
                                                              (compiled C) unless --python
    flexfmu inspect FMU [--markdown]                          model description and variable table
    flexfmu validate FMU ...                                  flexfmu's checks of the archive (readable, member paths,
                                                              this platform's binary) + fmpy's validation;
                                                              exit code = number of problems (max 255)
    flexfmu fmu-env [--shell]                                 what a host needs: nothing (native FMUs), the
                                                              variables of the pythonfmu FMUs; versions
"""
from __future__ import annotations

import platform
import shlex
import sys
from importlib import metadata
from pathlib import Path

from ..config import builtin_names
from ..fmi.build import build_fmus, fmu_kind_of
from ..fmi.docgen import markdown_table, variable_rows
from ..fmi.fmufile import read_description, validation_problems
from ..fmi.hostenv import pythonfmu_host_environment
from ..fmi.native_build import build_native_fmu, fmi3_validation_problems
from ..fmi.native_small import build_native_controller_fmu, build_native_orbit_fmu


def register(sub) -> None:
    """The ``build``, ``inspect``, ``validate`` and ``fmu-env`` subcommands."""
    bp = sub.add_parser("build", help="build the FMUs (spacecraft + orbit + controller): native, compiled from C, "
                                      "by default; pythonfmu with --python")
    bp.add_argument("spacecraft", nargs="*", help="built-in names or TOML paths (default: every built-in)")
    bp.add_argument("--out", default=None, metavar="DIR",
                    help="default fmus/native/ (fmus/native/fmi3/ with --fmi 3; fmus/ with --python): where "
                         "`flexfmu run --fmus fmus` finds them")
    bp.add_argument("--no-orbit", action="store_true", help="do not build orbit.fmu")
    bp.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                    help="FMI version of the native FMUs (default 2; 3: FMI 3.0 into fmus/native/fmi3/)")
    kind = bp.add_mutually_exclusive_group()
    kind.add_argument("--native", action="store_true",
                      help="native FMUs compiled from C, no Python at run time (the default when a C compiler is "
                           "present; without one the build falls back to pythonfmu with a warning): the spacecraft "
                           "as Model Exchange + Co-Simulation, orbit.fmu and controller.fmu as Co-Simulation")
    kind.add_argument("--python", action="store_true",
                      help="pythonfmu FMUs (FMI 2.0 co-simulation; need Python, numpy and scipy at run time) "
                           "into fmus/")
    bp.set_defaults(func=cmd_build)

    ip = sub.add_parser("inspect", help="model description and variables of an FMU")
    ip.add_argument("fmu")
    ip.add_argument("--markdown", action="store_true", help="a Markdown variable table (docs/fmus.md)")
    ip.set_defaults(func=cmd_inspect)

    vp = sub.add_parser("validate", help="check FMU files (archive, member paths, binary for this platform) and "
                                         "validate them with fmpy; exit code = number of problems")
    vp.add_argument("fmu", nargs="+")
    vp.set_defaults(func=cmd_validate)

    ep = sub.add_parser("fmu-env", help="what a host needs to run the FMUs: nothing for native ones; the "
                                        "environment variables for the pythonfmu ones, and package versions")
    ep.add_argument("--shell", action="store_true",
                    help="print only the pythonfmu FMUs' variables, as export lines "
                         "(eval \"$(flexfmu fmu-env --shell)\")")
    ep.set_defaults(func=cmd_fmu_env)


def cmd_build(args) -> int:
    kind = fmu_kind_of("python" if args.python else "native" if args.native else None)
    if kind == "native":
        out = Path(args.out if args.out is not None else "fmus/native" + ("/fmi3" if args.fmi == 3 else ""))
        names = args.spacecraft or builtin_names()
        paths = [build_native_fmu(n, out, fmi_version=args.fmi) for n in names]
        # as the pythonfmu set: orbit.fmu, and controller.fmu when sfu is built
        if not args.no_orbit:
            paths.append(build_native_orbit_fmu(out, fmi_version=args.fmi))
        if "sfu" in [str(n) for n in names]:
            paths.append(build_native_controller_fmu(out, "sfu", fmi_version=args.fmi))
    elif args.fmi != 2:
        raise ValueError(f"--fmi {args.fmi}: the pythonfmu FMUs are FMI 2.0 only; FMI 3.0 FMUs are native "
                         "(flexfmu build --fmi 3, without --python)")
    else:
        paths = build_fmus(args.spacecraft or None, Path(args.out or "fmus"), orbit=not args.no_orbit)
    n_bad = 0
    for p in paths:
        if args.fmi == 3:       # flexfmu's own reader runs FMI 2.0 FMUs: fmpy's checks and reader
            from fmpy import read_model_description     # lazy: fmpy only for FMI 3.0 (a fast --help)

            problems = fmi3_validation_problems(p)
            md = read_model_description(str(p))
        else:
            problems = validation_problems(p)
            md = read_description(p)
        n_bad += len(problems)
        print(f"wrote {p}  ({md.coSimulation.modelIdentifier}, guid {md.guid}, {len(md.modelVariables)} variables, "
              f"{'valid' if not problems else f'{len(problems)} problems'})")
        for pr in problems:
            print(f"  {pr}")
    if len(paths) > 1:                     # the last line says it all (one FMU: its own line does)
        folders = sorted({str(Path(p).parent) for p in paths})
        print(f"wrote {len(paths)} FMUs into {', '.join(folders)}: {', '.join(Path(p).name for p in paths)} "
              f"({'all valid' if not n_bad else f'{n_bad} problems'})")
    return 1 if n_bad else 0


def cmd_inspect(args) -> int:
    """The model description (an FMU for another platform, without this one's binary, is
    inspected too); FMUFileError, a ValueError the CLI reports, when the file is no FMU."""
    md = read_description(args.fmu, need_binary=False, need_co_simulation=False)
    cs = md.coSimulation
    de = md.defaultExperiment
    kind = "co-simulation" if cs is not None else "model exchange only (flexfmu runs co-simulation FMUs)"
    ident = (cs or md.modelExchange).modelIdentifier if (cs or md.modelExchange) is not None else "?"
    if args.markdown:
        print(f"### `{Path(args.fmu).name}`: {md.modelName}\n")
        print(f"{md.description}\n")
        print(f"modelIdentifier `{ident}`, GUID `{md.guid}`"
              + (f", default experiment {de.startTime}..{de.stopTime} s, step {de.stepSize} s" if de else "") + "\n")
        print(markdown_table(md))
        return 0
    print(f"{md.modelName}: {md.description}")
    print(f"  FMI {md.fmiVersion} {kind}, modelIdentifier {ident}, GUID {md.guid}")
    print(f"  generated by {md.generationTool}")
    if cs is not None:
        print(f"  state get/set {cs.canGetAndSetFMUstate}, serialize {cs.canSerializeFMUstate}, "
              f"variable step {cs.canHandleVariableCommunicationStepSize}")
    if de is not None:
        print(f"  default experiment: start {de.startTime}, stop {de.stopTime}, step {de.stepSize}, "
              f"tolerance {de.tolerance}")
    rows = variable_rows(md)
    w = max((len(r[0]) for r in rows), default=4)
    for cz in ("input", "parameter", "output"):
        sel = [r for r in rows if r[1] == cz]
        print(f"  {cz}s ({len(sel)}):")
        for r in sel:
            start = f" = {r[4]}" if r[4] else ""
            print(f"    {r[0]:{w}s} {r[3]:7s} {r[2]:10s} [{r[5] or '-'}]{start}  {r[6]}")
    return 0


def cmd_validate(args) -> int:
    total = 0
    for f in args.fmu:
        problems = validation_problems(f)
        total += len(problems)
        print(f"{f}: {'valid' if not problems else f'{len(problems)} problem(s)'}")
        for p in problems:
            print(f"  {p}")
    return min(total, 255)


def cmd_fmu_env(args) -> int:
    env = pythonfmu_host_environment()
    names = ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")
    if args.shell:                      # eval "$(flexfmu fmu-env --shell)"
        for pr in env["problems"]:
            print(f"# {pr}")
        for n in names:
            if env[n]:
                print(f"export {n}={shlex.quote(env[n])}")
        return 1 if env["LD_PRELOAD"] is None else 0

    def ver(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"

    print(f"python      {platform.python_version()} ({sys.executable}), {platform.system()} {platform.machine()}")
    for name in ("numpy", "scipy", "fmpy", "pythonfmu", "flexfmu"):
        print(f"{name:11s} {ver(name)}")
    try:
        from pythonfmu.builder import FmuBuilder     # lazy: pythonfmu is optional at run time

        print(f"pythonfmu binary for this platform: {'yes' if FmuBuilder.has_binary() else 'NO'}")
    except Exception as e:  # noqa: BLE001
        print(f"pythonfmu binary: unknown ({e})")
    print()
    print("native FMUs (flexfmu build, the default): a host needs nothing: no Python, no environment variable, no "
          "fmuResourceLocation (the binary links libc and libm only; the model is compiled in)")
    print()
    print("pythonfmu FMUs (flexfmu build --python): a non-Python host (a C program, ecos, libcosim, OMSimulator, "
          "...) must "
          "set, for the Python they were built with:")
    why = {"LD_PRELOAD": "pythonfmu's library does not link libpython (without it: 'undefined symbol: "
                         "_Py_NoneStruct', fmi2Fatal)",
           "PYTHONHOME": "the standard library of that libpython",
           "PYTHONPATH": "numpy and scipy for the embedded interpreter (the FMU carries flexfmu and pythonfmu)"}
    for n in names:
        print(f"  {n}={env[n] or '(none: see below)'}")
        print(f"      {why[n]}")
    print("  and pass fmuResourceLocation = the file:// URI of the extracted FMU's resources/ folder (pythonfmu "
          "loads its slave script from there; a wrong one crashes fmi2Instantiate)")
    print("  known: such a host process may still die at exit (SIGSEGV) after every call returned fmi2OK "
          "(pythonfmu 0.7 finalizes Python from its worker thread): prefer the native FMUs")
    for pr in env["problems"]:
        print(f"  problem: {pr}")
    print("  shell: eval \"$(flexfmu fmu-env --shell)\"")
    return 0
