"""A control moment gyro (gimballed momentum wheel) on the central body, gimbal driven.

A rotor of spin inertia J spins at the constant relative rate Omega about a(delta), which the
gimbal turns about the fixed gimbal axis g (B):

    a(delta) = cos(delta) a0 + sin(delta) (g x a0),   da/ddelta = g x a               (G1)
    h_B = J Omega a(delta)                                                           (G2)

(a0 the spin axis at delta = 0, perpendicular to g).  The gimbal angle is prescribed:
delta(t) = delta0 + the integral of the gimbal rate, ``rate`` over the intervals ``on``
(always without ``on``), 0 elsewhere.  The body feels the reaction of the rotor's momentum
changing in the inertial frame, the couple (Wie, *Space Vehicle Dynamics and Control*, 2nd
ed., sec. 7.3; as the speed-mode wheels of the equations, whose -omega x h term it shares)

    tau = -dh/dt|_B - omega x h = -J Omega delta' (g x a) - omega x h               (G3)

the gyroscopic torque J Omega delta' (a x g) plus the body-rate coupling.  The rotor's mass
and transverse inertia are part of Bc's (taken as isotropic: the gimbal motion moves only
the momentum), the gimbal's inertia and motor dynamics are not modelled, and h is not in the
H output (the total inertial angular momentum is C_NB (H_B + h_B)).

Inputs ``<name>.gimbal_angle`` delta_e [rad], ``<name>.gimbal_rate`` [rad/s] and
``<name>.gimbal_epoch`` t_e [s]: delta(t) = delta_e + rate (t - t_e) (the simulation sets
them from the schedule at the start of every chunk; the chunks end at its switching times).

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
INPUTS = ("gimbal_angle", "gimbal_rate", "gimbal_epoch")
INPUT_META = {"gimbal_angle": ("rad", "gimbal angle delta_e at gimbal_epoch: delta(t) = delta_e + rate (t - t_e)"),
              "gimbal_rate": ("rad/s", "gimbal rate delta' (held)"),
              "gimbal_epoch": ("s", "epoch t_e of gimbal_angle")}
FMU_PARAMETERS = (("momentum", ("par", 0), "N.m.s", "rotor angular momentum J Omega", ""),)


def schedule(spec: ControlMomentGyro, t: float) -> np.ndarray:
    """The inputs at t [s]: (delta(t), rate(t), t)."""
    return np.array([spec.angle_at(t), spec.rate_at(t), float(t)])


def resolve(spec: ControlMomentGyro, model, probes: Probes, name: str) -> Resolved:
    g = unit(probes.vector("Bc", unit(spec.gimbal_axis)))
    a0 = unit(probes.vector("Bc", unit(spec.spin_axis)))
    par = np.array([spec.rotor_inertia * spec.speed, *g, *a0])
    return Resolved(KIND, name, None, par, INPUTS, schedule(spec, 0.0), spec)


def momentum_B(par: np.ndarray, delta: float) -> np.ndarray:
    """h_B [N m s] at gimbal angle delta (eqs. G1, G2)."""
    g, a0 = par[1:4], par[4:7]
    return par[0] * (math.cos(delta) * a0 + math.sin(delta) * np.cross(g, a0))


def apply(res: Resolved, ctx: Context, u: np.ndarray, acc: Accumulator) -> None:
    """Add the couple of eq. (G3)."""
    delta = float(u[0]) + float(u[1]) * (ctx.t - float(u[2]))
    if not finite(delta):
        return
    h = momentum_B(res.par, delta)
    hdot = float(u[1]) * np.cross(res.par[1:4], h)
    acc.couple += -hdot - np.cross(ctx.w, h)
