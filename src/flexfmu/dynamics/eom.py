"""Equations of motion: Kane's equations for the quadrature points of the tree.

For every material point j (position rho_j from O_c, velocity v_j and
acceleration relative to B, all in B), with omega = omega_BN_B and r_j the
position relative to the system centre of mass r_c:

  a~_j = Psi_j p'' + omega' x rho_j + e_j,
  e_j  = b_j + 2 omega x v_j + omega x (omega x rho_j)          (docs/model.md eq. 6)

  libration:  sum m_j r_j x a~_j + I_c omega' + omega x I_c omega
              = tau + 3 n^2 o x J o       (n^2 = mu / R^3, o = local vertical in B)
  modes:      sum m_j Psi_j.(a~_j - G r_j) - S_k . (sum m a~ + F)/M + K p + D p' = Q

(G the gravity-gradient tensor n^2 (3 o o^T - 1); S_k = sum m_j Psi_jk; F the
momentum flux of material entering or leaving a deploying member's root, its stowed
stack and the channel between them.)
The mass matrix [[J, M_wp], [M_wp^T, M_pp]] is symmetric positive definite.

Everything here is a pure function of SI arrays, written to be read: it is the
reference and the test oracle of the compiled core (:mod:`flexfmu.native`, which the
integrators use; tests/native compares the two to 1e-12).  :func:`derivative` is
the integrators' entry point of this Python path (the fallback when the core is
not available).
"""
from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np

from .attitude import quat_derivative
from .deployment import length_state
from .structure import SystemModel

_I3 = np.eye(3)


class Inputs(NamedTuple):
    """Inputs of the equations: torques on B_c [N m] in B (external + control),
    generalized forces on p [N or N m], wheel motor torques [N m] (torque mode)."""

    torque: np.ndarray
    Q: np.ndarray
    wheel: np.ndarray

    @classmethod
    def zero(cls, model: SystemModel) -> "Inputs":
        return cls(np.zeros(3), np.zeros(model.layout.n), np.zeros(model.layout.n_wheels))


class Kinematics(NamedTuple):
    """Stacked points: m (N,), rho (N,3), Psi (N,3,n), v (N,3), b (N,3) and the
    root fluxes F (k,3) at positions r_F (k,3)."""

    m: np.ndarray
    rho: np.ndarray
    Psi: np.ndarray
    v: np.ndarray
    b: np.ndarray
    F: np.ndarray
    r_F: np.ndarray


def lengths_at(model: SystemModel, t: float):
    """(l, l_dot, l_ddot) arrays [m, m/s, m/s^2] of the deploying members at t [s]."""
    k = len(model.deploying)
    l = np.empty(k); ld = np.empty(k); ldd = np.empty(k)
    for i, dm in enumerate(model.deploying):
        pr = dm.profile
        if pr is None:
            l[i], ld[i], ldd[i] = dm.fixed_length, 0.0, 0.0
        else:
            l[i], ld[i], ldd[i] = length_state(t, pr.from_length, pr.to_length, pr.start, pr.duration,
                                               pr.acceleration)
    return l, ld, ldd


class FieldCoordinates(NamedTuple):
    """The coordinates u of the static point tables (structure.PointSet) at (p, p_dot):
    u = p except, per hinge k = joints[j], u[k] = sin p_k and u[n + j] = 1 - cos p_k
    (the exact rotation is linear in u).  u_dot = J p_dot with J = du/dp (n_u, n), and
    u_ddot = J p_ddot + c with c the part at p_ddot = 0 (-sin p_k p_k'^2, cos p_k p_k'^2)."""

    u: np.ndarray
    u_dot: np.ndarray
    c: np.ndarray
    J: np.ndarray


def field_coordinates(model: SystemModel, p: np.ndarray, pd: np.ndarray) -> FieldCoordinates:
    """:class:`FieldCoordinates` of the model at (p, p_dot)."""
    n = p.shape[0]
    jt = np.asarray(getattr(model, "joints", ()), int)
    nu = n + jt.size
    u = np.concatenate([p, np.zeros(jt.size)])
    J = np.eye(nu, n)
    c = np.zeros(nu)
    th = p[jt]
    sn, cs = np.sin(th), np.cos(th)
    u[jt] = sn
    u[n:] = 1.0 - cs
    J[jt, jt] = cs
    J[n + np.arange(jt.size), jt] = sn
    w2 = pd[jt] ** 2
    c[jt] = -sn * w2
    c[n:] = cs * w2
    return FieldCoordinates(u, J @ pd, c, J)


