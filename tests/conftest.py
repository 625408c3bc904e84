"""Shared fixtures: FMUs built once per test session (tests that need FMUs build them here)."""
import pytest


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """sfu, pmc and orbit FMUs, built by flexfmu's own builder into a session tmp dir."""
    from flexfmu.fmi.build import build_orbit_fmu, build_spacecraft_fmu

    d = tmp_path_factory.mktemp("fmus")
    for name in ("sfu", "pmc"):
        build_spacecraft_fmu(name, d)
    build_orbit_fmu(d)
    return d
