"""Prescribed length profiles l(t) of deploying/retrieving members (pure functions).

Constant velocity: l = l0 + v (t - t0) on [t0, t0 + T], v = (l1 - l0) / T; the
velocity jumps at both ends (the impulsive transport at the jumps is applied
by the integrator driver as a momentum-conserving state update, see
:func:`flexfmu.dynamics.invariants.velocity_jump`).

Trapezoidal velocity: constant acceleration a to the cruise velocity v,
cruise, constant deceleration a; v is the smaller root of
|l1 - l0| = v (T - v / a), so the move lasts exactly T.  Velocity is
continuous; only the acceleration jumps.
"""
from __future__ import annotations

import math


def cruise_velocity(delta: float, duration: float, accel: float | None) -> float:
    """Cruise speed [m/s] (>= 0) covering |delta| [m] in ``duration`` [s]."""
    d = abs(delta)
    if accel is None:
        return d / duration
    disc = accel * accel * duration * duration - 4.0 * accel * d
    return 0.5 * (accel * duration - math.sqrt(max(disc, 0.0)))


def length_state(t: float, l0: float, l1: float, t0: float, duration: float,
                 accel: float | None = None) -> tuple[float, float, float]:
    """(l [m], l_dot [m/s], l_ddot [m/s^2]) at time t [s]."""
    if t <= t0:
        return l0, 0.0, 0.0
    t_end = t0 + duration
    if t >= t_end:
        return l1, 0.0, 0.0
    sgn = 1.0 if l1 >= l0 else -1.0
    v = cruise_velocity(l1 - l0, duration, accel)
    tau = t - t0
    if accel is None:
        return l0 + sgn * v * tau, sgn * v, 0.0
    ta = v / accel
    if tau < ta:
        return l0 + sgn * 0.5 * accel * tau * tau, sgn * accel * tau, sgn * accel
    if tau <= duration - ta:
        return l0 + sgn * (0.5 * v * ta + v * (tau - ta)), sgn * v, 0.0
    rem = duration - tau
    return l1 - sgn * 0.5 * accel * rem * rem, sgn * accel * rem, -sgn * accel


def breakpoints(t0: float, duration: float, l0: float, l1: float, accel: float | None = None) -> list[float]:
    """Times [s] where the profile's velocity or acceleration is discontinuous."""
    if accel is None:
        return [t0, t0 + duration]
    ta = cruise_velocity(l1 - l0, duration, accel) / accel
    return [t0, t0 + ta, t0 + duration - ta, t0 + duration]
