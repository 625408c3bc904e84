"""What every environment and actuator load shares: facets, the evaluation context and the
generalized-force assembly (the checks of a description live with the descriptions in
:mod:`flexfmu.config.environment` and are re-exported here).

A load acts on the structure through

- forces F_j [N] at *facets* j: points of a member (undeformed position rho0_j [m] in B and
  first-order shape Phi_j (3 x n), so rho_j = rho0_j + Phi_j p) with an area A_j [m^2] and a
  unit normal n_j in B (normals follow B, not the local slope of the deformation);
- a couple tau [N m] on the whole body (B components);
- generalized forces Q_k [N or N m] directly on coordinates (thermal moments).

Kane's generalized active forces of the facet forces, with the body's centre of mass r_c and
S_k = sum_i m_i Psi_ik (the CM moves with p, partial velocity S_k / M):

    tau_cm = sum_j (rho_j - r_c) x F_j + tau,                                   (L1)
    Q_k    = sum_j Phi_jk . F_j - S_k . (sum_j F_j) / M + Q_direct,k          (L2)

(docs/model.md, "Environment and actuator loads").  The centre of mass keeps its Keplerian
orbit: the net force is not fed back into the orbit.

Facets on a deploying member (docs/model.md, "Loads on a deploying member") sit at fixed
fractions xi_j of its current length l(t): rho_j = r + xi_j l e1 + Phi(xi_j) p, area a_j l
(a_j [m^2/m] per metre of deployed length), moving relative to B at the material velocity
l' e1 + Phi_j p' + xi_j' Phi'(xi_j) p with xi' = l' (1 - xi) / l (eq. 10 to first order).

Context of one evaluation: time t [s], the state x, and the orbit: the true anomaly theta and
radius R give the CM position and velocity in N (the perifocal inertial frame of
flexfmu.orbit: x to periapsis, z along the orbit normal)

    r_N = R (cos theta, sin theta, 0),   v_N = (mu / h) (-sin theta, e + cos theta, 0),

and C_NO = [x_O y_O z_O] = [(0, 0, 1), (cos theta, sin theta, 0), (-sin theta, cos theta, 0)]
(columns), so that a vector s_N has s_B = C_OB^T C_NO^T s_N.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..config.model import Point
from ..dynamics import eom, shapes
from ..dynamics.attitude import quat_to_dcm
# the member frame and a shape's direction, as the build computes them (structure's own helpers)
from ..dynamics.structure import _direction, _member_rotation, build
# the checks of a description live with the descriptions (config.environment); re-exported
# here for the kinds' physics modules
from ..config.environment import (PointRequest, check_member, finite, from_table, member_surface, number,  # noqa: F401
                                  surface_problems, surface_requests, unit, vec3)

#: stride of one facet in the packed doubles: rho0[3], normal[3], area, Phi[3 n]
FACET_HEAD = 7
#: a deploying facet's extra doubles after Phi: xi, e1[3]; then dPhi/dxi[3 n] (c/loads/fl_loads.h)
DEP_FACET_EXTRA = 4
#: doubles of one row of the deployment-flow table before its Phibar[3 n]: mu, r - s[3], e1[3]
FLOW_HEAD = 7


# --------------------------------------------------------------------------- facets
@dataclass(frozen=True)
class Facets:
    """Facets of a load (see the module docstring): rho0 (N, 3) [m], Phi (N, 3, n), area (N,)
    [m^2], normal (N, 3) unit, all in B.  On a deploying member (``dep`` >= 0, its index in
    ``model.deploying``): rho0 the root r, ``area`` per metre of deployed length [m^2/m], Phi at
    the fractions ``xi`` (N,) of the current length along ``e1`` (3,), and ``dPhi`` = dPhi/dxi."""

    rho0: np.ndarray
    Phi: np.ndarray
    area: np.ndarray
    normal: np.ndarray
    dep: int = -1
    xi: Optional[np.ndarray] = None
    e1: Optional[np.ndarray] = None
    dPhi: Optional[np.ndarray] = None

    @property
    def count(self) -> int:
        return int(self.area.shape[0])

    @property
    def deploying(self) -> bool:
        return self.dep >= 0

    def positions(self, p: np.ndarray, ctx: Optional["Context"] = None) -> np.ndarray:
        """rho_j = rho0_j + Phi_j p [m] in B (first-order field), + xi_j l e1 on a deploying member
        (its current length from ``ctx``)."""
        rho = self.rho0 + self.Phi @ p
        if self.deploying:
            rho = rho + np.outer(self.xi * ctx.lengths[0][self.dep], self.e1)
        return rho

    def areas(self, ctx: Optional["Context"] = None) -> np.ndarray:
        """A_j [m^2]: fixed, or a_j l(t) on a deploying member."""
        return self.area * ctx.lengths[0][self.dep] if self.deploying else self.area

    def velocities(self, ctx: "Context") -> np.ndarray:
        """(N, 3) [m/s] velocity relative to B of the material at the facets: Phi_j p', + the
        deployment flow l' e1 + xi' dPhi_j p (xi' = l' (1 - xi) / l) on a deploying member."""
        v = self.Phi @ ctx.pd
        if self.deploying:
            l, ld = ctx.lengths[0][self.dep], ctx.lengths[1][self.dep]
            xid = ld * (1.0 - self.xi) / l
            v = v + ld * self.e1 + xid[:, None] * (self.dPhi @ ctx.p)
        return v

    def packed(self) -> np.ndarray:
        """The doubles of the C facet table: per facet rho0[3], normal[3], area, Phi[3][n], and on a
        deploying member then xi, e1[3], dPhi[3][n] (c/loads/fl_loads.h)."""
        N, n = self.count, self.Phi.shape[2]
        extra = DEP_FACET_EXTRA + 3 * n if self.deploying else 0
        out = np.empty((N, FACET_HEAD + 3 * n + extra))
        out[:, 0:3] = self.rho0
        out[:, 3:6] = self.normal
        out[:, 6] = self.area
        out[:, 7:7 + 3 * n] = self.Phi.reshape(N, 3 * n)
        if self.deploying:
            k = 7 + 3 * n
            out[:, k] = self.xi
            out[:, k + 1:k + 4] = self.e1
            out[:, k + 4:] = self.dPhi.reshape(N, 3 * n)
        return out.reshape(-1)


def deploying_index(model, member: str) -> int:
    """Index of ``member`` in ``model.deploying`` (-1: it does not deploy)."""
    names = [d.name for d in model.deploying]
    return names.index(member) if member in names else -1


def member_frame(model, member: str) -> np.ndarray:
    """C (3, 3): ``member``'s frame -> B of a member on the rigid central body (a deploying
    member's: its parent is B_c, so C = C_BS C_PM, as the build's)."""
    return model.C_BS @ _member_rotation(model.spacecraft.member(member))


def deploying_shapes(model, member: str, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, dPhi/dxi) (N, 3, n) of the deploying ``member``'s own bending shapes at the length
    fractions ``xi`` (N,): d_k phi_k(xi), as the deploying points' tables (structure._deploying_set);
    independent of the current length (the shapes are in xi = s / l)."""
    C = member_frame(model, member)
    xi = np.asarray(xi, float)
    Phi = np.zeros((xi.size, 3, model.layout.n))
    dPhi = np.zeros_like(Phi)
    for k, cd in enumerate(model.layout.coordinates):
        if cd.member != member or cd.kind not in ("bending_y", "bending_z"):
            continue
        f, f1, _ = shapes.bending(cd.order, xi)
        d = _direction(cd.kind, C)
        Phi[:, :, k] = np.outer(f, d)
        dPhi[:, :, k] = np.outer(f1, d)
    return Phi, dPhi


