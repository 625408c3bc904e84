"""Hinges and sliders are exact rigid-body rotations and translations (issue 14).

The hub with two hinged rigid panels of the Basilisk comparison
(benchmarks/basilisk/hub_two_panels.toml: hub 750 kg, I_xx = 900 kg m^2; two
rods of m = 57 kg, L = 9.7 m hinged at a = 1.5 m from the hub CM, hinge axes
along x_B, k = 2415.46 N m/rad), in free flight (no orbit rate, no field) with
zero angular momentum.  Equal hinge angles b (the "propeller" mode) keep the
CM at the hub centre; with hub angle psi and d = L/2, J_p = m L^2/12 the exact
planar kinetic energy is (docs/model.md, "Joints: the exact hinge")

    2 T = M_tt(b) psi'^2 + 2 M_tb(b) psi' b' + M_bb b'^2,   U = k b^2,
    M_tt = I_xx + 2 J_p + 2 m (a^2 + d^2 + 2 a d cos b),
    M_tb = 2 J_p + 2 m d (d + a cos b),     M_bb = 2 J_p + 2 m d^2.

psi is cyclic and its momentum zero, so b obeys the one-degree-of-freedom
Lagrangian 1/2 m_eff(b) b'^2 - k b^2, m_eff = M_bb - M_tb^2 / M_tt: a
pendulum-on-spring whose inertia depends on the angle.  Energy conservation
from rest at amplitude A gives the exact period

    T(A) = 4 int_0^{pi/2} sqrt(m_eff(A sin phi) / (2 k)) dphi,

and for A -> 0 the linear frequency omega0^2 = 2 k / m_eff(0).  The
second-order hinge field this replaces made the frequency A^2/4 low
(2.5e-5 at 0.01 rad, three times the true shift of -8.1e-6).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexfmu import native
from flexfmu.config import load_spacecraft
from flexfmu.config.model import CentralBody, Distribution, Joint, Member, Options, Point, Spacecraft
from flexfmu.dynamics import eom
from flexfmu.dynamics.attitude import rot_z
from flexfmu.dynamics.structure import build

TOML = Path(__file__).resolve().parents[1] / "benchmarks" / "basilisk" / "hub_two_panels.toml"


@pytest.fixture(scope="module")
def panels():
    """The free-flight model of hub_two_panels.toml and its parameters."""
    sc = load_spacecraft(str(TOML), overrides={"options.gravity": False})
    p1 = sc.member("P1")
    q = dict(I=sc.central.inertia[0], m=p1.mass(), L=p1.length, k=p1.joint.stiffness,
             a=float(np.linalg.norm(p1.position)))
    return build(sc), q


def m_eff(q: dict, b):
    """The propeller mode's effective inertia [kg m^2] at hinge angle b [rad] (module docstring)."""
    m, d, Jp = q["m"], q["L"] / 2, q["m"] * q["L"] ** 2 / 12
    M_tt = q["I"] + 2 * Jp + 2 * m * (q["a"] ** 2 + d * d + 2 * q["a"] * d * np.cos(b))
    M_tb = 2 * Jp + 2 * m * d * (d + q["a"] * np.cos(b))
    return 2 * Jp + 2 * m * d * d - M_tb ** 2 / M_tt


def exact_frequency(q: dict, A: float) -> float:
    """2 pi / T(A) [rad/s], the period by 40-point Gauss-Legendre quadrature of a smooth
    periodic integrand (exponentially convergent: 20 points agree to 1e-15)."""
    x, w = np.polynomial.legendre.leggauss(40)
    phi = (x + 1) * math.pi / 4
    T = 4 * (math.pi / 4) * np.sum(w * np.sqrt(m_eff(q, A * np.sin(phi)) / (2 * q["k"])))
    return 2 * math.pi / T


def simulated_frequency(model, A: float, half_periods: int = 8) -> float:
    """Frequency [rad/s] of the hinge oscillation from rest at b = A in free flight with zero
    angular momentum, from the zero crossings of P1.hinge (compiled core, DOP853 rtol 1e-13)."""
    n = model.layout.n
    core = native.Core(model)
    u = eom.Inputs.zero(model)
    x0 = np.zeros(model.layout.size)
    x0[0] = 1.0
    x0[7:7 + n] = A

    def f(t, x):
        return core.derivative(t, x, u, 0.0, 0.0)[0]

    def crossing(t, x):
        return x[7]

    w0 = math.sqrt(2 * 2415.46 / 1700.0)
    sol = solve_ivp(f, (0.0, (half_periods + 1) * math.pi / w0 * 1.1), x0, method="DOP853", rtol=1e-13,
                    atol=1e-15, events=crossing)
    assert sol.status >= 0, sol.message
    te = sol.t_events[0][:half_periods + 1]
    assert te.size == half_periods + 1
    # the two panels move together (propeller mode): the symmetry holds to round-off
    assert np.abs(sol.y[7] - sol.y[8]).max() < 1e-13
    return math.pi * half_periods / (te[-1] - te[0])


@pytest.fixture(scope="module")
def requires_core():
    if not native.available():
        pytest.skip(f"compiled core unavailable: {native.unavailable_reason()}")


