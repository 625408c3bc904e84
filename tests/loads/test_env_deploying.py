"""Environment loads on a deploying (or retrieving) member (issue 14; docs/model.md, "Loads on a
deploying member"): the environment sees the deployed part [0, l(t)] only.

Closed forms at the current length l(t) of a flat plate D (width w) deploying along y_B from its
root r, normal z_B, at the rigid-shape state p = p' = 0:

- SRP at normal incidence (absorbing): F = -P l w s, and its torque about the root (l / 2) e1 x F
  (the facets at xi_j = (j + 1/2) / N have mean xi 1/2);
- drag with omega = 0: every facet moves at v = C_BN v_N + l' e1 - r_c' (the deployment flow, and
  the CM's velocity relative to O_c, r_c' = mu l' (r - s + l e1) / M at p = 0), so
  F = -1/2 rho C_D l w |n . v| v (rho v^2 at normal incidence) and the torque about the root
  (l / 2) e1 x F;
- the CM velocity of the loads (envbase.cm_flow) is the time derivative of the model's own r_c
  (central differences are exact here: r_c is quadratic in t at constant l' and p');
- thermal bending of a deploying-then-held beam: the static tip of K(l) p = Q(l) equals that of a
  fixed member of the held length (to 1e-10) and kappa l^2 / 2 to the Ritz error of its modes.

The compiled loads equal the reference to 1e-12 mid-deployment and mid-retrieval (with a channel, a lagged thermal load
and a drag on a fixed member, which sees the deployment through r_c'), and with every load of
the deploying member at zero magnitude the inertial angular momentum about the CM is conserved
through a deployment.
"""
from __future__ import annotations

import ctypes
import dataclasses

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config.model import CentralBody, Member, Modes, Options, Profile, Spacecraft
from flexfmu.dynamics import eom
from flexfmu.dynamics.attitude import quat_to_dcm
from flexfmu.dynamics.structure import build
from flexfmu.loads import registry
from flexfmu.loads.drag import Drag, density
from flexfmu.loads.envbase import Accumulator, context, orbit_frame
from flexfmu.loads import native as lnative
from flexfmu.loads.native import NativeLoads
from flexfmu.loads.srp import SolarPressure
from flexfmu.loads.thermal import ThermalBending
from flexfmu.simulate import simulate

from envload_cases import ORBIT, U

P, W, MU, L_FULL, ROOT_Y = 4.56e-6, 1.2, 2.0, 8.0, 0.6
DEPLOY = Profile(2.0, 7.0, 200.0, 10.0)         # from 2 m to 7 m over 200 s from t = 10 s: l' = 0.025 m/s
RETRIEVE = Profile(7.0, 2.0, 200.0, 10.0)
MID = 110.0                                      # mid-profile: l = 4.5 m both ways
HUB = CentralBody(400.0, (300.0, 250.0, 200.0, 0.0, 0.0, 0.0))


def plate(profile=DEPLOY, modes=Modes(), stowage=None, name="D") -> Member:
    return Member(name, "Bc", "plate", L_FULL, U(MU), position=(0.0, ROOT_Y, 0.0), axis=(0, 1, 0), normal=(0, 0, 1),
                  width=W, EI_z=U(3000.0) if modes.z else None, modes=modes, deploy=profile, stowage=stowage)


def craft(members, environment=(), gravity=False, stiffening=False) -> Spacecraft:
    return Spacecraft("deploying", HUB, tuple(members), orbit=ORBIT,
                      options=Options(gravity=gravity, stiffening=stiffening), environment=tuple(environment))


def rest_state(model) -> np.ndarray:
    """q_OB = 1, omega = 0, p = p' = 0: B aligned with O, so z_B is along track."""
    x = np.zeros(model.layout.size)
    x[0] = 1.0
    return x


def forces(model, t: float, x, u):
    """(context, Accumulator) of the model's single load at (t, x) with inputs u (the reference)."""
    env = registry.resolve(model)
    ctx = context(model, t, x, ORBIT.to_orbit())
    acc = Accumulator.zero(model.layout.n)
    registry.kinds()[env.loads[0].kind][0].apply(env.loads[0], ctx, np.asarray(u, float), acc)
    return ctx, acc


