"""From a :class:`~flexfmu.config.Spacecraft` to the arrays the kernels run on.

The structure is represented by Gauss quadrature points of its members (the
modal integrals are these weighted sums), each point carrying, in the body
frame B, its undeformed position rho0, its first-order shape Phi (3 x n) and
its second-order shape H (3 x n x n) of the displacement field

    rho(p) = rho0 + Phi p + 1/2 H[p, p]                                  (1)

(docs/model.md, eq. 1).  The field is second order in the *field
coordinates* u, not in p: u equals p except that a hinge angle theta enters
as u = sin(theta) and an extra u = 1 - cos(theta) (``SystemModel.joints``),
so that a hinge turns its member by the exact rotation
R = I + sin(theta) [a x] + (1 - cos(theta)) [a x]^2, linear in u (no
foreshortening, no second-order mass on a joint coordinate).  Member
kinematics compose down the tree: a member's root frame inherits, to second
order in u, the translation T, second-order translation H_T and rotation
operator R(u) = I + Om u + 1/2 Om2[u, u] of its parent's attachment point; a
hinge multiplies R by its rotation, a slider adds a column to T.  Deploying
members (uniform, on a rigid central body) are kept apart because their
points are re-weighted with the current length l(t) and carry the mass-flow
(extrusion) kinematics.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..config import members as member_kinds
from ..config.model import CENTRAL, Initial, Member, Options, OrbitSpec, Spacecraft, SystemModes
from ..problems import ConfigError, Problem
from .attitude import rot_z
from .eig import generalized_eigh
from .layout import AuxState, Coordinate, StateLayout
from . import shapes

E1, E2, E3 = np.eye(3)


# eq=False: array fields have no value equality (a generated == would raise), so compare by identity
@dataclass(frozen=True, eq=False)
class PointSet:
    """Quadrature points with fixed geometry: masses m [kg] (N,), rho0 [m] (N, 3),
    Phi (N, 3, n_u) and H (N, 3, n_u, n_u) (None: linear field) in B, over the
    field coordinates u (n_u = n + number of hinges, see ``SystemModel.joints``)."""

    m: np.ndarray
    rho0: np.ndarray
    Phi: np.ndarray
    H: Optional[np.ndarray]


@dataclass(frozen=True, eq=False)
class DeployingSet:
    """Points of deploying members at fixed length fractions xi.

    Per point: ``member`` index into ``members``, ``xi``, quadrature weight
    ``w`` (mass = mu l(t) w), lateral offset ``off`` [m] (B), shapes in xi
    ``Phi``, ``dPhi``, ``ddPhi`` (N, 3, n) and the foreshortening integrals
    G(xi) = int_0^xi phi' phi'^T, ``dG`` = dG/dxi, ``ddG`` (N, n, n) or None.
    """

    member: np.ndarray
    xi: np.ndarray
    w: np.ndarray
    off: np.ndarray
    Phi: np.ndarray
    dPhi: np.ndarray
    ddPhi: np.ndarray
    G: Optional[np.ndarray]
    dG: Optional[np.ndarray]
    ddG: Optional[np.ndarray]


@dataclass(frozen=True, eq=False)
class DeployingMember:
    """A member of time-varying length on the rigid central body.

    ``root`` [m] in B, where the deployed part leaves the body; ``stowage`` [m] in B,
    where the stowed stack sits (= ``root`` by default), both spread over the
    cross-section ``offsets`` [m] (B) with ``weights``; between them a straight channel
    of length d = |root - stowage| holds mu d of the material, moving at l_dot along
    u = (root - stowage) / d (docs/model.md, "Stowage and channel").  ``e1`` its axis
    in B, ``mu`` [kg/m], ``length`` full material length [m] (stack + channel +
    deployed), ``K_hat`` and ``D_hat`` (n, n) with K = K_hat / l^3 and D = D_hat / l.
    """

    name: str
    root: np.ndarray
    offsets: np.ndarray
    weights: np.ndarray
    e1: np.ndarray
    mu: float
    length: float
    profile: object            # config Profile or None (fixed length)
    fixed_length: float
    K_hat: np.ndarray
    D_hat: np.ndarray
    stowage: np.ndarray

    @property
    def channel_length(self) -> float:
        """d = |root - stowage| [m]."""
        return float(np.linalg.norm(self.root - self.stowage))

    @property
    def channel_u(self) -> np.ndarray:
        """Unit direction (root - stowage) / d in B of the material's motion in the channel
        (zero when the stack sits at the root)."""
        d = self.channel_length
        return (self.root - self.stowage) / d if d > 0 else np.zeros(3)

    def channel_points(self) -> tuple[np.ndarray, np.ndarray]:
        """(positions (k, 3) [m] in B, weights (k,) summing to 1) of the channel material:
        the 2-point Gauss rule along the segment (exact for the first and second moments of
        a uniform segment) times the cross-section offsets; empty when d = 0."""
        d = self.channel_length
        if d == 0.0:
            return np.zeros((0, 3)), np.zeros(0)
        tg = 0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0)
        u = self.channel_u
        pos = np.array([self.stowage + t * d * u + o for t in tg for o in self.offsets])
        wts = np.array([0.5 * w for _ in tg for w in self.weights])
        return pos, wts


@dataclass(frozen=True, eq=False)
class SystemModel:
    """Everything the right-hand side needs, in SI and in B."""

    spacecraft: Spacecraft
    layout: StateLayout
    mass: float
    I_c: np.ndarray                    # rigid central body inertia about its CM (3, 3)
    static: PointSet
    deploying: tuple[DeployingMember, ...]
    deploy_points: Optional[DeployingSet]
    K: np.ndarray                      # (n, n) stiffness of fixed-length members and joints
    D: np.ndarray                      # (n, n) damping
    wheel_axes: np.ndarray             # (n_w, 3)
    wheel_J: np.ndarray                # (n_w,)
    wheel_torque_mode: np.ndarray      # (n_w,) bool
    gravity: bool
    stiffening: bool
    C_BS: np.ndarray                   # structure frame -> B (orientation mount)
    tips: dict = field(default_factory=dict)        # output name -> (n,) selection vector
    probes: dict = field(default_factory=dict)      # point name -> PointSet of one massless point
    member_lengths: dict = field(default_factory=dict)  # member -> fixed length or deploying index
    p0: np.ndarray = None              # initial generalized coordinates
    pdot0: np.ndarray = None
    # hinge coordinates (indices into p, ascending): the static point tables use the field
    # coordinates u = p except u[k] = sin p[k] and u[n + j] = 1 - cos p[k] for k = joints[j]
    joints: np.ndarray = field(default_factory=lambda: np.zeros(0, int))

    @property
    def n_u(self) -> int:
        """Number of field coordinates u of the static point tables."""
        return self.layout.n + len(self.joints)


# --------------------------------------------------------------------------- shapes
@dataclass(eq=False)
class _Branch:
    """A straight elastic line: origin [m] and unit direction e_b in B, length L_b,
    and its shape functions (global index k, kind, order r, direction d in B, sign)."""

    origin: np.ndarray
    e_b: np.ndarray
    L: float
    shapes: list
    order: int = 1             # highest shape order: sets the quadrature that resolves it


def _gauss_rule(requested: int, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss points and weights on [0, 1] for a member whose highest shape has
    ``order``: the requested count (options.quadrature), raised to
    shapes.points_for_order(order) so that the highest shape is resolved (the
    default 12 points resolve 4 shapes; 12 shapes need 28)."""
    return shapes.gauss01(max(int(requested), shapes.points_for_order(order)))


