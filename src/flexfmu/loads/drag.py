"""Aerodynamic drag on a member's surface in an exponential atmosphere (free-molecular flat plate).

The density at the CM radius R (the structure is small against the scale height):

    rho = rho0 exp(-(R - R0 - h0) / H)                                              (D1)

rho0 [kg/m^3] at the reference altitude h0 [m] above R0 (the body radius), H [m] the scale
height (Vallado, *Fundamentals of Astrodynamics*, 4th ed., sec. 8.6.2).  Each facet of area
A, unit normal n, moves through the atmosphere (at rest in N: its rotation is neglected) at

    v_j = C_BN v_N + omega x (rho_j - r_c) + v_j,B - r_c'                          (D2)

(B components): v_j,B the velocity relative to B of the material at the facet, Phi_j p' on a
fixed member and l' e1 + Phi_j p' + xi' Phi'_j p on a deploying one (the deployment flow, eq.
10 to first order: the atmosphere meets the material, which moves out at l'), and r_c' the
velocity of the CM relative to O_c, S p' / M plus the deployment flow of every deploying member
(flexfmu.loads.envbase.cm_flow), and feels the drag of its projected area

    F_j = -1/2 rho C_D A |n . v_j^| |v_j| v_j                                      (D3)

(Wertz 1978, sec. 17.2; C_D ~ 2.2 for a flat plate in free-molecular flow).

TOML: ``[[environment]] kind = "drag"`` with the keys of :class:`Drag`; rho0 is also the input
``<name>.density``.
"""
from __future__ import annotations

import math

import numpy as np

from ..config.environment import Drag  # noqa: F401  (its description, re-exported)
from .envbase import Accumulator, Context, Probes, Resolved, surface_facets

KIND = "drag"
#: C parameter layout (c/loads/fl_drag.c): C_D, h0, H, R0
PAR = ("drag_coefficient", "reference_altitude", "scale_height", "body_radius")
INPUTS = ("density",)
INPUT_META = {"density": ("kg/m3", "atmosphere density rho0 at the reference altitude (exponential atmosphere, "
                                   "eq. D1)")}
FMU_PARAMETERS = (("drag_coefficient", ("par", 0), "1", "drag coefficient C_D of the surface", "nonneg"),)


def resolve(spec: Drag, model, probes: Probes, name: str) -> Resolved:
    facets = surface_facets(model, probes, spec)
    par = np.array([spec.drag_coefficient, spec.reference_altitude, spec.scale_height, spec.body_radius])
    return Resolved(KIND, name, facets, par, INPUTS, np.array([spec.density]), spec, dep=facets.dep)


def density(rho0: float, h0: float, H: float, R0: float, R: float) -> float:
    """Eq. (D1) [kg/m^3]."""
    return rho0 * math.exp(-(R - R0 - h0) / H)


def apply(res: Resolved, ctx: Context, u: np.ndarray, acc: Accumulator) -> None:
    """Add the drag forces (eqs. D1-D3), rho0 = ``u[0]`` [kg/m^3]."""
    Cd, h0, H, R0 = res.par
    rho = density(float(u[0]), h0, H, R0, ctx.R)
    if rho == 0.0:
        return
    f = res.facets
    pos = f.positions(ctx.p, ctx)
    area = f.areas(ctx)
    vrel = f.velocities(ctx)
    v0 = ctx.C_BN @ ctx.v_N - ctx.cm_velocity()
    for j in range(f.count):
        v = v0 + np.cross(ctx.w, pos[j] - ctx.r_c) + vrel[j]
        speed = float(np.linalg.norm(v))
        if speed == 0.0:
            continue
        proj = abs(float(f.normal[j] @ v)) / speed
        acc.force(pos[j], f.Phi[j], -0.5 * rho * Cd * area[j] * proj * speed * v)