def length_at(model, t: float) -> tuple[float, float]:
    l, ld, _ = eom.lengths_at(model, t)
    return float(l[0]), float(ld[0])


@pytest.mark.parametrize("profile", [DEPLOY, RETRIEVE], ids=["deploying", "retrieving"])
@pytest.mark.parametrize("t", [MID, 60.0], ids=["mid", "early"])
def test_srp_force_is_P_times_the_current_area_and_acts_at_half_the_length(profile, t):
    model = build(craft([plate(profile)], [SolarPressure(member="D", pressure=P, facets=6, eclipse=False)]))
    x = rest_state(model)
    ctx0 = context(model, t, x, ORBIT.to_orbit())
    s_N = ctx0.C_BN.T @ np.array([0.0, 0.0, 1.0])          # the Sun along the plate's normal z_B at t
    ctx, acc = forces(model, t, x, s_N)
    l, _ = length_at(model, t)
    F = -P * l * W * np.array([0.0, 0.0, 1.0])
    f = np.abs(F).max()                                  # round-off scale (the rotation by the orbit at t)
    np.testing.assert_allclose(acc.F, F, rtol=0, atol=1e-13 * f)
    root = model.deploying[0].root
    e1 = model.deploying[0].e1
    torque_root = acc.tau_O - np.cross(root, acc.F)
    np.testing.assert_allclose(torque_root, np.cross(0.5 * l * e1, F), rtol=0, atol=1e-12 * f * l)
    tau_cm, _ = acc.generalized(ctx)
    np.testing.assert_allclose(tau_cm, np.cross(root + 0.5 * l * e1 - ctx.r_c, F), rtol=0, atol=1e-12 * f * l)
    assert l != L_FULL and l != profile.from_length     # a length of neither end: the facets follow l(t)


@pytest.mark.parametrize("profile", [DEPLOY, RETRIEVE], ids=["deploying", "retrieving"])
def test_drag_is_rho_v_squared_on_the_current_area_with_the_deployment_flow(profile):
    stow = (0.0, 0.2, -0.3)                              # a channel: r - s enters the CM's velocity
    rho0, cd = 3e-11, 2.2
    model = build(craft([plate(profile, stowage=stow)], [Drag(member="D", density=rho0, scale_height=6e4,
                                                               drag_coefficient=cd, facets=5)]))
    x = rest_state(model)
    ctx, acc = forces(model, MID, x, [rho0])
    l, ld = length_at(model, MID)
    dm = model.deploying[0]
    rho = density(rho0, 0.0, 6e4, Drag().body_radius, ctx.R)
    v_orbit = ctx.C_BN @ ctx.v_N
    np.testing.assert_allclose(v_orbit / np.linalg.norm(v_orbit), [0.0, 0.0, 1.0], atol=1e-15)
    r_c_dot = MU * ld * (dm.root - dm.stowage + l * dm.e1) / model.mass
    v = v_orbit + ld * dm.e1 - r_c_dot
    F = -0.5 * rho * cd * l * W * abs(v[2]) * v
    np.testing.assert_allclose(acc.F, F, rtol=0, atol=1e-13 * np.abs(F).max())
    np.testing.assert_allclose(acc.F[2], -0.5 * rho * cd * l * W * v[2] ** 2, rtol=1e-13)   # rho v^2, normal
    assert abs(acc.F @ dm.e1) > 1e-9 * abs(acc.F[2])     # the flow along the axis is counted
    torque_root = acc.tau_O - np.cross(dm.root, acc.F)
    np.testing.assert_allclose(torque_root, np.cross(0.5 * l * dm.e1, F), rtol=0, atol=1e-12 * np.abs(F).max() * l)


