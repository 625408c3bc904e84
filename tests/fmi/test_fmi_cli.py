"""flexfmu build / inspect / validate / fmu-env."""
from __future__ import annotations

import zipfile

from flexfmu.cli import main


def test_build_a_toml_spacecraft_and_validate(tmp_path, capsys):
    toml = tmp_path / "tiny.toml"
    toml.write_text('name = "tiny"\n[central]\nmass = 10.0\ninertia = [1.0, 2.0, 3.0, 0.0, 0.0, 0.0]\n')
    assert main(["build", "--python", str(toml), "--no-orbit", "--out", str(tmp_path / "out")]) == 0
    fmu = tmp_path / "out" / "tiny.fmu"
    assert fmu.is_file() and "valid" in capsys.readouterr().out
    assert main(["validate", str(fmu)]) == 0


def test_build_unknown_spacecraft_is_exit_2(tmp_path, capsys):
    assert main(["build", "no-such-craft", "--out", str(tmp_path)]) == 2
    assert "no-such-craft" in capsys.readouterr().err


def test_validate_exit_code_counts_problems(fmus, tmp_path, capsys):
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(fmus["orbit"]) as zin, zipfile.ZipFile(bad, "w") as zout:
        for name in zin.namelist():
            data = zin.read(name)
            if name == "modelDescription.xml":      # drop every output's <Unknown>: one problem per check
                data = data.replace(b"<Outputs>", b"<Outputs><!--").replace(b"</Outputs>", b"--></Outputs>")
            zout.writestr(name, data)
    n = main(["validate", str(bad), str(fmus["orbit"]), str(tmp_path / "missing.fmu")])
    out = capsys.readouterr().out
    assert n >= 2 and "missing.fmu: 1 problem" in out and f"{fmus['orbit']}: valid" in out


def test_inspect_lists_the_variables(fmus, capsys):
    assert main(["inspect", str(fmus["sfu"])]) == 0
    out = capsys.readouterr().out
    assert "FlexfmuSfuSpacecraft" in out and "B1.deploy_duration" in out and "B1.tip" in out
    assert main(["inspect", "--markdown", str(fmus["orbit"])]) == 0
    md = capsys.readouterr().out
    assert "| `theta_dot` | output | continuous | Real |  | rad/s |" in md


def test_fmu_env(capsys):
    assert main(["fmu-env"]) == 0
    out = capsys.readouterr().out
    assert "pythonfmu" in out and "scipy" in out


def test_docgen_tables_and_docs_markers(fmus):
    from pathlib import Path

    from flexfmu.fmi.docgen import BEGIN, END, tables

    text = tables([fmus["orbit"], fmus["controller"]])
    assert "### `orbit.fmu` (FlexfmuOrbit)" in text and "| `torque_x` | output | discrete | Real |" in text
    doc = (Path(__file__).parents[2] / "docs" / "fmus.md").read_text()
    assert BEGIN in doc and END in doc and "| `B1.deploy_duration` | parameter | fixed | Real |" in doc
