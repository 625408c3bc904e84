"""Samples and velocity jumps at the deployment breakpoints (the "exact" convention, the default).

A constant-velocity deployment or retrieval has l' jump at its start t0 and stop t1.  The state
at a sample there is the one after the jump; its outputs must take the profiles' right limit
(at t0: l = l0 with l' = v), not the profile's value at exactly t0 (the left limit, l' = 0), or
the angular momentum of that sample is off by ~1e-3 (the defect this module guards).

Invariants checked, in free flight (no torque, no gravity: H about the CM is constant in N):
- H_N at every sample, at, just before and just after t0 and t1, equals H_N(0) to 1e-11 of |H|,
  in the C and the Python engine, for a deployment and a retrieval (the "exact" convention
  conserves the generalized momenta across a jump to round-off; the integration error at
  rtol 1e-12 is below that);
- a sample at a breakpoint is the after-jump state's outputs with the right limit, and the
  state there is the before-jump state after the jump, in both engines;
- the jump conserves the generalized momenta to round-off (1e-13), C and Python alike, and the
  two jumps agree;
- in the earlier "simulate" convention the sample at t0 is consistent to that convention's
  1e-9 (the jump's lengths at tb -+ 1e-9 s);
- the C and Python engines agree on an sfu run with a deployment to 1e-9 of each output's peak.
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import load_spacecraft
from flexfmu.config.model import CentralBody, Distribution, Member, Modes, Options, Profile, Spacecraft
from flexfmu.dynamics.attitude import quat_to_dcm
from flexfmu.dynamics.eom import Inputs, lengths_at
from flexfmu.dynamics.invariants import generalized_momentum
from flexfmu.dynamics.outputs import evaluate_outputs
from flexfmu.dynamics.structure import build
from flexfmu.orbit import FreeFlight
from flexfmu.propagate import Propagator, PythonPropagator, lengths_one_sided
from flexfmu.simulate import simulate


T0, T1, STOP, DT = 1.0, 3.0, 4.0, 0.25          # s: the profile's start and stop, the run, the sample grid
PROFILES = {"deploy": Profile(2.0, 3.0, T1 - T0, T0), "retrieve": Profile(3.0, 2.0, T1 - T0, T0)}
FREE = FreeFlight.inertial()
U = Distribution.uniform


@pytest.fixture(scope="module")
def core_available():
    """The C cases need the compiled core (built by pip install -e . or on first use)."""
    if not native.available():
        pytest.skip(f"the compiled core is unavailable: {native.unavailable_reason()}")


def craft(profile: Profile) -> Spacecraft:
    """Free flight: a hub, a deploying plate (one bending mode, off-axis root) and a fixed beam."""
    members = (
        Member("D", "Bc", "plate", 4.0, U(1.5), position=(0.1, 0.8, -0.2),
               axis=(0, 1, 0), normal=(0, 0, 1), width=0.8, EI_z=U(900.0),
               modes=Modes(z=1), deploy=profile),
        Member("F", "Bc", "beam", 1.5, U(2.0), position=(0.0, -0.7, 0.1),
               axis=(0, -1, 0), normal=(1, 0, 0), EI_y=U(500.0), modes=Modes(y=1)),
    )
    return Spacecraft("free-deployer", CentralBody(300.0, (120.0, 90.0, 110.0, 1.0, -0.5, 0.8)), members,
                      options=Options(stiffening=True, gravity=False))


def start(model) -> np.ndarray:
    """Attitude identity, a tumbling rate, small elastic coordinates and rates."""
    lay = model.layout
    x = np.zeros(lay.size)
    x[0] = 1.0
    x[lay.omega] = (0.02, -0.01, 0.03)
    x[lay.p] = 0.01
    x[lay.p_dot] = -0.002
    return x


def H_inertial(res) -> np.ndarray:
    """H about the CM in N (free flight: O is inertial), one row per sample."""
    H_B = np.column_stack([res.column(f"H_{a}") for a in "xyz"])
    q = np.column_stack([res.column(f"q{i}") for i in range(4)])
    return np.array([quat_to_dcm(qi / np.linalg.norm(qi)) @ h for qi, h in zip(q, H_B)])


@pytest.fixture(scope="module", params=list(PROFILES))
def model(request):
    return build(craft(PROFILES[request.param]))


def run(model, engine: str, convention: str = "exact", stop: float = STOP):
    res = simulate(model, FREE, stop, output_interval=DT, rtol=1e-12, atol=1e-14, engine=engine, x0=start(model),
                   convention=convention)
    assert res.status == 0, res.message
    return res


@pytest.mark.parametrize("engine", ["c", "python"])
def test_H_is_conserved_at_and_around_the_breakpoints(model, engine, request):
    if engine == "c":
        request.getfixturevalue("core_available")
    res = run(model, engine)
    for tb in (T0, T1):
        assert np.any(res.t == tb)                       # samples exactly on the breakpoints
    H = H_inertial(res)
    dev = np.linalg.norm(H - H[0], axis=1) / np.linalg.norm(H[0])
    worst = int(np.argmax(dev))
    assert dev[worst] <= 1e-11, f"|H(t) - H(0)| / |H| = {dev[worst]:.3g} at t = {res.t[worst]:g} s"
    # the deployment really moves material and jumps the rates: lengths and l_dot-dependent terms
    i_len = res.names.index("D.length")
    k0, k1 = int(np.flatnonzero(res.t == T0)[0]), int(np.flatnonzero(res.t == T1)[0])
    assert res.y[k0, i_len] == model.deploying[0].profile.from_length
    assert res.y[k1, i_len] == model.deploying[0].profile.to_length


def test_a_run_ending_on_a_breakpoint_samples_the_state_before_its_jump(model, core_available):
    """At stop_time = t1 the state is the one before the jump (as simulate keeps it), and its
    outputs take the left limit: H is still conserved there, in both engines."""
    for engine in ("c", "python"):
        res = run(model, engine, stop=T1)
        H = H_inertial(res)
        dev = np.linalg.norm(H[-1] - H[0]) / np.linalg.norm(H[0])
        assert res.t[-1] == T1 and dev <= 1e-11, f"{engine}: {dev:.3g} at t1"


def test_simulate_convention_samples_at_a_start_are_consistent(model, core_available):
    """The earlier convention too: the sample at t0 (after its jump, lengths at t0 + 1e-9 s) shows
    H to that convention's 1e-9, not the 1e-3 of outputs taken with l_dot = 0."""
    for engine in ("c", "python"):
        res = run(model, engine, convention="simulate", stop=T0 + DT)
        H = H_inertial(res)
        dev = np.linalg.norm(H - H[0], axis=1) / np.linalg.norm(H[0])
        assert res.t[-2] == T0 and dev.max() <= 1e-9, f"{engine}: {dev.max():.3g}"


