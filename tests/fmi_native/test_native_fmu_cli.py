"""`flexfmu build --native`: the command builds native FMUs that validate and offer both interfaces."""
from __future__ import annotations

from fmpy import read_model_description

from flexfmu.cli import main


def test_build_native_writes_a_valid_me_and_cs_fmu(tmp_path, capsys):
    out = tmp_path / "native"
    assert main(["build", "--native", "sfu", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    for name in ("sfu", "orbit", "controller"):         # the spacecraft, the orbit and its controller, all native
        line = next(x for x in lines if x.startswith(f"wrote {out / (name + '.fmu')}"))
        assert line.endswith("valid)") and "_native" in line, line
    md = read_model_description(str(out / "sfu.fmu"))
    assert md.coSimulation is not None and md.modelExchange is not None
    assert md.modelExchange.providesDirectionalDerivative
    assert main(["validate", str(out / "sfu.fmu")]) == 0


def test_build_native_refuses_an_unknown_spacecraft(tmp_path, capsys):
    assert main(["build", "--native", "nosuch", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "nosuch" in err and "Traceback" not in err
