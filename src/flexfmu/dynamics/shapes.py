"""Admissible shape functions in the length fraction xi = s / l, and quadrature.

Bending shapes are the eigenfunctions of the uniform clamped-free
Euler-Bernoulli beam (Blevins, *Formulas for Natural Frequency and Mode
Shape*, Table 8-1, case 3):

    phi_r(xi) = cosh(b xi) - cos(b xi) - sigma_r (sinh(b xi) - sin(b xi)),
    sigma_r = (cosh b + cos b) / (sinh b + sin b),   1 + cos b cosh b = 0,

normalised to phi_r(1) = 1, so a bending coordinate equals the tip deflection
[m] it produces.  For non-uniform members they serve as Rayleigh-Ritz
admissible functions (they satisfy the geometric boundary conditions
phi(0) = phi'(0) = 0).  Torsion and axial shapes are the clamped-free string
shapes sin((2r - 1) pi xi / 2), also tip-normalised.

All derivatives are with respect to xi (dimensionless); divide by l^k for
derivatives with respect to arc length.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=None)
def cantilever_beta(r: int) -> float:
    """r-th root (r >= 1) of 1 + cos(b) cosh(b) = 0 (b_1 = 1.8751...)."""
    if r < 1:
        raise ValueError(f"mode index r must be >= 1, got {r}")
    guess = (2 * r - 1) * np.pi / 2
    # cos b cosh b + 1 scaled by exp(-b) to stay finite for large b
    f = lambda b: math.cos(b) * (1 + math.exp(-2 * b)) / 2 + math.exp(-b)
    # bisection to the last bit (no scipy.optimize: its import is a third of a short run's wall)
    lo, hi = guess - 0.6, guess + 0.6
    f_lo = f(lo)
    if f_lo * f(hi) > 0:                          # pragma: no cover - the bracket holds for every r >= 1
        raise ArithmeticError(f"cantilever_beta({r}): no sign change in [{lo}, {hi}]")
    while True:
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):                       # adjacent doubles: converged
            return mid
        f_mid = f(mid)
        if f_mid == 0.0:
            return mid
        if (f_mid < 0) == (f_lo < 0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid


def _bending_raw(r: int, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """phi, phi', phi'' (w.r.t. xi) of the r-th cantilever mode, unnormalised.

    Written with decaying exponentials so that it stays accurate for large r:
    cosh x - sigma sinh x = ((1 - sigma) e^x + (1 + sigma) e^-x) / 2 and
    1 - sigma = (sin b - cos b - e^-b) / (sinh b + sin b).
    """
    b = cantilever_beta(r)
    eb = np.exp(-b)
    sinh_b = (1 - eb * eb) / (2 * eb)
    one_minus_sigma = (np.sin(b) - np.cos(b) - eb) / (sinh_b + np.sin(b))
    sigma = 1 - one_minus_sigma
    x = b * xi
    # (1 - sigma) e^x = one_minus_sigma * exp(x): bounded since one_minus_sigma ~ e^-b
    ep = one_minus_sigma * np.exp(x)
    em = (1 + sigma) * np.exp(-x)
    ch_sh = 0.5 * (ep + em)          # cosh x - sigma sinh x
    sh_ch = 0.5 * (ep - em)          # sinh x - sigma cosh x  (its derivative pair)
    c, s = np.cos(x), np.sin(x)
    phi = ch_sh - c + sigma * s
    d1 = b * (sh_ch + s + sigma * c)
    d2 = b * b * (ch_sh + c - sigma * s)
    return phi, d1, d2


@lru_cache(maxsize=None)
def _bending_tip(r: int) -> float:
    return float(_bending_raw(r, np.array([1.0]))[0][0])


def bending(r: int, xi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tip-normalised r-th clamped-free bending shape: (phi, phi_xi, phi_xixi)."""
    xi = np.asarray(xi, dtype=float)
    phi, d1, d2 = _bending_raw(r, xi)
    tip = _bending_tip(r)
    return phi / tip, d1 / tip, d2 / tip


