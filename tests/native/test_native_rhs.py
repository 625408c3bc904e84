"""The compiled right-hand side (flexfmu.native.Core) equals the reference
flexfmu.dynamics.eom.evaluate to 1e-12 of the scale of each state-derivative
component (its largest magnitude over the states compared), on the
configuration matrix of native_cases.tree (the retired tests/test_fast_kernel.py) and on hinges, sliders,
plates, tapered members, wheels in both modes, system modes, deployment and
retrieval (constant-velocity and trapezoidal profiles), and the built-in
spacecraft, at random states with nonzero torques, Q and wheel inputs."""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import load_spacecraft
from flexfmu.config.model import CentralBody, Distribution, Joint, Member, Modes, Options, Spacecraft, Wheel
from flexfmu.dynamics.eom import Inputs, evaluate, lengths_at
from flexfmu.dynamics.structure import build, build_system_modes

from native_cases import (PROFILES, STOWAGE, TOL, core_available, deployer, jointed, random_inputs,  # noqa: F401
                          random_states, tree)

pytestmark = pytest.mark.usefixtures("core_available")
U = Distribution.uniform


def assert_matches(model, cases, theta_dot=1.1e-3, n2=1.3e-6, core=None):
    """C against eom.evaluate on (t, x, inputs, lengths) cases: every component of x_dot
    within TOL of its scale (largest |reference| over the cases), and omega_dot = x_dot[4:7]."""
    core = core or native.Core(model)
    ref, got = [], []
    for t, x, u, lengths in cases:
        r, wr, _ = evaluate(model, t, x, u, theta_dot, n2, lengths)
        g, wg = core.derivative(t, x, u, theta_dot, n2, lengths)
        np.testing.assert_array_equal(wg, g[4:7])
        ref.append(r)
        got.append(g)
    ref, got = np.array(ref), np.array(got)
    assert np.all(np.isfinite(got))
    scale = np.abs(ref).max(axis=0)
    err = np.abs(got - ref)
    bad = err > TOL * scale
    assert not bad.any(), (f"components {np.flatnonzero(bad.any(axis=0)).tolist()} differ: "
                           f"max relative error {np.max(err / np.where(scale > 0, scale, 1.0)):.3g}")
    return float(np.max(err / np.where(scale > 0, scale, 1.0)))


# ------------------------------------------------------------------ the test_fast_kernel matrix
@pytest.mark.parametrize("stiff", [True, False], ids=["stiffening", "linear"])
@pytest.mark.parametrize("gravity", [True, False], ids=["gravity", "free"])
@pytest.mark.parametrize("deploy", [True, False], ids=["deploying", "fixed"])
def test_fast_kernel_matrix(stiff, gravity, deploy):
    """hub + plate B1 (deploying 3 -> 9 m over [10, 210] s, or a flexible central beam),
    tapered beam B2 with torsion, hinged B3 on B2, wheels in torque and speed mode."""
    model = build(tree(stiff, gravity, deploy))
    rng = np.random.default_rng(11)
    cases = []
    for t in (5.0, 12.0, 100.0, 250.0):           # before, just after the start, mid, after the deployment
        for x in random_states(model, rng, 2):
            cases.append((t, x, random_inputs(model, rng), None))
    assert_matches(model, cases)


@pytest.mark.parametrize("gravity", [True, False], ids=["gravity", "free"])
@pytest.mark.parametrize("deploy", [True, False], ids=["deploying", "fixed"])
def test_per_point_groups(gravity, deploy):
    """The per-point kernels (the packer's fallback for a non-symmetric H or G) on the same matrix."""
    model = build(tree(True, gravity, deploy))
    core = native.Core(model, native.pack(model, gram=False))
    kinds = {g[0] for g in core.block.groups}
    assert kinds == ({native.block.GROUP_POINTS, native.block.GROUP_DEPLOY} if deploy else {native.block.GROUP_POINTS})
    rng = np.random.default_rng(12)
    cases = [(t, x, random_inputs(model, rng), None) for t in (5.0, 100.0) for x in random_states(model, rng, 2)]
    assert_matches(model, cases, core=core)


def test_group_kinds_of_the_matrix():
    """Stiffening gives Gram groups (second-order field), no stiffening moment groups, except
    the hinged member B3, whose exact rotation is second order in the field coordinates
    (sin, 1 - cos of the hinge angle times the parent's and its own coordinates); deploying
    members Gram groups of their own."""
    kinds = lambda m: {g[0] for g in native.pack(m).groups}
    G, L, DG = native.block.GROUP_GRAM, native.block.GROUP_LINEAR, native.block.GROUP_DGRAM
    assert kinds(build(tree(True, True, False))) == {G}
    linear = build(tree(False, True, False))
    assert kinds(linear) == {L, G}
    hinge = linear.layout.index("B3.hinge")
    gram_k = [g[1] for g in native.pack(linear).groups if g[0] == G]
    # B3's own (hinge, y1), its parent B2's, the central beam's (B2 hangs from it) and the hinge's 1 - cos
    local = sum(len(linear.layout.of_member(b)) for b in ("B3", "B2", "Bc")) + 1
    assert len(gram_k) == 1 and gram_k[0] == local
    assert hinge in linear.joints
    assert kinds(build(tree(True, True, True))) == {G, DG}
    assert kinds(build(tree(False, True, True))) == {L, G, DG}


