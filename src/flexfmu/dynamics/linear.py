"""Linear form x' = A x + B u, y = C x + D u of the same equations.

State (Euler-angle form, for control design):
    x_e = [pitch, roll, yaw, p (n), pitch', roll', yaw', p' (n), wheel speeds]
inputs u = [torque (3, B, N m), Q (n), wheel motor torques]; outputs y = x_e.

A and B are central-difference Jacobians of the nonlinear map
x_e -> x_e' (the right-hand side through the Euler-angle kinematics: the
compiled core's, ``flexfmu.native.Core.derivative``, when it is available
(flexfmu.native registers it in :mod:`flexfmu.dynamics.compiled`),
else the reference :func:`flexfmu.dynamics.eom.evaluate`; the two agree to
1e-12), verified against the nonlinear model's small-amplitude response in
the tests.  The default operating point is the
gravity-gradient equilibrium found by a Newton solve from zero libration.
Valid for circular orbits (time-invariant); deploying members are frozen at
their length at ``t``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
from scipy.linalg import expm
from scipy.optimize import root

from . import compiled
from .attitude import dcm_to_euler, dcm_to_quat, euler_rate_matrix, euler_rate_matrix_dot, euler_to_dcm, quat_to_dcm
from .eom import Inputs, evaluate, lengths_at
from .structure import SystemModel
from ..config.environment import describe_loads
from ..orbit import HeldRates


@dataclass
class LinearModel:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: list
    input_names: list
    output_names: list
    x_op: np.ndarray
    u_op: np.ndarray

    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    def frequencies_hz(self, min_hz: float = 1e-9) -> np.ndarray:
        """Distinct oscillation frequencies [Hz] (positive imaginary parts), ascending."""
        ev = self.eigenvalues()
        f = np.sort(ev.imag[ev.imag > 2 * np.pi * min_hz]) / (2 * np.pi)
        return f

    def save(self, path: Path) -> None:
        np.savez(path, A=self.A, B=self.B, C=self.C, D=self.D, x_op=self.x_op, u_op=self.u_op,
                 state_names=np.array(self.state_names), input_names=np.array(self.input_names),
                 output_names=np.array(self.output_names))


def _core_or_none(model: SystemModel, engine: str):
    """The compiled core of ``model`` for engine "auto" (when available) or "c" (required);
    None for "python" or when "auto" finds no core.  The core is the one flexfmu.native
    registers (flexfmu.dynamics.compiled: the kernel imports the dynamics, not the reverse)."""
    return compiled.core_for(model, engine)


class EulerForm:
    """The nonlinear equations in Euler-angle state x_e at fixed time t.

    ``engine`` "auto" (default: the compiled core when available, else the reference
    equations), "c" or "python" (:func:`flexfmu.dynamics.eom.evaluate`)."""

    def __init__(self, model: SystemModel, theta_dot: float, theta_ddot: float, n2: float, t: float = 0.0,
                 engine: str = "auto"):
        self.model = model
        self.core = _core_or_none(model, engine)
        self.engine = "python" if self.core is None else "c"
        self.thd, self.thdd, self.n2, self.t = theta_dot, theta_ddot, n2, t
        self.lengths = None
        if model.deploying:
            l, _, _ = lengths_at(model, t)
            z = np.zeros_like(l)
            self.lengths = (l, z, z)
        lay = model.layout
        self.n, self.nw = lay.n, lay.n_wheels

    def to_state(self, xe: np.ndarray) -> np.ndarray:
        n = self.n
        ang, p, rates, pd, Om = xe[0:3], xe[3:3 + n], xe[3 + n:6 + n], xe[6 + n:6 + 2 * n], xe[6 + 2 * n:]
        C = euler_to_dcm(*ang)
        w_BO = euler_rate_matrix(ang[1], ang[2]) @ rates
        x = np.concatenate([dcm_to_quat(C), w_BO + self.thd * C[0, :], p, pd, Om])
        return x

    def __call__(self, xe: np.ndarray, u: np.ndarray) -> np.ndarray:
        n, nw = self.n, self.nw
        ang, rates = xe[0:3], xe[3 + n:6 + n]
        x = self.to_state(xe)
        inp = Inputs(u[0:3], u[3:3 + n], u[3 + n:3 + n + nw])
        if self.core is not None:
            xdot, wdot = self.core.derivative(self.t, x, inp, self.thd, self.n2, self.lengths)
            xO = _orbit_normal(x[0:4])
        else:
            xdot, wdot, (_, _, _, _, xO) = evaluate(self.model, self.t, x, inp, self.thd, self.n2, self.lengths)
        w_BO = x[4:7] - self.thd * xO
        wdot_BO = wdot + self.thd * np.cross(w_BO, xO) - self.thdd * xO
        E = euler_rate_matrix(ang[1], ang[2])
        Ed = euler_rate_matrix_dot(ang[1], ang[2], rates[1], rates[2])
        acc = np.linalg.solve(E, wdot_BO - Ed @ rates)
        lay = self.model.layout
        return np.concatenate([rates, xe[6 + n:6 + 2 * n], acc, xdot[lay.p_dot], xdot[lay.wheels]])


def _orbit_normal(q: np.ndarray) -> np.ndarray:
    """x_O (the orbit normal) in B from the quaternion q_OB (normalized here): row 0 of C_OB,
    as :func:`flexfmu.dynamics.eom.evaluate` computes it."""
    q0, q1, q2, q3 = q / np.sqrt(q @ q)
    return np.array([1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)])


def state_names(model: SystemModel) -> list[str]:
    c = model.layout.names
    return (["pitch", "roll", "yaw"] + c + ["pitch_rate", "roll_rate", "yaw_rate"] + [f"{k}_rate" for k in c]
            + [f"{w}.speed" for w in model.layout.wheel_names])


def input_names(model: SystemModel) -> list[str]:
    return (["torque_x", "torque_y", "torque_z"] + [f"Q[{k}]" for k in model.layout.names]
            + [f"{w}.torque" for w in model.layout.wheel_names])


class EquilibriumError(ValueError):
    """No static equilibrium found: ``residual`` [rad/s^2 or m/s^2] per coordinate,
    ``offset`` the Newton correction still needed [rad or m]."""

    def __init__(self, message: str, names: list, residual: np.ndarray, offset: np.ndarray):
        super().__init__(message)
        self.names, self.residual, self.offset = names, residual, offset


#: An operating point is accepted when one more Newton step would move no
#: coordinate by more than this [rad or m]: a scale-free measure of the residual.
EQUILIBRIUM_TOL = 1e-10


def _newton_offset(resid, z: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The Newton correction dz with J dz = -r at z (central-difference J).

    Least squares, so that a neutral direction (a singular J, e.g. yaw
    without gravity gradient) gets no correction; NaN where -r is not in the
    range of J (no equilibrium along that direction)."""
    J = np.empty((r.size, z.size))
    for i in range(z.size):
        h = 1e-6 * max(1e-3, abs(z[i]))
        d = np.zeros_like(z); d[i] = h
        J[:, i] = (resid(z + d) - resid(z - d)) / (2 * h)
    dz, *_ = np.linalg.lstsq(J, -r, rcond=1e-12)
    if np.linalg.norm(J @ dz + r) > 1e-6 * np.linalg.norm(r):
        return np.full_like(z, np.nan)
    return dz


