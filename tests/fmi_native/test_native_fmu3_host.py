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

from c_host_checks import assert_twenty_clean_runs, assert_valgrind_clean  # noqa: E402 (tests/fmi_native on sys.path)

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
    assert_twenty_clean_runs(_args(host3, fmu, mode, 60))


@pytest.mark.skipif(shutil.which("valgrind") is None,
                    reason="valgrind is not installed (Debian package valgrind): the memcheck run is skipped")
@pytest.mark.parametrize("mode", ["cs", "me"])
def test_valgrind_finds_no_invalid_access_and_no_definite_leak_fmi3(host3, mode):
    assert_valgrind_clean(_args(host3, "sfu", mode, 5 if mode == "cs" else 300))
