"""Catalogue (issue 9): bad values to the tables and checks the pythonfmu slaves are built from
(issue 15, thin slaves): the controller FMU's parameters (flexfmu.fmi.controller_law), the
spacecraft FMU's run settings (flexfmu.fmi.parameters), its linear-equations and tumble checks
(flexfmu.fmi.model_equations).  The slaves log these messages at fmi2ExitInitializationMode
(fmi2Error) or fmi2DoStep (fmi2Discard); here each case asserts the outcome class - ``refused``
(ValueError) or ``legal`` - and a fragment of the message, without building an FMU.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.config import load_spacecraft
from flexfmu.dynamics.structure import build
from flexfmu.fmi import controller_law, model_equations, parameters


@pytest.fixture(scope="module")
def pmc():
    return build(load_spacecraft("pmc"))


@pytest.fixture(scope="module")
def sfu():
    return build(load_spacecraft("sfu"))


def _controller_values(model, **changed):
    values = {p.name: p.start for p in controller_law.controller_parameters(model, None)}
    values.update(changed)
    return values


@pytest.mark.parametrize("changed, outcome, fragment", [
    ({}, "legal", ""),
    ({"law": 3}, "refused", "parameter law = 3: must be 0 (off), 1 (PD) or 2 (LQR)"),
    ({"sample_period": -1.0}, "refused", "parameter sample_period = -1.0 must be >= 0"),
    ({"r_torque": 0.0}, "refused", "parameter r_torque = 0.0 must be > 0"),
    ({"q_modal": -1.0}, "refused", "parameter q_modal = -1.0 must be >= 0"),
    ({"kd_y": math.nan}, "refused", "parameter kd_y = nan must be finite"),
    ({"torque_max": math.inf}, "refused", "parameter torque_max = inf must be finite"),
    ({"torque_max": -1.0}, "legal", ""),                       # <= 0: no saturation (documented)
], ids=["defaults", "law-3", "negative-sample-period", "zero-r-torque", "negative-q-modal", "nan-gain",
        "infinite-torque-max", "negative-torque-max-no-saturation"])
def test_controller_parameter_values(pmc, changed, outcome, fragment):
    values = _controller_values(pmc, **changed)
    if outcome == "legal":
        controller_law.check_parameters(values)
        return
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        controller_law.check_parameters(values)


@pytest.mark.parametrize("field, value, fragment", [
    ("type", "String", "controller parameter p: type 'String' is not one of"),
    ("variability", "continuous", "controller parameter p: variability 'continuous' is not one of"),
], ids=["type", "variability"])
def test_controller_parameter_declaration(field, value, fragment):
    kw = dict(name="p", type="Real", start=1.0, unit=None, description="d", variability="fixed")
    kw[field] = value
    with pytest.raises(ValueError, match=fragment):
        controller_law.ControlParameter(**kw)


@pytest.mark.parametrize("changed, fragment", [
    ({"rtol": 0.0}, "parameter rtol = 0.0: must be in (0, 1)"),
    ({"rtol": 1.0}, "parameter rtol = 1.0: must be in (0, 1)"),
    ({"tumble_limit": 0.0}, "parameter tumble_limit = 0.0: must be > 0"),
    ({"pitch0": math.inf}, "non-finite parameter pitch0 = inf"),
    ({}, None),
], ids=["rtol-zero", "rtol-one", "tumble-limit-zero", "infinite-initial-pitch", "defaults-legal"])
def test_spacecraft_run_settings(pmc, changed, fragment):
    values = {p.name: p.start for p in parameters.spacecraft_parameters(pmc)}
    values.update(changed)
    if fragment is None:
        parameters.check_run_settings(values)
        return
    with pytest.raises(ValueError) as e:
        parameters.check_run_settings(values)
    assert fragment in str(e.value)


def test_linear_equations_refuse_a_deployment(sfu):
    with pytest.raises(ValueError, match=r"linear = true needs fixed lengths: disable the deployment"):
        model_equations.linear_stepper(sfu, set(), 1e-3, 1e-6)


def test_linear_equations_refuse_environment_loads_naming_them(pmc):
    with pytest.raises(ValueError, match=r"do not include the environment and actuator loads \(heat, jet\)"):
        model_equations.linear_stepper(pmc, {"jet", "heat"}, 1e-3, 1e-6)


def test_linear_equations_legal_on_a_fixed_craft(pmc):
    thd = 2 * math.pi / 5400.0
    st = model_equations.linear_stepper(pmc, set(), thd, thd ** 2)
    assert st.lin.A.shape[0] == st.lin.x_op.size > 6


@pytest.mark.parametrize("angles, outcome, fragment", [
    ((0.1, -0.2, 0.3), "legal", None),
    ((0.1, math.nan, 0.3), "discard", "non-finite libration angles at t = 3 s (linear equations)"),
    ((0.1, -2.0, 0.3), "discard", "tumbling: |roll| = 2 rad exceeds tumble_limit = 1.5 rad at t = 3 s"),
    ((1.5, 0.0, -1.6), "discard", "tumbling: |yaw| = 1.6 rad exceeds tumble_limit"),
], ids=["inside", "nan-roll", "roll-beyond", "yaw-beyond-pitch-at-limit"])
def test_tumble_check(angles, outcome, fragment):
    why = model_equations.tumble_problem(np.array(angles), 1.5, 3.0, " (linear equations)")
    if outcome == "legal":
        assert why is None
    else:
        assert fragment in why
