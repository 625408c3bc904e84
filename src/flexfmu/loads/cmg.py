"""A control moment gyro (gimballed momentum wheel) on the central body: its gimbal angle
prescribed, or a state driven by a gimbal-rate command.

A rotor of spin inertia J spins at the constant relative rate Omega about a(delta), which the
gimbal turns about the fixed gimbal axis g (B):

    a(delta) = cos(delta) a0 + sin(delta) (g x a0),   da/ddelta = g x a               (G1)
    h_B = J Omega a(delta)                                                           (G2)

(a0 the spin axis at delta = 0, perpendicular to g).  By default (``gimbal = "prescribed"``)
the gimbal angle is prescribed: delta(t) = delta0 + the integral of the gimbal rate, ``rate``
over the intervals ``on`` (always without ``on``), 0 elsewhere.  With ``gimbal = "state"`` it is
an auxiliary state of the model driven by the gimbal-rate command u (what a CMG steering law
outputs):

    d delta/dt = u,   delta(0) = delta0                                              (G4)

one state '<name>.gimbal_angle' [rad] (flexfmu.dynamics.layout, x[aux]; an output of the same
name) and one input '<name>.gimbal_rate' [rad/s], which ``rate``/``on`` drive in flexfmu
simulate (the same rate history as the prescribed mode) and a steering law drives in an FMU.
The body feels the reaction of the rotor's momentum changing in the inertial frame, the couple
(Wie, *Space Vehicle Dynamics and Control*, 2nd ed., sec. 7.3; as the speed-mode wheels of the
equations, whose -omega x h term it shares)

    tau = -dh/dt|_B - omega x h = -J Omega delta' (g x a) - omega x h               (G3)

the gyroscopic torque J Omega delta' (a x g) plus the body-rate coupling.  The rotor's mass
and transverse inertia are part of Bc's (taken as isotropic: the gimbal motion moves only
the momentum), the gimbal's inertia and motor dynamics are not modelled, and h is not in the
H output (the total inertial angular momentum is C_NB (H_B + h_B)).

Inputs, prescribed: ``<name>.gimbal_angle`` delta_e [rad], ``<name>.gimbal_rate`` [rad/s] and
``<name>.gimbal_epoch`` t_e [s]: delta(t) = delta_e + rate (t - t_e) (the simulation sets
them from the schedule at the start of every chunk; the chunks end at its switching times).
State: ``<name>.gimbal_rate`` u [rad/s] only (an FMU exposes no input it would ignore); the
couple (G3) takes delta from the state and delta' = u.  In the compiled twin (fl_cmg.c) a row
with one state is this mode; its input count is FL_KINDS' n_inputs_aux (fl_loads.c).

TOML: ``[[actuators]] kind = "cmg"`` with the keys of :class:`ControlMomentGyro`.
"""
from __future__ import annotations

import math

import numpy as np

from ..config.environment import ControlMomentGyro  # noqa: F401  (its description, re-exported)
from .envbase import Accumulator, Context, Probes, Resolved, finite, unit

KIND = "cmg"
#: C parameter layout (c/loads/fl_cmg.c): J Omega, g[3], a0[3]
PAR = ("momentum", "g_x", "g_y", "g_z", "a0_x", "a0_y", "a0_z")
#: the inputs of a prescribed gimbal, and of a gimbal angle state (eq. G4: its rate only)
INPUTS = ("gimbal_angle", "gimbal_rate", "gimbal_epoch")
STATE_INPUTS = ("gimbal_rate",)
INPUT_META = {"gimbal_angle": ("rad", "gimbal angle delta_e at gimbal_epoch: delta(t) = delta_e + rate (t - t_e)"),
              "gimbal_rate": ("rad/s", "gimbal rate delta' (held; with the gimbal angle a state, its rate "
                                       "command: eq. G4)"),
              "gimbal_epoch": ("s", "epoch t_e of gimbal_angle")}
FMU_PARAMETERS = (("momentum", ("par", 0), "N.m.s", "rotor angular momentum J Omega", ""),)


def inputs_of(spec: ControlMomentGyro) -> tuple:
    """The input names of ``spec``'s load: :data:`STATE_INPUTS` with a gimbal state, else :data:`INPUTS`."""
    return STATE_INPUTS if spec.gimbal_state else INPUTS


def schedule(spec: ControlMomentGyro, t: float) -> np.ndarray:
    """The inputs at t [s]: (delta(t), rate(t), t), or (rate(t),) with a gimbal state."""
    if spec.gimbal_state:
        return np.array([spec.rate_at(t)])
    return np.array([spec.angle_at(t), spec.rate_at(t), float(t)])


def resolve(spec: ControlMomentGyro, model, probes: Probes, name: str) -> Resolved:
    g = unit(probes.vector("Bc", unit(spec.gimbal_axis)))
    a0 = unit(probes.vector("Bc", unit(spec.spin_axis)))
    par = np.array([spec.rotor_inertia * spec.speed, *g, *a0])
    return Resolved(KIND, name, None, par, inputs_of(spec), schedule(spec, 0.0), spec)


def momentum_B(par: np.ndarray, delta: float) -> np.ndarray:
    """h_B [N m s] at gimbal angle delta (eqs. G1, G2)."""
    g, a0 = par[1:4], par[4:7]
    return par[0] * (math.cos(delta) * a0 + math.sin(delta) * np.cross(g, a0))


def gimbal(res: Resolved, ctx: Context, u: np.ndarray) -> tuple:
    """(delta [rad], delta' [rad/s]) at ctx.t: from the state x[aux] and the rate input (eq. G4), or
    prescribed, delta_e + rate (t - t_e)."""
    if res.aux is not None:
        return float(ctx.x[res.aux][0]), float(u[0])
    return float(u[0]) + float(u[1]) * (ctx.t - float(u[2])), float(u[1])


def aux_initial(res: Resolved, ctx: Context, u: np.ndarray) -> np.ndarray:
    """delta(0) = ``gimbal_angle`` [rad] (eq. G4)."""
    return np.array([float(res.spec.gimbal_angle)])


def aux_derivative(res: Resolved, ctx: Context, u: np.ndarray) -> np.ndarray:
    """d delta/dt = the rate input [rad/s] (eq. G4)."""
    return np.array([float(u[0])])


def apply(res: Resolved, ctx: Context, u: np.ndarray, acc: Accumulator) -> None:
    """Add the couple of eq. (G3)."""
    delta, rate = gimbal(res, ctx, u)
    if not finite(delta):
        return
    h = momentum_B(res.par, delta)
    hdot = rate * np.cross(res.par[1:4], h)
    acc.couple += -hdot - np.cross(ctx.w, h)
