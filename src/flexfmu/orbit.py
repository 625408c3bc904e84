"""Keplerian (two-body, elliptic) orbit of the spacecraft centre of mass.

Pure numerics in SI units: lengths in m, times in s, angles in rad,
gravitational parameter ``mu`` in m^3/s^2.  The layout follows poliastro's
``core`` package: vectorised pure functions (:func:`solve_kepler`, the anomaly
conversions and the :func:`kepler_state` kernel) plus one small frozen
dataclass, :class:`KeplerOrbit`, at the boundary.  ``KeplerOrbit.state_scalar``
is a ``math``-only fast path meant for ODE right-hand sides.

Equations (references: Vallado, *Fundamentals of Astrodynamics and
Applications*, 4th ed., sections 2.2-2.3; Curtis, *Orbital Mechanics for
Engineering Students*, 3rd ed., chapters 2-3):

* mean motion      n = sqrt(mu / a^3),  period T = 2 pi / n   (Kepler's 3rd law)
* Kepler equation  M = E - e sin E,  M = M0 + n t              (Vallado Alg. 2, KepEqtnE)
* semi-latus rectum p = a (1 - e^2),  angular momentum h = sqrt(mu p)
* orbit equation   R = p / (1 + e cos theta)
* rates            theta_dot = h / R^2,  R_dot = (mu / h) e sin theta,
                   theta_ddot = -2 R_dot theta_dot / R  (transverse acceleration 0)
* perifocal state  r = R (cos theta, sin theta, 0),
                   v = (mu / h) (-sin theta, e + cos theta, 0)   (Curtis ch. 2, perifocal frame)

Anomaly conversions use the continuous "beta" forms (Broucke & Cefola, 1973)

    nu = E + 2 atan2(beta sin E, 1 - beta cos E),
    E = nu - 2 atan2(beta sin nu, 1 + beta cos nu),   beta = e / (1 + sqrt(1 - e^2)),

which are smooth and strictly increasing over any number of revolutions, so
the true anomaly ``theta = 2 pi k + nu`` returned for time ``t`` is unwrapped.
The denominators are evaluated as ``(1 - beta) + 2 beta sin^2(x/2)`` (resp.
``cos^2``) to avoid cancellation when e -> 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

__all__ = [
    "MU_EARTH",
    "R_EARTH",
    "OrbitError",
    "OrbitState",
    "solve_kepler",
    "true_from_eccentric",
    "eccentric_from_true",
    "mean_from_true",
    "kepler_state",
    "KeplerOrbit",
]

MU_EARTH = 3.986004418e14
"""Earth gravitational parameter GM (WGS-84 / EGM-96), m^3/s^2."""
R_EARTH = 6378137.0
"""Earth equatorial radius (WGS-84), m."""

TWO_PI = 2.0 * math.pi
_EPS = float(np.finfo(float).eps)
_KEPLER_TOL = 2.0 * _EPS  # accepted |E - e sin E - M|, times (1 + |M|)
_KEPLER_MAXITER = 8  # Newton polish iterations after the Markley step
# Markley (1995) eq. 20 constants.
_MK_A = 3.0 * math.pi**2 / (math.pi**2 - 6.0)
_MK_B = 1.6 * math.pi / (math.pi**2 - 6.0)


class OrbitError(ValueError):
    """Invalid orbit input; the message names the argument and its value."""


class OrbitState(NamedTuple):
    """Polar state of the centre of mass in the orbit plane (SI units).

    theta: true anomaly, continuous over revolutions (rad);
    theta_dot (rad/s); theta_ddot (rad/s^2); R: orbit radius (m);
    R_dot (m/s); mu_over_R3: mu / R^3 (1/s^2, gravity-gradient factor).
    """

    theta: float | np.ndarray
    theta_dot: float | np.ndarray
    theta_ddot: float | np.ndarray
    R: float | np.ndarray
    R_dot: float | np.ndarray
    mu_over_R3: float | np.ndarray


# --------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------
def _check_e(e):
    """Return e as a float ndarray; raise OrbitError unless 0 <= e < 1."""
    e = np.asarray(e, dtype=float)
    bad = ~((e >= 0.0) & (e < 1.0))
    if bad.any():
        raise OrbitError(
            f"eccentricity e must satisfy 0 <= e < 1, got {float(e[bad].flat[0])!r}"
        )
    return e


def _check_finite(name, x):
    """Return x as a float ndarray; raise OrbitError if any value is not finite."""
    x = np.asarray(x, dtype=float)
    bad = ~np.isfinite(x)
    if bad.any():
        raise OrbitError(f"{name} must be finite, got {float(x[bad].flat[0])!r}")
    return x


def _element_problems(a, e, nu0, mu):
    """List of messages for every invalid element (empty when all are fine)."""
    problems = []
    if not (math.isfinite(a) and a > 0.0):
        problems.append(f"semi-major axis a must be finite and > 0 m, got {a!r}")
    if not (0.0 <= e < 1.0):
        problems.append(f"eccentricity e must satisfy 0 <= e < 1, got {e!r}")
    if not math.isfinite(nu0):
        problems.append(f"true anomaly nu0 must be finite (rad), got {nu0!r}")
    if not (math.isfinite(mu) and mu > 0.0):
        problems.append(
            f"gravitational parameter mu must be finite and > 0 m^3/s^2, got {mu!r}"
        )
    return problems


def _unwrap0d(x):
    """0-d arrays -> numpy float scalars (a ``float`` subclass); others as is."""
    return x[()] if isinstance(x, np.ndarray) and x.ndim == 0 else x


def _beta(e):
    """beta = e / (1 + sqrt(1 - e^2)) and 1 - beta, both without cancellation."""
    s = np.sqrt((1.0 - e) * (1.0 + e))
    return e / (1.0 + s), ((1.0 - e) + s) / (1.0 + s)


# --------------------------------------------------------------------------
# anomalies
# --------------------------------------------------------------------------
def true_from_eccentric(E, e):
    """True anomaly nu (rad) from eccentric anomaly E (rad), 0 <= e < 1.

    nu = E + 2 atan2(beta sin E, 1 - beta cos E) (equivalent to Vallado
    Algorithm 6, tan(nu/2) = sqrt((1+e)/(1-e)) tan(E/2)); continuous and
    increasing in E, nu - E is 2 pi periodic, so nu = E at E = k pi.
    """
    E = np.asarray(E, dtype=float)
    beta, omb = _beta(_check_e(e))
    sh = np.sin(0.5 * E)
    return _unwrap0d(E + 2.0 * np.arctan2(beta * np.sin(E), omb + 2.0 * beta * sh * sh))


def eccentric_from_true(nu, e):
    """Eccentric anomaly E (rad) from true anomaly nu (rad), 0 <= e < 1.

    E = nu - 2 atan2(beta sin nu, 1 + beta cos nu) (Vallado Algorithm 5 in a
    form that is continuous over revolutions); inverse of
    :func:`true_from_eccentric`.
    """
    nu = np.asarray(nu, dtype=float)
    beta, omb = _beta(_check_e(e))
    ch = np.cos(0.5 * nu)
    return _unwrap0d(nu - 2.0 * np.arctan2(beta * np.sin(nu), omb + 2.0 * beta * ch * ch))


def mean_from_true(nu, e):
    """Mean anomaly M = E - e sin E (rad) from true anomaly nu (rad), 0 <= e < 1.

    Continuous: nu + 2 pi k maps to M + 2 pi k (Vallado Alg. 2, KepEqtnE).
    """
    e = _check_e(e)
    E = np.asarray(eccentric_from_true(nu, e))
    return _unwrap0d(E - e * np.sin(E))


# --------------------------------------------------------------------------
# Kepler's equation
# --------------------------------------------------------------------------
def solve_kepler(M, e):
    """Eccentric anomaly E (rad) solving M = E - e sin E, for 0 <= e < 1.

    ``M`` is the mean anomaly (rad, any real, scalar or ndarray; ``e`` may
    broadcast against it).  M is reduced to x = |M - 2 pi k| in [0, pi];
    Markley's cubic starter (Markley 1995, Celest. Mech. 63:101, eqs. 5-20)
    plus his fifth-order correction (eq. 22) gives |residual| ~ eps already
    for every e < 1 including e -> 1 with M -> 0; Newton steps then polish
    any point with |E - e sin E - x| > 2 eps (1 + x) (at most 8 iterations).
    Returns E + 2 pi k with the sign of M restored: continuous and
    increasing in M, same shape as ``M``.
    """
    M = _check_finite("mean anomaly M", M)
    e = _check_e(e)
    M, e = np.broadcast_arrays(M, e)
    k = np.rint(M / TWO_PI)
    xs = M - k * TWO_PI
    x = np.abs(xs)
    # Markley starter: root of the cubic approximation of Kepler's equation.
    alpha = _MK_A + _MK_B * (math.pi - x) / (1.0 + e)
    d = 3.0 * (1.0 - e) + alpha * e
    q = 2.0 * alpha * d * (1.0 - e) - x * x
    r = 3.0 * alpha * d * (d - 1.0 + e) * x + x**3
    w = (np.abs(r) + np.sqrt(np.maximum(q**3 + r * r, 0.0))) ** (2.0 / 3.0)
    E = (2.0 * r * w / (w * w + w * q + q * q) + x) / d
    # Fifth-order (Householder-type) correction, Markley eq. 22.
    f2 = e * np.sin(E)
    f3 = e * np.cos(E)
    f0 = E - f2 - x
    f1 = 1.0 - f3
    d3 = -f0 / (f1 - 0.5 * f0 * f2 / f1)
    d4 = -f0 / (f1 + 0.5 * d3 * f2 + d3 * d3 * f3 / 6.0)
    d5 = -f0 / (f1 + 0.5 * d4 * f2 + d4 * d4 * f3 / 6.0 - d4**3 * f2 / 24.0)
    E = E + d5
    # Convergence check on the residual, Newton polish where needed.
    tol = _KEPLER_TOL * (1.0 + x)
    for _ in range(_KEPLER_MAXITER):
        f = E - e * np.sin(E) - x
        todo = np.abs(f) > tol
        if not todo.any():
            break
        E = np.where(todo, E - f / (1.0 - e * np.cos(E)), E)
    return _unwrap0d(np.copysign(E, xs) + k * TWO_PI)


def _solve_kepler_scalar(M, e):
    """``math``-only twin of :func:`solve_kepler` for one float M (rad), 0 < e < 1."""
    try:
        k = round(M / TWO_PI)
    except (ValueError, OverflowError):
        raise OrbitError(f"mean anomaly M must be finite, got {M!r}") from None
    xs = M - k * TWO_PI
    x = -xs if xs < 0.0 else xs
    alpha = _MK_A + _MK_B * (math.pi - x) / (1.0 + e)
    d = 3.0 * (1.0 - e) + alpha * e
    q = 2.0 * alpha * d * (1.0 - e) - x * x
    r = 3.0 * alpha * d * (d - 1.0 + e) * x + x**3
    w = (abs(r) + math.sqrt(max(q**3 + r * r, 0.0))) ** (2.0 / 3.0)
    E = (2.0 * r * w / (w * w + w * q + q * q) + x) / d
    f2 = e * math.sin(E)
    f3 = e * math.cos(E)
    f0 = E - f2 - x
    f1 = 1.0 - f3
    d3 = -f0 / (f1 - 0.5 * f0 * f2 / f1)
    d4 = -f0 / (f1 + 0.5 * d3 * f2 + d3 * d3 * f3 / 6.0)
    d5 = -f0 / (f1 + 0.5 * d4 * f2 + d4 * d4 * f3 / 6.0 - d4**3 * f2 / 24.0)
    E = E + d5
    tol = _KEPLER_TOL * (1.0 + x)
    for _ in range(_KEPLER_MAXITER):
        f = E - e * math.sin(E) - x
        if abs(f) <= tol:
            break
        E -= f / (1.0 - e * math.cos(E))
    return math.copysign(E, xs) + k * TWO_PI


# --------------------------------------------------------------------------
# kernel
# --------------------------------------------------------------------------
def _derived(a, e, mu):
    """(n [rad/s], p [m], h [m^2/s]) from a [m], e [-], mu [m^3/s^2]."""
    n = math.sqrt(mu / a**3)
    p = a * ((1.0 - e) * (1.0 + e))
    return n, p, math.sqrt(mu * p)


def kepler_state(t, a, e, nu0, mu=MU_EARTH):
    """Polar state (:class:`OrbitState`) at time(s) ``t`` (s) of an elliptic orbit.

    a: semi-major axis (m), e: eccentricity (0 <= e < 1), nu0: true anomaly at
    t = 0 (rad), mu: gravitational parameter (m^3/s^2).  theta is obtained from
    M = M0 + n t via :func:`solve_kepler` and is continuous in t; then
    R = p / (1 + e cos theta), theta_dot = h / R^2, R_dot = (mu/h) e sin theta,
    theta_ddot = -2 R_dot theta_dot / R, mu_over_R3 = mu / R^3.
    Scalar ``t`` gives float fields, array ``t`` gives arrays of its shape.
    """
    a, e, nu0, mu = float(a), float(e), float(nu0), float(mu)
    problems = _element_problems(a, e, nu0, mu)
    if problems:
        raise OrbitError("; ".join(problems))
    t = _check_finite("time t", t)
    n, p, h = _derived(a, e, mu)
    M = float(mean_from_true(nu0, e)) + n * t
    theta = np.asarray(true_from_eccentric(solve_kepler(M, e), e))
    R = p / (1.0 + e * np.cos(theta))
    theta_dot = h / (R * R)
    R_dot = (mu / h) * e * np.sin(theta)
    theta_ddot = -2.0 * R_dot * theta_dot / R
    mu_over_R3 = mu / R**3
    fields = (theta, theta_dot, theta_ddot, R, R_dot, mu_over_R3)
    if t.ndim == 0:
        return OrbitState(*(float(f) for f in fields))
    return OrbitState(*fields)


# --------------------------------------------------------------------------
# boundary object
# --------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class KeplerOrbit:
    """Elliptic Keplerian orbit in its perifocal plane.

    a: semi-major axis (m); e: eccentricity (0 <= e < 1); nu0: true anomaly at
    t = 0 (rad, any finite real); mu: gravitational parameter (m^3/s^2).
    Invalid elements raise one :class:`OrbitError` listing every problem.
    """

    a: float
    e: float = 0.0
    nu0: float = 0.0
    mu: float = MU_EARTH
    # derived constants, cached for the fast scalar path
    _n: float = field(init=False, repr=False, compare=False)
    _p: float = field(init=False, repr=False, compare=False)
    _h: float = field(init=False, repr=False, compare=False)
    _M0: float = field(init=False, repr=False, compare=False)
    _mu_h_e: float = field(init=False, repr=False, compare=False)
    _beta: tuple = field(init=False, repr=False, compare=False)
    _circ: tuple | None = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        vals, problems = {}, []
        for name in ("a", "e", "nu0", "mu"):
            value = getattr(self, name)
            try:
                vals[name] = float(value)
            except (TypeError, ValueError):
                problems.append(f"{name} must be a real number, got {value!r}")
                vals[name] = math.nan
        if not problems:
            problems = _element_problems(**vals)
        if problems:
            raise OrbitError("invalid KeplerOrbit: " + "; ".join(problems))
        a, e, nu0, mu = vals["a"], vals["e"], vals["nu0"], vals["mu"]
        n, p, h = _derived(a, e, mu)
        setter = object.__setattr__
        for name, value in vals.items():
            setter(self, name, value)
        setter(self, "_n", n)
        setter(self, "_p", p)
        setter(self, "_h", h)
        setter(self, "_M0", float(mean_from_true(nu0, e)))
        setter(self, "_mu_h_e", mu / h * e)
        setter(self, "_beta", tuple(float(b) for b in _beta(e)))
        # e == 0: R = p, theta_dot = h / p^2 constant, theta_ddot = 0.
        setter(self, "_circ", (h / (p * p), p, mu / p**3) if e == 0.0 else None)

    # ---------------------------------------------------------------- builders
    @classmethod
    def circular(cls, period=None, altitude=None, mu=MU_EARTH):
        """Circular orbit from exactly one of ``period`` (s) or ``altitude``
        (m above R_EARTH, >= 0); nu0 = 0."""
        if (period is None) == (altitude is None):
            raise OrbitError(
                "exactly one of period or altitude must be given, "
                f"got period={period!r}, altitude={altitude!r}"
            )
        if period is not None:
            return cls.from_period(period, e=0.0, nu0=0.0, mu=mu)
        try:
            alt = float(altitude)
        except (TypeError, ValueError):
            alt = math.nan
        if not (math.isfinite(alt) and alt >= 0.0):
            raise OrbitError(f"altitude must be finite and >= 0 m, got {altitude!r}")
        return cls(R_EARTH + alt, 0.0, 0.0, mu)

    @classmethod
    def from_period(cls, period, e=0.0, nu0=0.0, mu=MU_EARTH):
        """Orbit with period ``period`` (s): a = (mu (T / 2 pi)^2)^(1/3) (m)."""
        try:
            T, mu_f = float(period), float(mu)
        except (TypeError, ValueError):
            raise OrbitError(
                f"period and mu must be real numbers, got period={period!r}, mu={mu!r}"
            ) from None
        if not (math.isfinite(T) and T > 0.0):
            raise OrbitError(f"period must be finite and > 0 s, got {period!r}")
        if not (math.isfinite(mu_f) and mu_f > 0.0):
            raise OrbitError(
                f"gravitational parameter mu must be finite and > 0 m^3/s^2, got {mu!r}"
            )
        return cls((mu_f * (T / TWO_PI) ** 2) ** (1.0 / 3.0), e, nu0, mu_f)

    # -------------------------------------------------------------- properties
    @property
    def n(self) -> float:
        """Mean motion sqrt(mu / a^3), rad/s."""
        return self._n

    @property
    def period(self) -> float:
        """Orbital period 2 pi / n, s."""
        return TWO_PI / self._n

    @property
    def p(self) -> float:
        """Semi-latus rectum a (1 - e^2), m."""
        return self._p

    @property
    def h(self) -> float:
        """Specific angular momentum sqrt(mu p), m^2/s."""
        return self._h

    @property
    def perigee_radius(self) -> float:
        """Periapsis radius a (1 - e), m."""
        return self.a * (1.0 - self.e)

    # ------------------------------------------------------------------ states
    def state(self, t) -> OrbitState:
        """:class:`OrbitState` at time(s) ``t`` (s); see :func:`kepler_state`."""
        return kepler_state(t, self.a, self.e, self.nu0, self.mu)

    def state_scalar(self, t: float):
        """Fast ``math``-only state for one float time ``t`` (s).

        Returns the tuple (theta [rad], theta_dot [rad/s], theta_ddot [rad/s^2],
        R [m], mu_over_R3 [1/s^2]), same formulas as :meth:`state`; for e == 0
        no Kepler solve is made (theta = nu0 + n t).
        """
        if t - t != 0.0:  # nan or +-inf
            raise OrbitError(f"time t must be finite, got {t!r}")
        M = self._M0 + self._n * t
        circ = self._circ
        if circ is not None:
            return (M, circ[0], 0.0, circ[1], circ[2])
        e = self.e
        E = _solve_kepler_scalar(M, e)
        beta, omb = self._beta
        sh = math.sin(0.5 * E)
        theta = E + 2.0 * math.atan2(beta * math.sin(E), omb + 2.0 * beta * sh * sh)
        R = self._p / (1.0 + e * math.cos(theta))
        theta_dot = self._h / (R * R)
        R_dot = self._mu_h_e * math.sin(theta)
        return (theta, theta_dot, -2.0 * R_dot * theta_dot / R, R, self.mu / R**3)

    def position_velocity(self, t):
        """Position r_N (m) and velocity v_N (m/s), arrays of shape t.shape + (3,),
        in the perifocal inertial frame (x to periapsis, z along h):
        r = R (cos theta, sin theta, 0), v = (mu/h) (-sin theta, e + cos theta, 0).
        """
        st = self.state(t)
        theta, R = np.asarray(st.theta), np.asarray(st.R)
        c, s = np.cos(theta), np.sin(theta)
        zero = np.zeros_like(theta)
        r = np.stack([R * c, R * s, zero], axis=-1)
        v = (self.mu / self._h) * np.stack([-s, self.e + c, zero], axis=-1)
        return r, v


# --------------------------------------------------------------------------
# free flight (issue 14)
# --------------------------------------------------------------------------
FREE_RADIUS = 1.0e12
"""Distance [m] from the Earth at which a free-flying craft's environment models (drag,
magnetic field, eclipse) are evaluated: far beyond every field (docs/model.md "Free flight")."""


@dataclass(frozen=True, slots=True)
class FreeFlight(KeplerOrbit):
    """Free flight: no orbit, no gravity field, an inertial reference frame.

    The orbital frame O of the equations stays where it is at t = 0 (theta = nu0,
    theta_dot = 0, theta_ddot = 0, mu / R^3 = 0 at every time), so the libration angles
    and the quaternion q_OB are the attitude relative to an inertial frame.  ``a`` [m] is
    only the (fixed) distance from the Earth at which environment models are evaluated;
    e and mu must be 0.  Every consumer of a KeplerOrbit (the Python and the C drivers,
    the FMUs) reads the constants cached here, so no code path needs a special case."""

    def __post_init__(self):
        a, e, nu0, mu = (float(getattr(self, k)) for k in ("a", "e", "nu0", "mu"))
        problems = []
        if not (math.isfinite(a) and a > 0.0):
            problems.append(f"a must be finite and > 0 m, got {self.a!r}")
        if e != 0.0 or mu != 0.0:
            problems.append(f"e and mu must be 0 in free flight, got e = {self.e!r}, mu = {self.mu!r}")
        if not math.isfinite(nu0):
            problems.append(f"true anomaly nu0 must be finite (rad), got {self.nu0!r}")
        if problems:
            raise OrbitError("invalid FreeFlight: " + "; ".join(problems))
        setter = object.__setattr__
        for name, value in (("a", a), ("e", 0.0), ("nu0", nu0), ("mu", 0.0), ("_n", 0.0), ("_p", a),
                            ("_h", 0.0), ("_M0", nu0), ("_mu_h_e", 0.0), ("_beta", (0.0, 1.0)),
                            ("_circ", (0.0, a, 0.0))):
            setter(self, name, value)

    @classmethod
    def inertial(cls, radius: float = FREE_RADIUS) -> "FreeFlight":
        return cls(radius, 0.0, 0.0, 0.0)

    @property
    def period(self) -> float:
        """No orbit: infinite [s]."""
        return math.inf

    def state(self, t) -> OrbitState:
        t = _check_finite("time t", t)
        z = np.zeros_like(np.asarray(t, float))
        fields = (z + self.nu0, z, z, z + self.a, z, z)
        if z.ndim == 0:
            return OrbitState(*(float(f) for f in fields))
        return OrbitState(*fields)

    def position_velocity(self, t):
        """Fixed position a (cos nu0, sin nu0, 0) [m], zero velocity."""
        z = np.zeros_like(np.asarray(t, float))
        r = np.stack([z + self.a * math.cos(self.nu0), z + self.a * math.sin(self.nu0), z], axis=-1)
        return r, np.zeros_like(r)


class HeldRates:
    """Duck-typed orbit (``state_scalar(t)`` as :meth:`KeplerOrbit.state_scalar`) whose orbital
    rate ``theta_dot`` [rad/s] and ``n2`` = mu / R^3 [1/s^2] are held constant (the inputs of a
    spacecraft FMU, a circular orbit's linearization); true anomaly, its acceleration and R are 0."""

    def __init__(self, theta_dot: float, n2: float):
        self._s = (0.0, float(theta_dot), 0.0, 0.0, float(n2))

    def state_scalar(self, t):
        return self._s
