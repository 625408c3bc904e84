"""Aerodynamic drag on a member's surface in an exponential atmosphere (free-molecular flat plate).

The density at the CM radius R (the structure is small against the scale height):

    rho = rho0 exp(-(R - R0 - h0) / H)                                              (D1)

rho0 [kg/m^3] at the reference altitude h0 [m] above R0 (the body radius), H [m] the scale
height (Vallado, *Fundamentals of Astrodynamics*, 4th ed., sec. 8.6.2).  Each facet of area
A, unit normal n, moves through the atmosphere (at rest in N: its rotation is neglected) at

    v_j = C_BN v_N + omega x (rho_j - r_c) + Phi_j p' - S p' / M                   (D2)

(B components; S p' / M the velocity of the CM relative to O_c, deployment flow not
included) and feels the drag of its projected area

    F_j = -1/2 rho C_D A |n . v_j^| |v_j| v_j                                      (D3)

(Wertz 1978, sec. 17.2; C_D ~ 2.2 for a flat plate in free-molecular flow).

TOML: ``[[environment]] kind = "drag"`` with the keys of :class:`Drag`; rho0 is also the input
``<name>.density``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..problems import Collector
from ..orbit import R_EARTH
from .envbase import (Accumulator, Context, Probes, Resolved, surface_facets, surface_requests, number,
                      surface_problems, vec3)

KIND = "drag"
#: C parameter layout (c/loads/fl_drag.c): C_D, h0, H, R0
PAR = ("drag_coefficient", "reference_altitude", "scale_height", "body_radius")
INPUTS = ("density",)
INPUT_META = {"density": ("kg/m3", "atmosphere density rho0 at the reference altitude (exponential atmosphere, "
                                   "eq. D1)")}
FMU_PARAMETERS = (("drag_coefficient", ("par", 0), "1", "drag coefficient C_D of the surface", "nonneg"),)


@dataclass(frozen=True)
class Drag:
    """Drag on ``member``'s surface (``area``, ``normal``, ``facets``, ``position`` as for srp),
    ``density`` rho0 [kg/m^3] at ``reference_altitude`` h0 [m], ``scale_height`` H [m],
    ``drag_coefficient`` C_D, ``body_radius`` R0 [m].  ``name``: its inputs' prefix."""

    member: str = ""
    name: str = ""
    area: Optional[float] = None
    normal: tuple = (0.0, 0.0, 1.0)
    position: tuple = (0.0, 0.0, 0.0)
    facets: int = 8
    density: float = 0.0
    reference_altitude: float = 0.0
    scale_height: float = 1.0
    drag_coefficient: float = 2.2
    body_radius: float = R_EARTH

    def __post_init__(self):
        c = Collector()
        vec3(c, "normal", self.normal, nonzero=True)
        number(c, "density", self.density, 0.0, unit_text=" kg/m^3")
        number(c, "reference_altitude", self.reference_altitude, unit_text=" m")
        number(c, "scale_height", self.scale_height, 0.0, strict=True, unit_text=" m")
        number(c, "drag_coefficient", self.drag_coefficient, 0.0)
        number(c, "body_radius", self.body_radius, 0.0, unit_text=" m")
        c.check(isinstance(self.name, str), "name", f"must be a string, got {self.name!r}")
        c.raise_if_any()

    def problems_in(self, sc, c: Collector) -> None:
        surface_problems(sc, c, self.member, self.area, self.facets, self.position)

    def requests(self, sc):
        return surface_requests(sc, self)


def resolve(spec: Drag, model, probes: Probes, name: str) -> Resolved:
    facets = surface_facets(model, probes, spec)
    par = np.array([spec.drag_coefficient, spec.reference_altitude, spec.scale_height, spec.body_radius])
    return Resolved(KIND, name, facets, par, INPUTS, np.array([spec.density]), spec)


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
    pos = f.positions(ctx.p)
    v0 = ctx.C_BN @ ctx.v_N - ctx.S_p @ ctx.pd / ctx.M
    for j in range(f.count):
        v = v0 + np.cross(ctx.w, pos[j] - ctx.r_c) + f.Phi[j] @ ctx.pd
        speed = float(np.linalg.norm(v))
        if speed == 0.0:
            continue
        proj = abs(float(f.normal[j] @ v)) / speed
        acc.force(pos[j], f.Phi[j], -0.5 * rho * Cd * f.area[j] * proj * speed * v)
