r"""Element matrices: Timoshenko beam plane, 3-D frame, lumped mass, rigid offset.

All functions return dense ``numpy`` arrays in SI units (N/m, N, N m/rad ...
for stiffness; kg, kg m, kg m^2 for mass).  Nothing here knows about meshes
or global numbering; see :mod:`flexfmu.fem.assembly` for that.

Beam element choice
-------------------
The bending element is the two-node Timoshenko element with
**interdependent interpolation** (IIE) of Friedman & Kosmatka (1993), "An
improved two-node Timoshenko beam finite element", Computers & Structures
47(3), 473-481.  The transverse displacement w is cubic and the section
rotation theta quadratic, the coefficients being tied together so that both
homogeneous Timoshenko equations

.. math:: (k G A (w' - \theta))' = 0, \qquad E I \theta'' + k G A (w' - \theta) = 0

hold inside the element.  With the shear parameter
:math:`\phi = 12 E I / (k G A L^2)` this gives

* a stiffness matrix equal to the *exact* Timoshenko stiffness matrix
  (Przemieniecki 1968, "Theory of Matrix Structural Analysis", Ch. 5,
  beam element including shear deformation), hence free of shear locking
  for any slenderness and nodally exact in statics;
* a consistent mass matrix (translational plus rotary part) built from the
  same functions (Friedman & Kosmatka 1993, mass matrices M_rhoA, M_rhoI);
* for :math:`k G A \to \infty` (``phi = 0``) exactly the Hermite-cubic
  Euler-Bernoulli element: stiffness EI/L^3 [12 6L -12 6L; ...] and the
  consistent mass rhoA L/420 [156 22L 54 -13L; ...] plus the rotary-inertia
  matrix rhoI/(30 L) [36 3L -36 3L; ...] (Przemieniecki 1968, Ch. 11,
  inertia properties of elements; Cook, Malkus, Plesha & Witt 2002,
  "Concepts and Applications of Finite Element Analysis", 4th ed., Ch. 11).

It was preferred over linear interpolation with reduced (one-point) shear
integration (Reddy, "An Introduction to the Finite Element Method", 3rd ed.,
Ch. 5, Timoshenko beam elements) because that element needs many elements
even for slender members (its bending part is only linear, frequency error
O(h^2) with a large constant), while the IIE element is exact in statics,
reduces *exactly* to the Hermite element in the slender limit and keeps
two nodes and four DOFs per plane.

Expected frequency convergence (consistent mass, h = element length):

* shear-rigid limit (phi = 0, Hermite cubic): relative frequency error
  O(h^4) - the Rayleigh-Ritz eigenvalue estimate O(h^(2(k+1-m))) with
  polynomial degree k = 3 and energy order m = 2 (Strang & Fix 1973, "An
  Analysis of the Finite Element Method", Ch. 6).  Rotary inertia does not
  change this.
* with shear flexibility (phi > 0): asymptotically O(h^2).  The shear
  strain gamma = w' - theta of the IIE trial space is constant in each
  element, so its best approximation error is O(h) and the eigenvalue
  (energy) error O(h^2); the constant is proportional to the share of
  shear energy in the mode, so slender members still see the h^4
  behaviour on practical meshes.

Both rates are measured in ``tests/fem`` (cantilever Euler-Bernoulli: 4.0;
simply supported Timoshenko beam with L/h = 5: 2.0).  Frequencies converge
from above.

Sign conventions
----------------
Per bending plane the element DOFs are ``(w1, theta1, w2, theta2)`` with
theta the rotation of the cross-section, positive in the sense of dw/dx
(shear strain gamma = w' - theta).  In the 3-D frame element the x-y plane
uses ``(v, rz)`` (rz = +dv/dx in the shear-rigid limit) and the x-z plane
``(w, ry)`` with ry = -dw/dx, as in Przemieniecki (1968), Ch. 4 (the
12 x 12 beam-element stiffness).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..problems import FEMError, Problems
from .plate import PlateStrip, chordwise_limit_hz, plate_strip_section
from .sections import BeamSection

__all__ = [
    "shear_parameter",
    "interdependent_shape_functions",
    "timoshenko_stiffness",
    "timoshenko_mass",
    "bar_stiffness",
    "bar_mass",
    "frame_local_stiffness",
    "frame_local_mass",
    "frame_rotation",
    "frame_transformation",
    "frame_matrices",
    "point_mass_matrix",
    "rigid_offset_transformation",
    "offset_point_mass_matrix",
    "PlateStrip",
    "plate_strip_section",
    "chordwise_limit_hz",
]

#: Local DOF indices of the x-y bending plane (v1, rz1, v2, rz2) in the 12-DOF frame.
PLANE_XY = (1, 5, 7, 11)
#: Local DOF indices of the x-z bending plane (w1, ry1, w2, ry2) in the 12-DOF frame.
PLANE_XZ = (2, 4, 8, 10)
#: Sign change theta = -ry for the x-z plane.
_XZ_SIGN = np.array([1.0, -1.0, 1.0, -1.0])


# ---------------------------------------------------------------------------
# Timoshenko beam, one bending plane
# ---------------------------------------------------------------------------

def shear_parameter(length: float, EI: float, kGA: float) -> float:
    """Shear-deformation parameter phi = 12 E I / (k G A L^2) [-].

    ``length`` L [m], ``EI`` [N m^2], ``kGA`` [N]; ``kGA = inf`` gives 0
    (Euler-Bernoulli).  Friedman & Kosmatka (1993), definition of phi;
    Przemieniecki (1968), Ch. 5 (there Phi).
    """
    if math.isinf(kGA):
        return 0.0
    return 12.0 * EI / (kGA * length * length)


def interdependent_shape_functions(xi, length: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """Friedman-Kosmatka interdependent shape functions at ``xi = x / L``.

    Returns ``(N_w, N_theta)``, each of shape ``xi.shape + (4,)``, such that
    ``w(x) = N_w @ [w1, theta1, w2, theta2]`` [m] and
    ``theta(x) = N_theta @ [w1, theta1, w2, theta2]`` [rad].  ``length`` L
    [m], ``phi`` the shear parameter (:func:`shear_parameter`)::

        N_w1 = (2 xi^3 - 3 xi^2 - phi xi + 1 + phi) / (1 + phi)
        N_w2 = L (xi^3 - (2 + phi/2) xi^2 + (1 + phi/2) xi) / (1 + phi)
        N_w3 = -(2 xi^3 - 3 xi^2 - phi xi) / (1 + phi)
        N_w4 = L (xi^3 - (1 - phi/2) xi^2 - (phi/2) xi) / (1 + phi)
        N_t1 = 6 (xi^2 - xi) / ((1 + phi) L)
        N_t2 = (3 xi^2 - (4 + phi) xi + 1 + phi) / (1 + phi)
        N_t3 = -6 (xi^2 - xi) / ((1 + phi) L)
        N_t4 = (3 xi^2 - (2 - phi) xi) / (1 + phi)

    For phi = 0 these are the Hermite cubics and their derivatives.
    """
    xi = np.asarray(xi, dtype=float)
    L = float(length)
    c = 1.0 / (1.0 + phi)
    x2, x3 = xi * xi, xi * xi * xi
    nw = np.stack([
        c * (2 * x3 - 3 * x2 - phi * xi + 1 + phi),
        c * L * (x3 - (2 + phi / 2) * x2 + (1 + phi / 2) * xi),
        -c * (2 * x3 - 3 * x2 - phi * xi),
        c * L * (x3 - (1 - phi / 2) * x2 - (phi / 2) * xi),
    ], axis=-1)
    nt = np.stack([
        6 * c / L * (x2 - xi),
        c * (3 * x2 - (4 + phi) * xi + 1 + phi),
        -6 * c / L * (x2 - xi),
        c * (3 * x2 - (2 - phi) * xi),
    ], axis=-1)
    return nw, nt


def _check_plane(owner: str, length: float, EI: float, kGA: float) -> None:
    p = Problems(owner)
    p.positive("length", length)
    p.positive("EI", EI)
    p.positive("kGA", kGA, allow_inf=True)
    p.raise_if_any()


def timoshenko_stiffness(length: float, EI: float, kGA: float = math.inf) -> np.ndarray:
    """4 x 4 stiffness of the two-node Timoshenko beam in one plane.

    DOFs ``(w1, theta1, w2, theta2)`` [m, rad]; ``length`` L [m], ``EI``
    [N m^2], ``kGA`` effective shear rigidity [N] (``inf`` = Euler-Bernoulli).
    Exact Timoshenko stiffness (Przemieniecki 1968, Ch. 5; identical to
    Friedman & Kosmatka 1993)::

        K = EI / ((1 + phi) L^3) [[ 12,           6L,  -12,           6L],
                                  [ 6L, (4 + phi)L^2,  -6L, (2 - phi)L^2],
                                  [-12,          -6L,   12,          -6L],
                                  [ 6L, (2 - phi)L^2,  -6L, (4 + phi)L^2]]

    Units of the entries: N/m, N/rad, N m/rad.
    """
    _check_plane("timoshenko_stiffness", length, EI, kGA)
    L = float(length)
    phi = shear_parameter(L, EI, kGA)
    a = (4.0 + phi) * L * L
    b = (2.0 - phi) * L * L
    k = np.array([
        [12.0, 6 * L, -12.0, 6 * L],
        [6 * L, a, -6 * L, b],
        [-12.0, -6 * L, 12.0, -6 * L],
        [6 * L, b, -6 * L, a],
    ])
    return EI / ((1.0 + phi) * L ** 3) * k


def timoshenko_mass(length: float, EI: float, kGA: float, mass_per_length: float,
                    rotary_inertia: float = 0.0) -> np.ndarray:
    """4 x 4 consistent mass of the two-node Timoshenko beam in one plane.

    DOFs ``(w1, theta1, w2, theta2)``; ``length`` L [m], ``EI`` [N m^2],
    ``kGA`` [N] (enter through phi), ``mass_per_length`` rho A [kg/m],
    ``rotary_inertia`` rho I [kg m].  M = M_rhoA + M_rhoI of Friedman &
    Kosmatka (1993), the integrals of rho A N_w^T N_w and rho I N_t^T N_t::

        M_rhoA = rhoA L / (210 (1+phi)^2) *
          [[70phi^2+147phi+78, (35phi^2+77phi+44)L/4, 35phi^2+63phi+27, -(35phi^2+63phi+26)L/4],
           [.,  (7phi^2+14phi+8)L^2/4, (35phi^2+63phi+26)L/4, -(7phi^2+14phi+6)L^2/4],
           [.,  .,  70phi^2+147phi+78, -(35phi^2+77phi+44)L/4],
           [.,  .,  .,  (7phi^2+14phi+8)L^2/4]]
        M_rhoI = rhoI / (30 (1+phi)^2 L) *
          [[36, -(15phi-3)L, -36, -(15phi-3)L],
           [.,  (10phi^2+5phi+4)L^2, (15phi-3)L, (5phi^2-5phi-1)L^2],
           [.,  .,  36, (15phi-3)L],
           [.,  .,  .,  (10phi^2+5phi+4)L^2]]

    For phi = 0 this is rhoA L/420 [156 22L 54 -13L; ...] + rhoI/(30L)
    [36 3L -36 3L; ...] (Przemieniecki 1968, Ch. 11).  Units kg, kg m, kg m^2.
    """
    _check_plane("timoshenko_mass", length, EI, kGA)
    p = Problems("timoshenko_mass")
    p.non_negative("mass_per_length", mass_per_length)
    p.non_negative("rotary_inertia", rotary_inertia)
    p.raise_if_any()
    L = float(length)
    f = shear_parameter(L, EI, kGA)
    f2 = f * f
    a11 = 70 * f2 + 147 * f + 78
    a12 = (35 * f2 + 77 * f + 44) * L / 4
    a13 = 35 * f2 + 63 * f + 27
    a14 = (35 * f2 + 63 * f + 26) * L / 4
    a22 = (7 * f2 + 14 * f + 8) * L * L / 4
    a24 = (7 * f2 + 14 * f + 6) * L * L / 4
    m_t = np.array([
        [a11, a12, a13, -a14],
        [a12, a22, a14, -a24],
        [a13, a14, a11, -a12],
        [-a14, -a24, -a12, a22],
    ]) * (mass_per_length * L / (210.0 * (1 + f) ** 2))
    b12 = (15 * f - 3) * L
    b22 = (10 * f2 + 5 * f + 4) * L * L
    b24 = (5 * f2 - 5 * f - 1) * L * L
    m_r = np.array([
        [36.0, -b12, -36.0, -b12],
        [-b12, b22, b12, b24],
        [-36.0, b12, 36.0, b12],
        [-b12, b24, b12, b22],
    ]) * (rotary_inertia / (30.0 * (1 + f) ** 2 * L))
    return m_t + m_r


# ---------------------------------------------------------------------------
# Bar (axial or torsion), linear interpolation
# ---------------------------------------------------------------------------

def bar_stiffness(length: float, rigidity: float) -> np.ndarray:
    """2 x 2 stiffness ``rigidity / L [[1, -1], [-1, 1]]`` of a linear bar.

    Axial: ``rigidity`` = EA [N], entries N/m.  Torsion: ``rigidity`` = GJ
    [N m^2], entries N m/rad (Przemieniecki 1968, Ch. 4).
    """
    p = Problems("bar_stiffness")
    p.positive("length", length)
    p.positive("rigidity", rigidity)
    p.raise_if_any()
    return rigidity / length * np.array([[1.0, -1.0], [-1.0, 1.0]])


def bar_mass(length: float, inertia_per_length: float) -> np.ndarray:
    """2 x 2 consistent mass ``mu L / 6 [[2, 1], [1, 2]]`` of a linear bar.

    Axial: ``inertia_per_length`` mu = rho A [kg/m], entries kg.  Torsion:
    mu = rho I_p [kg m], entries kg m^2 (Przemieniecki 1968, Ch. 11; Cook et
    al. 2002, Ch. 11).  Frequencies of linear bars converge as O(h^2).
    """
    p = Problems("bar_mass")
    p.positive("length", length)
    p.non_negative("inertia_per_length", inertia_per_length)
    p.raise_if_any()
    return inertia_per_length * length / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])


# ---------------------------------------------------------------------------
# 3-D frame element (12 DOF)
# ---------------------------------------------------------------------------

def frame_local_stiffness(length: float, section: BeamSection) -> np.ndarray:
    """12 x 12 stiffness of the 3-D Timoshenko frame element in local axes.

    Local DOF order ``[u, v, w, rx, ry, rz]`` at node i then node j (m, rad).
    Axial EA and torsion GJ by :func:`bar_stiffness`; bending in the x-y plane
    (v, rz) with ``EI_z, kGA_y`` and in the x-z plane (w, ry) with
    ``EI_y, kGA_z`` by :func:`timoshenko_stiffness` (ry = -dw/dx sign
    change).  Przemieniecki (1968), Ch. 4 and 5.  ``length`` in m.
    """
    k = np.zeros((12, 12))
    ka = bar_stiffness(length, section.EA)
    kt = bar_stiffness(length, section.GJ)
    k[np.ix_((0, 6), (0, 6))] = ka
    k[np.ix_((3, 9), (3, 9))] = kt
    k[np.ix_(PLANE_XY, PLANE_XY)] = timoshenko_stiffness(length, section.EI_z, section.kGA_y)
    kz = timoshenko_stiffness(length, section.EI_y, section.kGA_z)
    k[np.ix_(PLANE_XZ, PLANE_XZ)] = _XZ_SIGN[:, None] * kz * _XZ_SIGN[None, :]
    return k


def frame_local_mass(length: float, section: BeamSection) -> np.ndarray:
    """12 x 12 consistent mass of the 3-D Timoshenko frame element, local axes.

    Same DOF order as :func:`frame_local_stiffness`.  Axial: rho A L/6
    [[2, 1], [1, 2]]; torsion: rho I_p L/6 [[2, 1], [1, 2]] with
    ``polar_inertia`` rho I_p [kg m]; bending: :func:`timoshenko_mass` with
    (``EI_z``, ``kGA_y``, ``rotary_inertia_z``) in x-y and (``EI_y``,
    ``kGA_z``, ``rotary_inertia_y``) in x-z.  Units kg, kg m, kg m^2.
    """
    m = np.zeros((12, 12))
    m[np.ix_((0, 6), (0, 6))] = bar_mass(length, section.mass_per_length)
    m[np.ix_((3, 9), (3, 9))] = bar_mass(length, section.polar_inertia)
    m[np.ix_(PLANE_XY, PLANE_XY)] = timoshenko_mass(
        length, section.EI_z, section.kGA_y, section.mass_per_length, section.rotary_inertia_z)
    mz = timoshenko_mass(length, section.EI_y, section.kGA_z, section.mass_per_length,
                         section.rotary_inertia_y)
    m[np.ix_(PLANE_XZ, PLANE_XZ)] = _XZ_SIGN[:, None] * mz * _XZ_SIGN[None, :]
    return m


def frame_rotation(x_i: Sequence[float], x_j: Sequence[float],
                   orientation: Sequence[float]) -> np.ndarray:
    """3 x 3 rotation R whose rows are the local axes in global coordinates.

    ``x_i``, ``x_j``: node positions [m]; ``orientation``: any vector [-]
    lying in the local x-y plane on the +y side (the "v vector" of
    NASTRAN CBAR/CBEAM).  Local x = (x_j - x_i)/|x_j - x_i|,
    z = x cross v / |x cross v|, y = z cross x (Przemieniecki 1968, Ch. 6,
    transformation of coordinates).  A local vector a_l = R a_g.
    Raises FEMError if the nodes coincide or v is parallel to the axis.
    """
    xi = np.asarray(x_i, dtype=float)
    xj = np.asarray(x_j, dtype=float)
    v = np.asarray(orientation, dtype=float)
    p = Problems("frame_rotation")
    d = xj - xi
    length = float(np.linalg.norm(d))
    if not np.all(np.isfinite(d)) or length == 0.0:
        p.add("x_j", "must differ from x_i (zero-length element)")
        p.raise_if_any()
    ex = d / length
    nv = float(np.linalg.norm(v))
    if v.shape != (3,) or not np.all(np.isfinite(v)) or nv == 0.0:
        p.add("orientation", f"must be a finite non-zero 3-vector, got {orientation!r}")
        p.raise_if_any()
    ez = np.cross(ex, v / nv)
    s = float(np.linalg.norm(ez))
    if s < 1e-8:
        p.add("orientation", f"{tuple(v)} is parallel to the element axis {tuple(ex)}")
        p.raise_if_any()
    ez /= s
    ey = np.cross(ez, ex)
    return np.vstack([ex, ey, ez])


def frame_transformation(rotation: np.ndarray) -> np.ndarray:
    """12 x 12 block-diagonal transformation diag(R, R, R, R).

    Local DOFs u_l = T u_g; element matrices transform as K_g = T^T K_l T
    (Przemieniecki 1968, Ch. 6).
    """
    t = np.zeros((12, 12))
    for b in range(4):
        t[3 * b:3 * b + 3, 3 * b:3 * b + 3] = rotation
    return t


def frame_matrices(x_i: Sequence[float], x_j: Sequence[float], section: BeamSection,
                   orientation: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Global 12 x 12 ``(K, M)`` of a frame element between two nodes.

    Global DOF order ``[ux, uy, uz, rx, ry, rz]`` at node i then node j
    [m, rad].  ``x_i``, ``x_j`` node positions [m]; ``orientation`` see
    :func:`frame_rotation`.
    """
    r = frame_rotation(x_i, x_j, orientation)
    length = float(np.linalg.norm(np.asarray(x_j, float) - np.asarray(x_i, float)))
    t = frame_transformation(r)
    k = t.T @ frame_local_stiffness(length, section) @ t
    m = t.T @ frame_local_mass(length, section) @ t
    return k, m


