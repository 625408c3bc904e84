"""Loads on a deploying member in the FMUs (issue 14): the native FMU (FMI 2.0 CS) and the
pythonfmu one of a plate that deploys under SRP, drag and thermal bending match `flexfmu
simulate` to 1e-8 of each output's peak (co-simulation on a circular orbit, where the FMUs' held
orbital rate is exact), and the loads change the result far beyond that (the control).
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import loads_spacecraft
from flexfmu.simulate import run

pytestmark = pytest.mark.skipif(not native.available(), reason="the compiled core is not available")

TOML = """
name = "depfmu"
[central]
mass = 400.0
inertia = [300.0, 250.0, 200.0, 0.0, 0.0, 0.0]
[[members]]
name = "D"
parent = "Bc"
type = "plate"
length = 8.0
mass = 16.0
width = 1.2
position = [0.0, 0.6, 0.0]
axis = [0.0, 1.0, 0.0]
normal = [0.0, 0.0, 1.0]
EI_z = 3000.0
modes = { z = 1 }
deploy = { from = 2.0, to = 7.0, duration = 40.0, start = 2.0, acceleration = 0.05 }
[orbit]
period = 5400.0
[[environment]]
kind = "srp"
name = "solar"
member = "D"
pressure = 1e-3
sun = [0.3, 0.9, -0.2]
facets = 4
[[environment]]
kind = "drag"
member = "D"
density = 1e-11
reference_altitude = 280e3
scale_height = 60e3
[[environment]]
kind = "thermal"
member = "D"
curvature = 3e-4
sun = [0.3, 0.9, -0.2]
"""
OUTPUTS = ("pitch", "roll", "yaw", "D.tip", "omega_x", "omega_y", "omega_z")
STOP, DT, RTOL = 20.0, 1.0, 1e-11


def _simulate(text: str) -> dict:
    r = run(loads_spacecraft(text, file="depfmu.toml"), STOP, output_interval=DT, rtol=RTOL)
    assert r.status == 0, r.message
    return {n: r.y[:, r.names.index(n)] for n in OUTPUTS}


def _worst(a: dict, b: dict) -> float:
    return max(float(np.abs(a[n] - b[n]).max() / np.abs(b[n]).max()) for n in OUTPUTS)


@pytest.mark.parametrize("kind", ["native", "pythonfmu"])
def test_fmu_with_loads_on_a_deploying_member_matches_simulate(tmp_path, kind):
    from fmpy import simulate_fmu

    from flexfmu.fmi.build import build_spacecraft_fmu
    from flexfmu.fmi.native_build import build_native_fmu
    from flexfmu.native import build as core_build

    if kind == "native" and core_build.find_compiler() is None:  # pragma: no cover - every CI image has cc
        pytest.skip("no C compiler: native FMUs are compiled")
    f = tmp_path / "depfmu.toml"
    f.write_text(TOML)
    path = build_native_fmu(f, tmp_path / "fmu") if kind == "native" else build_spacecraft_fmu(f, tmp_path / "fmu")
    r = simulate_fmu(str(path), stop_time=STOP, output_interval=DT, fmi_type="CoSimulation",
                     start_values={"rtol": RTOL}, output=list(OUTPUTS), record_events=False)
    ref = _simulate(TOML)
    assert _worst({n: np.asarray(r[n]) for n in OUTPUTS}, ref) < 1e-8
    unloaded = _simulate(TOML.replace("pressure = 1e-3", "pressure = 0.0").replace("curvature = 3e-4",
                                                                                   "curvature = 0.0"))
    assert _worst(unloaded, ref) > 1e-4                  # the loads on the deploying plate matter
