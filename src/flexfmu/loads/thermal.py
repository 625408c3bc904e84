"""Thermal bending of a boom heated by the Sun: quasi-static thermal curvature.

A thin-walled tube (radius r, wall h) lit by the solar flux S at incidence beta from its
normal absorbs alpha_s S cos(beta) max(cos phi, 0) around its circumference; the first
harmonic of that, alpha_s S cos(beta) / 2 cos(phi), drives the temperature perturbation
T_m cos(phi) across the section.  Its heat balance, linearized about the mean temperature T
(conduction around the wall k, radiation eps sigma T^4),

    rho c h dT_m/dt = -(k h / r^2 + 4 eps sigma T^3) T_m + alpha_s S cos(beta) / 2     (H1)

(Thornton & Kim, "Mechanism of thermally induced vibrations of a flexible boom",
J. Spacecraft Rockets 30(4), 1993; the quasi-static, uncoupled form of Boley, "Approximate
analyses of thermally induced vibrations of beams and plates", J. Appl. Mech. 39, 1972)
settles at T_m* = alpha_s S cos(beta) / (2 (k h / r^2 + 4 eps sigma T^3)) with the time
constant tau = rho c h / (k h / r^2 + 4 eps sigma T^3).  The thermal moment
M_T = E alpha_T int T y dA = E I alpha_T T_m / r gives the thermal curvature

    kappa = kappa0 cos(beta),  kappa0 = alpha_T T_m*(beta = 0) / r                    (H2)

directed away from the Sun (the lit side expands): kappa_vec = -kappa0 nu s_perp, with
s_perp = s - (s . e1) e1 the Sun direction across the axis e1 (|s_perp| = cos(beta)) and nu
the cylindrical shadow function.  Quasi-static (the default): T_m follows the Sun at once
(tau small against the attitude motion).

With ``lag`` = tau [s] > 0 the first-order lag of (H1) is kept: (H1) is linear in T_m with a
constant loss, so the curvature it drives obeys the same first-order law, component by
component in B (the gradient is fixed in the tube, so in B):

    d kappa_vec / dt = (kappa_qs(t) - kappa_vec) / tau,                               (H4)

kappa_qs the quasi-static curvature of (H2) (attitude, Sun direction and eclipse at t), with
kappa_vec(0) = kappa_qs(0) unless ``initial_curvature`` is given.  kappa_vec is the load's
three auxiliary states '<name>.kappa_x/y/z' [1/m] (flexfmu.dynamics.layout, x[aux]), and (H3)
uses it in place of kappa_qs.  The user computes tau = rho c h / (k h / r^2 + 4 eps sigma T^3)
from the tube's density and specific heat (Thornton & Kim's thermal time constant).

The strain energy 1/2 int EI (w'' - kappa)^2 ds gives, on each own bending coordinate p_k of
the member (shape d_k f_k(s / L), tip-normalized),

    Q_k = (kappa_vec . d_k) (1 / L) int_0^1 EI(xi) f_k''(xi) dxi                      (H3)

(= EI kappa f_k'(1) / L for a uniform member): a self-equilibrated load, no net force or
torque.  With a uniform kappa the static tip deflection converges to kappa L^2 / 2.  On a
deploying member L is the current length l(t) (the deployed part bends; the stowed material does
not): g_k is kept as int EI f_k'' dxi and divided by l at each evaluation, so with K = K_hat / l^3
a held member's static tip is kappa l^2 / 2.

TOML: ``[[environment]] kind = "thermal"`` with the keys of :class:`ThermalBending`; the Sun
direction is the input ``<name>.sun_x/y/z``.
"""
from __future__ import annotations

import numpy as np

# the description and its constants, re-exported
from ..config.environment import SOLAR_FLUX_1AU, STEFAN_BOLTZMANN, ThermalBending  # noqa: F401
from ..dynamics.layout import AuxState
from ..dynamics import shapes
from .envbase import (Accumulator, Context, Probes, Resolved, deploying_index, deploying_shapes, eclipsed, finite,
                      unit)

KIND = "thermal"
#: C parameter layout (c/loads/fl_thermal.c): kappa0, eclipse, shadow radius, e1[3], count,
#: then per coordinate (index, d[3], g), then the lag tau [s] (0: quasi-static).  On a deploying
#: member (the row's dep >= 0) g is int_0^1 EI f'' dxi [N m^2] and (H3) divides it by the current l(t).
PAR = ("curvature", "eclipse", "shadow_radius", "e1_x", "e1_y", "e1_z", "count")
INPUTS = ("sun_x", "sun_y", "sun_z")
INPUT_META = {f"sun_{a}": ("1", f"direction to the Sun in the inertial frame N, {a} (any length; the zero vector: "
                               "no heating)") for a in "xyz"}
