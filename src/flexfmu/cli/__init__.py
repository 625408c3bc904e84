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

One module per command family registers its subcommands (``register(sub)``) and holds
their ``cmd_*`` functions; nothing in flexfmu imports this package.
"""
from __future__ import annotations

import argparse
import os
import re
import sys

from ..outdir import OutputError
from ..problems import ConfigError
from ..simulate import is_interrupt
from . import batch, describe, fmus, linearize, modes, plot, run, simulate, ssp

#: the command modules in the order of ``flexfmu --help``
COMMANDS = (simulate, describe, linearize, run, modes, fmus, batch, plot, ssp)


def make_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="flexfmu", description="Flexible orbiting spacecraft dynamics and FMUs")
    sub = ap.add_subparsers(dest="command", required=True)
    for module in COMMANDS:
        module.register(sub)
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
        if not is_interrupt(e):         # a SystemError of its own: a bug, keep its traceback
            raise
        print("flexfmu: interrupted", file=sys.stderr)
        return 130
