"""Catalogue (issue 9): malformed FMU files through `flexfmu validate`, `flexfmu inspect` and
`flexfmu run`, FMUs written concurrently into one folder, and the extraction folders of the
master's units.

Each FMU case is a file made from the session's orbit.fmu (tests/conftest.py) and is given
to the three commands through ``flexfmu.cli.main``; each asserts the exit code, a fragment of
the message that names the file and the problem, and that no traceback is printed.  Outcome
classes: ``error`` (exit 1 from validate = its number of problems, exit 2 from inspect and
run), or ``legal`` (validate: "valid", inspect: the description, run: "completed").
"""
from __future__ import annotations

import gc
import os
import re
import subprocess
import sys
import tempfile
import textwrap
import zipfile
from pathlib import Path

import pytest

from flexfmu.cli import main
from flexfmu.cosim.participants import FMUUnit, UnitError
from flexfmu.fmi.fmufile import validation_problems

LIB = "binaries/linux64/FlexfmuOrbit.so"
ON_LINUX64 = sys.platform.startswith("linux") and os.uname().machine == "x86_64"

pytestmark = pytest.mark.skipif(not ON_LINUX64, reason="the cases are made from and for the linux64 binary")


# ------------------------------------------------------------------------------ the files
def _rewrite(src: Path, dst: Path, *, drop=lambda n: False, data=None, add=(), md=None) -> Path:
    """A copy of the FMU ``src`` without the members ``drop`` selects, with ``data(name, bytes)``
    applied to each member, ``md(text)`` to modelDescription.xml, and extra members ``add``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            if drop(info.filename):
                continue
            b = zin.read(info.filename)
            if md is not None and info.filename == "modelDescription.xml":
                b = md(b.decode()).encode()
            if data is not None:
                b = data(info.filename, b)
            zout.writestr(info.filename, b)
        for name, b in add:
            zout.writestr(zipfile.ZipInfo(name), b)
    return dst


def _damaged(src: Path, dst: Path) -> Path:
    """A stored (uncompressed) copy with one byte of the win64 DLL's data flipped: the zip
    opens, modelDescription.xml reads, the DLL fails its CRC-32."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_STORED) as zout:
        for info in zin.infolist():
            zout.writestr(info.filename, zin.read(info.filename))
    raw = bytearray(dst.read_bytes())
    with zipfile.ZipFile(dst) as z:
        info = z.getinfo("binaries/win64/FlexfmuOrbit.dll")
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    raw[start + 1000] ^= 0xFF
    dst.write_bytes(bytes(raw))
    return dst