def point_kinematics(ps, fc: FieldCoordinates):
    """(rho, Psi, v, b) of fixed-geometry points (or probes) ``ps`` at the field coordinates
    ``fc``: rho = rho0 + Phi u + 1/2 H[u, u], the partial velocities Psi = (Phi + H u) J
    (over p), v = (Phi + H u) u_dot and the acceleration at p_ddot = 0,
    b = H[u_dot, u_dot] + (Phi + H u) c."""
    u, ud = fc.u, fc.u_dot
    rho = ps.rho0 + ps.Phi @ u
    if ps.H is None:
        Psi_u = ps.Phi
        b = np.zeros_like(rho)
    else:
        Hu = ps.H @ u
        rho = rho + 0.5 * (Hu @ u)
        Psi_u = ps.Phi + Hu
        b = (ps.H @ ud) @ ud                # H[u', u']
    v = Psi_u @ ud
    if fc.J.shape[0] == fc.J.shape[1]:      # no hinge: u = p
        return rho, Psi_u, v, b
    return rho, Psi_u @ fc.J, v, b + Psi_u @ fc.c


def _static_kinematics(model, ps, p, pd):
    return point_kinematics(ps, field_coordinates(model, p, pd))


def _deploying_kinematics(model: SystemModel, l, ld, ldd, p, pd):
    """Extrusion kinematics (docs/model.md eq. 9-12): material moves out at l_dot,
    so at fixed xi the material derivative is d/dt + xi_dot d/dxi,
    xi_dot = l_dot (1 - xi) / l."""
    ds = model.deploy_points
    dms = model.deploying
    idx = ds.member
    mu = np.array([d.mu for d in dms])[idx]
    e1 = np.array([d.e1 for d in dms])[idx]
    root = np.array([d.root for d in dms])[idx]
    lp, ldp, lddp = l[idx], ld[idx], ldd[idx]
    xi = ds.xi
    m = mu * lp * ds.w
    inv = 1.0 / lp
    xid = ldp * (1.0 - xi) * inv
    Dxid = (lddp - 2.0 * ldp * ldp * inv) * (1.0 - xi) * inv
    Pp = ds.Phi @ p
    dPp = ds.dPhi @ p
    rho = root + (xi * lp)[:, None] * e1 + ds.off + Pp
    v = ldp[:, None] * e1 + ds.Phi @ pd + xid[:, None] * dPp
    b = (lddp[:, None] * e1 + (2.0 * xid)[:, None] * (ds.dPhi @ pd) + Dxid[:, None] * dPp
         + (xid * xid)[:, None] * (ds.ddPhi @ p))
    Psi = ds.Phi
    if ds.G is not None:
        Gp = ds.G @ p
        h = -0.5 * (Gp @ p)
        pGpd = Gp @ pd
        pdGpd = (ds.G @ pd) @ pd
        dGp = ds.dG @ p
        hx = -0.5 * (dGp @ p)
        pdGpdx = dGp @ pd
        hxx = -0.5 * ((ds.ddG @ p) @ p)
        Dh = -pGpd + xid * hx
        Dhx = -pdGpdx + xid * hxx
        DDh = -pdGpd - xid * pdGpdx + Dxid * hx + xid * Dhx
        rho = rho + (h * inv)[:, None] * e1
        Psi = ds.Phi - inv[:, None, None] * e1[:, :, None] * Gp[:, None, :]
        v = v + (Dh * inv - h * ldp * inv * inv)[:, None] * e1
        fdd = DDh * inv - 2.0 * Dh * ldp * inv * inv - h * lddp * inv * inv + 2.0 * h * ldp * ldp * inv ** 3
        b = b + fdd[:, None] * e1
    return m, rho, Psi, v, b


