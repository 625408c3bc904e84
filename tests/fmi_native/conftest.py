"""Session fixtures: the native FMUs (sfu, pmc) built once per session into a temporary folder."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # native_fmu_helpers


@pytest.fixture(scope="session")
def native_dir(tmp_path_factory):
    from flexfmu.fmi.native_build import build_native_fmu
    from flexfmu.native import build as core_build

    if core_build.find_compiler() is None:  # pragma: no cover - every CI image has cc
        pytest.skip("no C compiler: native FMUs are compiled")
    out = tmp_path_factory.mktemp("native_fmus")
    for name in ("sfu", "pmc"):
        build_native_fmu(name, out)
    return out


@pytest.fixture(scope="session")
def native_fmus(native_dir):
    return {p.stem: p for p in native_dir.glob("*.fmu")}


@pytest.fixture(scope="session")
def native_extracted(native_fmus):
    """name -> (model description, extraction folder): one extraction for all instances."""
    from fmpy import extract, read_model_description

    return {name: (read_model_description(str(p)), extract(str(p))) for name, p in native_fmus.items()}


@pytest.fixture
def make(native_extracted):
    """make(fmu="sfu", kind="cs" | "me", ...) -> an instance (native_fmu_helpers.Inst), freed after the test."""
    from native_fmu_helpers import Factory

    f = Factory(native_extracted)
    yield f
    f.close()


@pytest.fixture(scope="session")
def native3_dir(tmp_path_factory):
    """The FMI 3.0 native FMUs (sfu, pmc), built once per session."""
    from flexfmu.fmi.native_build import build_native_fmu
    from flexfmu.native import build as core_build

    if core_build.find_compiler() is None:  # pragma: no cover - every CI image has cc
        pytest.skip("no C compiler: native FMUs are compiled")
    out = tmp_path_factory.mktemp("native_fmus3")
    for name in ("sfu", "pmc"):
        build_native_fmu(name, out, fmi_version=3)
    return out


@pytest.fixture(scope="session")
def native3_fmus(native3_dir):
    return {p.stem: p for p in native3_dir.glob("*.fmu")}


@pytest.fixture(scope="session")
def native3_extracted(native3_fmus):
    from fmpy import extract, read_model_description

    return {name: (read_model_description(str(p)), extract(str(p))) for name, p in native3_fmus.items()}


@pytest.fixture(scope="session")
def native_small_fmus(tmp_path_factory):
    """The native orbit and controller (sfu) FMUs, built once per session: {"orbit": path, "controller": path}."""
    from flexfmu.fmi.native_small import build_native_controller_fmu, build_native_orbit_fmu
    from flexfmu.native import build as core_build

    if core_build.find_compiler() is None:  # pragma: no cover
        pytest.skip("no C compiler: native FMUs are compiled")
    out = tmp_path_factory.mktemp("native_small")
    return {"orbit": build_native_orbit_fmu(out), "controller": build_native_controller_fmu(out, "sfu")}


@pytest.fixture(scope="session")
def python_controller_fmu(tmp_path_factory):
    """The pythonfmu controller FMU of sfu (the native controller's twin)."""
    from flexfmu.fmi.build import build_controller_fmu

    return build_controller_fmu(tmp_path_factory.mktemp("py_controller"))