@pytest.mark.parametrize("profile", [DEPLOY, RETRIEVE], ids=["deploying", "retrieving"])
def test_the_cm_velocity_of_the_loads_is_the_derivative_of_the_models_cm(profile):
    model = build(craft([plate(profile, modes=Modes(z=2), stowage=(0.1, 0.2, -0.3))], stiffening=True))
    n = model.layout.n
    p0, pd = np.array([0.03, -0.01]), np.array([0.004, 0.002])
    x = rest_state(model)
    x[7:7 + n], x[7 + n:] = p0, pd

    def r_c(t):
        p = p0 + (t - MID) * pd
        return eom.mass_terms(model, eom.kinematics(model, t, p, pd)).r_c

    h = 1.0
    numeric = (r_c(MID + h) - r_c(MID - h)) / (2 * h)
    got = context(model, MID, x, ORBIT.to_orbit()).cm_velocity()
    np.testing.assert_allclose(got, numeric, rtol=0, atol=1e-12 * np.abs(numeric).max())
    assert np.abs(got).max() > 1e-5                     # a real motion of the CM: ~mu l l' / M


def _thermal_tip(member: Member, t: float, kappa0: float) -> float:
    sun_B = np.array([0.0, 0.0, 1.0])                  # across the axis, along the bending direction z
    model = build(craft([member], [ThermalBending(member=member.name, curvature=kappa0, eclipse=False,
                                                  sun=(0.0, 1.0, 0.0))]))
    x = rest_state(model)
    ctx = context(model, t, x, ORBIT.to_orbit())
    env = registry.resolve(model)
    _, Q = env.generalized_force(t, x, ORBIT.to_orbit(), ctx.C_BN.T @ sun_B)
    K, _ = eom.stiffness_damping(model, ctx.lengths[0] if model.deploying else None)
    p = np.linalg.solve(K, Q)
    return float(sum(p[k] for k, c in enumerate(model.layout.coordinates) if c.kind == "bending_z"))


def test_thermal_tip_of_a_deployed_then_held_beam_is_kappa_l2_over_2():
    kappa0, modes = 3e-4, 6
    held = {}
    for to in (5.0, 7.0):
        beam = plate(Profile(2.0, to, 100.0, 0.0), modes=Modes(z=modes))
        tip = _thermal_tip(beam, 150.0, kappa0)              # after the profile's end: held at l = to
        fixed = dataclasses.replace(beam, length=to, deploy=None)
        np.testing.assert_allclose(tip, _thermal_tip(fixed, 150.0, kappa0), rtol=1e-10)
        exact = -kappa0 * to ** 2 / 2                          # away from the Sun
        assert abs(tip / exact - 1.0) < 0.13 / modes ** 2 * 1.5, (tip, exact)
        held[to] = tip
    np.testing.assert_allclose(held[7.0] / held[5.0], (7.0 / 5.0) ** 2, rtol=1e-10)   # over the current length


