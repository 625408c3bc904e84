"""Catalogue (issue 9): numerics of pathological descriptions.

* The quadrature rule behind ``modes.z = 12`` (the documented maximum): a
  member's Gauss points are raised to shapes.points_for_order(r) = 2 r + 4 so
  that its highest shape is resolved; its frequencies are checked against the
  closed-form clamped-free values omega_r = (beta_r l)^2 sqrt(EI / (mu l^4)).
* Pathological-but-legal descriptions load, build and simulate briefly with a
  defined status (success) and a checked value.
* Inputs at the edge of double precision give a ConfigError naming the matrix
  and the coordinates when the model is built; the dataclasses refuse
  non-finite or out-of-range values at construction (the programmatic API).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import eigh

from flexfmu.config import ConfigError, load_spacecraft
from flexfmu.config.model import (CentralBeam, CentralBody, Distribution, Joint, Member, Modes, Options,
                                  OrbitSpec, Spacecraft, SystemModes)
from flexfmu.dynamics import shapes
from flexfmu.dynamics.structure import build
from flexfmu.orbit import R_EARTH
from flexfmu.simulate import simulate

BETA = np.array([shapes.cantilever_beta(r) for r in range(1, 13)])


def modal_matrices(r: int, points: int):
    """Clamped-free modal mass and stiffness matrices (unit length, unit mu and EI)
    of the first r tip-normalised shapes on an n-point Gauss rule."""
    x, w = shapes.gauss01(points)
    P = np.array([shapes.bending(k, x)[0] for k in range(1, r + 1)])
    D = np.array([shapes.bending(k, x)[2] for k in range(1, r + 1)])
    return (P * w) @ P.T, (D * w) @ D.T


@pytest.mark.parametrize("r", range(1, 13), ids=lambda r: f"{r}-shapes")
def test_the_quadrature_rule_resolves_r_shapes(r):
    M, K = modal_matrices(r, shapes.points_for_order(r))
    # tip-normalised eigenfunctions: int phi^2 = 1/4 and int phi''^2 = beta^4 / 4, orthogonal
    assert np.max(np.abs(M - np.eye(r) / 4)) * 4 < 1e-6
    lam = eigh(K, M, eigvals_only=True)
    np.testing.assert_allclose(np.sqrt(lam), BETA[:r] ** 2, rtol=1e-10)


def test_twelve_shapes_on_twelve_points_are_under_resolved():
    # why the rule exists: the old fixed 12 points make the 12-shape mass matrix near
    # singular and a frequency wrong by orders of magnitude (the modes.z = 12 blow-up)
    M, K = modal_matrices(12, 12)
    assert np.linalg.cond(M) > 1e6
    lam = eigh(K, M, eigvals_only=True)
    assert np.max(np.abs(np.sqrt(np.abs(lam)) / BETA ** 2 - 1)) > 10.0


def deploying_frequencies(sc, name):
    """Clamped frequencies [rad/s] of a deploying member at its initial length, from
    the model's deploying tables (K_hat / l^3 and the points' mu l w)."""
    model = build(sc)
    i = [d.name for d in model.deploying].index(name)
    d = model.deploying[i]
    l = sc.member(name).initial_length()
    ks = model.layout.of_member(name)
    ds = model.deploy_points
    sel = ds.member == i
    Phi = ds.Phi[sel][:, :, ks]
    M = np.einsum("j,jak,jal->kl", d.mu * l * ds.w[sel], Phi, Phi)
    return np.sqrt(eigh(d.K_hat[np.ix_(ks, ks)] / l ** 3, M, eigvals_only=True))


def test_twelve_modes_on_a_deploying_member_give_the_closed_form_frequencies():
    sc = load_spacecraft("sfu", overrides={"B1.modes.z": "12"})
    m = sc.member("B1")
    l, EI, mu = m.initial_length(), m.EI_z.mean(), m.mass_per_length.mean()
    ref = BETA ** 2 * math.sqrt(EI / (mu * l ** 4))            # omega_r = (beta_r l)^2 sqrt(EI / (mu l^4))
    np.testing.assert_allclose(deploying_frequencies(sc, "B1"), ref, rtol=1e-9)


HUB = CentralBody(1e9, (1e12, 1e12, 1e12, 0.0, 0.0, 0.0))
L, MU, EI = 10.0, 5.0, 1.6e5


def cantilever(n_modes: int, quadrature: int = 12, shape_functions: str = "analytic") -> Spacecraft:
    b1 = Member("B1", "Bc", "beam", L, Distribution.uniform(MU), position=(1.0, 0.0, 0.0),
                EI_y=Distribution.uniform(EI), modes=Modes(y=n_modes), shape_functions=shape_functions)
    # stiffening off: the frequencies need K and the first-order shapes only (and it builds 10x faster)
    return Spacecraft("cantilever", HUB, (b1,), options=Options(stiffening=False, gravity=False,
                                                                quadrature=quadrature))


def fixed_member_frequencies(sc):
    """Clamped frequencies [rad/s] of member B1 from the model's static points and K."""
    model = build(sc)
    ks = model.layout.of_member("B1")
    st = model.static
    M = np.einsum("j,jak,jal->kl", st.m, st.Phi[:, :, ks], st.Phi[:, :, ks])
    return np.sqrt(eigh(model.K[np.ix_(ks, ks)], M, eigvals_only=True)), model


