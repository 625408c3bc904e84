"""`flexfmu build --native --fmi 3`: FMI 3.0 native FMUs from the command line; --fmi 3 with
--python is refused (the pythonfmu FMUs are FMI 2.0)."""
from __future__ import annotations

from fmpy import read_model_description

from flexfmu.cli import main


def test_build_native_fmi3_writes_a_valid_me_and_cs_fmu(tmp_path, capsys):
    out = tmp_path / "native3"
    assert main(["build", "--native", "--fmi", "3", "sfu", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    for name, ident in (("sfu", "flexfmu_sfu_native3"), ("orbit", "flexfmu_orbit_native3"),
                        ("controller", "flexfmu_sfu_controller_native3")):     # with its orbit and controller
        line = next(x for x in lines if x.startswith(f"wrote {out / (name + '.fmu')}  "))
        assert line.startswith(f"wrote {out / (name + '.fmu')}  ({ident}, guid {{") and line.endswith("valid)"), line
        assert read_model_description(str(out / f"{name}.fmu")).fmiVersion == "3.0"
    assert lines[-1].endswith("(all valid)")
    md = read_model_description(str(out / "sfu.fmu"))
    assert md.fmiVersion == "3.0" and md.coSimulation is not None and md.modelExchange is not None


def test_fmi3_with_python_is_refused_with_the_reason(tmp_path, capsys):
    assert main(["build", "--python", "--fmi", "3", "sfu", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--fmi 3: the pythonfmu FMUs are FMI 2.0 only" in err and "Traceback" not in err
    assert not list(tmp_path.glob("*.fmu"))
