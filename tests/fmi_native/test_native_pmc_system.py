"""The native pmc-system FMU (system modes from the FE stage model) through fmpy: Model
Exchange with CVode and Co-Simulation against flexfmu simulate, and fmpy's validation."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
from native_fmu_helpers import at_times, peak_error, reference

REL = 1e-8                   # of each signal's peak (the bound)
START = {"pitch0": 0.01, "roll0": 0.004, "yaw_rate0": 1e-4}
OVERRIDES = {"pitch": 0.01, "roll": 0.004, "yaw_rate": 1e-4}
NAMES = ["pitch", "roll", "yaw", "S1", "S2"]


@pytest.fixture(scope="module")
def pmc_system(tmp_path_factory):
    from flexfmu.fmi.native_build import build_native_fmu
    from flexfmu.native import build as core_build

    if core_build.find_compiler() is None:  # pragma: no cover - every CI image has cc
        pytest.skip("no C compiler: native FMUs are compiled")
    return build_native_fmu("pmc-system", tmp_path_factory.mktemp("pmc_system"))


@pytest.fixture(scope="module")
def ref():
    return reference("pmc-system", OVERRIDES, 10.0, 0.1)


def test_validates(pmc_system):
    assert validate_fmu(str(pmc_system)) == []


@pytest.mark.parametrize("fmi_type,opts", [
    ("ModelExchange", {"relative_tolerance": 1e-12, "output_interval": 0.02}),
    ("CoSimulation", {"output_interval": 0.1}),
])
def test_matches_simulate(pmc_system, ref, fmi_type, opts):
    res = simulate_fmu(str(pmc_system), fmi_type=fmi_type, stop_time=10.0, output=NAMES, start_values=START, **opts)
    idx = at_times(res, ref.t)
    for name in NAMES:
        assert np.max(np.abs(ref.column(name))) > 0, name            # excited: the comparison can fail
        assert peak_error(res[name][idx], ref.column(name)) <= REL, (fmi_type, name)