# ------------------------------------------------------------------ joints, plates, taper
@pytest.mark.parametrize("stiff", [True, False], ids=["stiffening", "linear"])
@pytest.mark.parametrize("gravity", [True, False], ids=["gravity", "free"])
def test_hinges_slider_plate_taper_wheels(stiff, gravity):
    model = build(jointed(stiff, gravity))
    kinds = {c.kind for c in model.layout.coordinates}
    assert {"hinge", "slider", "torsion", "bending_y", "bending_z"} <= kinds
    assert list(model.wheel_torque_mode) == [True, False, True]
    rng = np.random.default_rng(5)
    cases = [(0.0, x, random_inputs(model, rng), None) for x in random_states(model, rng, 6, scale=0.1)]
    assert_matches(model, cases)


def test_rigid_hub_without_coordinates():
    """n = 0: a rigid hub with one wheel (the tables of p are empty)."""
    sc = Spacecraft("r", CentralBody(500.0, (200.0, 180.0, 150.0, 3.0, -2.0, 1.0)), (),
                    wheels=(Wheel("a", (1, 0, 0), 0.3, 20.0),))
    model = build(sc)
    assert model.layout.n == 0
    rng = np.random.default_rng(9)
    assert_matches(model, [(0.0, x, random_inputs(model, rng), None) for x in random_states(model, rng, 4)])


@pytest.mark.parametrize("stiff", [True, False], ids=["stiffening", "linear"])
def test_rigid_hinged_member_carrying_a_beam(stiff):
    members = (Member("R", "Bc", "rigid", 2.0, U(5.0), position=(0, -1, 0), axis=(0, -1, 0),
                      joint=Joint("hinge", (0, 0, 1), 10.0, 0.1)),
               Member("E", "R", "beam", 3.0, U(2.0), position=(2.0, 0, 0), axis=(1, 0, 0), EI_z=U(1e3), EI_y=U(1e3),
                      modes=Modes(y=1, z=1)))
    sc = Spacecraft("r2", CentralBody(500.0, (200.0, 180.0, 150.0, 3.0, -2.0, 1.0)), members,
                    options=Options(stiffening=stiff))
    model = build(sc)
    rng = np.random.default_rng(10)
    assert_matches(model, [(0.0, x, random_inputs(model, rng), None) for x in random_states(model, rng, 4, 0.2)])


def test_wheel_inputs_enter_only_in_torque_mode():
    """A speed-mode wheel's x_dot is 0 whatever its motor input; a torque-mode wheel's is
    u / J - a . omega_dot (checked against the reference above); here: changing the
    speed-mode input changes nothing."""
    model = build(jointed(True, True))
    core = native.Core(model)
    rng = np.random.default_rng(2)
    x = random_states(model, rng, 1)[0]
    u = random_inputs(model, rng)
    a, _ = core.derivative(0.0, x, u, 1e-3, 1e-6)
    w2 = u.wheel.copy()
    w2[1] += 10.0
    b, _ = core.derivative(0.0, x, u._replace(wheel=w2), 1e-3, 1e-6)
    np.testing.assert_array_equal(a, b)
    assert a[-2] == 0.0
    w2[0] += 1.0
    c, _ = core.derivative(0.0, x, u._replace(wheel=w2), 1e-3, 1e-6)
    assert c[-3] != a[-3]


# ------------------------------------------------------------------ deployment and retrieval
@pytest.mark.parametrize("which", list(PROFILES))
@pytest.mark.parametrize("stiff", [True, False], ids=["stiffening", "linear"])
@pytest.mark.parametrize("gram", [True, False], ids=["gram", "per-point"])
@pytest.mark.parametrize("stowage", list(STOWAGE), ids=[f"stowage-{k}" for k in STOWAGE])
def test_deployment_and_retrieval(which, stiff, gram, stowage):
    profile, times = PROFILES[which]
    model = build(deployer(profile, stiff, stowage))
    assert len(model.deploying) == 2 and model.deploying[1].profile is None
    assert (model.deploying[0].channel_length > 1.4) == (stowage == "offset")
    core = native.Core(model, native.pack(model, gram=gram))
    dep_kind = native.block.GROUP_DGRAM if gram else native.block.GROUP_DEPLOY
    assert [g[0] for g in core.block.groups].count(dep_kind) == 2
    rng = np.random.default_rng(3)
    cases = [(t, x, random_inputs(model, rng), None) for t in times for x in random_states(model, rng, 1)]
    assert_matches(model, cases, core=core)