@pytest.mark.parametrize("shape_functions, rtol", [("analytic", 1e-9), ("fe", 2e-4)])
def test_twelve_modes_on_a_fixed_member_give_the_closed_form_frequencies(shape_functions, rtol):
    f, _ = fixed_member_frequencies(cantilever(12, shape_functions=shape_functions))
    np.testing.assert_allclose(f, BETA ** 2 * math.sqrt(EI / (MU * L ** 4)), rtol=rtol)


def test_requested_quadrature_is_raised_to_resolve_the_highest_mode():
    _, model = fixed_member_frequencies(cantilever(5, quadrature=4))
    assert model.static.m.size == 1 + shapes.points_for_order(5)        # hub + 14 member points
    _, model = fixed_member_frequencies(cantilever(1, quadrature=16))
    assert model.static.m.size == 1 + 16                                 # more than needed is kept


def test_twelve_modes_deploying_simulate_briefly():
    # the documented maximum used to fail with "Array must not contain infs or NaNs"
    sc = load_spacecraft("sfu", overrides={"B1.modes.z": "12"})
    res = simulate(build(sc), sc.orbit.to_orbit(), 0.2, output_interval=0.1)
    assert res.success, res.message
    assert np.all(np.isfinite(res.y))
    assert res.column("B1.length")[-1] == pytest.approx(3.0 + 6.7 * 0.2 / 600.0, rel=1e-12)


def test_tip_at_the_small_deflection_bound_simulates():
    sc = load_spacecraft("sfu", overrides={"B1.tip_z": "0.3", "B1.deploy.enabled": "false"})
    res = simulate(build(sc), sc.orbit.to_orbit(), 0.5, output_interval=0.05)
    assert res.success, res.message
    tip = res.column("B1.tip")
    assert tip[0] == pytest.approx(0.3, rel=1e-12)
    assert np.all(np.abs(tip) <= 0.3 * (1 + 1e-3))           # undamped: it swings, it does not grow
    assert tip.min() < -0.29                                 # a half period (1.93 Hz at 3 m) is within 0.5 s


def test_eccentric_orbit_with_perigee_just_above_the_earth_simulates():
    a = R_EARTH / (1 - 0.9) * (1 + 1e-9)
    sc = load_spacecraft("sfu", overrides={"orbit.a": repr(a), "orbit.eccentricity": "0.9",
                                           "B1.deploy.enabled": "false", "B2.deploy.enabled": "false"})
    assert sc.orbit.to_orbit().a * (1 - 0.9) > R_EARTH
    res = simulate(build(sc), sc.orbit.to_orbit(), 5.0, output_interval=2.5)
    assert res.success, res.message
    assert np.all(np.isfinite(res.y))


