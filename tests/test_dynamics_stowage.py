"""The stowage position of a deploying member (issue 14, docs/model.md "Stowage and channel").

The stowed stack sits rigid in B at the stowage point s; between s and the root r the
tape runs through a straight channel of length d = |r - s| at l_dot along u = (r - s) / d;
the channel always holds mu d, the stack mu (L - d - l), the deployed part mu l.

Checks (closed forms and invariants):

* the default (no ``stowage``) and ``stowage = position`` are today's model bit for bit,
  and the mass bookkeeping stack + channel + deployed = mu L holds at every length;
* the system inertia about the CM at p = 0 equals the hand-computed sum of a point stack,
  a uniform rod from s to r and a uniform rod from r to r + l e1 (plus the rigid hub);
* free flight (orbit = "none"), no torque: the inertial angular momentum about the CM is
  constant to 1e-9 of |H| through a deployment and a retrieval of two members whose
  channels are oblique to their axes, on the reference equations (eom.py) and on the C path
  (the Propagator, with the velocity jumps of constant-velocity profiles);
* the velocity jump (invariants.velocity_jump) and the C core's agree, the channel's
  momentum mu d l_dot u being part of the generalized momentum;
* the linearization (EulerForm) runs with the channel terms, C and reference alike.
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import spacecraft_from_dict
from flexfmu.dynamics.attitude import quat_to_dcm
from flexfmu.dynamics.eom import Inputs, evaluate, kinematics, lengths_at, mass_terms
from flexfmu.dynamics.invariants import invariants, velocity_jump
from flexfmu.dynamics.linear import EulerForm
from flexfmu.dynamics.structure import build
from flexfmu.simulate import simulate

MU_D, L_D = 2.0, 10.0            # plate D: kg/m, full length [m]
MU_R, L_R = 1.5, 8.0             # beam R (retrieves): kg/m, m
ROOT_D, STOW_D = (0.3, 1.0, 0.1), (-0.4, -0.6, 0.3)        # channel oblique to D's axis +y
ROOT_R, STOW_R = (-0.5, 0.0, 0.2), (0.6, 0.4, -0.2)        # R's axis (-1, 0, 1) / sqrt 2


def description(deploy_D: dict, deploy_R: dict, stow_D=STOW_D, stow_R=STOW_R) -> dict:
    """A free-flying hub (CM offset, products of inertia, spinning) with a deploying plate D
    and a beam R, both bending, their stacks at stow_D / stow_R (None: at the root)."""
    D = {"name": "D", "type": "plate", "length": L_D, "mass_per_length": MU_D, "position": list(ROOT_D),
         "axis": [0, 1, 0], "normal": [0, 0, 1], "width": 1.2, "EI_z": 300.0, "modes": {"z": 1},
         "initial_modes": [0.01], "deploy": deploy_D}
    R = {"name": "R", "type": "beam", "length": L_R, "mass_per_length": MU_R, "position": list(ROOT_R),
         "axis": [-1, 0, 1], "normal": [1, 0, 1], "EI_y": 600.0, "EI_z": 900.0, "modes": {"y": 1, "z": 1},
         "initial_modes": [-0.01, 0.005], "deploy": deploy_R}
    for m, s in ((D, stow_D), (R, stow_R)):
        if s is not None:
            m["stowage"] = list(s)
    return {"name": "stow", "orbit": "none",
            "central": {"mass": 100.0, "inertia": [50.0, 40.0, 60.0, 2.0, -1.0, 3.0], "cm": [0.05, 0.02, -0.03]},
            "members": [D, R], "initial": {"pitch_rate": 0.01, "roll_rate": -0.02, "yaw_rate": 0.015}}


# trapezoidal profiles (continuous velocity, no jump) and constant-velocity ones (jumps)
SMOOTH = ({"from": 3.0, "to": 8.0, "duration": 40.0, "start": 2.3, "acceleration": 0.05},
          {"from": 6.0, "to": 2.5, "duration": 30.0, "start": 5.1, "acceleration": 0.05})
JUMPS = ({"from": 3.0, "to": 8.0, "duration": 40.0, "start": 2.3},
         {"from": 6.0, "to": 2.5, "duration": 30.0, "start": 5.1})
STOP = 50.0


def channel(d_root, d_stow) -> float:
    return float(np.linalg.norm(np.subtract(d_root, d_stow)))


# ------------------------------------------------------------------ default and bookkeeping
def test_default_and_explicit_root_are_todays_model_bit_for_bit():
    """No ``stowage`` and ``stowage = position`` build the same data block, and the same
    right-hand side as the model without a channel (no channel points at all)."""
    a = build(spacecraft_from_dict(description(*SMOOTH, stow_D=None, stow_R=None)))
    b = build(spacecraft_from_dict(description(*SMOOTH, stow_D=ROOT_D, stow_R=ROOT_R)))
    assert all(d.channel_length == 0.0 for d in a.deploying + b.deploying)
    pa, pb = native.pack(a), native.pack(b)
    np.testing.assert_array_equal(pa.iv, pb.iv)
    np.testing.assert_array_equal(pa.dv, pb.dv)
    rng = np.random.default_rng(4)
    x = rng.standard_normal(a.layout.size) * 0.05
    x[0:4] = [0.9, 0.1, -0.2, 0.3]
    u = Inputs(rng.standard_normal(3), rng.standard_normal(a.layout.n), np.zeros(0))
    ka = kinematics(a, 20.0, x[7:10], x[10:13])
    n_points = a.static.m.size + a.deploy_points.xi.size + sum(d.weights.size for d in a.deploying)
    assert ka.m.size == n_points                        # stacks at the roots, no channel points
    np.testing.assert_array_equal(evaluate(a, 20.0, x, u, 0.0, 0.0)[0], evaluate(b, 20.0, x, u, 0.0, 0.0)[0])


@pytest.mark.parametrize("t", [0.0, 10.0, 22.0, 45.0])
def test_mass_is_constant_and_split_stack_channel_deployed(t):
    model = build(spacecraft_from_dict(description(*SMOOTH)))
    n = model.layout.n
    kin = kinematics(model, t, np.zeros(n), np.zeros(n))
    total = 100.0 + MU_D * L_D + MU_R * L_R
    assert model.mass == total
    assert kin.m.sum() == pytest.approx(total, rel=1e-14)
    l, _, _ = lengths_at(model, t)
    dD, dR = channel(ROOT_D, STOW_D), channel(ROOT_R, STOW_R)
    assert [d.channel_length for d in model.deploying] == pytest.approx([dD, dR], rel=1e-15)
    # the stack: mu (L - d - l) at the stowage point (B = structure frame, in-plane)
    ns, nd = model.static.m.size, model.deploy_points.xi.size
    stack = kin.m[ns + nd:ns + nd + 2 + 1]              # D's 2 width points, R's 1
    assert stack[:2].sum() == pytest.approx(MU_D * (L_D - dD - l[0]), rel=1e-14)
    assert stack[2] == pytest.approx(MU_R * (L_R - dR - l[1]), rel=1e-14)
    np.testing.assert_allclose(kin.rho[ns + nd + 2], STOW_R, rtol=0, atol=1e-15)
    # the channel: mu d, 2 Gauss points along it (x the cross-section points)
    chan = kin.m[ns + nd + 3:]
    assert chan.size == 2 * 2 + 2 * 1
    assert chan.sum() == pytest.approx(MU_D * dD + MU_R * dR, rel=1e-14)


def rod_moments(m, a, b):
    """First and second moments of a uniform rod of mass m from a to b: m (a + b) / 2 and
    m (a a^T + (a b^T + b a^T) / 2 + b b^T) / 3."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return m * (a + b) / 2.0, m * (np.outer(a, a) + 0.5 * (np.outer(a, b) + np.outer(b, a)) + np.outer(b, b)) / 3.0