def string(r: int, xi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tip-normalised clamped-free torsion/axial shape sin((2r-1) pi xi / 2)."""
    xi = np.asarray(xi, dtype=float)
    k = (2 * r - 1) * np.pi / 2
    sign = (-1.0) ** (r + 1)
    return sign * np.sin(k * xi), sign * k * np.cos(k * xi), -sign * k * k * np.sin(k * xi)


def gauss01(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on [0, 1] (weights sum to 1); fresh arrays."""
    x, w = _gauss01(int(n))
    return x.copy(), w.copy()


@lru_cache(maxsize=None)
def _gauss01(n: int) -> tuple[np.ndarray, np.ndarray]:
    # cached: a build asks for the same few rules hundreds of times (a rule is ~0.5 ms)
    x, w = leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def leggauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on [-1, 1] for ``n`` >= 1 points: the algorithm and
    operations of numpy.polynomial.legendre.leggauss (numpy 2.4; equal to the last bit there),
    without importing numpy.polynomial, ~3 ms of every process that builds a model.  The
    eigenvalues of the symmetric companion matrix of P_n, one Newton step, weights
    1 / (P_{n-1}(x) P_n'(x)) scaled to sum to 2, both symmetrised."""
    n = int(n)
    if n < 1:
        raise ValueError(f"leggauss: n must be an integer >= 1, got {n}")
    c = np.zeros(n + 1)
    c[-1] = 1.0                                     # the Legendre series of P_n
    if n == 1:
        x = np.array([-c[0] / c[1]])
    else:
        scl = 1.0 / np.sqrt(2 * np.arange(n) + 1)
        off = np.arange(1, n) * scl[:n - 1] * scl[1:n]
        m = np.zeros((n, n))
        m.reshape(-1)[1::n + 1] = off
        m.reshape(-1)[n::n + 1] = off
        x = np.linalg.eigvalsh(m)
    dy = _legval(x, c)
    df = _legval(x, _legder(c))
    x = x - dy / df
    fm = _legval(x, c[1:])
    fm = fm / np.abs(fm).max()
    df = df / np.abs(df).max()
    w = 1 / (fm * df)
    w = (w + w[::-1]) / 2
    x = (x - x[::-1]) / 2
    w = w * (2.0 / w.sum())
    return x, w


def _legval(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """sum_k c_k P_k(x) by Clenshaw's recurrence (numpy.polynomial.legendre.legval's operations)."""
    if len(c) == 1:
        return c[0] + 0 * x
    if len(c) == 2:
        return c[0] + c[1] * x
    nd = len(c)
    c0, c1 = c[-2], c[-1]
    for i in range(3, len(c) + 1):
        tmp = c0
        nd = nd - 1
        c0 = c[-i] - c1 * ((nd - 1) / nd)
        c1 = tmp + c1 * x * ((2 * nd - 1) / nd)
    return c0 + c1 * x


def _legder(c: np.ndarray) -> np.ndarray:
    """The Legendre series of the derivative of sum_k c_k P_k (numpy's legder, once)."""
    c = np.array(c, dtype=float)
    n = len(c) - 1
    if n == 0:
        return c[:1] * 0
    der = np.empty(n)
    for j in range(n, 2, -1):
        der[j - 1] = (2 * j - 1) * c[j]
        c[j - 2] += c[j]
    if n > 1:
        der[1] = 3 * c[2]
    der[0] = c[1]
    return der


def points_for_order(order: int) -> int:
    """Fewest Gauss points on [0, 1] that resolve the shape functions up to ``order``.

    A product phi_r phi_s (or phi_r'' phi_s'') oscillates like cos(2 beta_r xi)
    with beta_r ~ (r - 1/2) pi, and an n-point rule integrates it only once n
    exceeds about beta_r; below that the modal mass matrix of r shapes becomes
    singular (12 shapes on 12 points: condition number 8e7, frequencies off by
    a factor 1800; that made ``modes.z = 12`` blow up).  2 r + 4 points give the
    clamped-free modal mass matrix to < 1e-6 relative and the frequencies to
    < 1e-10 for every r <= 12 (measured; tests/catalogue/test_numerics.py).
    """
    return 2 * int(order) + 4


def cumulative_slope_products(xi: np.ndarray, d1_fun, nsub: int = 16) -> np.ndarray:
    """G_kl(xi) = int_0^xi phi_k'(z) phi_l'(z) dz for shape derivative callables.

    ``d1_fun(z)`` returns an array (m, len(z)) of the shape derivatives.
    Integrated with Gauss-Legendre on [0, xi_j] per point (exact to machine
    precision for these smooth shapes).  Returns (len(xi), m, m).
    """
    zq, wq = gauss01(nsub)
    out = []
    for x in np.atleast_1d(xi):
        z = zq * x
        d = d1_fun(z)                       # (m, nq)
        out.append((d * (wq * x)) @ d.T)
    return np.array(out)


class HermiteShape:
    """A shape known at nodes xi_i by value w_i and slope dw/dxi, interpolated
    by cubic Hermite polynomials per element (the Euler-Bernoulli element's own
    interpolation); callable like :func:`bending` (phi, phi_xi, phi_xixi)."""

    def __init__(self, nodes: np.ndarray, w: np.ndarray, slope: np.ndarray):
        self.x = np.asarray(nodes, float)
        self.w = np.asarray(w, float)
        self.s = np.asarray(slope, float)

    def __call__(self, xi):
        xi = np.asarray(xi, dtype=float)
        flat = np.atleast_1d(xi)
        e = np.clip(np.searchsorted(self.x, flat, side="right") - 1, 0, self.x.size - 2)
        a, b = self.x[e], self.x[e + 1]
        h = b - a
        s = (flat - a) / h
        w0, w1, t0, t1 = self.w[e], self.w[e + 1], self.s[e], self.s[e + 1]
        H = (1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3), 3 * s**2 - 2 * s**3, h * (-s**2 + s**3))
        dH = (-6 * s + 6 * s**2, h * (1 - 4 * s + 3 * s**2), 6 * s - 6 * s**2, h * (-2 * s + 3 * s**2))
        ddH = (-6 + 12 * s, h * (-4 + 6 * s), 6 - 12 * s, h * (-2 + 6 * s))
        f = H[0] * w0 + H[1] * t0 + H[2] * w1 + H[3] * t1
        d1 = (dH[0] * w0 + dH[1] * t0 + dH[2] * w1 + dH[3] * t1) / h
        d2 = (ddH[0] * w0 + ddH[1] * t0 + ddH[2] * w1 + ddH[3] * t1) / (h * h)
        shape = np.shape(xi)
        return f.reshape(shape), d1.reshape(shape), d2.reshape(shape)


def fe_cantilever_shapes(mass_per_length, EI, count: int, elements: int = 60) -> list[HermiteShape]:
    """The first ``count`` clamped-free modes of a non-uniform Euler-Bernoulli
    member (``mass_per_length``, ``EI``: callables of xi), by finite elements
    (flexfmu.fem Hermite elements on a unit length: shapes are length-free),
    tip-normalised.  They replace the uniform-beam eigenfunctions as
    admissible functions (component-mode synthesis with FE component modes)."""
    from scipy.linalg import eigh

    from ..fem.elements import timoshenko_mass, timoshenko_stiffness  # lazy: flexfmu.fem, only for non-uniform members

    x = np.linspace(0.0, 1.0, elements + 1)
    nd = 2 * (elements + 1)
    K = np.zeros((nd, nd))
    M = np.zeros((nd, nd))
    mid = 0.5 * (x[1:] + x[:-1])
    mu = np.asarray(mass_per_length(mid), float)
    ei = np.asarray(EI(mid), float)
    h = 1.0 / elements
    for e in range(elements):
        sl = slice(2 * e, 2 * e + 4)
        K[sl, sl] += timoshenko_stiffness(h, float(ei[e]))
        M[sl, sl] += timoshenko_mass(h, float(ei[e]), float("inf"), float(mu[e]))
    free = slice(2, nd)                           # clamped root: w = theta = 0
    lam, V = eigh(K[free, free], M[free, free], subset_by_index=[0, count - 1])
    out = []
    for r in range(count):
        full = np.concatenate([[0.0, 0.0], V[:, r]])
        w, th = full[0::2], full[1::2]
        out.append(HermiteShape(x, w / w[-1], th / w[-1]))
    return out