def equilibrium(form: EulerForm, guess: Optional[np.ndarray] = None) -> np.ndarray:
    """Static equilibrium (zero rates) of angles and p nearest to ``guess`` (default 0).

    Convergence is judged by the residual, not by the solver's flag: scipy's
    hybr can converge to round-off and still report "not making good
    progress".  The point is accepted when the Newton correction it still
    needs is below :data:`EQUILIBRIUM_TOL` in every coordinate (after up to
    three polishing Newton steps); otherwise :class:`EquilibriumError` names
    the residual and the coordinates.  Never a silent fallback.
    """
    n = form.n
    size = 6 + 2 * n + form.nw
    xe = np.zeros(size) if guess is None else np.array(guess, float)
    u = np.zeros(3 + n + form.nw)
    idx = np.r_[0:3 + n]
    names = ["pitch", "roll", "yaw"] + list(form.model.layout.names)

    def resid(z):
        y = xe.copy()
        y[idx] = z
        return form(y, u)[3 + n:6 + 2 * n]        # accelerations must vanish

    sol = root(resid, xe[idx], method="hybr", options={"xtol": 1e-14})
    z = sol.x if np.all(np.isfinite(sol.x)) else xe[idx].copy()
    for _ in range(4):
        r = resid(z)
        dz = _newton_offset(resid, z, r)
        if np.all(np.abs(dz) <= EQUILIBRIUM_TOL):
            out = xe.copy()
            out[idx] = z
            return out
        if not np.all(np.isfinite(dz)):
            break
        z = z + dz
    r = resid(z)
    # rank by the correction still needed where it is known, else by the residual itself
    key = np.abs(dz) if np.all(np.isfinite(dz)) else np.abs(r)
    worst = np.argsort(-key)[:3]
    detail = ", ".join(f"{names[i]}: acceleration {r[i]:.3g} rad/s^2 or m/s^2, correction {dz[i]:.3g}"
                       for i in worst)
    why = " ".join(str(sol.message).split())
    raise EquilibriumError(f"no static equilibrium found near the guess (solver: {why}); "
                           f"largest remaining residuals: {detail}", names, r, dz)


