"""`flexfmu build --native --fmi 3`: FMI 3.0 native FMUs from the command line; --fmi 3 without
--native is refused (the pythonfmu FMUs are FMI 2.0)."""
from __future__ import annotations

from fmpy import read_model_description

from flexfmu.cli import main


def test_build_native_fmi3_writes_a_valid_me_and_cs_fmu(tmp_path, capsys):
    out = tmp_path / "native3"
    assert main(["build", "--native", "--fmi", "3", "sfu", "--out", str(out)]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith(f"wrote {out / 'sfu.fmu'}  (flexfmu_sfu_native3, guid {{") and line.endswith("valid)")
    md = read_model_description(str(out / "sfu.fmu"))
    assert md.fmiVersion == "3.0" and md.coSimulation is not None and md.modelExchange is not None


def test_fmi3_without_native_is_refused_with_the_reason(tmp_path, capsys):
    assert main(["build", "--fmi", "3", "sfu", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--fmi 3: the pythonfmu FMUs are FMI 2.0 only" in err and "Traceback" not in err
    assert not list(tmp_path.glob("*.fmu"))