def test_the_sample_at_a_breakpoint_is_the_after_jump_states_outputs(model, core_available):
    """C: advance to t0 with the jump left out and with it; the sample at t0 is the core's
    outputs of the after-jump state with the profiles' right limit there, and differs from the
    outputs with the left limit (the test would see the defect).  Python: the sampled state at t0
    is PythonPropagator's jump of the state before, its row the reference outputs at the right limit."""
    u = Inputs.zero(model)
    prop = Propagator(model, 1e-12, 1e-14)
    x0 = start(model)
    before = prop.advance(x0, 0.0, T0, theta_dot=0.0, n2=0.0, end_jump=False)
    prop.reset_step()
    after = prop.advance(x0, 0.0, T0, theta_dot=0.0, n2=0.0, sample_times=np.array([T0]))
    assert before.ok and after.ok and after.stats.jumps == 1
    np.testing.assert_array_equal(after.states[0], after.x)
    np.testing.assert_allclose(after.x, prop.jump(T0, before.x), rtol=0, atol=1e-15)
    right = evaluate_outputs(model, T0, after.x, u, 0.0, 0.0, lengths_one_sided(model, T0, 1.0))
    left = evaluate_outputs(model, T0, after.x, u, 0.0, 0.0, lengths_at(model, T0))
    scale = np.maximum(np.abs(right), 1e-300)
    i_H = prop.names.index("H")
    assert abs(left[i_H] - right[i_H]) > 1e-5 * abs(right[i_H])       # the limits differ visibly
    finite = np.isfinite(right)
    assert np.all(np.abs(after.samples[0] - right)[finite] <= 1e-11 * np.maximum(scale[finite], 1e-6))

    res = run(model, "python", stop=T0 + DT)
    k = int(np.flatnonzero(res.t == T0)[0])
    py = PythonPropagator(model, 1e-12, 1e-14)
    pre = py.advance(x0, 0.0, T0, theta_dot=0.0, n2=0.0, end_jump=False)
    np.testing.assert_allclose(res.states[k], py.jump(T0, pre.x), rtol=0, atol=1e-11)
    ref = evaluate_outputs(model, T0, res.states[k], u, 0.0, 0.0, lengths_one_sided(model, T0, 1.0))
    np.testing.assert_array_equal(res.y[k], ref)


