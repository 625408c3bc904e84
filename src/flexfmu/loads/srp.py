"""Solar radiation pressure on a member's surface (flat plate, both sides).

Per facet of area A and unit normal n (B), with s the unit vector towards the Sun in B and
cos(theta) = |n . s| (the lit side's normal n' = sign(n . s) n):

    F = -nu P A cos(theta) [ (1 - rho_s) s + 2 (rho_s cos(theta) + rho_d / 3) n' ]      (S1)

(Montenbruck & Gill, *Satellite Orbits*, 2000, eq. 3.73 with a Lambertian diffuse part;
Wertz, *Spacecraft Attitude Determination and Control*, 1978, sec. 17.2).  P [N/m^2] the
radiation pressure (4.56e-6 at 1 AU), rho_s, rho_d the specular and diffuse reflectivities
(absorbed 1 - rho_s - rho_d), nu the shadow function: 0 inside the cylindrical shadow of the
central body (radius ``shadow_radius``, the CM behind it: r . s < 0 and
|r - (r . s) s| < radius), else 1.  The Sun direction is fixed in the inertial frame N
(``sun``, the input ``<name>.sun_x/y/z``); no self-shadowing between members.  On a deploying
member the facets cover the deployed part [0, l(t)] (areas a_j l, flexfmu.loads.envbase).

TOML: ``[[environment]] kind = "srp"`` with the keys of :class:`SolarPressure`.
"""
from __future__ import annotations

import numpy as np

from ..config.environment import SOLAR_PRESSURE_1AU, SolarPressure  # noqa: F401  (its description, re-exported)
from .envbase import Accumulator, Context, Probes, Resolved, eclipsed, finite, surface_facets, unit

KIND = "srp"
#: C parameter layout (c/loads/fl_srp.c): pressure, rho_s, rho_d, eclipse flag, shadow radius
PAR = ("pressure", "specular", "diffuse", "eclipse", "shadow_radius")
INPUTS = ("sun_x", "sun_y", "sun_z")
#: FMU variables (flexfmu.loads.registry.Environment.fmu_inputs / fmu_parameters): each input's
#: (unit, description), and the parameters (name, slot, unit, description, check)
INPUT_META = {f"sun_{a}": ("1", f"direction to the Sun in the inertial frame N, {a} (any length; the zero vector: "
                               "no pressure)") for a in "xyz"}
FMU_PARAMETERS = (
    ("specular", ("par", 1), "1", "specular reflectivity rho_s (specular + diffuse <= 1)", "unit"),
    ("diffuse", ("par", 2), "1", "diffuse reflectivity rho_d (specular + diffuse <= 1)", "unit"),
    ("pressure", ("par", 0), "N/m2", "solar radiation pressure P at the spacecraft (4.56e-6 at 1 AU)", "nonneg"),
)


def resolve(spec: SolarPressure, model, probes: Probes, name: str) -> Resolved:
    facets = surface_facets(model, probes, spec)
    par = np.array([spec.pressure, spec.specular, spec.diffuse, 1.0 if spec.eclipse else 0.0, spec.shadow_radius])
    return Resolved(KIND, name, facets, par, INPUTS, np.array(unit(spec.sun)), spec, dep=facets.dep)


def facet_force(P: float, rho_s: float, rho_d: float, area: float, n: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Eq. (S1) without the shadow: the force [N] on a flat facet lit from s (unit, B)."""
    c = float(n @ s)
    if c < 0.0:
        n, c = -n, -c
    return -P * area * c * ((1.0 - rho_s) * s + 2.0 * (rho_s * c + rho_d / 3.0) * n)


def apply(res: Resolved, ctx: Context, u: np.ndarray, acc: Accumulator) -> None:
    """Add the SRP forces at state ``ctx`` with inputs ``u`` (the Sun direction in N, any length)."""
    P, rho_s, rho_d, ecl, radius = res.par
    norm = float(np.linalg.norm(u))
    if not (finite(norm) and norm > 0.0):
        return                                  # no Sun direction: no pressure (documented)
    s_N = np.asarray(u, float) / norm
    if ecl and eclipsed(ctx.r_N, s_N, radius):
        return
    s_B = ctx.C_BN @ s_N
    f = res.facets
    rho = f.positions(ctx.p, ctx)
    area = f.areas(ctx)                         # a deploying member's grow with l(t)
    for j in range(f.count):
        acc.force(rho[j], f.Phi[j], facet_force(P, rho_s, rho_d, area[j], f.normal[j], s_B))
