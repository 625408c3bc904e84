"""A plain C host (fmu3_c_host.c, compiled here) runs the FMI 3.0 native FMUs with no Python and
no environment: 20 processes each exit 0 with the same result; valgrind memcheck finds no
invalid access and no definite leak."""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from flexfmu.native import build as core_build

HOST = Path(__file__).with_name("fmu3_c_host.c")


@pytest.fixture(scope="module")
def host3(native3_fmus, tmp_path_factory):
    """(host executable, {fmu: (library, token, vr pitch0, vr pitch, number of states)})."""
    cc = core_build.find_compiler()
    if cc is None:  # pragma: no cover
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("c_host3")
    fmus = {}
    for name in ("sfu", "pmc"):
        with zipfile.ZipFile(native3_fmus[name]) as z:
            z.extractall(d / name)
        md = read_model_description(str(native3_fmus[name]))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        lib = d / name / "binaries" / "x86_64-linux" / f"{md.coSimulation.modelIdentifier}.so"
        fmus[name] = (lib, md.guid, vr["pitch0"], vr["pitch"], md.numberOfContinuousStates)
    exe = d / "fmu3_c_host"
    cmd = cc.split() + ["-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-I", str(d / "sfu" / "sources"),
                        str(HOST), "-o", str(exe), "-ldl", "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return exe, fmus


def _args(host3, fmu, mode, steps):
    exe, fmus = host3
    lib, token, vr0, vr, nx = fmus[fmu]
    return [str(exe), str(lib), token, mode, str(steps), str(vr0), str(vr), str(nx)]


@pytest.mark.parametrize("fmu, mode", [("sfu", "cs"), ("sfu", "me"), ("pmc", "cs")])
def test_a_c_host_runs_the_fmi3_fmu_20_times_without_environment(host3, fmu, mode):
    outs = set()
    for _ in range(20):
        res = subprocess.run(_args(host3, fmu, mode, 60), capture_output=True, text=True, env={}, timeout=60)
        assert res.returncode == 0, (res.returncode, res.stderr[-2000:])
        assert res.stderr == ""                      # every call returned fmi3OK, nothing logged
        outs.add(res.stdout)
    assert len(outs) == 1
    pitch = float(outs.pop().split()[1])
    assert 0.0 < abs(pitch) < 0.02                   # a libration started at 0.01 rad, 60 s later


@pytest.mark.skipif(shutil.which("valgrind") is None,
                    reason="valgrind is not installed (Debian package valgrind): the memcheck run is skipped")
@pytest.mark.parametrize("mode", ["cs", "me"])
def test_valgrind_finds_no_invalid_access_and_no_definite_leak_fmi3(host3, mode):
    cmd = ["valgrind", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite",
           "--show-leak-kinds=definite"] + _args(host3, "sfu", mode, 5 if mode == "cs" else 300)
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-4000:]
    assert "ERROR SUMMARY: 0 errors" in res.stderr
    assert "definitely lost: 0 bytes" in res.stderr or "All heap blocks were freed" in res.stderr