@pytest.mark.parametrize("tb", [T0, T1])
def test_the_jump_conserves_the_generalized_momenta(model, tb, core_available):
    """pi(x-, left limit) = pi(x+, right limit) to round-off, in C and in Python; the two agree."""
    x = start(model)
    left, right = lengths_one_sided(model, tb, -1.0), lengths_one_sided(model, tb, 1.0)
    prop = Propagator(model)
    assert prop.convention == "exact"
    y_c = prop.jump(tb, x)
    y_py = PythonPropagator(model).jump(tb, x)
    du = np.abs(y_py - x).max()
    assert du > 1e-4                                                 # a real jump of the rates
    np.testing.assert_allclose(y_c, y_py, rtol=0, atol=1e-12 * du)
    pi_b, _ = generalized_momentum(model, tb, x, left)
    for y in (y_c, y_py):
        pi_a, _ = generalized_momentum(model, tb, y, right)
        assert np.abs(pi_a - pi_b).max() <= 1e-13 * np.abs(pi_b).max()
        pi_a_c, _ = prop.core.momentum(tb, y, right)
        assert np.abs(pi_a_c - pi_b).max() <= 1e-13 * np.abs(pi_b).max()


def test_one_sided_lengths_are_the_profiles_limits():
    """l(tb) with the rates of each side: at a start l' jumps 0 -> v, at a stop v -> 0."""
    model = build(craft(PROFILES["deploy"]))
    v = 1.0 / (T1 - T0)
    for tb, (ld_left, ld_right) in ((T0, (0.0, v)), (T1, (v, 0.0))):
        l_left, l_right = lengths_one_sided(model, tb, -1.0), lengths_one_sided(model, tb, 1.0)
        assert l_left[0][0] == l_right[0][0] == lengths_at(model, tb)[0][0]
        assert l_left[1][0] == pytest.approx(ld_left, abs=1e-15) and l_right[1][0] == pytest.approx(ld_right, abs=1e-15)


@pytest.mark.parametrize("convention", ["exact", "simulate"])
def test_c_and_python_agree_on_an_sfu_deployment(convention, core_available):
    """sfu's pedals deploying 3 -> 9.7 m over [5, 25] s from a 1 mrad pitch, 30 s, samples every
    0.5 s (on both breakpoints): the engines agree to 1e-9 of each output's peak."""
    sc = load_spacecraft("sfu", overrides={**{f"{b}.deploy.{k}": v for b in ("B1", "B2")
                                              for k, v in (("start", 5.0), ("duration", 20.0))}, "pitch": 1e-3})
    model, orbit = build(sc), sc.orbit.to_orbit()
    ref = simulate(model, orbit, 30.0, output_interval=0.5, engine="python", convention=convention)
    got = simulate(model, orbit, 30.0, output_interval=0.5, engine="c", convention=convention)
    assert ref.status == 0 and got.status == 0, (ref.message, got.message)
    assert np.any(got.t == 5.0) and np.any(got.t == 25.0)
    np.testing.assert_array_equal(got.t, ref.t)
    peak = np.abs(ref.y).max(axis=0)
    units = np.array(ref.units)
    scale = np.maximum(peak, 1e-6 * np.array([peak[units == un].max() for un in units]))
    err = np.abs(got.y - ref.y).max(axis=0) / scale
    worst = int(np.argmax(err))
    assert err[worst] <= 1e-9, f"{ref.names[worst]} differs by {err[worst]:.3g} of its peak"
