"""Catalogue (issue 9): bad command lines at the top of ``flexfmu``, where the command is chosen.

A run builds the parser of its own command only (flexfmu.cli.COMMAND_MODULES, issue 10's
start-up); these cases hold that the top-level errors did not get worse for it.  Outcome
class "refused": exit 2 and argparse's usage on stderr, which names every command (also
when only one command's parser was built) and says what is wrong; no traceback.  "legal":
``--help`` exits 0 and lists every command.
"""
from __future__ import annotations

import pytest

from flexfmu.cli import COMMAND_MODULES, main

EVERY = "{" + ",".join(COMMAND_MODULES) + "}"

# (id, argv, fragments of stderr)
REFUSED = [
    ("no-command", [], ["the following arguments are required: command"]),
    ("unknown-command", ["simulat", "sfu", "--stop-time", "10"],
     ["argument command: invalid choice: 'simulat'", "'simulate'", "'fmu-env'"]),
    ("option-before-the-command", ["--stop-time", "10", "simulate", "sfu"],
     ["argument command: invalid choice: '10'", "'simulate'"]),     # the option's value taken for the command
    ("command-in-capitals", ["SIMULATE", "sfu"], ["invalid choice: 'SIMULATE'"]),
    ("unknown-option-of-a-known-command", ["fmu-env", "--bogus"], ["unrecognized arguments: --bogus"]),
    ("simulate-without-its-arguments", ["simulate"],
     ["usage: flexfmu simulate", "the following arguments are required: spacecraft, --stop-time"]),
    ("ssp-without-its-subcommand", ["ssp"], ["usage: flexfmu ssp", "required: ssp_command"]),
]


@pytest.mark.parametrize("argv, words", [c[1:] for c in REFUSED], ids=[c[0] for c in REFUSED])
def test_a_bad_command_line_exits_2_with_the_usage(argv, words, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: flexfmu") and "Traceback" not in err
    if not err.startswith("usage: flexfmu simulate") and not err.startswith("usage: flexfmu ssp"):
        assert err.startswith(f"usage: flexfmu [-h] {EVERY} ...")      # every command, whichever parser ran
    for w in words:
        assert w in err


@pytest.mark.parametrize("argv", [["--help"], ["-h", "simulate"]], ids=["help", "help-before-a-command"])
def test_the_top_level_help_lists_every_command(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 0
    out = capsys.readouterr().out
    for name in COMMAND_MODULES:
        assert f"\n    {name} " in out, name                       # each with its help line


def test_a_command_help_is_its_own(capsys):
    with pytest.raises(SystemExit) as e:
        main(["build", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: flexfmu build") and "--python" in out and "--stop-time" not in out