def _sub_rule(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss rule of the foreshortening integrals int_0^xi phi_k' phi_l' (24 points,
    more for shapes of high order)."""
    return shapes.gauss01(max(24, shapes.points_for_order(order) + 4))


def _shape_values(kind: str, r, xi):
    """(phi, phi', phi'') in xi: ``r`` a mode number (analytic shapes) or a
    callable shape (FE component modes, shapes.HermiteShape)."""
    if callable(r):
        return r(xi)
    if kind in ("bending_y", "bending_z"):
        return shapes.bending(r, xi)
    return shapes.string(r, xi)


def _branch_shapes(br: _Branch, xi: float, off: np.ndarray, n: int, stiffening: bool):
    """Own displacement Psi (3, n), rotation Theta (3, n) and second-order H (3, n, n)
    at length fraction xi of a branch, for a point at lateral offset ``off`` (B)."""
    Psi = np.zeros((3, n))
    Th = np.zeros((3, n))
    H = np.zeros((3, n, n))
    bend = []
    for (k, kind, r, d, sgn) in br.shapes:
        phi, dphi, _ = _shape_values(kind, r, np.array([xi]))
        phi, dphi = float(phi[0]), float(dphi[0])
        if kind in ("bending_y", "bending_z"):
            Psi[:, k] += sgn * d * phi
            Th[:, k] += sgn * _cross(br.e_b, d) * dphi / br.L
            bend.append((k, kind, r, d, sgn))
        elif kind == "torsion":
            Th[:, k] += sgn * br.e_b * phi
        elif kind == "axial":
            Psi[:, k] += sgn * br.e_b * phi
    Psi += _cross(Th.T, off).T                       # rotation of the cross-section offset
    if stiffening:
        # foreshortening -1/(2 L) int_0^xi (u')^2 along e_b  (same-direction pairs)
        for (k, kk, rk, dk, sk) in bend:
            for (l, kl, rl, dl, sl) in bend:
                dd = float(dk @ dl)
                if dd == 0.0:
                    continue
                fk = lambda z, rk=rk, kk=kk: _shape_values(kk, rk, z)[1][None, :]
                fl = lambda z, rl=rl, kl=kl: _shape_values(kl, rl, z)[1][None, :]
                zq, wq = _sub_rule(br.order)
                z = zq * xi
                g = float(np.sum(fk(z)[0] * fl(z)[0] * wq * xi))
                H[:, k, l] += -sk * sl * dd * g / br.L * br.e_b
        # second-order rotation of the offset: 1/2 (Th_k x (Th_l x off) + Th_l x (Th_k x off))
        if np.any(off):
            TxO = _cross(Th.T, off)                    # (n, 3)
            C = _cross(Th.T[:, None, :], TxO[None, :, :])          # (n, n, 3): Th_k x (Th_l x off)
            H += 0.5 * (C + C.transpose(1, 0, 2)).transpose(2, 0, 1)
    return Psi, Th, H


def _compose(fr: "_Frame", x0, Psi_o, H_o):
    """First- and second-order shapes (Phi (3, n_u), H (3, n_u, n_u)) of a point at x0
    (from the frame root, B) given the frame (T, H_T, rotation operator Om, Om2) and the
    point's own (Psi_o, H_o):  rho = o(u) + R(u) (x0 + Psi_o u + 1/2 H_o[u, u]) to second
    order in u, with R = I + Om u + 1/2 Om2[u, u]."""
    Omx = fr.Om @ x0                                    # (n_u, 3): Om_k x0
    Phi = fr.T + Omx.T + Psi_o
    H = fr.HT + H_o
    if fr.Om.any():                                     # the frame turns with some coordinate
        A = np.einsum("kab,bl->akl", fr.Om, Psi_o)          # (3, n_u, n_u): Om_k Psi_l
        H = H + A + A.transpose(0, 2, 1) + np.einsum("klab,b->akl", fr.Om2, x0)
    return Phi, H


def _small_rotation(Th: np.ndarray):
    """Rotation operator (Om, Om2) of a small rotation vector Theta u (Th (3, n_u)):
    R = I + [Theta u x] + 1/2 [Theta u x]^2 to second order."""
    Om = _skew_columns(Th)                              # (n_u, 3, 3)
    P = np.einsum("kab,lbc->klac", Om, Om)
    return Om, 0.5 * (P + P.transpose(1, 0, 2, 3))


def _skew_columns(Th: np.ndarray) -> np.ndarray:
    """[Theta_k x] for each column k of Th (3, n_u): (n_u, 3, 3)."""
    n_u = Th.shape[1]
    S = np.zeros((n_u, 3, 3))
    S[:, 0, 1] = -Th[2]; S[:, 0, 2] = Th[1]
    S[:, 1, 0] = Th[2]; S[:, 1, 2] = -Th[0]
    S[:, 2, 0] = -Th[1]; S[:, 2, 1] = Th[0]
    return S


def _then(Om_a, Om2_a, Om_b, Om2_b):
    """Rotation operator of R_a R_b (second order in u): Om = Om_a + Om_b,
    Om2_kl = Om2_a + Om2_b + Om_a,k Om_b,l + Om_a,l Om_b,k."""
    X = np.einsum("kab,lbc->klac", Om_a, Om_b)
    return Om_a + Om_b, Om2_a + Om2_b + X + X.transpose(1, 0, 2, 3)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis, broadcasting: np.cross's arithmetic without its
    per-call axis handling, which dominated the build's run time."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack(np.broadcast_arrays(a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


@dataclass(eq=False)
class _Frame:
    """A member's root frame: origin o0 [m] and orientation C (member -> B) undeformed; the
    origin's first- and second-order shapes T (3, n_u), HT (3, n_u, n_u) and the frame's
    rotation operator R(u) = I + Om u + 1/2 Om2[u, u], Om (n_u, 3, 3), Om2 (n_u, n_u, 3, 3)."""

    o0: np.ndarray
    C: np.ndarray
    T: np.ndarray
    HT: np.ndarray
    Om: np.ndarray
    Om2: np.ndarray

    @classmethod
    def rest(cls, o0, C, n_u: int) -> "_Frame":
        return cls(np.asarray(o0, float), C, np.zeros((3, n_u)), np.zeros((3, n_u, n_u)),
                   np.zeros((n_u, 3, 3)), np.zeros((n_u, n_u, 3, 3)))


def _member_rotation(m: Member) -> np.ndarray:
    """C_PM: member frame -> parent frame, columns (x, y, z) = (axis, normal x axis, normal)."""
    x = np.asarray(m.axis, float) / np.linalg.norm(m.axis)
    z = np.asarray(m.normal, float) / np.linalg.norm(m.normal)
    return np.column_stack([x, np.cross(z, x), z])


def _cross_section(m: Member):
    """Lateral offsets (in member y, z) and weights of a member's cross-section points:
    its kind's (config/members.py, e.g. the box rule of a rigid member)."""
    return member_kinds.kind_of(m).section(m)


# --------------------------------------------------------------------------- build
def coordinates_of(sc: Spacecraft) -> list[Coordinate]:
    """Generalized coordinates in state order: central beam, then each member
    (joint first, then modes y, z, torsion, axial): the rows of
    :func:`flexfmu.config.members.coordinate_rows`."""
    return [Coordinate(*row) for row in member_kinds.coordinate_rows(sc)]


_AXIS = {d.kind: d.axis for d in member_kinds.DIRECTIONS}


def _direction(kind: str, C: np.ndarray) -> np.ndarray:
    """The column of C (member -> B) a shape of direction ``kind`` moves along or about."""
    return C[:, _AXIS[kind]]


def _damping(K: np.ndarray, M: np.ndarray, zeta: float) -> np.ndarray:
    """Modal damping matrix M V diag(2 zeta omega) V^T M of the pair (K, M)."""
    if zeta == 0.0 or K.size == 0 or not (np.all(np.isfinite(K)) and np.all(np.isfinite(M))):
        return np.zeros_like(K)          # a non-finite K is reported by _check_finite
    lam, V = generalized_eigh(K, M)
    w = np.sqrt(np.clip(lam, 0.0, None))
    return M @ V @ np.diag(2.0 * zeta * w) @ V.T @ M


def build(sc: Spacecraft) -> SystemModel:
    """Assemble the point tables, stiffness and damping of a spacecraft."""
    if getattr(sc, "system_modes", None) is not None:
        return build_from_stage(sc)              # system-mode method (FE stage)
    # an overflow is reported once, by _check_finite (ConfigError naming the coordinates)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        return _build_members(sc)


def _aux_rows(sc: Spacecraft) -> tuple:
    """The auxiliary-state rows of ``sc``'s environment and actuator loads
    (flexfmu.config.environment.aux_rows); none for a craft without such loads."""
    if not (getattr(sc, "environment", ()) or getattr(sc, "actuators", ())):
        return ()
    from ..config.environment import aux_rows  # lazy: the load kinds, only for a craft with loads

    return aux_rows(sc)


def _build_members(sc: Spacecraft) -> SystemModel:
    """build() of a central body with members (the component-mode method)."""
    coords = coordinates_of(sc)
    aux = tuple(AuxState(*row) for row in _aux_rows(sc))    # the loads' states (thermal lag, thruster delta-v)
    layout = StateLayout(tuple(coords), tuple(w.name for w in sc.wheels), aux)
    n = layout.n
    stiff = sc.options.stiffening
    nq = sc.options.quadrature
    C_BS = np.eye(3) if sc.orientation == "in-plane" else rot_z(-np.pi / 2)
    # field coordinates u: a hinge k is u[k] = sin p[k] and u[n + j] = 1 - cos p[k]
    joints = np.array([k for k, c in enumerate(coords) if c.kind == "hinge"], int)
    n_u = n + joints.size
    cos_index = {int(k): n + j for j, k in enumerate(joints)}
    elastic = np.array([c.kind not in ("hinge", "slider") for c in coords] + [False] * joints.size, bool)

    pts_m, pts_rho, pts_Phi, pts_H = [], [], [], []
    K = np.zeros((n, n))
    D = np.zeros((n, n))
    p0 = np.zeros(n)
    pd0 = np.zeros(n)
    tips: dict = {}
    zero_T = np.zeros((3, n_u))
    zero_H = np.zeros((3, n_u, n_u))

    def add_point(m, rho0, Phi, H):
        pts_m.append(m)
        pts_rho.append(rho0)
        pts_Phi.append(Phi)
        pts_H.append(H if H is not None else zero_H)

    # ---- central body: rigid part
    cen = sc.central
    I_c = C_BS @ cen.inertia_matrix() @ C_BS.T
    add_point(cen.mass, C_BS @ np.asarray(cen.cm, float), zero_T.copy(), None)

    frames: dict[str, _Frame] = {CENTRAL: _Frame.rest(np.zeros(3), C_BS, n_u)}
    branches: dict[str, list[_Branch]] = {}
    lengths: dict[str, float] = {}

    # ---- central body: flexible free-free beam along B's structure-x axis
    if cen.beam is not None:
        beam = cen.beam
        Lb = beam.length / 2.0
        e1 = C_BS @ E1
        ks = [k for k, c in enumerate(coords) if c.member == CENTRAL]
        brs = []
        for sgn_b in (1.0, -1.0):
            shp = []
            for k in ks:
                c = coords[k]
                d = C_BS @ (E2 if c.kind == "bending_y" else E3)
                sign = 1.0 if c.symmetric else sgn_b
                shp.append((k, c.kind, c.order, d, sign))
            brs.append(_Branch(np.zeros(3), sgn_b * e1, Lb, shp, max([coords[k].order for k in ks] + [1])))
        xg, wg = _gauss_rule(nq, brs[0].order)
        branches[CENTRAL] = brs
        lengths[CENTRAL] = beam.length
        Mown = np.zeros((n, n))
        for br in brs:
            frac = 0.5 + np.sign(br.e_b @ e1) * xg / 2.0          # fraction of the full length
            mu = beam.mass_per_length(frac)
            for j in range(xg.size):
                Psi, Th, Ho = _branch_shapes(br, xg[j], np.zeros(3), n_u, stiff)
                x0 = br.e_b * xg[j] * Lb
                Phi, H = _compose(frames[CENTRAL], x0, Psi, Ho)
                mj = mu[j] * Lb * wg[j]
                add_point(mj, x0, Phi, H)
                Mown += mj * Psi[:, :n].T @ Psi[:, :n]
            for kind, EI in (("bending_y", beam.EI_y), ("bending_z", beam.EI_z)):
                sel = [(k, r, s) for (k, kd, r, d, s) in br.shapes if kd == kind]
                if not sel:
                    continue
                EIq = EI(frac)
                dd = np.array([shapes.bending(r, xg)[2] for (_, r, _) in sel])   # (m, nq)
                Kb = (dd * (EIq * wg)) @ dd.T / Lb**3
                sg = np.array([s for (_, _, s) in sel])
                idx = [k for (k, _, _) in sel]
                K[np.ix_(idx, idx)] += Kb * np.outer(sg, sg)
        D[np.ix_(ks, ks)] += _damping(K[np.ix_(ks, ks)], Mown[np.ix_(ks, ks)], beam.damping_ratio)
        _initial_shape(p0, ks, coords, K, Mown, beam.initial_modes, beam.initial_tip, tips, CENTRAL)

    # ---- members, parents first
    order = _topological(sc)
    deploying: list[DeployingMember] = []
    dep_rows: list[dict] = []
    for m in order:
        parent = frames[m.parent]
        C_pm = _member_rotation(m)
        C = parent.C @ C_pm
        X_a = np.asarray(m.position, float)
        # attachment point kinematics on the parent: origin (T, HT) and rotation (Om, Om2)
        if m.parent == CENTRAL and cen.beam is None:
            x0a = C_BS @ X_a
            frame = _Frame.rest(parent.o0 + x0a, C, n_u)
        else:
            br, xi_a, off_a_local = _locate(m.parent, X_a, branches, lengths)
            x0a = parent.C @ X_a
            off_a = parent.C @ off_a_local
            Psi_a, Th_own_a, Ho_a = _branch_shapes(br, xi_a, off_a, n_u, stiff)
            Phi_a, H_a = _compose(parent, x0a, Psi_a, Ho_a)
            # the parent's frame, then the cross-section rotation (slope, twist) at the station
            Om_a, Om2_a = _then(parent.Om, parent.Om2, *_small_rotation(Th_own_a))
            frame = _Frame(parent.o0 + x0a, C, Phi_a, H_a, Om_a, Om2_a)
        if m.joint.type != "fixed":
            kj = layout.index(f"{m.name}.{'hinge' if m.joint.type == 'hinge' else 'slide'}")
            a = C @ (np.asarray(m.joint.axis, float) / np.linalg.norm(m.joint.axis))
            frame = _hinged(frame, a, kj, cos_index[kj]) if m.joint.type == "hinge" else _slid(frame, a, kj)
            K[kj, kj] += m.joint.stiffness
            D[kj, kj] += m.joint.damping
            p0[kj] = m.joint.initial
            pd0[kj] = m.joint.initial_rate
        frames[m.name] = frame
        ks = [k for k, c in enumerate(coords) if c.member == m.name and c.kind not in ("hinge", "slider")]
        fe = _fe_shapes(m) if m.shape_functions == "fe" else {}
        shp = [(k, coords[k].kind, fe.get((coords[k].kind, coords[k].order), coords[k].order),
                _direction(coords[k].kind, C), 1.0) for k in ks]
        length = m.initial_length()
        br = _Branch(frame.o0, C @ E1, length, shp, max([coords[k].order for k in ks] + [1]))
        xg, wg = _gauss_rule(nq, br.order)
        branches[m.name] = [br]
        lengths[m.name] = length
        offs, wts = _cross_section(m)
        if m.deploy is not None:
            deploying.append(_deploying_member(m, frame, C, br, ks, n, xg, wg, offs, wts, parent))
            dep_rows.append(dict(index=len(deploying) - 1, br=br, offs=[C @ o for o in offs], wts=wts,
                                 xg=xg, wg=wg))
            _initial_shape(p0, ks, coords, deploying[-1].K_hat / length**3,
                           _own_mass(br, xg, wg, m.mass_per_length.mean() * length, n), m.initial_modes,
                           m.initial_tip, tips, m.name)
            continue
        xs, ms = member_kinds.kind_of(m).stations(m, xg, wg, length)     # fractions, masses [kg]
        Mown = np.zeros((n, n))
        for j in range(xs.size):
            for off_l, wt in zip(offs, wts):
                off = C @ off_l
                Psi, Th, Ho = _branch_shapes(br, xs[j], off, n_u, stiff)
                x0 = C @ (E1 * xs[j] * length) + off
                Phi, H = _compose(frame, x0, Psi, Ho)
                mj = ms[j] * wt
                add_point(mj, frame.o0 + x0, Phi, H)
                Mown += mj * Psi[:, :n].T @ Psi[:, :n]
        _member_stiffness(K, m, br, xg, wg, length)
        if ks:
            D[np.ix_(ks, ks)] += _damping(K[np.ix_(ks, ks)], Mown[np.ix_(ks, ks)], m.damping_ratio)
            _initial_shape(p0, ks, coords, K, Mown, m.initial_modes, m.initial_tip, tips, m.name)

    static = PointSet(np.array(pts_m), np.array(pts_rho), np.array(pts_Phi),
                      _field_H(np.array(pts_H), elastic, stiff))
    dep_set = _deploying_set(dep_rows, deploying, n, stiff) if deploying else None

    probes = {}
    for pt in sc.points:
        probes[pt.name] = _probe(pt, frames, branches, lengths, cen, C_BS, n_u, elastic, stiff)

    _check_finite(sc, layout, K=K, D=D, p0=p0, pdot0=pd0, point_masses=static.m, point_positions=static.rho0,
                  point_shapes=static.Phi, **{f"{d.name}_stiffness": d.K_hat for d in deploying})
    mass = float(static.m.sum()) + sum(d.mu * d.length for d in deploying)
    wa = np.array([C_BS @ (np.asarray(w.axis, float) / np.linalg.norm(w.axis)) for w in sc.wheels]).reshape(-1, 3)
    return SystemModel(
        spacecraft=sc, layout=layout, mass=mass, I_c=I_c, static=static, deploying=tuple(deploying),
        deploy_points=dep_set, K=K, D=D, wheel_axes=wa,
        wheel_J=np.array([w.inertia for w in sc.wheels], float),
        wheel_torque_mode=np.array([w.mode == "torque" for w in sc.wheels], bool),
        gravity=sc.options.gravity, stiffening=stiff, C_BS=C_BS, tips=tips, probes=probes,
        member_lengths=lengths, p0=p0, pdot0=pd0, joints=joints,
    )


def _hinged(fr: _Frame, a: np.ndarray, k: int, kc: int) -> _Frame:
    """The frame turned by the exact rotation about the hinge axis a (B, undeformed):
    R_h = I + sin(theta) [a x] + (1 - cos(theta)) [a x]^2 with u[k] = sin theta,
    u[kc] = 1 - cos theta, applied after the attachment's rotation (R = R_a R_h)."""
    n_u = fr.T.shape[1]
    Om_h = np.zeros((n_u, 3, 3))
    A = _skew_columns(a[:, None])[0]
    Om_h[k] = A
    Om_h[kc] = A @ A
    Om, Om2 = _then(fr.Om, fr.Om2, Om_h, np.zeros_like(fr.Om2))
    return _Frame(fr.o0, fr.C, fr.T, fr.HT, Om, Om2)


def _slid(fr: _Frame, a: np.ndarray, k: int) -> _Frame:
    """The frame translated along the slider axis a (B, undeformed) by u[k], the axis
    turning with the attachment: o += R_a(u) a u_k, so T[:, k] += a and
    HT[:, l, k] = HT[:, k, l] += Om_l a."""
    T = fr.T.copy()
    HT = fr.HT.copy()
    T[:, k] += a
    Oa = fr.Om @ a                                      # (n_u, 3)
    HT[:, :, k] += Oa.T
    HT[:, k, :] += Oa.T
    return _Frame(fr.o0, fr.C, T, HT, fr.Om, fr.Om2)


def _field_H(H: np.ndarray, elastic: np.ndarray, stiffening: bool) -> Optional[np.ndarray]:
    """The second-order shapes (..., 3, n_u, n_u) of a point set: all of H with
    ``stiffening``; without it the field is linear in the elastic coordinates (``elastic``,
    (n_u,) bool: the pairs of two of them dropped), while the joints stay exact rigid
    rotations and translations.  None when nothing is left."""
    if not stiffening:
        H = H.copy()
        H[..., elastic[:, None] & elastic[None, :]] = 0.0
    return H if np.any(H != 0.0) else None


def _check_finite(sc: Spacecraft, layout: StateLayout, **arrays) -> None:
    """ConfigError if an assembled array is not finite: every input is finite, so a
    property or length at the edge of double precision overflowed (e.g. EI / l^3
    with l = 1e-200 m).  Names the array and, for (n, n) matrices, the coordinates."""
    problems = []
    for what, a in arrays.items():
        a = np.asarray(a, float)
        if np.all(np.isfinite(a)):
            continue
        where = ""
        if layout.n and a.shape in ((layout.n,), (layout.n, layout.n)):
            bad = np.unique(np.nonzero(~np.isfinite(a.reshape(layout.n, -1)))[0])
            where = " at " + ", ".join(layout.names[i] for i in bad)
        problems.append(Problem(what, f"non-finite values{where}: a property or length of the description is "
                                "too large or too small for double precision"))
    if problems:
        raise ConfigError([Problem(p.key, p.message, f"spacecraft {sc.name!r}") for p in problems])


def _topological(sc: Spacecraft) -> list[Member]:
    done = {CENTRAL}
    out: list[Member] = []
    pending = list(sc.members)
    while pending:
        nxt = [m for m in pending if m.parent in done]
        for m in nxt:
            out.append(m)
            done.add(m.name)
        pending = [m for m in pending if m.name not in done]
        if not nxt:      # cycles are rejected by the config; defensive
            raise ValueError(f"members {[m.name for m in pending]} do not hang from {CENTRAL}")
    return out


def _locate(parent: str, X_a: np.ndarray, branches, lengths):
    """Branch, length fraction and lateral offset (parent frame) of a point X_a."""
    brs = branches[parent]
    if parent == CENTRAL:
        x = X_a[0]
        half = lengths[CENTRAL] / 2.0
        br = brs[0] if x >= 0 else brs[1]
        xi = min(abs(x) / half, 1.0)
        return br, xi, X_a - np.array([x, 0.0, 0.0])
    L = lengths[parent]
    xi = min(max(X_a[0] / L, 0.0), 1.0)
    return brs[0], xi, X_a - np.array([xi * L, 0.0, 0.0])


def _fe_shapes(m: Member) -> dict:
    """(kind, r) -> the member's own r-th clamped FE mode in that bending plane."""
    out = {}
    for kind, count, EI in (("bending_y", m.modes.y, m.EI_y), ("bending_z", m.modes.z, m.EI_z)):
        if count:
            for r, sh in enumerate(shapes.fe_cantilever_shapes(m.mass_per_length, EI, count), start=1):
                out[(kind, r)] = sh
    return out


def _member_stiffness(K, m: Member, br: _Branch, xg, wg, length):
    props = {d.kind: (getattr(m, d.stiffness), d.power) for d in member_kinds.DIRECTIONS}
    if m.shape_functions == "fe":
        # FE shapes have piecewise-linear curvature: integrate element by element
        edges = np.linspace(0.0, 1.0, 61)
        g3, w3 = shapes.gauss01(3)
        xg = (edges[:-1, None] + np.diff(edges)[:, None] * g3).ravel()
        wg = (np.diff(edges)[:, None] * w3).ravel()
    for kind, (prop, power) in props.items():
        sel = [(k, r) for (k, kd, r, d, s) in br.shapes if kd == kind]
        if not sel:
            continue
        vals = prop(xg)
        col = 2 if power == 3 else 1
        dd = np.array([_shape_values(kind, r, xg)[col] for (_, r) in sel])
        idx = [k for (k, _) in sel]
        K[np.ix_(idx, idx)] += (dd * (vals * wg)) @ dd.T / length**power


def _own_mass(br: _Branch, xg, wg, mass, n):
    """Own (clamped) modal mass matrix of a uniform member of total ``mass``."""
    Mown = np.zeros((n, n))
    for j in range(len(xg)):
        Psi, _, _ = _branch_shapes(br, xg[j], np.zeros(3), n, False)
        Mown += mass * wg[j] * Psi.T @ Psi
    return Mown


def _initial_shape(p0, ks, coords, K, Mown, initial_modes, initial_tip, tips, member):
    """Initial coordinates: explicit modal values, or the member's first
    (clamped, symmetric for the central beam) eigenmode per bending direction
    scaled to the requested tip deflection; also records the tip outputs."""
    if initial_modes:
        for k, v in zip(ks, initial_modes):
            p0[k] = v
    dirs = [("bending_y", "tip_y", 0), ("bending_z", "tip_z", 1)]
    present = [d for d in dirs if any(coords[k].kind == d[0] for k in ks)]
    n = len(p0)
    for kind, tag, i in present:
        sel = [k for k in ks if coords[k].kind == kind]
        name = f"{member}.{tag}" if len(present) > 1 else f"{member}.tip"
        v = np.zeros(n)
        v[sel] = 1.0                   # every shape is tip-normalised (+ end for Bc)
        tips[name] = v
        tip = initial_tip[i]
        if tip and not initial_modes:
            cand = [k for k in sel if coords[k].symmetric] or sel
            if not (np.all(np.isfinite(K[np.ix_(cand, cand)])) and np.all(np.isfinite(Mown[np.ix_(cand, cand)]))):
                continue                 # reported by _check_finite
            lam, V = generalized_eigh(K[np.ix_(cand, cand)], Mown[np.ix_(cand, cand)])
            vec = V[:, 0] / V[:, 0].sum()
            p0[cand] = tip * vec


def _deploying_member(m: Member, frame: _Frame, C, br: _Branch, ks, n, xg, wg, offs, wts,
                      parent: _Frame) -> DeployingMember:
    mu = m.mass_per_length.mean()
    Khat = np.zeros((n, n))
    for kind, EI in (("bending_y", m.EI_y), ("bending_z", m.EI_z)):
        sel = [(k, r) for (k, kd, r, d, s) in br.shapes if kd == kind]
        if not sel:
            continue
        dd = np.array([shapes.bending(r, xg)[2] for (_, r) in sel])
        idx = [k for (k, _) in sel]
        Khat[np.ix_(idx, idx)] += (dd * (EI.mean() * wg)) @ dd.T
    Mhat = _own_mass(br, xg, wg, 1.0, n)                   # unit mass, unit length
    Dhat = np.zeros((n, n))
    if ks and m.damping_ratio > 0:
        sub = np.ix_(ks, ks)
        Dhat[sub] = _damping(Khat[sub], mu * Mhat[sub], m.damping_ratio)
    prof = m.deploy if m.deploy.enabled else None
    # the stowage point on the (rigid) parent, like the root: parent origin + C_parent X
    stow = frame.o0.copy() if m.stowage is None else parent.o0 + parent.C @ np.asarray(m.stowage, float)
    return DeployingMember(m.name, frame.o0.copy(), np.array([C @ o for o in offs]), np.array(wts, float),
                           C @ E1, mu, m.length, prof,
                           m.deploy.from_length, Khat, Dhat, stow)


def _deploying_set(rows, members, n, stiff) -> DeployingSet:
    mem, xi, w, off, Phi, dPhi, ddPhi, G, dG, ddG = ([] for _ in range(10))
    for row in rows:
        br = row["br"]
        xg, wg = row["xg"], row["wg"]
        zq, wq = _sub_rule(br.order)
        bend = [(k, r, d) for (k, kd, r, d, s) in br.shapes]
        for j in range(len(xg)):
            P = np.zeros((3, n)); dP = np.zeros((3, n)); ddP = np.zeros((3, n))
            g = np.zeros((n, n)); dg = np.zeros((n, n)); ddg = np.zeros((n, n))
            vals = {}
            for (k, r, d) in bend:
                f, f1, f2 = (float(a[0]) for a in shapes.bending(r, np.array([xg[j]])))
                vals[k] = (f1, f2, d, r)
                P[:, k] = d * f; dP[:, k] = d * f1; ddP[:, k] = d * f2
            for (k, rk, dk) in bend:
                for (l, rl, dl) in bend:
                    dd = float(dk @ dl)
                    if dd == 0.0:
                        continue
                    z = zq * xg[j]
                    g[k, l] = dd * float(np.sum(shapes.bending(rk, z)[1] * shapes.bending(rl, z)[1] * wq * xg[j]))
                    f1k, f2k = vals[k][0], vals[k][1]
                    f1l, f2l = vals[l][0], vals[l][1]
                    dg[k, l] = dd * f1k * f1l
                    ddg[k, l] = dd * (f2k * f1l + f1k * f2l)
            for o, wt in zip(row["offs"], row["wts"]):
                mem.append(row["index"]); xi.append(xg[j]); w.append(wg[j] * wt); off.append(o)
                Phi.append(P); dPhi.append(dP); ddPhi.append(ddP); G.append(g); dG.append(dg); ddG.append(ddg)
    arr = np.array
    return DeployingSet(arr(mem, int), arr(xi), arr(w), arr(off), arr(Phi), arr(dPhi), arr(ddPhi),
                        arr(G) if stiff else None, arr(dG) if stiff else None, arr(ddG) if stiff else None)


def _probe(pt, frames, branches, lengths, cen, C_BS, n_u, elastic, stiff) -> PointSet:
    """A massless point (for accelerations) on a fixed-length member or B_c, over the
    field coordinates u (n_u of them)."""
    X = np.asarray(pt.position, float)
    zero_T = np.zeros((3, n_u)); zero_H = np.zeros((3, n_u, n_u))
    if pt.member == CENTRAL and cen.beam is None:
        return PointSet(np.zeros(1), (C_BS @ X)[None], zero_T[None], zero_H[None] if stiff else None)
    fr = frames[pt.member]
    br, xi, off_l = _locate(pt.member, X, branches, lengths)
    x0 = fr.C @ X
    Psi, Th, Ho = _branch_shapes(br, xi, fr.C @ off_l, n_u, stiff)
    Phi, H = _compose(fr, x0, Psi, Ho)
    H = _field_H(H[None], elastic, stiff)
    return PointSet(np.zeros(1), (fr.o0 + x0)[None], Phi[None], H if H is not None or not stiff else zero_H[None])


# --------------------------------------------------------------------------- system modes
def build_system_modes(name: str, masses, positions, shapes, frequencies_hz, damping_ratio: float = 0.0,
                       orbit_spec=None, options=None, *, axes: str = "structure", I_c=None,
                       initial=None, wheels=(), initial_modes=None, spacecraft: Optional[Spacecraft] = None,
                       description: str = "") -> SystemModel:
    """A spacecraft described by m system modes of the whole structure (N_q = 3 + m).

    ``masses`` (N,) [kg], ``positions`` (N, 3) [m] and ``shapes`` (N, 3, m)
    (translation of each point per unit modal coordinate) in the structure's
    frame; ``frequencies_hz`` (m,) the elastic frequencies, rigid-body modes
    removed.  The body frame B has its origin at the undeformed centre of
    mass; its axes are the structure's (``axes = "structure"``) or the
    principal axes of inertia (``"principal"``, ordered and signed to lie
    closest to the structure's).  ``I_c`` (3, 3) [kg m^2] is an optional
    rigid inertia about the centre of mass added to the points' (default 0:
    the points carry all the inertia).  The displacement field is linear
    (stiffening off).  Modal matrices: M_pp = sum m Phi^T Phi,
    K = diag(omega) M_pp diag(omega) (= diag(omega^2) M_pp for shapes that
    are orthogonal in the point metric, which reproduces the frequencies
    exactly), D = diag(2 zeta omega) M_pp likewise.  Coordinates are named
    ``S1 .. Sm``; their unit is that of the shapes (metres of peak
    translation for the FE path, see flexfmu.fem.system).
    """
    m = np.asarray(masses, float)
    X = np.asarray(positions, float)
    S = np.asarray(shapes, float)
    f = np.atleast_1d(np.asarray(frequencies_hz, float))
    if S.ndim == 2:
        S = S[:, :, None]
    problems = []
    if m.ndim != 1 or m.size == 0 or np.any(m < 0) or not np.all(np.isfinite(m)) or m.sum() <= 0:
        problems.append("masses: must be a non-empty (N,) array of finite masses >= 0 with a positive sum")
    if X.shape != (m.size, 3) or not np.all(np.isfinite(X)):
        problems.append(f"positions: must be a finite (N, 3) array, got shape {X.shape}")
    if S.ndim != 3 or S.shape[:2] != (m.size, 3) or not np.all(np.isfinite(S)):
        problems.append(f"shapes: must be a finite (N, 3, m) array, got shape {S.shape}")
    elif f.shape != (S.shape[2],) or np.any(~np.isfinite(f)) or np.any(f <= 0):
        problems.append(f"frequencies_hz: must be {S.shape[2]} finite frequencies > 0, got {f}")
    if not (0.0 <= float(damping_ratio) < 1.0):
        problems.append(f"damping_ratio: must be in [0, 1), got {damping_ratio!r}")
    if axes not in ("structure", "principal"):
        problems.append(f"axes: must be 'structure' or 'principal', got {axes!r}")
    if problems:
        raise ValueError("build_system_modes: " + "; ".join(problems))
    nm = S.shape[2]
    M = float(m.sum())
    cm = (m[:, None] * X).sum(0) / M
    r = X - cm
    P = np.einsum("j,ja,jb->ab", m, r, r)
    J = np.trace(P) * np.eye(3) - P + (np.zeros((3, 3)) if I_c is None else np.asarray(I_c, float))
    R = np.eye(3)                                       # columns: B axes in the structure frame
    if axes == "principal":
        _, V = np.linalg.eigh(J)
        order = []
        for a in range(3):                              # structure axis a -> closest free eigenvector
            cand = [k for k in range(3) if k not in order]
            order.append(max(cand, key=lambda k: abs(V[a, k])))
        V = V[:, order]
        V = V * np.sign(np.diag(V))
        if np.linalg.det(V) < 0:
            V[:, 2] *= -1
        R = V
    rho0 = r @ R
    Phi = np.einsum("ab,jak->jbk", R, S)
    Mpp = np.einsum("j,jak,jal->kl", m, Phi, Phi)
    w = 2.0 * np.pi * f
    K = w[:, None] * Mpp * w[None, :]
    D = float(damping_ratio) * (w[:, None] + w[None, :]) * Mpp      # = diag(2 zeta omega) M_pp if diagonal
    coords = [Coordinate(f"S{k + 1}", "system", "system", k + 1) for k in range(nm)]
    if spacecraft is None:
        if options is not None and options.stiffening:
            options = dataclasses.replace(options, stiffening=False)     # linear field only

        spacecraft = Spacecraft(name=name, central=None, wheels=tuple(wheels),
                                orbit=orbit_spec if orbit_spec is not None else OrbitSpec(period=5400.0),
                                initial=initial if initial is not None else Initial(),
                                options=options if options is not None else Options(stiffening=False),
                                system_modes=SystemModes(stage=name, count=nm, damping_ratio=float(damping_ratio),
                                                         axes=axes),
                                description=description)
    opts = spacecraft.options
    wl = spacecraft.wheels
    layout = StateLayout(tuple(coords), tuple(w_.name for w_ in wl))
    p0 = np.zeros(nm)
    if initial_modes is not None and len(initial_modes):
        p0[:] = np.asarray(initial_modes, float)
    wa = np.array([R.T @ (np.asarray(w_.axis, float) / np.linalg.norm(w_.axis)) for w_ in wl]).reshape(-1, 3)
    Ic = np.zeros((3, 3)) if I_c is None else R.T @ np.asarray(I_c, float) @ R
    return SystemModel(
        spacecraft=spacecraft, layout=layout, mass=M, I_c=Ic,
        static=PointSet(m.copy(), rho0, Phi, None), deploying=(), deploy_points=None, K=K, D=D,
        wheel_axes=wa, wheel_J=np.array([w_.inertia for w_ in wl], float),
        wheel_torque_mode=np.array([w_.mode == "torque" for w_ in wl], bool),
        gravity=opts.gravity, stiffening=False, C_BS=R.T, tips={}, probes={}, member_lengths={},
        p0=p0, pdot0=np.zeros(nm),
    )


def build_from_stage(sc: Spacecraft) -> SystemModel:
    """The system-mode model of a spacecraft with ``[system_modes]``: the
    stage's lumped-mass FE modes (flexfmu.fem.system), the first ``count``
    elastic ones, each scaled to a peak nodal translation of 1 m."""
    from ..config.stages import load_stage_model  # lazy: the stage reader and the FE model, only for [system_modes]
    from ..fem.system import lumped_modes, point_set  # lazy: the FE model (flexfmu.fem), only for [system_modes]

    spec = sc.system_modes
    st = load_stage_model(spec.stage, element_length=spec.element_length)
    mg = [g for g in st.member_group]
    pg = [""] * len(st.structure.point_masses)
    for g, (_, pi) in st.groups.items():
        for i in pi:
            pg[i] = g
    lm = lumped_modes(st.structure, spec.count + 6, member_group=mg, mass_group=pg)
    el = lm.elastic[:spec.count]
    if el.size < spec.count:
        raise ValueError(f"system_modes.count: stage {st.name!r} gives only {el.size} elastic modes")
    m, X, Sh, _ = point_set(lm, el)
    full = lm.full_shapes[:, el]
    peak = np.array([np.max(np.linalg.norm(full[:, k].reshape(-1, 6)[:, :3], axis=1)) for k in range(el.size)])
    Sh = Sh / peak[None, None, :]
    return build_system_modes(st.name, m, X, Sh, lm.frequency_hz[el], spec.damping_ratio, sc.orbit, sc.options,
                              axes=spec.axes, initial_modes=spec.initial_modes or None, spacecraft=sc)