# ---------------------------------------------------------------------------
# Lumped mass and rigid offset
# ---------------------------------------------------------------------------

def _skew(r: np.ndarray) -> np.ndarray:
    """Matrix S(r) with S(r) a = r x a."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def _inertia_array(inertia, p: Problems, name: str = "inertia") -> np.ndarray | None:
    if inertia is None:
        return np.zeros((3, 3))
    try:
        j = np.asarray(inertia, dtype=float)
    except (TypeError, ValueError):
        p.add(name, "must be a 3 x 3 array of real numbers")
        return None
    if j.shape != (3, 3) or not np.all(np.isfinite(j)):
        p.add(name, f"must be a finite 3 x 3 array, got shape {j.shape}")
        return None
    scale = max(1.0, float(np.abs(j).max()))
    if not np.allclose(j, j.T, rtol=0.0, atol=1e-12 * scale):
        p.add(name, "must be symmetric")
        return None
    if np.linalg.eigvalsh(j).min() < -1e-12 * scale:
        p.add(name, "must be positive semi-definite")
        return None
    return j


def point_mass_matrix(mass: float, inertia=None) -> np.ndarray:
    """6 x 6 lumped mass ``diag(m I3, J)`` of a rigid body at its centre of mass.

    ``mass`` m [kg]; ``inertia`` J [kg m^2], 3 x 3 symmetric positive
    semi-definite inertia tensor about the centre of mass in global axes
    (``None`` = 0).  DOFs ``[ux, uy, uz, rx, ry, rz]`` of the body's
    centre of mass (Cook et al. 2002, Ch. 11, lumped mass).
    """
    p = Problems("point_mass_matrix")
    p.non_negative("mass", mass)
    j = _inertia_array(inertia, p)
    p.raise_if_any()
    out = np.zeros((6, 6))
    out[:3, :3] = float(mass) * np.eye(3)
    out[3:, 3:] = j
    return out


def rigid_offset_transformation(offset: Sequence[float]) -> np.ndarray:
    """6 x 6 rigid-link transformation from a node to a point at ``offset``.

    ``offset`` r = x_point - x_node [m], global axes.  Small rigid motion:
    u_point = u_node + theta_node x r, theta_point = theta_node, i.e.

        [u_p; theta_p] = [[I, -S(r)], [0, I]] [u_n; theta_n]

    with S(r) a = r x a (rigid link / eccentric connection by explicit
    transformation; Cook et al. 2002, Ch. 9, constraints).
    """
    r = np.asarray(offset, dtype=float)
    if r.shape != (3,) or not np.all(np.isfinite(r)):
        raise FEMError("rigid_offset_transformation", [("offset", f"must be a finite 3-vector, got {offset!r}")])
    t = np.eye(6)
    t[:3, 3:] = -_skew(r)
    return t


def offset_point_mass_matrix(mass: float, inertia, offset: Sequence[float]) -> np.ndarray:
    """6 x 6 mass matrix at a node of a rigid body whose CoM sits at ``offset``.

    ``M_node = T^T diag(m I, J) T`` with T = :func:`rigid_offset_transformation`;
    the rotational block becomes J + m (|r|^2 I - r r^T) (parallel-axis
    theorem) and the coupling blocks m S(r)^T, m S(r).  ``mass`` [kg],
    ``inertia`` [kg m^2] about the CoM, ``offset`` [m].
    """
    t = rigid_offset_transformation(offset)
    return t.T @ point_mass_matrix(mass, inertia) @ t
