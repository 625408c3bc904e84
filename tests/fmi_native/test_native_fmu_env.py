"""`flexfmu fmu-env`: what a non-Python host needs.  The variables it prints for the pythonfmu
FMUs are checked end to end: a plain C host (fmu_c_host.c) runs the pythonfmu sfu FMU with
exactly them, and without them it gets the reason it fails; a native FMU needs none."""
from __future__ import annotations

import math
import os
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from flexfmu.cli import main
from flexfmu.fmi.hostenv import pythonfmu_host_environment
from flexfmu.native import build as core_build

HOST = Path(__file__).with_name("fmu_c_host.c")


def test_fmu_env_prints_nothing_needed_for_native_fmus_and_the_variables_for_pythonfmu(capsys):
    assert main(["fmu-env"]) == 0
    out = capsys.readouterr().out
    env = pythonfmu_host_environment()
    assert "native FMUs (flexfmu build, the default): a host needs nothing" in out
    for name in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH"):
        assert f"  {name}={env[name]}" in out
    assert Path(env["LD_PRELOAD"]).name.startswith("libpython") and Path(env["LD_PRELOAD"]).is_file()
    import numpy

    assert str(Path(numpy.__file__).parents[1]) in env["PYTHONPATH"].split(os.pathsep)
    assert main(["fmu-env", "--shell"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [x.split("=")[0] for x in lines if x.startswith("export ")] == \
           ["export LD_PRELOAD", "export PYTHONHOME", "export PYTHONPATH"]


@pytest.fixture(scope="module")
def c_host(fmu_dir, tmp_path_factory):
    cc = core_build.find_compiler()
    if cc is None:  # pragma: no cover
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("env_host")
    exe = d / "fmu_c_host"
    inc = Path(core_build.__file__).parent / "c" / "fmi2"
    res = subprocess.run(cc.split() + ["-std=c99", "-O1", "-I", str(inc), str(HOST), "-o", str(exe), "-ldl", "-lm"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    with zipfile.ZipFile(fmu_dir / "sfu.fmu") as z:
        z.extractall(d / "sfu")
    md = read_model_description(str(fmu_dir / "sfu.fmu"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    lib = d / "sfu" / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return [str(exe), str(lib), md.guid, "cs", "3", str(vr["pitch0"]), str(vr["pitch"]), "0"]


def test_the_pythonfmu_fmu_runs_in_a_c_host_with_exactly_those_variables(c_host):
    env = {k: v for k, v in pythonfmu_host_environment().items() if k != "problems"}
    res = subprocess.run(c_host, capture_output=True, text=True, env=env, timeout=300)
    words = res.stdout.split()
    assert words[:1] == ["pitch"] and math.isfinite(float(words[1])) and abs(float(words[1]) - 0.01) < 1e-3, \
        (res.returncode, res.stdout, res.stderr[-2000:])
    # res.returncode is not asserted: pythonfmu 0.7 may crash the process at exit (docs/fmus.md)


def test_without_them_the_pythonfmu_fmu_says_why_it_cannot_load(c_host):
    res = subprocess.run(c_host, capture_output=True, text=True, env={}, timeout=300)
    assert res.returncode != 0
    assert "cannot load the pythonfmu library" in res.stderr and "undefined symbol: _Py_NoneStruct" in res.stderr