def jacobians(form: EulerForm, xe: np.ndarray, u: np.ndarray, rel_step: float = 1e-6):
    """Central-difference (A, B) at (xe, u)."""
    f0 = form(xe, u)
    A = np.empty((f0.size, xe.size))
    for i in range(xe.size):
        h = rel_step * max(1e-3, abs(xe[i]))
        d = np.zeros_like(xe); d[i] = h
        A[:, i] = (form(xe + d, u) - form(xe - d, u)) / (2 * h)
    B = np.empty((f0.size, u.size))
    for i in range(u.size):
        h = rel_step * max(1.0, abs(u[i]))
        d = np.zeros_like(u); d[i] = h
        B[:, i] = (form(xe, u + d) - form(xe, u - d)) / (2 * h)
    return A, B


def linearize(model: SystemModel, orbit, t: float = 0.0, xe: Optional[np.ndarray] = None,
              u: Optional[np.ndarray] = None, find_equilibrium: bool = True, engine: str = "auto") -> LinearModel:
    """Linear model about ``xe`` (default: the gravity-gradient equilibrium); ``engine``
    the right-hand side used (see :class:`EulerForm`)."""
    sc = model.spacecraft
    if getattr(sc, "environment", ()) or getattr(sc, "actuators", ()):     # not silently linearized without them
        raise ValueError(f"{sc.name}: [[environment]] / [[actuators]] loads (flexfmu.loads.registry) are not "
                         f"linearized ({describe_loads(sc)}): they depend on time through the orbit position and "
                         "their constant part moves the equilibrium; remove them to linearize the structure")
    _, thd, thdd, _, n2 = orbit.state_scalar(t)
    form = EulerForm(model, thd, thdd, n2, t, engine=engine)
    n, nw = form.n, form.nw
    u = np.zeros(3 + n + nw) if u is None else np.asarray(u, float)
    if xe is None:
        xe = equilibrium(form) if find_equilibrium else np.zeros(6 + 2 * n + nw)
    A, B = jacobians(form, xe, u)
    names = state_names(model)
    return LinearModel(A, B, np.eye(A.shape[0]), np.zeros((A.shape[0], B.shape[1])), names,
                       input_names(model), list(names), xe, u)


def euler_state(model: SystemModel, x: np.ndarray, theta_dot: float) -> np.ndarray:
    """The Euler-angle state x_e of the full state ``x`` (the inverse of :meth:`EulerForm.to_state`;
    ``theta_dot`` [rad/s] the orbital rate the body rates are relative to)."""
    lay = model.layout
    q = x[0:4] / np.sqrt(float(x[0:4] @ x[0:4]))
    C = quat_to_dcm(q)
    ang = np.array(dcm_to_euler(C))
    w_BO = x[4:7] - theta_dot * C[0, :]
    rates = np.linalg.solve(euler_rate_matrix(ang[1], ang[2]), w_BO)
    return np.concatenate([ang, x[lay.p], rates, x[lay.p_dot], x[lay.wheels]])


class HeldInputStepper:
    """Exact steps of x_e' = A (x_e - x_op) + B (u - u_op) with the inputs u held over each
    step (zero-order hold): x_e(t + dt) = x_op + Phi(dt) (x_e - x_op) + Gamma(dt) (u - u_op),
    Phi and Gamma from one matrix exponential per step size dt [s] (cached).  ``lin`` a
    :class:`LinearModel`, ``form`` the :class:`EulerForm` it was made with (its ``to_state``
    maps back to the full state)."""

    def __init__(self, lin: LinearModel, form: EulerForm):
        self.lin, self.form = lin, form
        self._cache: dict = {}

    @classmethod
    def about_equilibrium(cls, model: SystemModel, theta_dot: float, n2: float) -> "HeldInputStepper":
        """The linear equations about the gravity-gradient equilibrium of ``model`` at the orbital
        rate ``theta_dot`` [rad/s] and ``n2`` = mu / R^3 [1/s^2] held (a circular orbit)."""
        return cls(linearize(model, HeldRates(theta_dot, n2)), EulerForm(model, theta_dot, 0.0, n2))

    def _matrices(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        key = float(dt)
        if key not in self._cache:
            L = self.lin
            n, m = L.A.shape[0], L.B.shape[1]
            E = np.zeros((n + m, n + m))
            E[:n, :n], E[:n, n:] = L.A * dt, L.B * dt
            F = expm(E)
            self._cache[key] = (F[:n, :n], F[:n, n:])
        return self._cache[key]

    def advance(self, x: np.ndarray, dt: float, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(full state, Euler-angle state) after dt [s] from the full state ``x`` with the inputs
        ``u`` (the order of :func:`input_names`) held."""
        L = self.lin
        Phi, Gam = self._matrices(dt)
        xe = euler_state(self.form.model, x, self.form.thd)
        xe = L.x_op + Phi @ (xe - L.x_op) + Gam @ (np.asarray(u, float) - L.u_op)
        return self.form.to_state(xe), xe