class Probes:
    """The requested points of every load, resolved by one build of the spacecraft with them
    added as massless probes (so their kinematics are exactly the model's, to first order)."""

    def __init__(self, model, requests: list[PointRequest]):
        self.n = model.layout.n
        self._index: dict = {}
        if not requests:
            self._probes = {}
            return
        names = []
        for r in requests:
            key = (r.member, tuple(float(v) for v in r.position))
            if key not in self._index:
                self._index[key] = f"envload{len(self._index)}"
                names.append((self._index[key], r))
        sc = model.spacecraft
        pts = tuple(Point(nm, r.member, tuple(float(v) for v in r.position)) for nm, r in names)
        augmented = build(dataclasses.replace(sc, points=tuple(sc.points) + pts))
        if augmented.layout.n != self.n:      # pragma: no cover - a probe adds no coordinate
            raise RuntimeError("load probes changed the coordinates")
        self._probes = augmented.probes

    def point(self, member: str, position) -> tuple[np.ndarray, np.ndarray]:
        """(rho0 (3,) [m], Phi (3, n)) in B of a requested point: its first-order shape in p.  (The
        model's tables are over the field coordinates u, where a hinge k has u_k = sin p_k and an
        extra 1 - cos p_k; to first order in p these are the first n columns.)"""
        ps = self._probes[self._index[(member, tuple(float(v) for v in position))]]
        return ps.rho0[0].copy(), ps.Phi[0][:, :self.n].copy()

    def vector(self, member: str, v) -> np.ndarray:
        """A vector given in ``member``'s frame, in B (from the probes at v and at the origin)."""
        return self.point(member, v)[0] - self.point(member, (0.0, 0.0, 0.0))[0]


