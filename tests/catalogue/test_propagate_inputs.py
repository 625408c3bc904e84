"""Catalogue (issue 9): bad arguments to the C propagator (flexfmu.propagate.Propagator,
simulate_native), checked in Python (sizes, types) and in C (c/propagate.c: finiteness,
times, sample order).

Each case asserts the outcome class, ``error`` (ValueError, nothing integrated, a message
naming the argument) or a defined ``status`` (with its value), and a fragment of the message.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config.model import CentralBody, Distribution, Initial, Joint, Member, Options, OrbitSpec, Spacecraft
from flexfmu.dynamics.eom import Inputs
from flexfmu.dynamics.structure import build
from flexfmu.native import build as native_build

pytestmark = pytest.mark.skipif(not native.available() and native_build.find_compiler() is None,
                                reason="no C compiler: the compiled core cannot be built here")


@pytest.fixture(scope="module")
def setup():
    from flexfmu.propagate import Propagator

    bar = Member("P", "Bc", "rigid", 3.0, Distribution.uniform(10.0), position=(0.0, 1.0, 0.0), axis=(0, 1, 0),
                 normal=(0, 0, 1), width=0.0, joint=Joint("hinge", axis=(0.0, 0.0, 1.0), stiffness=100.0))
    sc = Spacecraft("bar", CentralBody(700.0, (900.0, 800.0, 600.0, 0.0, 0.0, 0.0)), (bar,),
                    orbit=OrbitSpec(period=5400.0), initial=Initial(pitch=0.01), options=Options(quadrature=8))
    model, orbit = build(sc), sc.orbit.to_orbit()
    prop = Propagator(model, orbit=orbit)
    return model, orbit, prop, prop.initial_state()


def _nan_at(x, i, v=math.nan):
    y = np.array(x)
    y[i] = v
    return y


# (id, call(model, orbit, prop, x0) -> result, fragment)
ERRORS = [
    ("x-nan", lambda m, o, p, x: p.advance(_nan_at(x, 4), 0.0, 1.0), "x[4] = nan is not finite"),
    ("x-inf", lambda m, o, p, x: p.advance(_nan_at(x, 7, math.inf), 0.0, 1.0), "x[7] = inf is not finite"),
    ("x-short", lambda m, o, p, x: p.advance(x[:-1], 0.0, 1.0), "x must have 9 elements, got 8"),
    ("x-text", lambda m, o, p, x: p.advance("state", 0.0, 1.0), "x must be an array of 9 numbers"),
    ("t-end-before-t", lambda m, o, p, x: p.advance(x, 5.0, 4.0), "t_end = 4 s is before t = 5 s"),
    ("t-nan", lambda m, o, p, x: p.advance(x, math.nan, 4.0), "must be finite"),
    ("t-end-inf", lambda m, o, p, x: p.advance(x, 0.0, math.inf), "must be finite"),
    ("t-text", lambda m, o, p, x: p.advance(x, "zero", 1.0), "t must be a number, got 'zero'"),
    ("sample-outside", lambda m, o, p, x: p.advance(x, 0.0, 1.0, sample_times=[0.5, 2.0]),
     "sample_t[1] = 2 s is outside [t, t_end] = [0, 1] s"),
    ("sample-before-t", lambda m, o, p, x: p.advance(x, 1.0, 2.0, sample_times=[0.5]),
     "sample_t[0] = 0.5 s is outside"),
    ("samples-decreasing", lambda m, o, p, x: p.advance(x, 0.0, 1.0, sample_times=[0.5, 0.2]),
     "sample_t[1] = 0.2 s is before sample_t[0] = 0.5 s: the times must be non-decreasing"),
    ("sample-nan", lambda m, o, p, x: p.advance(x, 0.0, 1.0, sample_times=[math.nan]),
     "sample_t[0] = nan s is outside"),
    ("samples-2d", lambda m, o, p, x: p.advance(x, 0.0, 1.0, sample_times=[[0.0, 1.0]]),
     "sample_times must be a 1-D array"),
    ("torque-inf", lambda m, o, p, x: p.advance(x, 0.0, 1.0, Inputs(np.array([0.0, math.inf, 0.0]), np.zeros(1),
                                                                      np.zeros(0))), "torque[1] = inf is not finite"),
    ("torque-size", lambda m, o, p, x: p.advance(x, 0.0, 1.0, Inputs(np.zeros(2), np.zeros(1), np.zeros(0))),
     "inputs.torque must have 3 elements, got 2"),
    ("Q-size", lambda m, o, p, x: p.advance(x, 0.0, 1.0, Inputs(np.zeros(3), np.zeros(4), np.zeros(0))),
     "inputs.Q must have 1 elements, got 4"),
    ("Q-nan", lambda m, o, p, x: p.advance(x, 0.0, 1.0, Inputs(np.zeros(3), np.array([math.nan]), np.zeros(0))),
     "Q[0] = nan is not finite"),
    ("theta-dot-alone", lambda m, o, p, x: p.advance(x, 0.0, 1.0, theta_dot=1e-3), "give both theta_dot and n2"),
    ("n2-nan", lambda m, o, p, x: p.advance(x, 0.0, 1.0, theta_dot=1e-3, n2=math.nan), "must be finite"),
    ("no-orbit", lambda m, o, p, x: _bare(m).advance(x, 0.0, 1.0), "no theta_dot/n2 and no orbit"),
    ("out-shape", lambda m, o, p, x: p.advance(x, 0.0, 1.0, sample_times=[0.5], out=np.zeros((2, 3))),
     "out must be a writeable C-contiguous float64 array of shape (1,"),
    ("rtol-below-100-eps", lambda m, o, p, x: _bare(m, rtol=1e-16), "rtol must be a number in [100 eps"),
    ("rtol-one", lambda m, o, p, x: _bare(m, rtol=1.0), "rtol must be a number in [100 eps"),
    ("atol-negative", lambda m, o, p, x: _bare(m, atol=-1.0), "atol must be a finite number >= 0, got -1.0"),
    ("tumble-negative", lambda m, o, p, x: _bare(m, tumble_limit=-0.1), "tumble_limit must be finite and > 0 rad"),
    ("tumble-axis", lambda m, o, p, x: _bare(m, tumble_limit=1.0, tumble_axes=("spin",)),
     "tumble_axes: 'spin' is not one of pitch, roll, yaw"),
    ("tumble-no-axis", lambda m, o, p, x: _bare(m, tumble_limit=1.0, tumble_axes=()), "tumble_axes is empty"),
    ("convention", lambda m, o, p, x: _bare(m, convention="fast"), "convention must be one of 'simulate', 'exact'"),
    ("h-max-zero", lambda m, o, p, x: _bare(m, h_max=0.0), "h_max = 0 must be > 0"),
    ("step-negative", lambda m, o, p, x: setattr(_bare(m), "step", -1.0), "h = -1 must be finite and >= 0"),
    ("orbit-type", lambda m, o, p, x: _bare(m, orbit="LEO"), "orbit must be a flexfmu.orbit.KeplerOrbit, got str"),
    ("native-stop-negative", lambda m, o, p, x: _native(m, o, -1.0),
     "stop_time must be a finite number of seconds > 0"),
    ("native-x0-shape", lambda m, o, p, x: _native(m, o, 1.0, x0=np.zeros(3)), "x0 must have 9 components"),
    ("native-chunks", lambda m, o, p, x: _native(m, o, 1.0, chunks=0), "chunks must be an integer >= 1, got 0"),
    ("native-interval", lambda m, o, p, x: _native(m, o, 1.0, output_interval=2.0),
     "output_interval = 2 s is longer than stop_time = 1 s"),
]


def _bare(model, **kw):
    from flexfmu.propagate import Propagator

    return Propagator(model, **kw)


def _native(model, orbit, stop, **kw):
    from flexfmu.simulate import simulate_native

    return simulate_native(model, orbit, stop, **kw)


@pytest.mark.parametrize("call, fragment", [c[1:] for c in ERRORS], ids=[c[0] for c in ERRORS])
def test_bad_argument_is_a_clear_error(setup, call, fragment):
    model, orbit, prop, x0 = setup
    with pytest.raises(ValueError) as e:
        call(model, orbit, prop, x0)
    assert fragment in str(e.value)


def test_zero_length_call_is_legal_and_changes_nothing(setup):
    model, orbit, prop, x0 = setup
    r = prop.advance(x0, 3.0, 3.0, sample_times=[3.0])
    assert r.status == "ok" and r.t == 3.0 and r.stats.steps == 0
    np.testing.assert_array_equal(r.x, x0)
    np.testing.assert_array_equal(r.states[0], x0)


def test_start_beyond_the_tumble_limit_is_the_tumbled_status(setup):
    model, orbit, _, x0 = setup
    prop = _bare(model, orbit=orbit, tumble_limit=0.005)       # the initial pitch is 0.01 rad
    r = prop.advance(x0, 0.0, 10.0, sample_times=[0.0, 1.0])
    assert r.status == "tumbled" and r.t == 0.0 and r.samples.shape[0] == 1
    assert "tumbling: |pitch| = 0.01 rad exceeds tumble_limit = 0.005 rad at t = 0 s" in r.message