def _mixed(profile):
    sun = (0.3, 0.9, -0.2)
    d = dataclasses.replace(plate(profile, modes=Modes(z=2), stowage=(0.0, 0.2, -0.3)),
                            position=(0.0, ROOT_Y, 0.1), axis=(0.3, 1.0, 0.0))
    b = Member("B", "Bc", "beam", 5.0, U(1.0), position=(0.5, 0.0, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
               EI_y=U(2000.0), EI_z=U(2500.0), modes=Modes(y=1, z=2))
    env = (SolarPressure(member="D", specular=0.3, diffuse=0.1, pressure=1e-3, sun=sun, facets=5),
           Drag(member="D", density=1e-9, reference_altitude=500e3, scale_height=60e3, facets=4),
           Drag(member="B", area=2.0, normal=(0, 1, 0), density=1e-9, reference_altitude=500e3, scale_height=60e3),
           ThermalBending(member="D", curvature=2e-4, sun=sun), ThermalBending(member="B", curvature=3e-4, sun=sun),
           ThermalBending(member="D", curvature=1e-4, sun=(0.0, 0.0, 1.0), lag=30.0, name="lagged"))
    return craft([d, b], env, gravity=True, stiffening=True)


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
@pytest.mark.parametrize("profile", [DEPLOY, RETRIEVE], ids=["mid-deployment", "mid-retrieval"])
def test_the_compiled_loads_equal_the_reference(profile):
    model = build(_mixed(profile))
    orbit = ORBIT.to_orbit()
    env = registry.resolve(model)
    assert [ld.dep for ld in env.loads] == [0, 0, -1, 0, -1, 0]
    core = native.Core(model)
    loads = NativeLoads(env, orbit)
    rng = np.random.default_rng(11)
    n = model.layout.n
    for t in (MID, 150.0):
        x = np.zeros(model.layout.size)
        q = rng.normal(size=4)
        x[0:4] = q / np.linalg.norm(q)
        x[4:7] = rng.normal(size=3) * 0.01
        x[7:7 + n] = rng.normal(size=n) * 0.02
        x[7 + n:7 + 2 * n] = rng.normal(size=n) * 0.01
        x[model.layout.aux] = rng.normal(size=3) * 1e-4          # the lagged curvature (eq. H4)
        u = env.inputs_at(t)
        loads.set_inputs(u)
        got, _ = loads.evaluate(core, t, x, orbit)
        ref = env.reference_derivative(t, x, orbit, u)
        scale = np.abs(ref).max()
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * scale)
        bare, _ = eom.derivative(model, t, x, eom.Inputs.zero(model), *orbit.state_scalar(t)[1:5:3])
        assert np.abs(bare - ref).max() > 1e-6 * scale            # the loads matter


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_zero_loads_on_a_deploying_member_conserve_the_angular_momentum():
    def H_inertial(pressure: float):
        sun = (0.3, 0.9, -0.2)
        env = (SolarPressure(member="D", pressure=pressure, sun=sun, eclipse=False),
               Drag(member="D", density=0.0, scale_height=6e4),
               ThermalBending(member="D", curvature=0.0, sun=sun))
        smooth = Profile(2.0, 4.0, 40.0, 5.0, acceleration=0.02)      # trapezoidal: no velocity jump
        model = build(craft([plate(smooth, modes=Modes(z=1), stowage=(0.0, 0.2, -0.3))], env, stiffening=True))
        orbit = ORBIT.to_orbit()
        x0 = rest_state(model)
        x0[4:7] = [0.02, -0.01, 0.03]
        x0[7] = 0.01
        r = simulate(model, orbit, 50.0, output_interval=5.0, engine="c", x0=x0, rtol=1e-11, atol=1e-14)
        assert r.status == 0, r.message
        H_B = np.column_stack([r.column(f"H_{a}") for a in "xyz"])
        q = np.column_stack([r.column(f"q{i}") for i in range(4)])
        theta = [orbit.state_scalar(float(t))[0] for t in r.t]
        return np.array([orbit_frame(th) @ quat_to_dcm(qi) @ h for th, qi, h in zip(theta, q, H_B)])

    H = H_inertial(0.0)
    assert np.abs(H - H[0]).max() < 1e-9 * np.linalg.norm(H[0])
    H = H_inertial(1e-2)                                  # the control: a pressure on the plate breaks it
    assert np.abs(H - H[0]).max() > 1e-6 * np.linalg.norm(H[0])


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_the_python_engine_runs_the_deploying_loads_as_the_core_does():
    """Cross-engine through a deployment's start (the velocity jump at t = 0.5 s) with every kind on
    the deploying plate: simulate's Python engine (the reference modules) and its C engine agree
    to what two DOP853 runs at rtol 1e-9 allow."""
    sun = (0.3, 0.9, -0.2)
    env = (SolarPressure(member="D", pressure=1e-3, sun=sun, facets=3),
           Drag(member="D", density=1e-9, reference_altitude=500e3, scale_height=60e3, facets=3),
           ThermalBending(member="D", curvature=2e-4, sun=sun))
    model = build(craft([plate(Profile(2.0, 7.0, 200.0, 0.5), modes=Modes(z=1), stowage=(0.0, 0.2, -0.3))], env))
    orbit = ORBIT.to_orbit()
    x0 = rest_state(model)
    x0[4:7] = [0.002, -0.001, 0.003]
    runs = {e: simulate(model, orbit, 1.0, output_interval=0.25, rtol=1e-9, atol=1e-12, engine=e, x0=x0)
            for e in ("c", "python")}
    assert all(r.success for r in runs.values()), {e: r.message for e, r in runs.items()}
    for name in ("pitch", "roll", "yaw", "D.z1", "alpha_x", "H_z"):
        c, p = runs["c"].column(name), runs["python"].column(name)
        assert np.max(np.abs(c)) > 0, name
        assert np.max(np.abs(c - p)) <= 1e-6 * np.max(np.abs(c)), name


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_c_loads_data_check_names_a_bad_deploying_member_index():
    """fl_init: a row's dep must be -1 (fixed) or one of the header's n_dep deploying members."""
    model = build(craft([plate()], [SolarPressure(member="D", facets=2)]))
    env = registry.resolve(model)
    lib = lnative._lib()
    iv, dv = env.packed(lambda k: lib.fl_kind_index(k.encode()))
    row0 = registry.FL_HEADER_INTS
    assert iv[row0 + 8] == 0 and iv[9] == 1                # the row follows member 0 of the header's 1
    iv = iv.copy()
    iv[row0 + 8] = 1
    u = np.array(env.defaults, float)
    rec = lnative._Env()
    err = ctypes.create_string_buffer(512)
    rc = lib.fl_init(ctypes.addressof(rec), iv.ctypes.data, iv.size, dv.ctypes.data, dv.size, u.ctypes.data, err, 512)
    assert rc == 1 and "load 0 (srp) follows deploying member 1 (the model has 1)" in err.value.decode(), err.value


