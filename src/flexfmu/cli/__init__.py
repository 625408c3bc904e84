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
their ``cmd_*`` functions; nothing in flexfmu imports this package.  A run imports the
module of its command only (``COMMAND_MODULES``): ``flexfmu simulate`` does not load the
FMU builders, the master, the batch runner or the SSP reader (~70 ms of its start-up);
``flexfmu --help``, no command or an unknown one build the whole parser.
"""
from __future__ import annotations

import argparse
import atexit
import gc
import importlib
import os
import re
import sys

# One BLAS thread unless the user chose otherwise, set before numpy is first imported (through
# flexfmu.simulate below): flexfmu's matrices have tens of rows, so BLAS threads never pay, and
# OpenBLAS starts one per core at numpy's import, each spinning ~0.1 s: every command paid
# ~0.1 s of CPU per extra core, and ~40 ms of wall on a busy 2-core machine.
BLAS_THREADS = "OPENBLAS_NUM_THREADS"
os.environ.setdefault(BLAS_THREADS, "1")

from ..outdir import OutputError  # noqa: E402 - after the BLAS setting
from ..problems import ConfigError, FEMError  # noqa: E402
from ..simulate import is_interrupt  # noqa: E402

#: the command modules (flexfmu.cli.<name>) in the order of ``flexfmu --help``
COMMANDS = ("simulate", "describe", "linearize", "run", "modes", "fmus", "batch", "plot", "ssp")
#: each subcommand's module, which registers it (tests/test_startup_imports.py holds this equal
#: to what the modules register)
COMMAND_MODULES = {"simulate": "simulate", "describe": "describe", "linearize": "linearize", "run": "run",
                   "modes": "modes", "build": "fmus", "inspect": "fmus", "validate": "fmus", "fmu-env": "fmus",
                   "batch": "batch", "plot": "plot", "ssp": "ssp"}


def command_module(name: str):
    """The module flexfmu.cli.<name> (one of COMMANDS), imported on first use."""
    return importlib.import_module(f"{__name__}.{name}")   # lazy: a run loads its own command's module only


def make_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or of ``command`` alone (a known subcommand name: the
    parser a run of it needs, with no other command's module imported)."""
    # every command in the usage line, also when one command's parser alone is built
    usage = "%(prog)s [-h] {" + ",".join(COMMAND_MODULES) + "} ..."
    ap = argparse.ArgumentParser(prog="flexfmu", usage=usage,
                                 description="Flexible orbiting spacecraft dynamics and FMUs")
    sub = ap.add_subparsers(dest="command", required=True, prog="flexfmu")
    names = (COMMAND_MODULES[command],) if command in COMMAND_MODULES else COMMANDS
    for name in names:
        command_module(name).register(sub)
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
    # an output folder's or an FE model's error says where itself (the folder; the FE object and field)
    if not isinstance(e, ConfigError) or isinstance(e, (OutputError, FEMError)) or not e.problems:
        return str(e)
    command = next((a for a in argv if not a.startswith("-")), "")
    in_files = [p for p in e.problems if p.file]
    kind = FILE_KINDS.get(command, "input") if in_files else "command line"
    n = len(e.problems)
    return "\n  ".join([f"{n} problem{'s' if n != 1 else ''} in the {kind}:"] + [str(p) for p in e.problems])


def freeze_heap_at_exit() -> None:
    """Register gc.freeze as an exit handler (once per process).  At exit the interpreter runs a
    full cyclic collection over every object it tracks (numpy's and flexfmu's modules): 10-15 ms
    of each command here, after its work is done and its files are closed.  Frozen objects are
    left out of that pass; reference counting still frees the rest and the other exit handlers
    still run, so nothing is lost (Python never promised finalizers of objects alive at exit)."""
    if not _EXIT_HANDLER:
        atexit.register(gc.freeze)
        _EXIT_HANDLER.append(gc.freeze)


_EXIT_HANDLER: list = []


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    freeze_heap_at_exit()
    try:
        # the subcommand comes first: the parser's only option of its own is --help
        args = make_parser(argv[0] if argv else None).parse_args(_join_negative_values(argv))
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