FMU_PARAMETERS = (("curvature", ("par", 0), "1/m", "thermal curvature kappa0 at normal incidence (eq. H2)", ""),)


def _coordinates(model, spec: ThermalBending, probes: Probes, dep: int):
    """Per own bending coordinate of the member: (index k, d_k (3,) in B, g_k [N m^2 / m] of eq. H3);
    on a deploying member (``dep`` >= 0) g_k L = int_0^1 EI f_k'' dxi [N m^2] instead (divided by the
    current length at each evaluation) and d_k from its deploying shapes at the tip."""
    m = model.spacecraft.member(spec.member)
    L = m.length
    if dep >= 0:
        Phi_tip = deploying_shapes(model, spec.member, np.array([1.0]))[0][0]
        Phi_root = np.zeros_like(Phi_tip)
        L = 1.0                             # the current length divides at each evaluation (apply)
    else:
        _, Phi_tip = probes.point(spec.member, (L, 0.0, 0.0))
        _, Phi_root = probes.point(spec.member, (0.0, 0.0, 0.0))
    xg, wg = shapes.gauss01(48)
    rows = []
    for k, cd in enumerate(model.layout.coordinates):
        if cd.member != spec.member or cd.kind not in ("bending_y", "bending_z"):
            continue
        EI = m.EI_y if cd.kind == "bending_y" else m.EI_z
        g = float(np.sum(EI(xg) * shapes.bending(cd.order, xg)[2] * wg)) / L
        rows.append((k, unit(Phi_tip[:, k] - Phi_root[:, k]), g))
    return rows


def resolve(spec: ThermalBending, model, probes: Probes, name: str) -> Resolved:
    L = model.spacecraft.member(spec.member).length
    dep = deploying_index(model, spec.member)
    e1 = unit(model.deploying[dep].e1) if dep >= 0 else unit(probes.vector(spec.member, (L, 0.0, 0.0)))
    rows = _coordinates(model, spec, probes, dep)
    par = [spec.kappa0, 1.0 if spec.eclipse else 0.0, spec.shadow_radius, *e1, float(len(rows))]
    for k, d, g in rows:
        par += [float(k), *d, g]
    par.append(spec.tau if spec.lagged else 0.0)
    return Resolved(KIND, name, None, np.array(par), INPUTS, np.array(unit(spec.sun)), spec, dep=dep)


def aux_states(spec: ThermalBending, name: str) -> tuple:
    """The load's auxiliary states as AuxState declarations: the lagged curvature '<name>.kappa_x/y/z' [1/m] (eq. H4), from
    the description's ``aux_rows`` (flexfmu.config.environment); none without them."""
    return tuple(AuxState(*row) for row in spec.aux_rows(name))


def aux_initial(res: Resolved, ctx: Context, u: np.ndarray) -> np.ndarray:
    """kappa_vec(0) [1/m] in B: ``initial_curvature``, else the quasi-static curvature at the start."""
    if res.spec.initial_curvature is not None:
        return np.array(res.spec.initial_curvature, float)
    return curvature_B(res, ctx, u)


def aux_derivative(res: Resolved, ctx: Context, u: np.ndarray) -> np.ndarray:
    """d kappa_vec / dt [1/(m s)] of eq. (H4)."""
    return (curvature_B(res, ctx, u) - ctx.x[res.aux]) / res.spec.tau


def curvature_B(res: Resolved, ctx: Context, u: np.ndarray) -> np.ndarray:
    """kappa_vec [1/m] in B (eq. H2) for the Sun direction ``u`` (N)."""
    kappa0, ecl, radius = res.par[0:3]
    e1 = res.par[3:6]
    norm = float(np.linalg.norm(u))
    if not (finite(norm) and norm > 0.0):
        return np.zeros(3)
    s_N = np.asarray(u, float) / norm
    if ecl and eclipsed(ctx.r_N, s_N, radius):
        return np.zeros(3)
    s_B = ctx.C_BN @ s_N
    return -kappa0 * (s_B - float(s_B @ e1) * e1)


def apply(res: Resolved, ctx: Context, u: np.ndarray, acc: Accumulator) -> None:
    """Add the generalized forces of eq. (H3), with the lagged curvature (its states) if ``lag``."""
    kappa = ctx.x[res.aux] if res.spec.lagged else curvature_B(res, ctx, u)
    count = int(res.par[6])
    # (H3) over the current length of a deploying member: g_k L / l(t)
    il = 1.0 / ctx.lengths[0][res.dep] if res.dep >= 0 else 1.0
    for i in range(count):
        row = res.par[7 + 5 * i: 12 + 5 * i]
        g = row[4] * il if res.dep >= 0 else row[4]
        acc.Q[int(row[0])] += float(kappa @ row[1:4]) * g
