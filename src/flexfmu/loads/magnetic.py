"""Magnetic torque of a residual dipole in a dipole field.

The central body's field is a dipole of unit axis a (N) with equatorial surface strength B0
[T] at reference radius R0 [m]; at the CM position r (N, |r| = R):

    B_N = B0 (R0 / R)^3 [ 3 (a . r^) r^ - a ]                                     (M1)

(Wertz 1978, sec. 5.1 and app. H: the Earth's dipole points to geographic south, B0 =
mu0 |m_E| / (4 pi R_E^3) ~ 3.12e-5 T).  N here is the perifocal frame of flexfmu.orbit, so
``axis`` carries the orbit's inclination: (0, 0, -1) is an equatorial prograde orbit, a
vector in the orbit's x-y plane a polar one.  The residual (or magnetorquer) dipole m [A m^2]
is fixed in B, and the torque on the body is the couple

    tau_B = m x B_B,   B_B = C_BN B_N                                             (M2)

TOML: ``[[environment]] kind = "magnetic"`` with the keys of :class:`MagneticTorque`; the
dipole is also the input ``<name>.dipole_x/y/z`` (a magnetorquer command).
"""
from __future__ import annotations

import numpy as np

from ..config.environment import EARTH_DIPOLE_FIELD, MagneticTorque  # noqa: F401  (its description, re-exported)
from .envbase import Accumulator, Context, Resolved, unit

KIND = "magnetic"
#: C parameter layout (c/loads/fl_magnetic.c): B0, R0, axis[3]
PAR = ("field", "radius", "axis_x", "axis_y", "axis_z")
INPUTS = ("dipole_x", "dipole_y", "dipole_z")
INPUT_META = {f"dipole_{a}": ("A.m2", f"residual (or magnetorquer) dipole m, body {a}") for a in "xyz"}
FMU_PARAMETERS = (("field", ("par", 0), "T", "equatorial surface strength B0 of the central body's dipole field",
                   "nonneg"),)


def resolve(spec: MagneticTorque, model, probes, name: str) -> Resolved:
    a = unit(spec.axis)
    par = np.array([spec.field, spec.radius, *a])
    return Resolved(KIND, name, None, par, INPUTS, np.array(spec.dipole, float), spec)


def field_N(B0: float, R0: float, a: np.ndarray, r_N: np.ndarray) -> np.ndarray:
    """Eq. (M1): the dipole field [T] at r_N [m] (N components)."""
    R = float(np.linalg.norm(r_N))
    rh = r_N / R
    return B0 * (R0 / R) ** 3 * (3.0 * float(a @ rh) * rh - a)


def apply(res: Resolved, ctx: Context, u: np.ndarray, acc: Accumulator) -> None:
    """Add the couple m x B (eq. M2), m = ``u`` [A m^2] in B."""
    B0, R0 = res.par[0], res.par[1]
    B_B = ctx.C_BN @ field_N(B0, R0, res.par[2:5], ctx.r_N)
    acc.couple += np.cross(np.asarray(u, float), B_B)