@pytest.mark.parametrize("which", list(PROFILES))
def test_lengths_match_the_profiles(which):
    """fc_lengths equals eom.lengths_at (deployment.length_state) on a grid through every
    phase and exactly at the breakpoints."""
    from flexfmu.dynamics.deployment import breakpoints

    profile, _ = PROFILES[which]
    model = build(deployer(profile))
    core = native.Core(model)
    pr = model.deploying[0].profile
    bps = breakpoints(pr.start, pr.duration, pr.from_length, pr.to_length, pr.acceleration)
    for t in np.concatenate([np.linspace(0.0, 230.0, 461), bps, np.nextafter(bps, 1e9), np.nextafter(bps, -1e9)]):
        got = core.lengths(t)
        ref = lengths_at(model, t)
        for g, r in zip(got, ref):
            np.testing.assert_allclose(g, r, rtol=1e-15, atol=1e-15, err_msg=f"t = {t!r}")


def test_lengths_override():
    """Given (l, l_dot, l_ddot), the C core uses them instead of the profiles (as evaluate does)."""
    model = build(deployer(PROFILES["deploy-constant"][0]))
    rng = np.random.default_rng(8)
    cases = []
    for x in random_states(model, rng, 3):
        lengths = (np.array([4.0, 2.0]), np.array([0.07, 0.0]), np.array([-0.01, 0.0]))
        cases.append((50.0, x, random_inputs(model, rng), lengths))
    assert_matches(model, cases)
    core = native.Core(model)
    x, u = cases[0][1], cases[0][2]
    a, _ = core.derivative(50.0, x, u, 1e-3, 1e-6, cases[0][3])
    b, _ = core.derivative(50.0, x, u, 1e-3, 1e-6)            # profiles again after an override
    r, _, _ = evaluate(model, 50.0, x, u, 1e-3, 1e-6)
    assert np.abs(a - b).max() > 1e-6 * np.abs(b).max()
    np.testing.assert_allclose(b, r, rtol=0, atol=1e-12 * np.abs(r).max())


# ------------------------------------------------------------------ system modes
def test_system_modes_random_structure():
    """build_system_modes (linear field, moment groups) with principal axes, a rigid
    inertia and wheels."""
    rng = np.random.default_rng(4)
    N, m = 40, 5
    masses = rng.uniform(1.0, 5.0, N)
    pos = rng.uniform(-5.0, 5.0, (N, 3))
    shapes = rng.standard_normal((N, 3, m))
    model = build_system_modes("r", masses, pos, shapes, np.linspace(0.5, 3.0, m), 0.02, axes="principal",
                               I_c=np.diag([10.0, 20.0, 30.0]),
                               wheels=(Wheel("w1", (1, 0, 0), 0.1, 4.0), Wheel("w2", (0, 1, 0), 0.1, 2.0, "speed")))
    core = native.Core(model)
    assert [g[0] for g in core.block.groups] == [native.block.GROUP_LINEAR]
    cases = [(0.0, x, random_inputs(model, rng), None) for x in random_states(model, rng, 6, scale=0.02)]
    assert_matches(model, cases, core=core)


def test_singular_mass_matrix_raises_as_the_reference():
    """A system mode without any modal mass (a zero shape) makes the mass matrix singular:
    both paths raise numpy's LinAlgError."""
    rng = np.random.default_rng(13)
    shapes = rng.standard_normal((10, 3, 2))
    shapes[:, :, 1] = 0.0
    model = build_system_modes("s", rng.uniform(1.0, 2.0, 10), rng.uniform(-1.0, 1.0, (10, 3)), shapes, [1.0, 2.0])
    x = random_states(model, rng, 1)[0]
    u = Inputs.zero(model)
    with pytest.raises(np.linalg.LinAlgError):
        evaluate(model, 0.0, x, u, 0.0, 0.0)
    with pytest.raises(np.linalg.LinAlgError, match=r"flexcore: the mass matrix is singular at t = 0.0 s"):
        native.Core(model).derivative(0.0, x, u, 0.0, 0.0)


# ------------------------------------------------------------------ the built-in spacecraft
@pytest.mark.parametrize("name, times", [("sfu", (0.0, 1.0, 300.0, 599.0, 700.0)), ("pmc", (0.0,)),
                                         ("pmc-system", (0.0,))])
def test_builtin_spacecraft(name, times):
    sc = load_spacecraft(name)
    model = build(sc)
    rng = np.random.default_rng(6)
    cases = []
    for t in times:
        for x in random_states(model, rng, 3, scale=0.01):
            cases.append((t, x, random_inputs(model, rng), None))
    orbit = sc.orbit.to_orbit()
    _, thd, _, _, n2 = orbit.state_scalar(0.0)
    assert_matches(model, cases, theta_dot=thd, n2=n2)


def test_state_length_is_checked():
    model = build(jointed(True, True))
    core = native.Core(model)
    with pytest.raises(ValueError, match=r"x has 5 elements, the model's state has"):
        core.derivative(0.0, np.zeros(5), Inputs.zero(model), 0.0, 0.0)