def surface_facets(model, probes: "Probes", spec) -> "Facets":
    """The facets of a flat-surface load: points from the probes, equal areas, the normal
    in the body frame on every facet (on a deploying member: :func:`deploying_facets`)."""
    if deploying_index(model, spec.member) >= 0:
        return deploying_facets(model, spec)
    reqs, areas, normal = member_surface(model.spacecraft, spec.member, int(spec.facets), spec.area, spec.normal,
                                         spec.position)
    pts = [probes.point(r.member, r.position) for r in reqs]
    n_B = unit(probes.vector(spec.member, unit(normal)))
    return Facets(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]), areas, np.tile(n_B, (len(pts), 1)))


def deploying_facets(model, spec) -> "Facets":
    """The facets of a flat-surface load on a deploying member: ``facets`` equal parts of the
    deployed length, centres at xi_j = (j + 1/2) / facets on the centreline, each of area
    (A / L) l(t) / facets with A = ``area`` or length x width, L the full material length (so
    that a plate's facets cover l x width: the stowed stack and the channel inside the body see
    nothing); the normal ``normal`` of the member frame in B."""
    k = deploying_index(model, spec.member)
    dm = model.deploying[k]
    m = model.spacecraft.member(spec.member)
    N = int(spec.facets)
    A = float(spec.area) if spec.area is not None else m.length * m.width
    xi = (np.arange(N) + 0.5) / N
    Phi, dPhi = deploying_shapes(model, spec.member, xi)
    n_B = unit(member_frame(model, spec.member) @ unit(spec.normal))
    return Facets(np.tile(dm.root, (N, 1)), Phi, np.full(N, A / (m.length * N)), np.tile(n_B, (N, 1)),
                  k, xi, np.array(dm.e1, float), dPhi)


# --------------------------------------------------------------------------- deployment flow
def flow_table(model) -> np.ndarray:
    """(k, FLOW_HEAD + 3 n): per deploying member mu [kg/m], r - s (3,) [m], e1 (3,) and
    Phibar = sum_j w_j Phi_j (3, n), the weighted mean shape of its deploying points: the terms
    of d(M r_c)/dl at fixed p (:func:`cm_flow`)."""
    n = model.layout.n
    out = np.zeros((len(model.deploying), FLOW_HEAD + 3 * n))
    ds = model.deploy_points
    for d, dm in enumerate(model.deploying):
        sel = ds.member == d
        Pbar = np.einsum("j,jak->ak", ds.w[sel], ds.Phi[sel])
        out[d, 0] = dm.mu
        out[d, 1:4] = dm.root - dm.stowage
        out[d, 4:7] = dm.e1
        out[d, 7:] = Pbar.reshape(-1)
    return out


def cm_flow(table: np.ndarray, l: np.ndarray, ld: np.ndarray, p: np.ndarray, M: float) -> np.ndarray:
    """The deployment part of the CM velocity relative to O_c in B [m/s]:

        r_c' = S_p p' / M + sum_d mu_d l_d' (r_d - s_d + l_d e1_d + Phibar_d p) / M

    (material leaves the stack at s and enters the deployed part, whose first moment
    mu l (r + l/2 e1 + Phibar p) grows with l; the offsets and the foreshortening cancel)."""
    v = np.zeros(3)
    n = p.shape[0]
    for d in range(table.shape[0]):
        row = table[d]
        Pbar = row[7:].reshape(3, n)
        v += row[0] * ld[d] * (row[1:4] + l[d] * row[4:7] + Pbar @ p)
    return v / M


# --------------------------------------------------------------------------- context
@dataclass(frozen=True)
class Context:
    """One evaluation: t [s], p, p_dot, omega_BN_B [rad/s], C_BN (N -> B), the CM position r_N [m]
    and velocity v_N [m/s] in N, the CM r_c [m] in B, S_p (3, n) [kg], the mass M [kg]; with
    deploying members their ``lengths`` (l, l', l'') [m, m/s, m/s^2] and ``v_flow`` [m/s] the
    deployment part of the CM velocity relative to O_c (:func:`cm_flow`)."""

    t: float
    p: np.ndarray
    pd: np.ndarray
    w: np.ndarray
    C_BN: np.ndarray
    r_N: np.ndarray
    v_N: np.ndarray
    r_c: np.ndarray
    S_p: np.ndarray
    M: float
    x: Optional[np.ndarray] = None      # the whole state (a load with states reads x[Resolved.aux])
    lengths: Optional[tuple] = None
    v_flow: Optional[np.ndarray] = None

    def cm_velocity(self) -> np.ndarray:
        """r_c' [m/s] in B, relative to O_c: S_p p' / M, + the deployment flow (with deploying members)."""
        v = self.S_p @ self.pd / self.M
        return v if self.v_flow is None else v + self.v_flow

    @property
    def R(self) -> float:
        return float(np.linalg.norm(self.r_N))


