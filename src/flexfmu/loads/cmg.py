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
from dataclasses import dataclass

import numpy as np

from ..problems import Collector
from .envbase import Accumulator, Context, PointRequest, Probes, Resolved, check_member, finite, number, unit, vec3

KIND = "cmg"
#: C parameter layout (c/loads/fl_cmg.c): J Omega, g[3], a0[3]
PAR = ("momentum", "g_x", "g_y", "g_z", "a0_x", "a0_y", "a0_z")
INPUTS = ("gimbal_angle", "gimbal_rate", "gimbal_epoch")
INPUT_META = {"gimbal_angle": ("rad", "gimbal angle delta_e at gimbal_epoch: delta(t) = delta_e + rate (t - t_e)"),
              "gimbal_rate": ("rad/s", "gimbal rate delta' (held)"),
              "gimbal_epoch": ("s", "epoch t_e of gimbal_angle")}
FMU_PARAMETERS = (("momentum", ("par", 0), "N.m.s", "rotor angular momentum J Omega", ""),)


@dataclass(frozen=True)
class ControlMomentGyro:
    """``rotor_inertia`` J [kg m^2] spinning at ``speed`` Omega [rad/s] about ``spin_axis`` a0
    (Bc frame) at gimbal angle 0, turned about ``gimbal_axis`` g (Bc frame, perpendicular to
    a0); ``gimbal_angle`` delta0 [rad] at t = 0, ``rate`` [rad/s] over the intervals ``on``
    (pairs [t0, t1] [s]; empty: always).  ``member``: only ``Bc``."""

    rotor_inertia: float = 0.0
    speed: float = 0.0
    name: str = ""
    member: str = "Bc"
    gimbal_axis: tuple = (0.0, 0.0, 1.0)
    spin_axis: tuple = (1.0, 0.0, 0.0)
    gimbal_angle: float = 0.0
    rate: float = 0.0
    on: tuple = ()

    def __post_init__(self):
        from .thruster import Thruster

        c = Collector()
        number(c, "rotor_inertia", self.rotor_inertia, 0.0, unit_text=" kg m^2")
        number(c, "speed", self.speed, unit_text=" rad/s")
        number(c, "gimbal_angle", self.gimbal_angle, unit_text=" rad")
        number(c, "rate", self.rate, unit_text=" rad/s")
        ok = vec3(c, "gimbal_axis", self.gimbal_axis, nonzero=True) & vec3(c, "spin_axis", self.spin_axis,
                                                                           nonzero=True)
        if ok:
            cos = float(unit(self.gimbal_axis) @ unit(self.spin_axis))
            c.check(abs(cos) < 1e-9, "spin_axis", f"must be perpendicular to gimbal_axis (cosine {cos:.3g})")
        c.check(self.member == "Bc", "member", f"a CMG sits on the central body 'Bc', got {self.member!r}")
        c.check(isinstance(self.name, str), "name", f"must be a string, got {self.name!r}")
        Thruster._check_schedule(self, c)          # the same interval rules as a thruster's
        c.raise_if_any()
        object.__setattr__(self, "on", tuple((float(a), float(b)) for a, b in self.on))

    def problems_in(self, sc, c: Collector) -> None:
        check_member(sc, c, self.member)

    def requests(self, sc):
        return [PointRequest("Bc", (0.0, 0.0, 0.0)), PointRequest("Bc", tuple(unit(self.gimbal_axis))),
                PointRequest("Bc", tuple(unit(self.spin_axis)))]

    def rate_at(self, t: float) -> float:
        """The gimbal rate [rad/s] at t [s] (right-continuous)."""
        if not self.on:
            return float(self.rate)
        return float(self.rate) if any(a <= t < b for a, b in self.on) else 0.0

    def angle_at(self, t: float) -> float:
        """delta(t) [rad]: delta0 plus the rate integrated over the intervals up to t."""
        if not self.on:
            return float(self.gimbal_angle + self.rate * t)
        fired = sum(max(0.0, min(t, b) - a) for a, b in self.on if t > a)
        return float(self.gimbal_angle + self.rate * fired)

    def breaks(self) -> tuple:
        return tuple(v for w in self.on for v in w)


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
