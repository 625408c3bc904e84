"""Coupling error of spacecraft + orbit FMUs on an eccentric orbit, against the monolithic run.

On an e = 0.1 orbit theta_dot and mu/R^3 vary along the step, and the
spacecraft FMU holds its inputs over each communication step.  Gauss-Seidel
(orbit first) hands it the values at the step's end: a zero-order hold, whose
global error is O(h).  Linear extrapolation to the middle of the step (here an
interpolation between the step's two ends) is the midpoint rule: O(h^2);
quadratic extrapolation stays O(h^2) (the hold over the step itself is second
order).  Each
doStep integrates at rtol 1e-9, far below these coupling errors, so the
measured rates are those of the coupling.
"""
import dataclasses

import numpy as np
import pytest

from flexfmu.config import load_spacecraft
from flexfmu.cosim.run import run_scenario
from flexfmu.cosim.scenario import load_scenario
from flexfmu.dynamics.structure import build
from flexfmu.simulate import simulate

STOP = 480.0
STEPS = (16.0, 8.0, 4.0)


@pytest.fixture(scope="module")
def reference():
    # the orbit of X1's orbit FMU (period 6600 s, e = 0.1: perigee 466 km above the Earth)
    craft = load_spacecraft("sfu", overrides={"orbit.period": "6600", "orbit.eccentricity": "0.1"})
    return simulate(build(craft), craft.orbit.to_orbit(), STOP, output_interval=STEPS[0])


def _pitch_error(fmu_dir, out, h, order, ref):
    base = load_scenario("scenarios/X1-sfu-deploy-eccentric-orbit.toml")
    sc = dataclasses.replace(base, step=h, extrapolation=order, record=("sc.pitch",), record_interval=STEPS[0])
    res = run_scenario(sc, out, fmu_dir=fmu_dir, stop_time=STOP, plots=False)
    assert res.verdict == "completed"
    data = np.genfromtxt(res.path, delimiter=",", names=True)
    assert data["time"] == pytest.approx(ref.t)
    return float(np.abs(data["scpitch"] - ref.column("pitch")).max())


@pytest.mark.parametrize("order, expected", [(0, 1.0), (1, 2.0), (2, 2.0)])
def test_eccentric_orbit_coupling_error_falls_at_the_predicted_order(fmu_dir, tmp_path, reference, order, expected):
    errors = [_pitch_error(fmu_dir, tmp_path / f"h{h}", h, order, reference) for h in STEPS]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    peak = np.abs(reference.column("pitch")).max()
    assert errors[-1] < 1e-2 * peak                      # small, and well above the integrator's ~3e-8
    assert errors[-1] > 1e-6 * peak
    assert rates == pytest.approx([expected, expected], abs=0.25), (errors, rates)