def test_joint_coordinate_keeps_its_generalized_mass(panels):
    """A rigid rotation keeps its mass: the hinge rows of the mass matrix do not depend on
    the hinge angle (the second-order field added theta^2: +1.000e-4 at 0.01 rad)."""
    model, q = panels
    M = []
    for th in (0.0, 0.01, 0.1):
        kin = eom.kinematics(model, 0.0, np.array([th, th]), np.zeros(2))
        M.append(eom.mass_terms(model, kin).M_pp)
    # M_pp = sum m Psi^T Psi - S_p S_p^T / M: each panel's moment about its hinge m L^2/3 less the
    # CM-shift part (m L/2)^2 / M_total on the diagonal, both independent of the angle
    M_tot = model.mass
    diag = q["m"] * q["L"] ** 2 / 3 - (q["m"] * q["L"] / 2) ** 2 / M_tot
    for Mi in M:
        assert Mi[0, 0] == pytest.approx(diag, rel=1e-13)
        assert np.abs(Mi - M[0]).max() < 1e-12 * diag


def test_small_amplitude_frequency_matches_the_closed_form(panels, requires_core):
    """A = 1e-4 rad: the nonlinear shift (~ -8e-10) is far below the 1e-7 tolerance."""
    model, q = panels
    w0 = math.sqrt(2 * q["k"] / m_eff(q, 0.0))
    w = simulated_frequency(model, 1e-4)
    assert w / w0 - 1 == pytest.approx(0.0, abs=1e-7)


@pytest.mark.parametrize("A", [0.01, 0.1])
def test_amplitude_dependence_is_the_exact_pendulum_on_spring(panels, requires_core, A):
    """The frequency shift omega(A) - omega0 matches the exact quadrature to 1e-3 of itself
    (at 0.01 rad the shift is -8.1e-6 relative: the old A^2/4 error would be 3x the shift)."""
    model, q = panels
    w0 = math.sqrt(2 * q["k"] / m_eff(q, 0.0))
    w_exact = exact_frequency(q, A)
    shift = w_exact - w0
    assert shift < 0 and abs(shift / w0) > 5e-6 * (A / 0.01) ** 2        # a softening, ~A^2
    w = simulated_frequency(model, A)
    assert abs((w - w0) - shift) < 1e-3 * abs(shift)


def test_nested_hinges_and_slider_are_exact_rigid_motions():
    """Rigid arm A on a hinge (axis z) on the hub, a rigid member B on an oblique hinge at A's
    tip, a rigid member S on a slider along A: at large joint values every point sits where the
    exact rigid-body motion puts it, x = o_A + R_A (r_B + R_B x_B) and o_A + R_A (r_S + t e + x_S)."""
    arm = Member("A", "Bc", "rigid", 2.0, Distribution.uniform(3.0), position=(0.5, 0.0, 0.0), axis=(1, 0, 0),
                 normal=(0, 0, 1), joint=Joint("hinge", (0, 0, 1), 10.0))
    axis_B = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    bar = Member("B", "A", "rigid", 1.5, Distribution.uniform(2.0), position=(2.0, 0.0, 0.0), axis=(0, 1, 0),
                 normal=(0, 0, 1), joint=Joint("hinge", tuple(axis_B), 5.0))
    sl = Member("S", "A", "rigid", 1.0, Distribution.uniform(1.0), position=(1.0, 0.0, 0.0), axis=(0, 0, 1),
                normal=(1, 0, 0), joint=Joint("slider", (0, 0, 1), 100.0))
    pts = (Point("a", "A", (1.7, 0.0, 0.0)), Point("b", "B", (1.2, 0.0, 0.0)), Point("s", "S", (0.8, 0.0, 0.0)))
    for stiff in (True, False):
        sc = Spacecraft("nest", CentralBody(100.0, (10.0, 10.0, 10.0, 0.0, 0.0, 0.0)), (arm, bar, sl), points=pts,
                        options=Options(gravity=False, stiffening=stiff))
        model = build(sc)
        lay = model.layout
        p = np.zeros(lay.n)
        th_A, th_B, t_S = 0.9, -0.6, 0.4
        p[lay.index("A.hinge")], p[lay.index("B.hinge")], p[lay.index("S.slide")] = th_A, th_B, t_S
        fc = eom.field_coordinates(model, p, np.zeros(lay.n))
        got = {k: eom.point_kinematics(ps, fc)[0][0] for k, ps in model.probes.items()}
        R_A = rot_z(th_A)                    # about z_B (A's frame is B's)
        # B's frame: member x = y_B, z = z_B, so its hinge axis (0, 1, 1)/sqrt 2 is (-1, 0, 1)/sqrt 2 in B
        a_B = np.array([-1.0, 0.0, 1.0]) / math.sqrt(2.0)
        K = np.array([[0, -a_B[2], a_B[1]], [a_B[2], 0, -a_B[0]], [-a_B[1], a_B[0], 0]])
        R_B = np.eye(3) + math.sin(th_B) * K + (1 - math.cos(th_B)) * K @ K
        o_A = np.array([0.5, 0.0, 0.0])
        want = {"a": o_A + R_A @ np.array([1.7, 0.0, 0.0]),
                "b": o_A + R_A @ (np.array([2.0, 0.0, 0.0]) + R_B @ np.array([0.0, 1.2, 0.0])),
                # S: member x = z_B, z = x_B, so the slider axis (member z) is x_B
                "s": o_A + R_A @ (np.array([1.0, 0.0, 0.0]) + t_S * np.array([1.0, 0.0, 0.0])
                                  + np.array([0.0, 0.0, 0.8]))}
        for k in want:
            np.testing.assert_allclose(got[k], want[k], rtol=0, atol=1e-14, err_msg=f"point {k}, stiffening {stiff}")
