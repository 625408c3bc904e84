"""Angular momentum, energy and generalized momenta from the state (pure functions).

Velocities of the points relative to the system centre of mass, in B:
V_j = v_j + omega x rho_j - V_c with V_c = sum m (v + omega x rho) / M.
"""
from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np

from .eom import kinematics, lengths_at, mass_terms, stiffness_damping
from .structure import SystemModel


class Invariants(NamedTuple):
    """H_B: angular momentum about the CM in B [N m s]; T kinetic, U_el elastic,
    U_gg gravity-gradient potential energy [J]: U_gg = -1/2 sum m r^T G r = n^2/2 (3 o.J o - tr J)
    (MacCullagh; its gradient is the torque 3 n^2 o x J o of the equations)."""

    H_B: np.ndarray
    T: float
    U_el: float
    U_gg: float


def _split(model: SystemModel, x):
    n = model.layout.n
    return x[0:4], x[4:7], x[7:7 + n], x[7 + n:7 + 2 * n], x[model.layout.wheels]


class _Motion(NamedTuple):
    kin: object
    mt: object
    V: np.ndarray        # point velocities relative to O_c in N, B components (N, 3)
    mV: np.ndarray
    sum_mV: np.ndarray
    H: np.ndarray        # angular momentum about the CM without wheels


def _motion(model: SystemModel, t: float, x: np.ndarray, lengths: Optional[tuple], kin=None, mt=None) -> _Motion:
    q, w, p, pd, Om = _split(model, x)
    if kin is None:
        if lengths is None and model.deploying:
            lengths = lengths_at(model, t)
        kin = kinematics(model, t, p, pd, lengths)
    if mt is None:
        mt = mass_terms(model, kin)
    V = kin.v + np.cross(w, kin.rho)
    mV = kin.m[:, None] * V
    sum_mV = mV.sum(0)
    H = np.cross(kin.rho, mV).sum(0) - np.cross(mt.r_c, sum_mV) + model.I_c @ w
    return _Motion(kin, mt, V, mV, sum_mV, H)


def generalized_momentum(model: SystemModel, t: float, x: np.ndarray,
                         lengths: Optional[tuple] = None) -> tuple[np.ndarray, np.ndarray]:
    """(pi, M): generalized momenta conjugate to (omega, p_dot) and the mass
    matrix; pi_omega is the angular momentum about the CM (B) without wheels."""
    mo = _motion(model, t, x, lengths)
    kin, mt = mo.kin, mo.mt
    n = model.layout.n
    N = kin.m.shape[0]
    pi_p = ((kin.m[:, None, None] * kin.Psi).reshape(3 * N, n).T @ mo.V.reshape(3 * N)
            - mt.S_p.T @ mo.sum_mV / model.mass)
    M = np.empty((3 + n, 3 + n))
    M[:3, :3] = mt.J
    M[:3, 3:] = mt.M_wp
    M[3:, :3] = mt.M_wp.T
    M[3:, 3:] = mt.M_pp
    return np.concatenate([mo.H, pi_p]), M


def invariants(model: SystemModel, t: float, x: np.ndarray, n2: float = 0.0,
               lengths: Optional[tuple] = None, kin=None, mt=None) -> Invariants:
    """Angular momentum and energies at time t [s]; n2 = mu / R^3 [1/s^2].
    ``kin``/``mt``: the kinematics and mass terms of this state, when already at hand."""
    q, w, p, pd, Om = _split(model, x)
    if lengths is None and model.deploying:
        lengths = lengths_at(model, t)
    mo = _motion(model, t, x, lengths, kin, mt)
    mt, mV, sum_mV, V, H = mo.mt, mo.mV, mo.sum_mV, mo.V, mo.H
    T = 0.5 * float(np.sum(mV * V)) - 0.5 * float(sum_mV @ sum_mV) / model.mass + 0.5 * float(w @ model.I_c @ w)
    if model.layout.n_wheels:
        a = model.wheel_axes
        H = H + (model.wheel_J * Om) @ a
        aw = a @ w
        T += 0.5 * float(np.sum(model.wheel_J * ((aw + Om) ** 2 - aw ** 2)))
    K, _ = stiffness_damping(model, lengths[0] if model.deploying else None)
    U_el = 0.5 * float(p @ K @ p)
    U_gg = 0.0
    if model.gravity and n2:
        qn = q / np.linalg.norm(q)
        q0, q1, q2, q3 = qn
        oB = np.array([2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 - q0 * q1)])
        U_gg = 0.5 * n2 * float(3.0 * oB @ mt.J @ oB - np.trace(mt.J))
    return Invariants(H, T, U_el, U_gg)


def velocity_jump(model: SystemModel, t: float, x: np.ndarray, before: tuple, after: tuple) -> np.ndarray:
    """State just after a jump of the deploying velocities (constant-velocity
    profiles start and stop impulsively): the generalized momenta of the free
    coordinates are continuous (Kane's equations integrated over the impulse),
    so M (u+ - u-) = pi(l_dot-) - pi(l_dot+), positions unchanged."""
    pi_b, M = generalized_momentum(model, t, x, before)
    pi_a, _ = generalized_momentum(model, t, x, after)
    du = np.linalg.solve(M, pi_b - pi_a)
    n = model.layout.n
    y = x.copy()
    y[4:7] += du[:3]
    y[7 + n:7 + 2 * n] += du[3:]
    return y