@pytest.mark.skipif(not native.available(), reason="the compiled core is not available")
def test_loads_of_a_model_without_that_deployment_give_nan_not_silent_lengths():
    """Loads packed for a craft with a deploying member, evaluated on one without: NaN, not a guess."""
    fixed = build(craft([dataclasses.replace(plate(), deploy=None, length=4.5)]))
    loads = NativeLoads(registry.resolve(build(craft([plate()], [SolarPressure(member="D")]))), ORBIT.to_orbit())
    core = native.Core(fixed)
    core._u.env = loads.address                             # bypassing attach: what fl_apply must catch
    core._loads = loads
    loads.set_orbit_state(0.0, ORBIT.to_orbit().a)
    xd, _ = core.derivative(MID, rest_state(fixed), None, 0.0, 0.0)
    assert np.all(np.isnan(xd[4:7]))


def test_the_python_loads_take_the_one_sided_lengths_at_a_breakpoint():
    """At a constant-velocity start t0 the Python engine evaluates after the jump with the profile's
    right limit (propagate.lengths_one_sided); the loads' context must see the same lengths (the
    drag's deployment flow l' e1), not the profile's value at t0 (l' = 0), as the C core does."""
    from flexfmu.loads.envbase import context
    from flexfmu.propagate import lengths_one_sided

    env = (Drag(member="D", density=1e-9, reference_altitude=500e3, scale_height=60e3, facets=3),)
    t0 = 10.0
    model = build(craft([plate(DEPLOY)], env))
    orbit = ORBIT.to_orbit()
    x = rest_state(model)
    right = lengths_one_sided(model, t0, 1.0)
    assert right[1][0] == pytest.approx(0.025, rel=1e-12)        # l' of the cruise
    at_t0 = context(model, t0, x, orbit)                          # the profile at t0: l' = 0
    limit = context(model, t0, x, orbit, right)
    assert at_t0.lengths[1][0] == 0.0 and limit.lengths[1][0] == right[1][0]
    after = context(model, t0 + 1e-6, x, orbit)                   # just after t0: the flow is on
    np.testing.assert_allclose(limit.v_flow, after.v_flow, rtol=1e-6, atol=0)
    assert np.abs(at_t0.v_flow - limit.v_flow).max() > 1e-3 * np.abs(limit.v_flow).max()