def test_inertia_with_the_stack_at_the_stowage_point_is_the_hand_computed_one():
    """A beam (no width) D on a hub at the origin, root r = (0, 2, 0) along +y, stack at
    s = (0.5, 1, 0): J about the CM = I_hub + sum of (point stack, rod s -> r, rod r -> r + l y)."""
    L, mu, l = 9.0, 3.0, 4.0
    r, s = np.array([0.0, 2.0, 0.0]), np.array([0.5, 1.0, 0.0])
    sc = spacecraft_from_dict(sc_dict(L, mu, l, r, s))
    model = build(sc)
    J = mass_terms(model, kinematics(model, 0.0, np.zeros(1), np.zeros(1))).J
    d = float(np.linalg.norm(r - s))
    S1, P1 = rod_moments(mu * d, s, r)
    S2, P2 = rod_moments(mu * l, r, r + l * np.array([0.0, 1.0, 0.0]))
    ms = mu * (L - d - l)
    M = 500.0 + mu * L
    S = S1 + S2 + ms * s
    P = P1 + P2 + ms * np.outer(s, s) - np.outer(S, S) / M
    J_hand = np.trace(P) * np.eye(3) - P + np.diag([300.0, 200.0, 250.0])
    np.testing.assert_allclose(J, J_hand, rtol=1e-13, atol=1e-12 * np.abs(J_hand).max())
    # the check can fail: the stack at the root instead gives another inertia
    at_root = build(spacecraft_from_dict(sc_dict(L, mu, l, r, None)))
    J_root = mass_terms(at_root, kinematics(at_root, 0.0, np.zeros(1), np.zeros(1))).J
    assert np.abs(J - J_root).max() > 10.0


