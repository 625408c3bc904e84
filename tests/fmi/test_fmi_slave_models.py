"""The model sides of the thin pythonfmu slaves, without an FMU or a slave instance:
flexfmu.fmi.model_equations.FmuEquations (the spacecraft's) and
flexfmu.fmi.controller_law.ControllerModel (the controller's)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import builtin_path
from flexfmu.fmi.controller_law import ControllerModel
from flexfmu.fmi.model_equations import FmuEquations, libration_angles
from flexfmu.propagate import MIN_RTOL

FIXED = {"B1.deploy_enabled": False, "B2.deploy_enabled": False}      # sfu at its stowed lengths
ENGINE = "c" if native.available() else "python"


def _text(name: str = "sfu") -> str:
    return builtin_path(name).read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def sfu_text():
    return _text()


def _values(e):
    """The FMU input and parameter values at their start (what a fresh slave holds)."""
    return {i.name: i.start for i in e.inputs}, {n: p.start for n, p in e.parameters.items()}


# ------------------------------------------------------------------ FmuEquations
def test_preview_applies_the_parameters_and_leaves_the_model(sfu_text):
    e = FmuEquations(sfu_text, ENGINE, warn=pytest.fail)
    u, p = _values(e)
    model = e.model
    names = [s.name for s in e.specs]
    y = e.preview(u, dict(p, pitch0=0.01, roll0=-0.02), 0.0)
    assert y[names.index("pitch")] == pytest.approx(0.01, rel=1e-12)       # the start state of pitch0
    assert y[names.index("roll")] == pytest.approx(-0.02, rel=1e-12)
    assert e.model is model                                                 # previewing applies nothing
    bad = e.preview(u, dict(p, rtol=2.0), 0.0)                              # initialization says why
    assert bad.shape == y.shape and np.all(np.isnan(bad)) and e.model is model


def test_check_names_the_bad_parameter(sfu_text):
    e = FmuEquations(sfu_text, ENGINE, warn=pytest.fail)
    _, p = _values(e)
    with pytest.raises(ValueError, match=r"tumble_limit = -1\.0: must be > 0"):
        e.check(dict(p, tumble_limit=-1.0))
    with pytest.raises(ValueError, match=r"non-finite parameter pitch0 = nan"):
        e.check(dict(p, pitch0=math.nan))


def test_rtol_below_100_eps_is_clamped_and_said_once_per_value(sfu_text):
    notes = []
    e = FmuEquations(sfu_text, ENGINE, warn=notes.append)
    _, p = _values(e)
    assert e.rtol(p) == 1e-9 and notes == []
    tiny = dict(p, rtol=1e-20)
    assert e.rtol(tiny) == MIN_RTOL and e.rtol(tiny) == MIN_RTOL
    assert len(notes) == 1 and "rtol = 1e-20 is below 100 eps" in notes[0]
    assert e.rtol(dict(p, rtol=1e-19)) == MIN_RTOL and len(notes) == 2       # another value: said again


def test_linear_step_is_the_linear_equations_and_near_the_nonlinear_one(sfu_text):
    e = FmuEquations(sfu_text, ENGINE, warn=pytest.fail)
    u, p = _values(e)
    p.update(FIXED, pitch0=1e-4, linear=True)
    x0 = e.initialize(u, p, 0.0, "")
    assert e.linear is not None
    r = e.step(x0, 0.0, 10.0, u, p, 0.0)
    assert r.ok and r.nfev == 0 and r.where == " (linear equations)" and r.angles is not None
    e2 = FmuEquations(sfu_text, ENGINE, warn=pytest.fail)
    x0n = e2.initialize(u, dict(p, linear=False), 0.0, "")
    assert e2.linear is None
    rn = e2.step(x0n, 0.0, 10.0, u, dict(p, linear=False), 0.0)
    assert rn.ok and rn.nfev > 0 and rn.where == "" and rn.angles is None
    pitch_lin, pitch = r.angles[0], libration_angles(rn.x)[0]
    assert pitch != 1e-4 and abs(pitch_lin - pitch) <= 1e-7 * abs(pitch)    # apart by O(pitch^2): 1e-4 rad


def test_an_unknown_engine_is_refused(sfu_text):
    with pytest.raises(ValueError, match=r"engine must be one of \('c', 'python'\), got 'fortran'"):
        FmuEquations(sfu_text, "fortran", warn=pytest.fail)


def test_linear_equations_are_refused_on_a_deploying_configuration(sfu_text):
    e = FmuEquations(sfu_text, ENGINE, warn=pytest.fail)
    u, p = _values(e)
    with pytest.raises(ValueError, match="needs fixed lengths"):
        e.initialize(u, dict(p, linear=True), 0.0, "")


# ------------------------------------------------------------------ ControllerModel
def _controller(**values):
    notes = []
    ctl = ControllerModel(_text(), warn=notes.append)
    v = dict({p.name: p.start for p in ctl.parameters}, **values)
    measured = {i.name: i.start for i in ctl.inputs}
    return ctl, v, measured, notes


def test_controller_samples_on_its_clock_and_holds_between():
    ctl, v, measured, notes = _controller(law=1, sample_period=2.0)
    ctl.initialize(v, 0.0)
    measured["pitch"] = 0.02
    torque, k = ctl.sample(0.0, 0, v, measured)
    assert k == 1 and torque[0] == pytest.approx(-v["kp_x"] * 0.02, rel=1e-12)      # PD, rates 0
    assert ctl.sample(1.0, 1, v, measured) is None                                   # held until t = 2 s
    assert ctl.sample(2.0 - 1e-12, 1, v, measured)[1] == 2                           # an accumulated 2 s is 2 s
    assert notes == []


def test_controller_says_when_the_lqr_gain_is_rigid_only_and_keeps_it_through_a_state():
    ctl, v, measured, notes = _controller(law=2)
    ctl.initialize(v, 0.0)
    assert ctl.gain.rigid_only and len(notes) == 1 and "rigid libration" in notes[0]   # sfu's symmetric pedals
    saved = ctl.state()
    other, _, _, _ = _controller()
    other.restore(saved, v, 0.0, True)
    assert np.array_equal(other.gain.K, ctl.gain.K) and np.array_equal(other.gain.u_op, ctl.gain.u_op)
    measured["roll"] = 0.01
    assert np.array_equal(other.torque(v, measured), ctl.torque(v, measured)) and len(notes) == 1


@pytest.mark.parametrize("values, words", [
    ({"sample_period": -1.0}, "sample_period = -1.0 must be >= 0"),
    ({"law": 3}, "law = 3: must be 0 (off), 1 (PD) or 2 (LQR)"),
    ({"r_torque": 0.0}, "r_torque = 0.0 must be > 0"),
], ids=["negative-sample-period", "unknown-law", "zero-torque-weight"])
def test_controller_initialization_names_the_bad_parameter(values, words):
    ctl, v, _, _ = _controller(**values)
    with pytest.raises(ValueError) as e:
        ctl.initialize(v, 0.0)
    assert words in str(e.value)


def test_controller_outputs_depend_on_every_input():
    ctl, _, measured, _ = _controller()
    assert ctl.output_dependencies() == {f"torque_{a}": list(measured) for a in "xyz"}
    initial = ctl.initial_dependencies()["torque_y"]
    assert initial[:len(measured)] == list(measured) and {"law", "sample_period", "kp_y"} <= set(initial)