def kinematics(model: SystemModel, t: float, p: np.ndarray, pd: np.ndarray,
               lengths: Optional[tuple] = None) -> Kinematics:
    """Positions, partial velocities, velocities and velocity-dependent
    accelerations of every point at time t [s] (the state's p, p_dot)."""
    ps = model.static
    rho, Psi, v, b = _static_kinematics(model, ps, p, pd)
    if not model.deploying:
        z = np.zeros((0, 3))
        return Kinematics(ps.m, rho, Psi, v, b, z, z)
    l, ld, ldd = lengths if lengths is not None else lengths_at(model, t)
    md, rd, Pd, vd, bd = _deploying_kinematics(model, l, ld, ldd, p, pd)
    dms = model.deploying
    n = model.layout.n
    # stowed stack: rigid in B at the stowage point (the root by default), over the
    # cross-section points, mu (L - d - l) of material
    ms = np.concatenate([d.mu * (d.length - d.channel_length - li) * d.weights for d, li in zip(dms, l)])
    rs = np.concatenate([d.stowage + d.offsets for d in dms])
    # channel stowage -> root (d > 0 only): mu d of material at fixed points moving at
    # l_dot u (inextensible tape), v = l_dot u, b = l_ddot u, no elastic coordinates
    ch = [(d, d.channel_points(), ldi, lddi) for d, ldi, lddi in zip(dms, ld, ldd) if d.channel_length > 0]
    mc = [d.mu * d.channel_length * w for d, (_, w), _, _ in ch]
    rc = [pos for _, (pos, _), _, _ in ch]
    vc = [np.tile(ldi * d.channel_u, (w.size, 1)) for d, (_, w), ldi, _ in ch]
    bc = [np.tile(lddi * d.channel_u, (w.size, 1)) for d, (_, w), _, lddi in ch]
    k = ms.shape[0] + sum(w.size for w in mc)
    # F: momentum flux of the material crossing the root and the channel's ends, either
    # way: mu l_dot^2 u at s plus mu l_dot^2 (e1 - u) at r equals mu l_dot^2 e1 at r
    # (docs/model.md, "Stowage and channel")
    F = np.array([d.mu * li * li * d.e1 for d, li in zip(dms, ld)])
    r_F = np.array([d.root for d in dms])
    z3 = np.zeros((ms.shape[0], 3))
    return Kinematics(
        np.concatenate([ps.m, md, ms] + mc),
        np.concatenate([rho, rd, rs] + rc),
        np.concatenate([Psi, Pd, np.zeros((k, 3, n))]),
        np.concatenate([v, vd, z3] + vc),
        np.concatenate([b, bd, z3] + bc),
        F, r_F,
    )


def stiffness_damping(model: SystemModel, l) -> tuple[np.ndarray, np.ndarray]:
    """K and D [SI] at the current lengths l of the deploying members."""
    if not model.deploying:
        return model.K, model.D
    K = model.K.copy()
    D = model.D.copy()
    for dm, li in zip(model.deploying, l):
        K += dm.K_hat / li ** 3
        D += dm.D_hat / li
    return K, D


def _skew_stack(r: np.ndarray) -> np.ndarray:
    S = np.zeros((r.shape[0], 3, 3))
    S[:, 0, 1] = -r[:, 2]; S[:, 0, 2] = r[:, 1]
    S[:, 1, 0] = r[:, 2]; S[:, 1, 2] = -r[:, 0]
    S[:, 2, 0] = -r[:, 1]; S[:, 2, 1] = r[:, 0]
    return S


class MassTerms(NamedTuple):
    """Mass matrix blocks and the centre of mass of one configuration."""

    r_c: np.ndarray       # CM in B [m]
    J: np.ndarray         # inertia about the CM incl. I_c [kg m^2]
    M_wp: np.ndarray      # (3, n)
    M_pp: np.ndarray      # (n, n)
    S_p: np.ndarray       # (3, n) modal first moments sum m Psi


def mass_terms(model: SystemModel, kin: Kinematics) -> MassTerms:
    m, rho, Psi = kin.m, kin.rho, kin.Psi
    M = model.mass
    mrho = m[:, None] * rho
    r_c = mrho.sum(0) / M
    P = rho.T @ mrho - M * np.outer(r_c, r_c)
    J = np.trace(P) * _I3 - P + model.I_c
    N, _, n = Psi.shape
    mPsi = m[:, None, None] * Psi
    S_p = mPsi.sum(0)
    sk = _skew_stack(rho)                                  # (N, 3, 3)
    rxPsi = sk.transpose(1, 0, 2).reshape(3, 3 * N) @ mPsi.reshape(3 * N, n)
    M_wp = rxPsi - np.cross(r_c, S_p.T).T
    M_pp = Psi.reshape(3 * N, n).T @ mPsi.reshape(3 * N, n) - S_p.T @ S_p / M
    return MassTerms(r_c, J, M_wp, M_pp, S_p)