def sc_dict(L, mu, l, r, s) -> dict:
    D = {"name": "D", "type": "beam", "length": L, "mass_per_length": mu, "position": list(r),
         "axis": [0, 1, 0], "normal": [0, 0, 1], "EI_z": 1e3, "modes": {"z": 1},
         "deploy": {"from": l, "to": 7.0, "duration": 100.0, "start": 10.0}}
    if s is not None:
        D["stowage"] = list(s)
    return {"name": "hand", "orbit": "none", "central": {"mass": 500.0, "inertia": [300.0, 200.0, 250.0, 0, 0, 0]},
            "members": [D]}


# ------------------------------------------------------------------ angular momentum
def inertial_H_reference(model, res) -> np.ndarray:
    """C_OB H_B of dynamics/invariants.py at every sample (O inertial in free flight)."""
    return np.array([quat_to_dcm(x[:4] / np.linalg.norm(x[:4])) @ invariants(model, float(t), x).H_B
                     for t, x in zip(res.t, res.states)])


def drift(H) -> float:
    return float(np.linalg.norm(H - H[0], axis=1).max() / np.linalg.norm(H[0]))


def test_angular_momentum_is_conserved_on_the_reference_equations():
    """eom.py's right-hand side (engine "python"), D deploying and R retrieving with smooth
    profiles: |H_N(t) - H_N(0)| <= 1e-9 |H_N|."""
    sc = spacecraft_from_dict(description(*SMOOTH))
    model = build(sc)
    res = simulate(model, sc.orbit.to_orbit(), STOP, output_interval=0.5, rtol=1e-11, atol=1e-14, engine="python")
    assert res.status == 0, res.message
    l = np.column_stack([res.column("D.length"), res.column("R.length")])
    assert l[0].tolist() == [3.0, 6.0] and l[-1] == pytest.approx([8.0, 2.5], abs=1e-12)
    assert drift(inertial_H_reference(model, res)) <= 1e-9


def c_momentum_run(model, stop=STOP):
    """The Propagator (C integration loop, exact jump convention): samples of H in N."""
    from flexfmu.propagate import Propagator

    prop = Propagator(model, convention="exact")
    x0 = prop.jump(0.0, model_state(model))
    ts = np.linspace(0.0, stop, 101)
    res = prop.advance(x0, 0.0, stop, theta_dot=0.0, n2=0.0, sample_times=ts)
    assert res.ok
    ih = [prop.names.index(f"H_{a}") for a in "xyz"]
    H = np.array([quat_to_dcm(x[:4] / np.linalg.norm(x[:4])) @ y[ih] for x, y in zip(res.states, res.samples)])
    return res, H


def model_state(model) -> np.ndarray:
    from flexfmu.propagate import initial_state

    sc = model.spacecraft
    return initial_state(model, sc.orbit.to_orbit())


@pytest.mark.parametrize("profiles", [SMOOTH, JUMPS], ids=["trapezoid", "constant-velocity"])
def test_angular_momentum_is_conserved_on_the_c_path(profiles):
    """The C core and integration loop, including the velocity jumps of constant-velocity
    profiles at both ends of both moves (4 jumps): H_N constant to 1e-9 of |H_N|."""
    model = build(spacecraft_from_dict(description(*profiles)))
    res, H = c_momentum_run(model)
    assert res.stats.jumps == (4 if profiles is JUMPS else 0)
    assert np.linalg.norm(H[0]) > 1.0
    assert drift(H) <= 1e-9


# ------------------------------------------------------------------ jumps and linearization
def test_velocity_jump_in_c_equals_the_reference_with_a_channel():
    model = build(spacecraft_from_dict(description(*JUMPS)))
    core = native.Core(model)
    x = model_state(model)
    tb = 2.3
    l0 = lengths_at(model, tb)[0]
    before = (l0, np.zeros(2), np.zeros(2))
    after = (l0, lengths_at(model, tb + 1e-6)[1], np.zeros(2))
    assert after[1][0] > 0.1
    ref = velocity_jump(model, tb, x, before, after)
    got = core.velocity_jump(tb, x, before, after)
    jump = np.abs(ref - x).max()
    assert jump > 1e-5
    assert np.abs(got - ref).max() <= 1e-12 * jump
    # the angular momentum about the CM is continuous across the jump
    Hb = invariants(model, tb, x, lengths=before).H_B
    Ha = invariants(model, tb, ref, lengths=after).H_B
    np.testing.assert_allclose(Ha, Hb, rtol=1e-13, atol=1e-15)


def test_linearization_with_a_channel_c_equals_reference():
    model = build(spacecraft_from_dict(description(*SMOOTH)))
    xe = np.zeros(6 + 2 * model.layout.n)
    xe[0:3] = [0.01, -0.02, 0.03]
    xe[3:6] = [0.01, 0.002, -0.003]
    u = np.zeros(3 + model.layout.n)
    fc = EulerForm(model, 0.0, 0.0, 0.0, t=20.0, engine="c")
    fp = EulerForm(model, 0.0, 0.0, 0.0, t=20.0, engine="python")
    a, b = fc(xe, u), fp(xe, u)
    np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-12 * np.abs(b).max())
