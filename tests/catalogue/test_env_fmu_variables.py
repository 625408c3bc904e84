"""Catalogue (issue 9): bad values of the environment and actuator loads' FMU variables.

A spacecraft with one load of every kind is built into both FMU kinds (native FMI 2.0, pythonfmu)
once per module; each case sets load parameters or inputs (``<load>.<parameter>``,
``<load>.<input>``) as start values through fmpy.  Outcome class "a defined status with a clear
message": fmi2ExitInitializationMode fails (fmpy raises) and the logged message names the
variable and what is wrong with its value; a legal edge value (specular + diffuse = 1, a zero
thrust, a negative curvature) initializes and steps.
"""
from __future__ import annotations

import math

import pytest

from flexfmu import native

pytestmark = pytest.mark.skipif(not native.available(), reason="the compiled core is not available")

TOML = """
name = "envcat"
[central]
mass = 200.0
inertia = [100.0, 120.0, 140.0, 0.0, 0.0, 0.0]

[[members]]
name = "P"
parent = "Bc"
type = "plate"
length = 4.0
mass = 8.0
width = 1.0
position = [0.0, 0.5, 0.0]
axis = [0.0, 1.0, 0.0]
normal = [0.0, 0.0, 1.0]
EI_z = 5000.0
modes = { z = 1 }

[orbit]
period = 5400.0

[[environment]]
kind = "srp"
member = "P"
specular = 0.3
diffuse = 0.1
pressure = 1e-4
facets = 2

[[environment]]
kind = "drag"
member = "P"
density = 1e-12
reference_altitude = 280e3
scale_height = 60e3
facets = 2

[[environment]]
kind = "magnetic"
dipole = [1.0, 0.0, 0.0]

[[environment]]
kind = "thermal"
member = "P"
curvature = 1e-4

[[actuators]]
kind = "thruster"
thrust = 0.01
position = [0.0, 1.0, 0.0]
direction = [0.0, 0.0, 1.0]

[[actuators]]
kind = "cmg"
rotor_inertia = 0.01
speed = 100.0
gimbal_axis = [0.0, 0.0, 1.0]
spin_axis = [1.0, 0.0, 0.0]
"""

NAN = math.nan
# (id, start values, fragments of the message; None: legal)
CASES = [
    ("negative-thrust", {"thruster1.thrust": -1.0}, ["thruster1.thrust = -1", "must be >= 0"]),
    ("reflectivity-sum-above-one", {"srp1.specular": 0.95}, ["srp1.specular + srp1.diffuse = 1.05", "must be <= 1"]),
    ("diffuse-above-one", {"srp1.diffuse": 1.5, "srp1.specular": 0.0}, ["srp1.diffuse = 1.5", "must be <= 1"]),
    ("negative-specular", {"srp1.specular": -0.2}, ["srp1.specular = -0.2", "must be >= 0"]),
    ("negative-pressure", {"srp1.pressure": -1e-6}, ["srp1.pressure = -1e-06", "must be >= 0"]),
    ("negative-drag-coefficient", {"drag1.drag_coefficient": -2.2}, ["drag1.drag_coefficient = -2.2", ">= 0"]),
    ("negative-field", {"magnetic1.field": -3e-5}, ["magnetic1.field = -3e-05", "must be >= 0"]),
    ("nan-curvature", {"thermal1.curvature": NAN}, ["non-finite parameter thermal1.curvature = nan"]),
    ("inf-momentum", {"cmg1.momentum": math.inf}, ["non-finite parameter cmg1.momentum = inf"]),
    ("nan-density-input", {"drag1.density": NAN}, ["non-finite input drag1.density = nan"]),
    ("inf-throttle-input", {"thruster1.throttle": math.inf}, ["non-finite input thruster1.throttle = inf"]),
    ("nan-sun-input", {"srp1.sun_y": NAN}, ["non-finite input srp1.sun_y = nan"]),
    ("legal-reflectivity-sum-one", {"srp1.specular": 0.6, "srp1.diffuse": 0.4}, None),
    ("legal-zero-thrust", {"thruster1.thrust": 0.0}, None),
    ("legal-negative-curvature", {"thermal1.curvature": -2e-4, "cmg1.momentum": -1.0}, None),
    ("legal-zero-sun", {"srp1.sun_x": 0.0, "srp1.sun_y": 0.0, "srp1.sun_z": 0.0}, None),
]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    from flexfmu.fmi.build import build_spacecraft_fmu
    from flexfmu.fmi.native_build import build_native_fmu
    from flexfmu.native import build as core_build

    if core_build.find_compiler() is None:  # pragma: no cover - every CI image has cc
        pytest.skip("no C compiler: native FMUs are compiled")
    d = tmp_path_factory.mktemp("envcat")
    f = d / "envcat.toml"
    f.write_text(TOML)
    return {"native": build_native_fmu(f, d / "native"), "pythonfmu": build_spacecraft_fmu(f, d / "py")}


@pytest.mark.parametrize("kind", ["native", "pythonfmu"])
@pytest.mark.parametrize("start,fragments", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_load_variable_is_named(fmus, kind, start, fragments):
    from fmpy import simulate_fmu

    messages = []

    def logger(env, instance, status, category, message):
        messages.append(message.decode() if isinstance(message, bytes) else str(message))

    if fragments is None:                       # legal: initializes and steps
        r = simulate_fmu(str(fmus[kind]), stop_time=2.0, output_interval=1.0, start_values=start, output=["pitch"])
        assert len(r) == 3 and all(math.isfinite(v) for v in r["pitch"])
        return
    with pytest.raises(Exception):
        simulate_fmu(str(fmus[kind]), stop_time=1.0, start_values=start, logger=logger)
    text = "\n".join(messages)
    assert "initialization failed at t = 0 s" in text, text
    for frag in fragments:
        assert frag in text, text