def orbit_frame(theta: float) -> np.ndarray:
    """C_NO: the columns x_O (orbit normal), y_O (local vertical), z_O (local horizontal) in N."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[0.0, c, -s], [0.0, s, c], [1.0, 0.0, 0.0]])


def mu_over_h(orbit) -> float:
    """mu / h [m/s] of the orbit's velocity; 0 in free flight (mu = h = 0: the CM at rest in N at
    the distance ``a``, where the environment is evaluated)."""
    return orbit.mu / orbit.h if orbit.h > 0.0 else 0.0


def context(model, t: float, x: np.ndarray, orbit, lengths=None) -> Context:
    """The :class:`Context` of state x at t [s] on ``orbit`` (a KeplerOrbit), with r_c and S_p
    from the reference kinematics (:func:`flexfmu.dynamics.eom.mass_terms`) and, with deploying
    members, their lengths (``lengths``: (l, l_dot, l_ddot) as eom.lengths_at gives them, e.g. a
    one-sided limit at a breakpoint; default the profile at t) and the deployment flow of the CM."""
    lay = model.layout
    n = lay.n
    p, pd = x[7:7 + n], x[7 + n:7 + 2 * n]
    theta, _, _, R, _ = orbit.state_scalar(t)
    C_NB = orbit_frame(theta) @ quat_to_dcm(x[0:4] / np.linalg.norm(x[0:4]))
    r_N = R * np.array([math.cos(theta), math.sin(theta), 0.0])
    v_N = mu_over_h(orbit) * np.array([-math.sin(theta), orbit.e + math.cos(theta), 0.0])
    if not model.deploying:
        lengths = None
    elif lengths is None:
        lengths = eom.lengths_at(model, t)
    kin = eom.kinematics(model, t, p, pd, lengths)
    mt = eom.mass_terms(model, kin)
    flow = cm_flow(flow_table(model), lengths[0], lengths[1], p, model.mass) if model.deploying else None
    return Context(float(t), p, pd, x[4:7].copy(), C_NB.T, r_N, v_N, mt.r_c, mt.S_p, model.mass, np.asarray(x, float),
                   lengths, flow)


def eclipsed(r_N: np.ndarray, sun_N: np.ndarray, radius: float) -> bool:
    """Cylindrical shadow: behind the body (r . s < 0) and within ``radius`` [m] of the Sun line."""
    along = float(r_N @ sun_N)
    if along >= 0.0:
        return False
    perp = r_N - along * sun_N
    return float(perp @ perp) < radius * radius


# --------------------------------------------------------------------------- assembly
@dataclass
class Accumulator:
    """Sums of one evaluation: net facet force F [N], its moment about O_c tau_O [N m], Phi^T F
    (n,) and the couples and direct generalized forces."""

    F: np.ndarray
    tau_O: np.ndarray
    PhiF: np.ndarray
    couple: np.ndarray
    Q: np.ndarray

    @classmethod
    def zero(cls, n: int) -> "Accumulator":
        return cls(np.zeros(3), np.zeros(3), np.zeros(n), np.zeros(3), np.zeros(n))

    def force(self, rho: np.ndarray, Phi: np.ndarray, F: np.ndarray) -> None:
        """A force F [N] (B) at the point rho [m] of first-order shape Phi (3 x n)."""
        self.F += F
        self.tau_O += np.cross(rho, F)
        self.PhiF += Phi.T @ F

    def generalized(self, ctx: Context) -> tuple[np.ndarray, np.ndarray]:
        """(tau_cm (3,) [N m], Q (n,)): eqs. (L1), (L2)."""
        tau = self.tau_O - np.cross(ctx.r_c, self.F) + self.couple
        Q = self.PhiF - ctx.S_p.T @ self.F / ctx.M + self.Q
        return tau, Q


# --------------------------------------------------------------------------- a resolved load
@dataclass(frozen=True)
class Resolved:
    """A load bound to a model: what both evaluations read.  ``kind`` (registry name), ``name``
    (prefix of its inputs), ``facets`` (or None), ``par`` the packed parameters (the C layout of
    its kind), ``inputs`` the names of its inputs and ``defaults`` their values, ``spec`` the
    description it came from, ``aux`` the slice of its auxiliary states in the state vector
    (None: it has none; set by flexfmu.loads.registry.resolve from the model's layout), ``dep``
    the deploying member it acts on (-1: a fixed one; the C row's ``dep``)."""

    kind: str
    name: str
    facets: Optional[Facets]
    par: np.ndarray
    inputs: tuple
    defaults: np.ndarray
    spec: object
    aux: Optional[slice] = None
    dep: int = -1       # the deploying member (index in model.deploying) whose current length it follows
