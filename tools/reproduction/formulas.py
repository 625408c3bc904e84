"""Closed-form checks used by the reproduction report (docs/reproduction.md).

Every function says its units.  Frames: the SFU's body axes in the in-plane attitude
(docs/configurations.md): x the orbit normal, y the local vertical (the pedal axes),
z the local horizontal.  The out-of-plane attitude rolls the body 90 deg about z, so the
in-plane y axis becomes the orbit normal and x the local vertical.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

G0 = 9.80665                     # m/s^2: 1 g, the study's micro-g unit (1 ug = 1e-6 G0)
BETA1 = 1.8751040687119611       # first root of cos b cosh b = -1 (uniform cantilever)


# ------------------------------------------------------------------ unit conversions
def ugpm_to_rad_s2(a_ugpm):
    """An angular acceleration in ug/m (1 ug felt 1 m from the origin) in rad/s^2."""
    return np.asarray(a_ugpm, float) * 1e-6 * G0


def deg_s_to_rad_s(w_deg_s):
    """deg/s -> rad/s."""
    return np.radians(np.asarray(w_deg_s, float))


# ------------------------------------------------------------------ momentum bound
def momentum_bound(t, inertia, n):
    """Pitch swing [rad] that angular-momentum exchange alone produces by each time of ``t`` [s]:
    b(t) = integral_0^t n (I0 / I(t') - 1) dt', with ``inertia`` [kg m^2] the inertia about the
    orbit normal sampled at ``t`` and ``n`` the orbital rate [rad/s].  Without external torque
    H = I (n + psi') is constant, hence psi' = n (I0 / I - 1).  Trapezoidal rule on the samples."""
    t = np.asarray(t, float)
    inertia = np.asarray(inertia, float)
    if t.shape != inertia.shape or t.ndim != 1 or t.size < 2:
        raise ValueError(f"momentum_bound: t and inertia must be 1-D of one length >= 2, got {t.shape} and {inertia.shape}")
    if np.any(np.diff(t) <= 0) or np.any(inertia <= 0):
        raise ValueError("momentum_bound: t must increase and inertia be positive")
    rate = n * (inertia[0] / inertia - 1.0)
    return np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])


def gg_impulse_bound(t, d_inertia, n, swing):
    """Upper bound [N m s] on the gravity-gradient impulse about the orbit normal while the pitch
    stays within |psi| <= ``swing`` [rad] (<= 45 deg): integral 1.5 n^2 dI(t) |sin 2 swing| dt,
    ``d_inertia`` = I_horizontal - I_vertical [kg m^2] sampled at ``t`` [s]."""
    t = np.asarray(t, float)
    y = 1.5 * n * n * np.abs(np.asarray(d_inertia, float)) * abs(math.sin(2 * min(abs(swing), math.pi / 4)))
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def libration_energy(inertia, d_inertia, n, psi, psi_dot):
    """Pitch libration energy [J] in the orbiting frame: 0.5 I psi'^2 + 1.5 n^2 dI sin^2 psi
    (constant for a rigid body of constant inertia in a circular orbit), dI = I_h - I_v [kg m^2]."""
    return 0.5 * inertia * np.asarray(psi_dot) ** 2 + 1.5 * n * n * d_inertia * np.sin(psi) ** 2


def tumble_barrier(d_inertia, n):
    """Energy [J] a pitch libration needs to pass 90 deg from rest at 0: 1.5 n^2 dI."""
    return 1.5 * n * n * d_inertia


def swing_after(psi1, rate1, inertia, d_inertia, n):
    """Largest |pitch| [rad] reached after a deployment that ends at pitch ``psi1`` [rad] with rate
    ``rate1`` [rad/s], the body then rigid with ``inertia`` and dI = I_h - I_v > 0 (conserved
    libration energy).  math.inf when the energy passes the 90 deg barrier (the body tumbles)."""
    s2 = math.sin(psi1) ** 2 + inertia * rate1 ** 2 / (3.0 * n * n * d_inertia)
    return math.asin(math.sqrt(s2)) if s2 <= 1.0 else math.inf


def kinetic_energy_to_turn(inertia, angle, duration):
    """Least kinetic energy [J] a body of ``inertia`` [kg m^2] must reach to turn ``angle`` [rad]
    within ``duration`` [s] from rest: its mean rate is angle / duration, so its peak rate is
    at least that: 0.5 I (angle / duration)^2."""
    return 0.5 * inertia * (angle / duration) ** 2


# ------------------------------------------------------------------ rigid pitch model
def rigid_pitch(t_eval, inertia_fn, d_inertia_fn, n, psi0=0.0, rate0=0.0, inertia_rate_fn=None, breaks=(),
                rtol=1e-9):
    """Pitch [rad] of a rigid body whose inertia about the orbit normal varies: d/dt(I (n + psi'))
    = -1.5 n^2 dI sin 2 psi, circular orbit of rate ``n`` [rad/s].  ``inertia_fn(t)``,
    ``d_inertia_fn(t)`` (= I_h - I_v) [kg m^2] and ``inertia_rate_fn(t)`` [kg m^2/s] (default:
    central differences of inertia_fn); the integration restarts at each of ``breaks`` [s] (where
    the inertia history has a kink).  Returns (psi, psi_dot) sampled at ``t_eval`` [s]."""
    from scipy.integrate import solve_ivp

    t_eval = np.asarray(t_eval, float)
    h = 1e-3
    rate_fn = inertia_rate_fn or (lambda t: (inertia_fn(t + h) - inertia_fn(t - h)) / (2 * h))

    def rhs(t, y):
        psi, w = y
        return [w, (-1.5 * n * n * d_inertia_fn(t) * math.sin(2 * psi) - rate_fn(t) * (n + w)) / inertia_fn(t)]

    edges = [t_eval[0]] + sorted(b for b in breaks if t_eval[0] < b < t_eval[-1]) + [t_eval[-1]]
    psi, w = np.empty(t_eval.size), np.empty(t_eval.size)
    y = [psi0, rate0]
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (t_eval >= a) & (t_eval <= b)
        sol = solve_ivp(rhs, (a, b), y, t_eval=t_eval[sel], rtol=rtol, atol=1e-13, method="DOP853",
                        dense_output=True)
        if sol.status != 0:
            raise RuntimeError(f"rigid_pitch: the integration failed at t = {sol.t[-1]} s: {sol.message}")
        psi[sel], w[sel] = sol.y[0], sol.y[1]
        y = sol.sol(b)
    return psi, w


def growth_from_rest(rate, time):
    """Amplification cosh(rate t) of a saddle's coordinate released from rest."""
    return math.cosh(rate * time)


def time_to_grow(rate, start, target):
    """Time [s] a saddle of growth ``rate`` [1/s] takes to carry a coordinate released from rest
    at ``start`` to ``target`` (same unit), in the linear approximation: arccosh(target/start)/rate."""
    return math.acosh(target / start) / rate


# ------------------------------------------------------------------ alpha / omega
def alpha_over_omega(alpha_rad_s2, omega_rad_s):
    """alpha / omega [rad/s]: for a harmonic omega = W sin(w t) the ratio of the peaks is w."""
    return alpha_rad_s2 / omega_rad_s


def rms_ratio(x, dxdt):
    """rms(dx/dt) / rms(x - mean x) [1/s]: for a sum of harmonics it is the rms-weighted frequency,
    never above the highest frequency present (Parseval)."""
    x = np.asarray(x, float)
    return float(np.sqrt(np.mean(np.asarray(dxdt, float) ** 2)) / np.sqrt(np.mean((x - x.mean()) ** 2)))


def dominant_frequency(t, x):
    """Angular frequency [rad/s] of the largest peak of the spectrum of ``x`` (uniform samples at
    ``t`` [s]; mean removed, Hann window, zero padding x8, parabolic interpolation of the peak)."""
    t = np.asarray(t, float)
    x = np.asarray(x, float) - np.mean(x)
    dt = float(np.median(np.diff(t)))
    nfft = 8 * int(2 ** math.ceil(math.log2(x.size)))
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size), nfft))
    k = int(np.argmax(spec[1:])) + 1
    if 1 <= k < spec.size - 1:
        a, b, c = spec[k - 1], spec[k], spec[k + 1]
        k = k + 0.5 * (a - c) / (a - 2 * b + c)
    return 2 * math.pi * k / (nfft * dt)


# ------------------------------------------------------------------ cantilever energy
def cantilever_tip_stiffness(mass, freq_hz):
    """Modal stiffness [N/m] of a uniform cantilever's first mode normalised to a unit tip
    deflection: k = w^2 integral phi^2 dm = 0.25 m w^2 (the tip-normalised first eigenfunction
    has integral_0^1 phi^2 = 1/4)."""
    return 0.25 * mass * (2 * math.pi * freq_hz) ** 2


def cantilever_shape(xi):
    """First eigenfunction of a uniform cantilever at xi = x / l, normalised to 1 at the tip."""
    b = BETA1
    s = (math.cos(b) + math.cosh(b)) / (math.sin(b) + math.sinh(b))
    f = lambda z: np.cosh(b * z) - np.cos(b * z) - s * (np.sinh(b * z) - np.sin(b * z))
    return f(np.asarray(xi, float)) / f(1.0)


def deflection_cap(energy, mass, freq_hz):
    """Largest tip amplitude [m] a cantilever's first mode can reach with ``energy`` [J]: sqrt(2E/k)."""
    return math.sqrt(2 * energy / cantilever_tip_stiffness(mass, freq_hz))


# ------------------------------------------------------------------ SFU inertia
TABLE2 = dict(Ic_after=(7524.0, 4410.0, 5764.0), Ic_before=(7839.2, 4410.0, 6079.2),
              l_before=3.0, l_after=9.7, m_before=17.6, m_after=57.0,
              own_before=(20.0, 68.7, 69.0), own_after=(20.0, 2321.0, 2331.0), width=2.4)


SFU_ROOT, SFU_STOW = 2.45, 2.0     # m: flexfmu's sfu: roots at l_c / 2, stowed stacks at sqrt(315.2 / 78.8)


def channel_inertia(mu, a, b, width=0.0):
    """(I_xx, I_yy, I_zz) [kg m^2] about O_c of one pedal's channel: a uniform rod of mu |b - a| kg
    on the y axis from |y| = a to b, spread over ``width`` along x: int y^2 dm = m (a^2 + a b + b^2)/3."""
    m = mu * abs(b - a)
    yy, xx = m * (a * a + a * b + b * b) / 3.0, m * width * width / 12.0
    return np.array([yy, xx, yy + xx])


@dataclass(frozen=True)
class SfuInertia:
    """Inertia [kg m^2] of the SFU about its centre of mass, in the in-plane body axes, for pedal
    lengths (l1, l2) [m].

    ``pedal``: "table2" takes each pedal's own inertia about its root from Table 2: I_xx = 20, and
    I_yy, I_zz = k(l) m l^2 with k interpolated linearly in l between Table 2's two lengths (it is
    0.433 at both); the stowed stack is a point at radius ``r_stow`` on the y axis, as Table 2's
    "before" column treats it.  "uniform" is flexfmu's model: a uniform 2.4 m strip
    (m w^2/12, m l^2/3, m l^2/3 + m w^2/12) and the stowed stack spread over the width.
    ``r_root`` [m] is the pedal root radius (default B_c's face, l_c / 2 = 2.45 m, as in flexfmu's
    sfu), ``r_stow`` [m] that of the stowed stack (default 2.0 m, from Table 2's inertia drop; None:
    at the root).  Between them a channel holds mu |r_root - r_stow| of each pedal's material at
    every length (flexfmu's model, docs/model.md "Stowage and channel"); B_c's tabulated "after"
    mass and inertia contain the channels of the default geometry (as flexfmu's sfu books them,
    docs/configurations.md), so another geometry swaps them for its own."""

    pedal: str = "table2"
    r_root: float = SFU_ROOT
    r_stow: float | None = SFU_STOW
    mass_per_length: float = 57.0 / 9.7
    full_length: float = 9.7

    def __post_init__(self):
        if self.pedal not in ("table2", "uniform"):
            raise ValueError(f"SfuInertia.pedal: must be 'table2' or 'uniform', got {self.pedal!r}")
        if not (self.r_root >= 0 and (self.r_stow is None or self.r_stow >= 0)):
            raise ValueError(f"SfuInertia: radii must be >= 0, got r_root={self.r_root}, r_stow={self.r_stow}")

    def own(self, l):
        """(I_x, I_y, I_z) [kg m^2] of a pedal of deployed length l [m] about its root, member axes."""
        t = TABLE2
        m = self.mass_per_length * l
        if self.pedal == "uniform":
            w2 = t["width"] ** 2 / 12
            return np.array([m * w2, m * l * l / 3, m * l * l / 3 + m * w2])
        f = (l - t["l_before"]) / (t["l_after"] - t["l_before"])
        k = [(1 - f) * b / (t["m_before"] * t["l_before"] ** 2) + f * a / (t["m_after"] * t["l_after"] ** 2)
             for b, a in zip(t["own_before"][1:], t["own_after"][1:])]
        return np.array([20.0, k[0] * m * l * l, k[1] * m * l * l])

    def body(self, l1, l2, pedals=(True, True)):
        """Diagonal (I_xx, I_yy, I_zz) [kg m^2] about the centre of mass, in-plane body axes; B1 along
        +y, B2 along -y; ``pedals`` says which pedals exist."""
        mu, L = self.mass_per_length, self.full_length
        r, rs = self.r_root, (self.r_root if self.r_stow is None else self.r_stow)
        w = TABLE2["width"] if self.pedal == "uniform" else 0.0
        # B_c after deployment holds the default geometry's two channels: swap them for this one's
        ch0, ch = channel_inertia(mu, SFU_STOW, SFU_ROOT, w), channel_inertia(mu, rs, r, w)
        d0, d = SFU_ROOT - SFU_STOW, abs(r - rs)
        I = np.array(TABLE2["Ic_after"], float) - 2 * ch0
        M = 3886.0 - 2 * mu * d0 + 2 * mu * L
        first = 0.0                               # integral y dm over the pedal material
        w2 = TABLE2["width"] ** 2 / 12
        for sign, l, on in ((1.0, l1, pedals[0]), (-1.0, l2, pedals[1])):
            if not on:
                continue
            I += ch
            M += mu * d
            first += sign * mu * d * (r + rs) / 2
            ms, md = mu * (L - l), mu * l
            Ix, Iy, Iz = self.own(l)
            transport = 2 * r * md * l / 2 + r * r * md    # from the root at r to O_c, about x and z
            I += [ms * rs * rs + Iy + transport, Ix, ms * rs * rs + Iz + transport]
            if self.pedal == "uniform":
                I += [0.0, ms * w2, ms * w2]
            first += sign * (ms * rs + md * (r + l / 2))
        c = first / M
        return I - M * c * c * np.array([1.0, 0.0, 1.0])


def pitch_axes(I_body, orientation):
    """(I_pitch, dI = I_horizontal - I_vertical) [kg m^2] of the SFU for an in-plane-labelled
    body inertia diagonal: in-plane the orbit normal is x and the local vertical y; out-of-plane
    (rolled 90 deg about z) the orbit normal is y and the local vertical x."""
    Ix, Iy, Iz = I_body
    if orientation == "in-plane":
        return Ix, Iz - Iy
    if orientation == "out-of-plane":
        return Iy, Iz - Ix
    raise ValueError(f"pitch_axes: orientation must be 'in-plane' or 'out-of-plane', got {orientation!r}")


def length_profile(t, start, stop, duration, t0=0.0):
    """Pedal length [m] at ``t`` [s] for a constant-velocity deployment (or retrieval) from
    ``start`` to ``stop`` [m] over ``duration`` [s] beginning at ``t0``."""
    f = np.clip((np.asarray(t, float) - t0) / duration, 0.0, 1.0)
    return start + (stop - start) * f
