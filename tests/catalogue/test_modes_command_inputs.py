"""Catalogue (issue 9): bad input to ``flexfmu modes STAGE``.

Each case runs the command (flexfmu.cli.main) and asserts the outcome class: "a clear error"
(exit code 2, the message naming the option, or the stage file and key, or the FE object
and field) or "legal" (exit code 0), and a fragment of what it prints."""
from __future__ import annotations

import pytest

from flexfmu.cli import main
from flexfmu.config.stages import stage_path

# (id, arguments after the stage, fragments of stderr)
REFUSED = [
    ("count-zero", ["--count", "0"], ["flexfmu: 1 problem in the command line:",
                                      "--count: must be an integer >= 1 (modes incl. the rigid-body ones), got 0"]),
    ("count-negative", ["--count", "-3"], ["--count: must be an integer >= 1 (modes incl. the rigid-body ones), "
                                           "got -3"]),
    ("plots-negative", ["--plots", "-1"], ["--plots: must be an integer >= 0 (mode-shape plots), got -1"]),
    ("count-and-plots", ["--count", "0", "--plots", "-2"], ["flexfmu: 2 problems in the command line:",
                                                            "--count: must be", "--plots: must be"]),
    # the FE model's own error, as before the merge into flexfmu.problems: its function and field
    ("lumped-count-beyond-the-mass-dofs", ["--count", "100000", "--mass", "lumped"],
     ["flexfmu: lumped_modes: count: must be < the number of mass-carrying DOFs (237), got 100001"]),
]


@pytest.mark.parametrize("args, fragments", [c[1:] for c in REFUSED], ids=[c[0] for c in REFUSED])
def test_refused_with_a_message_naming_what(args, fragments, capsys):
    assert main(["modes", "mb1", *args, "--out", ""]) == 2
    err = capsys.readouterr().err
    for f in fragments:
        assert f in err, err


# (id, a line of mb1.toml, its replacement, the problem as printed)
STAGE_FILES = [
    ("plate-thicker-than-wide", "width = 1.1547", "width = 0.1",
     "plates[0] (B4).thickness: must not exceed the width (0.25 > 0.1)"),
    ("section-negative-torsion", "GJ = 72110923.0", "GJ = -5.0", "sections.truss.GJ: must be > 0, got -5.0"),
]


@pytest.mark.parametrize("line, replacement, problem", [c[1:] for c in STAGE_FILES], ids=[c[0] for c in STAGE_FILES])
def test_a_bad_stage_file_names_its_file_and_key(line, replacement, problem, tmp_path, capsys):
    text = stage_path("mb1").read_text(encoding="utf-8")
    assert line in text
    f = tmp_path / "s.toml"
    f.write_text(text.replace(line, replacement, 1), encoding="utf-8")
    assert main(["modes", str(f), "--out", ""]) == 2
    assert f"{f}: {problem}" in capsys.readouterr().err


def test_legal_the_smallest_count_with_the_elastic_modes(capsys):
    assert main(["modes", "mb1", "--count", "8", "--out", ""]) == 0
    out = capsys.readouterr().out
    assert "6 rigid-body modes" in out
    lines = out.splitlines()
    rows = [ln.split() for ln in lines[next(i for i, ln in enumerate(lines) if "f [Hz]" in ln) + 1:]]
    assert [int(r[0]) for r in rows] == list(range(1, 9))
    assert all(float(r[1]) > 0.05 for r in rows[6:])     # the elastic ones, above the rigid-body ones