def _make(case: str, src: Path, d: Path) -> Path:
    p = d / f"{case}.fmu"
    raw = src.read_bytes()
    makers = {
        "valid": lambda: p.write_bytes(raw),
        "truncated": lambda: p.write_bytes(raw[: len(raw) // 2]),
        "tail-cut": lambda: p.write_bytes(raw[:-100]),
        "random-bytes": lambda: p.write_bytes(os.urandom(4096)),
        "empty-file": lambda: p.write_bytes(b""),
        "text-file": lambda: p.write_text("this is not an FMU\n"),
        "damaged-member": lambda: _damaged(src, p),
        "no-binaries": lambda: _rewrite(src, p, drop=lambda n: n.startswith("binaries/")),
        "windows-binary-only": lambda: _rewrite(src, p, drop=lambda n: n.startswith("binaries/linux64/")),
        "binary-not-elf": lambda: _rewrite(src, p, data=lambda n, b: os.urandom(4096) if n == LIB else b),
        "binary-truncated-elf": lambda: _rewrite(src, p, data=lambda n, b: b[:64] if n == LIB else b),
        "identifier-without-binary": lambda: _rewrite(src, p, md=lambda t: t.replace(
            'modelIdentifier="FlexfmuOrbit"', 'modelIdentifier="Other"')),
        "no-model-description": lambda: _rewrite(src, p, drop=lambda n: n == "modelDescription.xml"),
        "model-description-not-xml": lambda: _rewrite(src, p, md=lambda t: t[: len(t) // 2]),
        "model-description-wrong-root": lambda: _rewrite(src, p, md=lambda t: "<?xml version='1.0'?><model/>"),
        "model-description-fmi3": lambda: _rewrite(src, p, md=lambda t: t.replace('fmiVersion="2.0"',
                                                                                   'fmiVersion="3.0"')),
        "model-description-no-guid": lambda: _rewrite(src, p, md=lambda t: re.sub(r' guid="[^"]*"', "", t)),
        "variable-without-type": lambda: _rewrite(src, p, md=lambda t: re.sub(r"<Real[^>]*/>", "", t, count=1)),
        "model-exchange-only": lambda: _rewrite(src, p, md=lambda t: re.sub(
            r"<CoSimulation [^>]*/>", '<ModelExchange modelIdentifier="FlexfmuOrbit"/>', t)),
        "absolute-member": lambda: _rewrite(src, p, add=[("/tmp/flexfmu-evil.txt", b"x")]),
        "drive-letter-member": lambda: _rewrite(src, p, add=[("C:/evil.txt", b"x")]),
        "dotdot-member": lambda: _rewrite(src, p, add=[("resources/../../flexfmu-evil.txt", b"x")]),
        "backslash-member": lambda: _rewrite(src, p, add=[("resources\\evil.txt", b"x")]),
        "directory": lambda: p.mkdir(),
        "missing": lambda: None,
    }
    makers[case]()
    return p


# case -> (validate: None = "valid", else a fragment; inspect: None = legal, else a fragment;
#          run: None = "completed", else a fragment)
NOT_ZIP = "is not a zip archive"
NO_BIN = "has no binary for this platform: binaries/linux64/FlexfmuOrbit.so is missing"
CASES = {
    "valid": (None, None, None),
    "truncated": (NOT_ZIP, NOT_ZIP, NOT_ZIP),
    "tail-cut": (NOT_ZIP, NOT_ZIP, NOT_ZIP),
    "random-bytes": (NOT_ZIP, NOT_ZIP, NOT_ZIP),
    "empty-file": ("is empty (0 bytes)", "is empty (0 bytes)", "is empty (0 bytes)"),
    "text-file": (NOT_ZIP, NOT_ZIP, NOT_ZIP),
    "damaged-member": ("member 'binaries/win64/FlexfmuOrbit.dll' is damaged", None,
                       "cannot be extracted: BadZipFile: Bad CRC-32 for file 'binaries/win64/FlexfmuOrbit.dll'"),
    "no-binaries": (NO_BIN + " (the archive has no binaries)", None, NO_BIN),
    "windows-binary-only": (NO_BIN + " (the archive has binaries/win64/FlexfmuOrbit.dll)", None, NO_BIN),
    "binary-not-elf": ("FlexfmuOrbit.so is not a shared library (no ELF header)", None,
                       "FlexfmuOrbit.so is not a shared library (no ELF header)"),
    # validate does not load binaries (that would run their code): only a load finds this one
    "binary-truncated-elf": (None, None, "its binary binaries/linux64/FlexfmuOrbit cannot be loaded"),
    "identifier-without-binary": ("binaries/linux64/Other.so is missing (the archive has binaries/linux64/"
                                  "FlexfmuOrbit.so", None, "binaries/linux64/Other.so is missing"),
    "no-model-description": ("has no modelDescription.xml", "has no modelDescription.xml",
                             "has no modelDescription.xml"),
    "model-description-not-xml": ("modelDescription.xml is not well-formed XML", "is not well-formed XML",
                                  "is not well-formed XML"),
    "model-description-wrong-root": ("the root element is <model>, not <fmiModelDescription>", "the root element "
                                     "is <model>", "the root element is <model>"),
    "model-description-fmi3": ("fmiVersion = '3.0': flexfmu runs FMI 2.0 FMUs", "fmiVersion = '3.0'",
                               "fmiVersion = '3.0'"),
    "model-description-no-guid": ("modelDescription.xml has no guid", "has no guid", "has no guid"),
    "variable-without-type": ("Element 'ScalarVariable': Missing child element", "fmpy cannot read its "
                              "modelDescription.xml", "fmpy cannot read its modelDescription.xml"),
    "model-exchange-only": ("has no <CoSimulation>: not a co-simulation FMU", None, "is not a co-simulation FMU"),
    "absolute-member": ("member '/tmp/flexfmu-evil.txt' has an absolute path", "has an absolute path",
                        "has an absolute path"),
    "drive-letter-member": ("member 'C:/evil.txt' has an absolute path", "has an absolute path",
                            "has an absolute path"),
    "dotdot-member": ("member 'resources/../../flexfmu-evil.txt' leaves the FMU's folder", "leaves the FMU's folder",
                      "leaves the FMU's folder"),
    "backslash-member": ("has backslashes (FMI requires forward slashes)", "has backslashes", "has backslashes"),
    "directory": ("is a directory, not an FMU file", "is a directory, not an FMU file", "no FMU file"),
    "missing": ("no such file", "no such file", "no FMU file"),
}


@pytest.fixture(scope="module")
def bad_fmus(fmu_dir, tmp_path_factory):
    d = tmp_path_factory.mktemp("bad_fmus")
    return {case: _make(case, fmu_dir / "orbit.fmu", d) for case in CASES}


def _cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return rc, out, err


@pytest.mark.parametrize("case", list(CASES))
def test_validate(case, bad_fmus, capsys):
    path = bad_fmus[case]
    want = CASES[case][0]
    rc, out, _ = _cli(capsys, "validate", path)
    lines = out.splitlines()
    assert lines[0].startswith(f"{path}: ")
    if want is None:
        assert rc == 0 and lines == [f"{path}: valid"]
    else:
        n = int(re.match(r".*: (\d+) problem\(s\)$", lines[0]).group(1))
        assert rc == n == len(lines) - 1 >= 1          # exit code = number of problems, one per line
        assert want in out


@pytest.mark.parametrize("case", list(CASES))
def test_inspect(case, bad_fmus, capsys):
    path = bad_fmus[case]
    want = CASES[case][1]
    rc, out, err = _cli(capsys, "inspect", path)
    if want is None:
        assert rc == 0 and out.startswith("flexfmu_orbit: Keplerian orbit")
        assert "outputs (11):" in out and "theta_dot" in out
    else:
        assert rc == 2 and out == ""
        assert err.startswith(f"flexfmu: {path}: ") and want in err


@pytest.mark.parametrize("case", list(CASES))
def test_run(case, bad_fmus, tmp_path, capsys):
    path = bad_fmus[case]
    want = CASES[case][2]
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'name = "bad-fmu"\n[experiment]\nstop_time = 2.0\nstep = 1.0\n'
                        f'[[fmus]]\nname = "x"\nfmu = "{path}"\n')
    rc, out, err = _cli(capsys, "run", scenario, "--out", tmp_path / "out", "--fmus", tmp_path / "fmus",
                        "--no-plots")
    if want is None:
        assert rc == 0 and "completed" in out
    else:
        assert rc == 2
        assert str(path) in err and want in err and "fmus[0] (x)" in err


# ------------------------------------------------------------------------------ concurrent builds
BUILDER = textwrap.dedent("""
    import os, sys, time
    from pathlib import Path
    from flexfmu.fmi import build
    from flexfmu.fmi.fmufile import validation_problems

    out, barrier, kind, n = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3], int(sys.argv[4])
    (barrier / str(os.getpid())).touch()           # all four start together, after their imports
    t0 = time.time()
    while len(os.listdir(barrier)) < 4 and time.time() - t0 < 60:
        time.sleep(0.005)
    bad = []
    for _ in range(n):
        p = build.build_orbit_fmu(out) if kind == "orbit" else build.build_spacecraft_fmu(kind, out)
        bad += validation_problems(p)              # read while the others write
    print("BAD" if bad else "OK", bad)
""")


@pytest.mark.parametrize("kind, trials, builds", [("orbit", 2, 2), ("sfu", 1, 1)])
def test_concurrent_builds_into_one_empty_folder(kind, trials, builds, tmp_path):
    """Four processes build (and read back) the same FMU into one empty folder at once: each
    FMU is written to a temporary file and renamed under the folder's lock, so no reader ever
    sees a half-written zip (before: BadZipFile in 2 of 6 trials of three `flexfmu run`)."""
    for trial in range(trials):
        out = tmp_path / f"fmus{trial}"
        barrier = tmp_path / f"barrier{trial}"
        barrier.mkdir()
        procs = [subprocess.Popen([sys.executable, "-c", BUILDER, str(out), str(barrier), kind, str(builds)],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(4)]
        results = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
        for so, se, rc in results:
            assert rc == 0 and so.startswith("OK"), (rc, so[-2000:], se[-2000:])
        name = "orbit" if kind == "orbit" else kind
        assert sorted(os.listdir(out)) == sorted([f"{name}.fmu", f".{name}.fmu.lock"])    # no temporary left
        assert validation_problems(out / f"{name}.fmu") == []


# ------------------------------------------------------------------------------ extraction folders
def _run_briefly(u: FMUUnit) -> None:
    u.instantiate()
    u.setup(0.0, 20.0)
    u.enter_initialization()
    u.exit_initialization()
    u.do_step(0.0, 10.0)
    assert u.get(["theta"])[0] > 0.0


def test_a_terminated_unit_leaves_no_extraction_folder(fmu_dir):
    u = FMUUnit("orbit", fmu_dir / "orbit.fmu")
    d = Path(u.unzip_dir)
    assert (d / "binaries" / "linux64").is_dir()
    _run_briefly(u)
    u.terminate()
    assert not d.exists()


def test_a_unit_that_never_ran_is_removed_by_close_or_when_dropped(fmu_dir):
    u = FMUUnit("orbit", fmu_dir / "orbit.fmu")
    d = Path(u.unzip_dir)
    u.close()
    assert not d.exists()
    u = FMUUnit("orbit", fmu_dir / "orbit.fmu")
    d = Path(u.unzip_dir)
    u.instantiate()
    u.close()                                   # freed without fmi2Terminate (never initialized)
    assert not d.exists()
    u = FMUUnit("orbit", fmu_dir / "orbit.fmu")
    d = Path(u.unzip_dir)
    del u
    gc.collect()
    assert not d.exists()


def test_a_unit_of_a_broken_fmu_leaves_nothing(bad_fmus, tmp_path, monkeypatch):
    """The truncated binary is found only by loading it, after the extraction."""
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    cwd = os.getcwd()
    with pytest.raises(UnitError, match="its binary binaries/linux64/FlexfmuOrbit cannot be loaded") as e:
        FMUUnit("x", bad_fmus["binary-truncated-elf"])
    assert e.value.path == str(bad_fmus["binary-truncated-elf"])
    assert os.getcwd() == cwd                  # fmpy's failed load had left it in the (removed) binaries folder
    with pytest.raises(UnitError, match="cannot be extracted"):
        FMUUnit("x", bad_fmus["damaged-member"])
    assert os.listdir(tmp_path) == []


def test_a_run_leaves_no_extraction_folder(fmu_dir, tmp_path, monkeypatch, capsys):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'name = "two-units"\n[experiment]\nstop_time = 3.0\nstep = 1.0\n'
                        f'[[fmus]]\nname = "o1"\nfmu = "{fmu_dir / "orbit.fmu"}"\n'
                        f'[[fmus]]\nname = "o2"\nfmu = "{fmu_dir / "orbit.fmu"}"\n')
    rc, out, _ = _cli(capsys, "run", scenario, "--out", tmp_path / "out", "--no-plots")
    assert rc == 0 and "completed" in out
    assert os.listdir(tmp) == []
