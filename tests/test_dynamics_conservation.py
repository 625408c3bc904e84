"""Conservation laws of the torque-free flexible tree (no orbit, no gravity).

With theta_dot = 0 the orbital frame O is inertial, so C_OB(q) H_B is the
inertial angular momentum about the system centre of mass; with no external
torque it is constant whatever the internal (elastic, joint, damping)
forces.  Without damping the total energy T + U_el is constant as well; with
modal damping dE/dt = -p_dot^T D p_dot <= 0.

The tree exercises every kinematic path of structure.build: a rigid central
body with a CM offset and products of inertia, a beam with y and z bending, a
plate of finite width (bending along its normal and torsion, so cross-section
offsets rotate), and a member carried by the plate's tip at a lateral offset,
on a spring hinge whose axis is not along the member.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import simpson, solve_ivp
from scipy.linalg import eigh

from flexfmu.config.model import (CentralBody, Distribution, Joint, Member, Modes, Options,
                                  Spacecraft)
from flexfmu.dynamics.attitude import quat_to_dcm
from flexfmu.dynamics.eom import Inputs, kinematics, mass_terms
from flexfmu.dynamics.invariants import invariants
from flexfmu.dynamics.structure import build
from rhs_helpers import rhs_function

U = Distribution.uniform


def tree(stiffening: bool, zeta: float = 0.0, hinge_damping: float = 0.0) -> Spacecraft:
    """Rigid hub + beam (y, z) + plate (z, torsion) + beam on the plate on a hinge."""
    hub = CentralBody(500.0, (300.0, 250.0, 200.0, 12.0, -8.0, 5.0), cm=(0.1, -0.05, 0.08))
    b1 = Member("B1", "Bc", "beam", 8.0, U(2.0), position=(0.5, 0.2, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
                EI_y=U(2000.0), EI_z=U(3500.0), modes=Modes(y=1, z=1), damping_ratio=zeta)
    b2 = Member("B2", "Bc", "plate", 6.0, U(4.0), position=(-0.4, 0.0, 0.3), axis=(0, -1, 0), normal=(0, 0, 1),
                width=1.5, EI_z=U(8000.0), GJ=U(400.0), modes=Modes(z=1, torsion=1), damping_ratio=zeta)
    # root on the plate's tip, 0.2 m off its centre line; hinge axis (0, 1, 1)
    # in B3's frame: oblique, not along B3's own length (its x axis)
    b3 = Member("B3", "B2", "beam", 3.0, U(1.5), position=(6.0, 0.2, 0.0), axis=(0, 0, 1), normal=(1, 0, 0),
                EI_y=U(60.0), modes=Modes(y=1), damping_ratio=zeta,
                joint=Joint("hinge", axis=(0.0, 1.0, 1.0), stiffness=150.0, damping=hinge_damping))
    return Spacecraft("tree", hub, (b1, b2, b3),
                      options=Options(stiffening=stiffening, gravity=False, quadrature=8))


def initial_state(model) -> np.ndarray:
    lay = model.layout
    x = np.zeros(lay.size)
    x[lay.quaternion] = [1.0, 0.0, 0.0, 0.0]
    x[lay.omega] = [0.02, -0.01, 0.03]                       # tumbling, rad/s
    # every coordinate displaced and moving (m, rad; m/s, rad/s): large
    # enough that the second-order field (stiffening) matters
    x[lay.p] = 0.02 * np.array([1.0, -1.0, 1.0, 0.5, -1.0, 1.0])
    x[lay.p_dot] = 0.01 * np.array([1.0, 1.0, -1.0, 1.0, 1.0, -1.0])
    return x


def lowest_frequency(model) -> float:
    """Lowest elastic frequency [rad/s] of the free-free tree at rest
    (generalized eigenproblem of the full mass matrix, K on the p block)."""
    n = model.layout.n
    mt = mass_terms(model, kinematics(model, 0.0, np.zeros(n), np.zeros(n)))
    M = np.block([[mt.J, mt.M_wp], [mt.M_wp.T, mt.M_pp]])
    K = np.zeros_like(M)
    K[3:, 3:] = model.K
    lam = eigh(K, M, eigvals_only=True)
    assert np.all(np.abs(lam[:3]) < 1e-9 * lam[-1])          # three rigid rotations
    return float(np.sqrt(lam[3]))


def integrate(model, t_end, rtol=1e-11):
    u = Inputs.zero(model)
    f = rhs_function(model)
    sol = solve_ivp(lambda t, y: f(t, y, u, 0.0, 0.0)[0], (0.0, t_end), initial_state(model),
                    method="DOP853", rtol=rtol, atol=1e-12, dense_output=True)
    assert sol.success, sol.message
    return sol


def inertial_H_and_energy(model, x):
    inv = invariants(model, 0.0, x, 0.0)
    return quat_to_dcm(x[0:4]) @ inv.H_B, inv.T + inv.U_el, inv


@pytest.mark.parametrize("stiffening", [True, False], ids=["stiffening", "linear-field"])
def test_torque_free_tree_conserves_H_and_energy(stiffening):
    model = build(tree(stiffening))
    assert [c.kind for c in model.layout.coordinates] == \
        ["bending_y", "bending_z", "bending_z", "torsion", "hinge", "bending_y"]
    w1 = lowest_frequency(model)
    t_end = 20.0 * 2 * np.pi / w1                            # 20 periods of the lowest mode (~76 s)
    sol = integrate(model, t_end)
    H0, E0, inv0 = inertial_H_and_energy(model, sol.y[:, 0])
    ts = np.linspace(0.0, t_end, 41)
    H = np.empty((ts.size, 3))
    E = np.empty(ts.size)
    HB = np.empty((ts.size, 3))
    Uel = np.empty(ts.size)
    for i, t in enumerate(ts):
        H[i], E[i], inv = inertial_H_and_energy(model, sol.sol(t))
        HB[i], Uel[i] = inv.H_B, inv.U_el
    # the test is not trivial: the body-frame H rotates and the energy
    # flows between kinetic and elastic
    assert np.max(np.linalg.norm(HB - HB[0], axis=1)) > 0.1 * np.linalg.norm(H0)
    assert np.ptp(Uel) > 0.05 * E0
    # DOP853 at rtol 1e-11 drifts ~5e-12 (E) and ~5e-14 (H) over this
    # horizon; a missing or inconsistent term (Coriolis, second-order field,
    # hinge kinematics, CM shift) scales with the exchanged energy, ~10 %
    # of E here.  Tolerance 1e-9 relative.
    assert np.max(np.linalg.norm(H - H0, axis=1)) < 1e-9 * np.linalg.norm(H0)
    assert np.max(np.abs(E - E0)) < 1e-9 * E0


def test_modal_damping_dissipates_energy_monotonically_and_conserves_H():
    model = build(tree(True, zeta=0.02, hinge_damping=5.0))
    n = model.layout.n
    assert np.all(np.linalg.eigvalsh(model.D) > -1e-12 * np.abs(model.D).max())   # D is PSD
    w1 = lowest_frequency(model)
    t_end = 6.0 * 2 * np.pi / w1
    sol = integrate(model, t_end)
    H0, E0, _ = inertial_H_and_energy(model, sol.y[:, 0])
    ts = np.linspace(0.0, t_end, 601)
    X = sol.sol(ts)
    H = np.empty((ts.size, 3))
    E = np.empty(ts.size)
    for i in range(ts.size):
        H[i], E[i], _ = inertial_H_and_energy(model, X[:, i])
    # internal damping exerts no external torque: H conserved (1e-9 as above)
    assert np.max(np.linalg.norm(H - H0, axis=1)) < 1e-9 * np.linalg.norm(H0)
    # monotonic decrease (dE/dt = -p'^T D p' <= 0); allow integration noise
    # of 1e-11 E0 per sample
    assert np.all(np.diff(E) < 1e-11 * E0)
    dissipated = E0 - E[-1]
    assert dissipated > 0.05 * E0                            # damping is significant
    # energy balance: E(0) - E(t) = int_0^t p'^T D p' dt (Simpson on 4800
    # intervals, ~40 per period of the fastest mode; observed 1e-9 relative)
    tq = np.linspace(0.0, t_end, 4801)
    pd = sol.sol(tq)[7 + n:7 + 2 * n]
    power = np.einsum("it,ij,jt->t", pd, model.D, pd)
    work = simpson(power, x=tq)
    assert dissipated == pytest.approx(work, rel=1e-7)