def evaluate(model: SystemModel, t: float, x: np.ndarray, inputs: Inputs,
             theta_dot: float, n2: float, lengths: Optional[tuple] = None):
    """Reference (per-point, readable) evaluation: state derivative dx/dt,
    omega_dot [rad/s^2] and the intermediate quantities (:func:`derivative`
    returns the first two only).

    ``theta_dot`` [rad/s] is the orbital rate of O, ``n2`` = mu / R^3 [1/s^2]
    (ignored when gravity is off).  Returns (x_dot, omega_dot, extras) where
    extras = (kin, mass_terms, A_c, oB, xO): the :class:`Kinematics` and
    :class:`MassTerms` of the instant, A_c the acceleration of O_c relative
    to the centre of mass [m/s^2] (for point accelerations), oB and xO the
    local vertical y_O and the orbit normal x_O in B (rows 1 and 0 of C_OB).
    """
    lay = model.layout
    q = x[0:4]
    w = x[4:7]
    n = lay.n
    p = x[7:7 + n]
    pd = x[7 + n:7 + 2 * n]
    Om = x[lay.wheels]
    qn = q / np.sqrt(q @ q)
    q0, q1, q2, q3 = qn
    # rows 0 and 1 of C_OB: x_O (orbit normal) and y_O (local vertical) in B
    xO = np.array([1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)])
    oB = np.array([2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 - q0 * q1)])

    if lengths is None and model.deploying:
        lengths = lengths_at(model, t)
    kin = kinematics(model, t, p, pd, lengths)
    mt = mass_terms(model, kin)
    m, rho, Psi, v, b = kin.m, kin.rho, kin.Psi, kin.v, kin.b
    M = model.mass
    N = m.shape[0]

    wxr = np.cross(w, rho)
    e = b + 2.0 * np.cross(w, v) + np.cross(w, wxr)
    me = m[:, None] * e
    A2 = me.sum(0) + kin.F.sum(0)
    A1 = np.cross(rho, me).sum(0) + np.cross(kin.r_F, kin.F).sum(0)
    rhs_w = inputs.torque - (A1 - np.cross(mt.r_c, A2)) - np.cross(w, model.I_c @ w)
    mPsi_flat = (m[:, None, None] * Psi).reshape(3 * N, n)
    f = e
    if model.gravity:
        Jo = mt.J @ oB
        rhs_w = rhs_w + 3.0 * n2 * np.cross(oB, Jo)
        Grho = n2 * (3.0 * (rho @ oB)[:, None] * oB - rho)
        Grc = n2 * (3.0 * (mt.r_c @ oB) * oB - mt.r_c)
        f = e - Grho
        rhs_p_extra = mt.S_p.T @ Grc
    else:
        rhs_p_extra = 0.0
    K, D = stiffness_damping(model, lengths[0] if model.deploying else None)
    rhs_p = (inputs.Q - K @ p - D @ pd - mPsi_flat.T @ f.reshape(3 * N)
             - rhs_p_extra + mt.S_p.T @ A2 / M)
    Jw = mt.J
    if lay.n_wheels:
        a = model.wheel_axes
        hw = (model.wheel_J * Om) @ a
        rhs_w = rhs_w - np.cross(w, hw)
        tm = model.wheel_torque_mode
        if tm.any():
            rhs_w = rhs_w - (inputs.wheel * tm) @ a
            Jw = Jw - (a[tm].T * model.wheel_J[tm]) @ a[tm]
    Mfull = np.empty((3 + n, 3 + n))
    Mfull[:3, :3] = Jw
    Mfull[:3, 3:] = mt.M_wp
    Mfull[3:, :3] = mt.M_wp.T
    Mfull[3:, 3:] = mt.M_pp
    sol = np.linalg.solve(Mfull, np.concatenate([rhs_w, rhs_p]))
    wdot = sol[:3]
    pdd = sol[3:]

    xdot = np.empty_like(x)
    w_BO = w - theta_dot * xO
    xdot[0:4] = quat_derivative(q, w_BO)
    xdot[4:7] = wdot
    xdot[7:7 + n] = pd
    xdot[7 + n:7 + 2 * n] = pdd
    if lay.n_wheels:
        tm = model.wheel_torque_mode
        xdot[lay.wheels] = np.where(tm, inputs.wheel / model.wheel_J - model.wheel_axes @ wdot, 0.0)
    # the loads' auxiliary states (flexfmu.loads, x[lay.aux]) are held here: their derivatives are
    # the loads' (flexfmu.loads.registry.Environment.aux_derivative, added by the caller)
    xdot[lay.aux] = 0.0
    # acceleration of O_c relative to the CM: sum m A = 0
    sum_ma = mt.S_p @ pdd + np.cross(wdot, M * mt.r_c) + A2
    A_c = -sum_ma / M
    return xdot, wdot, (kin, mt, A_c, oB, xO)


def derivative(model: SystemModel, t: float, x: np.ndarray, inputs: Inputs, theta_dot: float, n2: float,
               lengths: Optional[tuple] = None) -> tuple[np.ndarray, np.ndarray]:
    """(dx/dt, omega_dot [rad/s^2]) of :func:`evaluate`: the right-hand side of the Python
    path (``flexfmu.native.Core.derivative`` is the compiled one, same arguments)."""
    xdot, wdot, _ = evaluate(model, t, x, inputs, theta_dot, n2, lengths)
    return xdot, wdot