BUILD_ERRORS = [
    ("length-1e-110", "pmc", {"B1.length": "1e-110"}, "K", "non-finite values at B1.y1, B1.z1"),
    ("EI-1e308", "pmc", {"B1.EI_y": "1e308"}, "K", "non-finite values at B1.y1"),
    # damping and the initial shape need eigenvalues of K: they must not fail first
    ("length-1e-110-damped-with-tip", "pmc", {"B1.length": "1e-110", "B1.damping_ratio": "0.01",
                                              "B1.tip_y": "1e-112"}, "K", "at B1.y1, B1.z1"),
    ("deploying-EI-1e308-damped", "sfu", {"B1.EI_z": "1e308", "B1.damping_ratio": "0.01"}, "B1_stiffness",
     "non-finite values at B1.z1"),
]


@pytest.mark.parametrize("name, overrides, key, fragment", [pytest.param(*c[1:], id=c[0]) for c in BUILD_ERRORS])
def test_overflowing_properties_are_a_config_error_at_build(recwarn, name, overrides, key, fragment):
    sc = load_spacecraft(name, overrides=overrides)          # finite, so the loader accepts it
    with pytest.raises(ConfigError) as ei:
        build(sc)
    (p,) = ei.value.problems
    assert p.key == key and fragment in p.message and p.file == f"spacecraft {name!r}"
    assert "double precision" in p.message
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]   # reported once, cleanly


U = Distribution.uniform
DATACLASS_ERRORS = [
    ("member-tip-nan", lambda: Member("B1", "Bc", "beam", 2.0, U(1.0), EI_y=U(1.0), modes=Modes(y=1),
                                      initial_tip=(math.nan, 0.0)), "initial_tip", "finite"),
    ("member-modes-inf", lambda: Member("B1", "Bc", "beam", 2.0, U(1.0), EI_y=U(1.0), modes=Modes(y=1),
                                        initial_modes=(math.inf,)), "initial_modes", "finite"),
    ("member-tip-beyond-bound", lambda: Member("B1", "Bc", "beam", 2.0, U(1.0), EI_y=U(1.0), modes=Modes(y=1),
                                               initial_tip=(0.5, 0.0)), "initial_tip", "= 0.2 m"),
    ("fixed-joint-with-stiffness", lambda: Joint("fixed", stiffness=3.0), "stiffness", "this joint is fixed"),
    ("hinge-angle-beyond-bound", lambda: Joint("hinge", initial=-0.2), "initial", "0.1 rad"),
    ("orbit-period-overflows", lambda: OrbitSpec(period=1e200), "period", "beyond double precision"),
    ("orbit-inside-the-earth", lambda: OrbitSpec(a=1000.0, body_radius=R_EARTH), "a", "passes through"),
    ("orbit-body-radius-nan", lambda: OrbitSpec(a=7e6, body_radius=math.nan), "body_radius", "finite"),
    ("central-beam-tip-beyond-bound", lambda: CentralBeam(20.0, U(1.0), EI_y=U(1.0), modes=Modes(y=1),
                                                          initial_tip=(1.5, 0.0)), "initial_tip", "= 1 m"),
    ("central-beam-without-mass", lambda: CentralBeam(20.0, U(0.0), EI_y=U(1.0), modes=Modes(y=1)),
     "mass_per_length", "needs mass"),
    ("system-modes-nan", lambda: SystemModes("mb1", count=2, initial_modes=(0.0, math.nan)), "initial_modes",
     "finite"),
]


@pytest.mark.parametrize("make, key, fragment", [pytest.param(*c[1:], id=c[0]) for c in DATACLASS_ERRORS])
def test_dataclass_refuses_at_construction(make, key, fragment):
    with pytest.raises(ConfigError) as ei:
        make()
    hits = [p for p in ei.value.problems if p.key == key]
    assert hits and fragment in hits[0].message, str(ei.value)


def test_orbit_without_a_surface_is_a_point_mass_field():
    # the dataclass default (body_radius None): short test orbits stay possible
    assert OrbitSpec(period=200.0).to_orbit().period == pytest.approx(200.0, rel=1e-12)
