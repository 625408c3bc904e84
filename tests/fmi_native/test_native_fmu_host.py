"""A plain C host (fmu_c_host.c, compiled here) runs the native FMUs with no Python and no
environment: 20 processes each exit 0 with the same result; valgrind memcheck finds no invalid
access and no definite leak; the FMU's sources built with AddressSanitizer and UBSan run clean."""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from flexfmu.native import build as core_build

from c_host_checks import assert_twenty_clean_runs, assert_valgrind_clean  # noqa: E402 (tests/fmi_native on sys.path)

HOST = Path(__file__).with_name("fmu_c_host.c")


def _compile(out: Path, include: Path, extra: list[str], opt: str = "-O1") -> Path:
    cc = core_build.find_compiler()
    if cc is None:  # pragma: no cover
        pytest.skip("no C compiler")
    cmd = cc.split() + ["-std=c99", opt, "-g", "-Wall", "-Wextra", "-Werror", "-I", str(include), str(HOST)] + extra \
        + ["-o", str(out), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)}:\n{res.stderr}")
    return out


@pytest.fixture(scope="module")
def host(native_fmus, tmp_path_factory):
    """(host executable, {fmu: (library, guid, vr pitch0, vr pitch, number of states)})."""
    d = tmp_path_factory.mktemp("c_host")
    fmus = {}
    for name in ("sfu", "pmc"):
        with zipfile.ZipFile(native_fmus[name]) as z:
            z.extractall(d / name)
        md = read_model_description(str(native_fmus[name]))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        lib = d / name / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        fmus[name] = (lib, md.guid, vr["pitch0"], vr["pitch"], md.numberOfContinuousStates)
    exe = _compile(d / "fmu_c_host", d / "sfu" / "sources", ["-ldl"])
    return exe, fmus


def _args(host, fmu, mode, steps):
    exe, fmus = host
    lib, guid, vr0, vr, nx = fmus[fmu]
    return [str(exe), str(lib), guid, mode, str(steps), str(vr0), str(vr), str(nx)]


@pytest.mark.parametrize("fmu, mode", [("sfu", "cs"), ("sfu", "me"), ("pmc", "cs")])
def test_a_c_host_runs_the_fmu_20_times_without_environment(host, fmu, mode):
    assert_twenty_clean_runs(_args(host, fmu, mode, 60))


@pytest.mark.skipif(shutil.which("valgrind") is None,
                    reason="valgrind is not installed (Debian package valgrind): the memcheck run is skipped")
@pytest.mark.parametrize("mode", ["cs", "me"])
def test_valgrind_finds_no_invalid_access_and_no_definite_leak(host, mode):
    assert_valgrind_clean(_args(host, "sfu", mode, 5 if mode == "cs" else 300))


def test_sanitizers_find_nothing(native_dir, tmp_path):
    """The FMU's sources/ compiled into the host with -fsanitize=address,undefined."""
    with zipfile.ZipFile(native_dir / "sfu.fmu") as z:
        z.extractall(tmp_path / "sfu")
    src = tmp_path / "sfu" / "sources"
    flags = ["-DFMU_STATIC", "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]
    try:
        exe = _compile(tmp_path / "host_asan", src, flags + [str(p) for p in sorted(src.glob("*.c"))], "-O0")
    except AssertionError as e:
        if "asan" in str(e).lower() or "ubsan" in str(e).lower() or "sanitize" in str(e).lower():
            pytest.skip(f"the compiler cannot build with sanitizers here: {str(e)[-300:]}")
        raise
    md = read_model_description(str(native_dir / "sfu.fmu"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    for mode, steps in (("cs", 20), ("me", 500)):
        res = subprocess.run([str(exe), "-", md.guid, mode, str(steps), str(vr["pitch0"]), str(vr["pitch"]),
                              str(md.numberOfContinuousStates)], capture_output=True, text=True, timeout=300,
                             env={"ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "print_stacktrace=1"})
        assert res.returncode == 0, (mode, res.stderr[-4000:])
