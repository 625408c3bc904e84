"""Rigid and flexible spacecraft in a circular orbit with gravity gradient.

Axes (docs/model.md): x_O orbit normal (pitch axis), y_O local vertical, z_O
local horizontal (roll axis); yaw is about the local vertical.  For a rigid
body with principal axes along O, Ixx (orbit normal), Iyy (local vertical),
Izz (local horizontal), the linearised libration (Kaplan, *Modern Spacecraft
Dynamics and Control*, sec. 6.3, with his 1/2/3 = our z/x/y) is

    pitch:     psi'' + 3 n^2 (Izz - Iyy)/Ixx psi = 0
    roll-yaw:  s^4 + s^2 n^2 (1 + 3 kR + kR kY) + 4 kR kY n^4 = 0,
               kR = (Ixx - Iyy)/Izz,  kY = (Ixx - Izz)/Iyy.

Ixx > Izz > Iyy (largest inertia on the orbit normal, smallest on the local
vertical) is in the Lagrange stable region.

In the orbital frame, which rotates uniformly at n = theta_dot x_O on a
circular orbit, the Jacobi integral E_J = T - n . H + U_el + V_gg is
conserved (T, H inertial, about the CM; T - n.H = T2 - T0 in rotating
coordinates), V_gg = -1/2 sum m r^T G r = n^2/2 (3 o.J o - tr J) the
gravity-gradient potential (G = n^2 (3 o o^T - 1), docs/model.md).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from flexfmu.config.model import (CentralBody, Distribution, Initial, Joint, Member, Modes, Options,
                                  OrbitSpec, Spacecraft)
from flexfmu.dynamics.attitude import dcm_to_quat, euler_to_dcm, quat_to_dcm, rot_z
from flexfmu.dynamics.eom import Inputs, kinematics
from flexfmu.dynamics.invariants import invariants
from flexfmu.dynamics.linear import linearize
from flexfmu.dynamics.structure import build
from rhs_helpers import rhs_function
from flexfmu.simulate import simulate

U = Distribution.uniform
IXX, IYY, IZZ = 300.0, 100.0, 250.0            # kg m^2, Lagrange-stable ordering
ORBIT = OrbitSpec(period=5400.0)


def rigid(pitch=0.0, roll=0.0) -> Spacecraft:
    return Spacecraft("rigid", CentralBody(1000.0, (IXX, IYY, IZZ, 0.0, 0.0, 0.0)), orbit=ORBIT,
                      initial=Initial(pitch=pitch, roll=roll), options=Options(quadrature=8))


def closed_form_hz(n):
    """(pitch, roll-yaw slow, roll-yaw fast) frequencies [Hz] for mean motion n [rad/s]."""
    kR = (IXX - IYY) / IZZ
    kY = (IXX - IZZ) / IYY
    b = 1.0 + 3.0 * kR + kR * kY
    c = 4.0 * kR * kY
    disc = math.sqrt(b * b - 4.0 * c)
    w_slow = n * math.sqrt((b - disc) / 2.0)
    w_fast = n * math.sqrt((b + disc) / 2.0)
    w_pitch = n * math.sqrt(3.0 * (IZZ - IYY) / IXX)
    return w_pitch / (2 * math.pi), w_slow / (2 * math.pi), w_fast / (2 * math.pi)


def test_closed_form_reference_values():
    # guard the reference itself: kR = 0.8, kY = 0.5 -> b = 3.8, c = 1.6
    n = ORBIT.to_orbit().n
    fp, fs, ff = closed_form_hz(n)
    assert 2 * math.pi * fp / n == pytest.approx(math.sqrt(1.5), rel=1e-14)
    for w in (2 * math.pi * fs / n, 2 * math.pi * ff / n):
        s2 = -w * w
        assert s2 * s2 + 3.8 * s2 + 1.6 == pytest.approx(0.0, abs=1e-13)


def fit_frequencies(t, y, k):
    """Frequencies [Hz] of a least-squares fit of y(t) by k sinusoids plus a
    constant, the frequencies free; started from the peaks of a zero-padded,
    Hann-windowed FFT (so the fit does not assume the expected answer)."""
    dt = t[1] - t[0]
    N = t.size
    spec = np.abs(np.fft.rfft((y - y.mean()) * np.hanning(N), 16 * N))
    freq = np.fft.rfftfreq(16 * N, dt)
    peaks = [i for i in range(1, spec.size - 1) if spec[i] > spec[i - 1] and spec[i] >= spec[i + 1]]
    peaks = sorted(peaks, key=lambda i: -spec[i])[:k]
    w0 = np.sort(2 * np.pi * freq[peaks])
    amp = np.max(np.abs(y))

    def resid(par):
        out = np.full_like(t, par[-1]) - y
        for j in range(k):
            out += par[k + 2 * j] * np.cos(par[j] * t) + par[k + 2 * j + 1] * np.sin(par[j] * t)
        return out

    sol = least_squares(resid, np.r_[w0, np.zeros(2 * k + 1)], x_scale=np.r_[w0, np.full(2 * k + 1, amp)],
                        xtol=1e-14, ftol=1e-14)
    assert np.max(np.abs(sol.fun)) < 1e-3 * amp          # a k-sinusoid signal indeed
    return np.sort(sol.x[:k]) / (2 * np.pi)


def test_linear_model_rigid_libration_frequencies():
    orbit = ORBIT.to_orbit()
    lm = linearize(build(rigid()), orbit)
    f = lm.frequencies_hz()
    assert f.size == 3
    ref = np.sort(closed_form_hz(orbit.n))
    # central differences of the exact nonlinear map about zero libration
    # (observed 1e-15): 1e-9 relative, much tighter than the brief's 0.5 %
    np.testing.assert_allclose(f, ref, rtol=1e-9)
    # pitch is decoupled: its eigenvector has no roll/yaw component
    ev, V = np.linalg.eig(lm.A)
    k = np.argmin(np.abs(ev.imag - 2 * np.pi * closed_form_hz(orbit.n)[0]))
    v = V[:, k]
    assert np.all(np.abs(v[[1, 2, 4, 5]]) < 1e-8 * np.abs(v[[0, 3]]).max())


def test_nonlinear_pitch_frequency():
    orbit = ORBIT.to_orbit()
    fp = closed_form_hz(orbit.n)[0]
    res = simulate(build(rigid(pitch=0.01)), orbit, 4.0 / fp, output_interval=20.0, rtol=1e-10)
    assert res.success
    t, pitch = res.t, res.column("pitch")
    assert np.max(np.abs(res.column("roll"))) < 1e-9                # planar motion stays planar
    # zero crossings (linear interpolation between samples 20 s apart, 220
    # per period: interpolation error ~1e-5 of a half period)
    i = np.flatnonzero(np.sign(pitch[:-1]) != np.sign(pitch[1:]))
    tz = t[i] - pitch[i] * (t[i + 1] - t[i]) / (pitch[i + 1] - pitch[i])
    assert tz.size >= 7
    f_cross = 1.0 / (2.0 * np.mean(np.diff(tz)))
    f_fit = fit_frequencies(t, pitch, 1)[0]
    assert f_cross == pytest.approx(fp, rel=5e-3)            # brief: 0.5 %
    assert f_fit == pytest.approx(fp, rel=5e-3)
    # sharper: the exact pitch equation on a circular orbit is
    # Ixx psi'' + 3 n^2 (Izz - Iyy) sin psi cos psi = 0, a pendulum in 2 psi,
    # whose frequency falls by (2 psi0)^2 / 16 = psi0^2 / 4 = 2.5e-5 at
    # psi0 = 0.01 rad (observed 2.499e-5; fit error ~1e-8)
    assert f_fit / fp - 1.0 == pytest.approx(-0.01 ** 2 / 4.0, abs=1e-6)
    assert f_cross / fp - 1.0 == pytest.approx(-0.01 ** 2 / 4.0, abs=2e-5)


def test_nonlinear_roll_yaw_frequencies():
    orbit = ORBIT.to_orbit()
    _, fs, ff = closed_form_hz(orbit.n)
    # a pure roll offset excites both roll-yaw modes; 4 periods of the slow one
    res = simulate(build(rigid(roll=0.01)), orbit, 4.0 / fs, output_interval=20.0, rtol=1e-10)
    assert res.success
    # pitch is linearly decoupled: excited only through O(amp^2) terms
    # (observed 2e-4 rad = 2 amp^2); 5 % of the roll amplitude
    assert np.max(np.abs(res.column("pitch"))) < 5e-4
    got = fit_frequencies(res.t, res.column("roll"), 2)
    np.testing.assert_allclose(got, [fs, ff], rtol=5e-3)    # brief: 0.5 %
    np.testing.assert_allclose(got, [fs, ff], rtol=5e-4)    # observed -1.7e-4, -2.4e-5 (amplitude effects)


# --------------------------------------------------------------------------- Jacobi integral
def flexible_tree() -> Spacecraft:
    """Undamped flexible tree with CM offset, products of inertia, a plate
    carrying a hinged member (same topology as test_dynamics_conservation)."""
    hub = CentralBody(500.0, (300.0, 250.0, 200.0, 12.0, -8.0, 5.0), cm=(0.1, -0.05, 0.08))
    b1 = Member("B1", "Bc", "beam", 8.0, U(2.0), position=(0.5, 0.2, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
                EI_y=U(2000.0), EI_z=U(3500.0), modes=Modes(y=1, z=1))
    b2 = Member("B2", "Bc", "plate", 6.0, U(4.0), position=(-0.4, 0.0, 0.3), axis=(0, -1, 0), normal=(0, 0, 1),
                width=1.5, EI_z=U(8000.0), GJ=U(400.0), modes=Modes(z=1, torsion=1))
    b3 = Member("B3", "B2", "beam", 3.0, U(1.5), position=(6.0, 0.2, 0.0), axis=(0, 0, 1), normal=(1, 0, 0),
                EI_y=U(60.0), modes=Modes(y=1), joint=Joint("hinge", axis=(0.0, 1.0, 1.0), stiffness=150.0))
    # a short orbit period (n = 0.0105 rad/s) makes the gravity-gradient and
    # centrifugal terms large within a short horizon (the equations hold
    # for any mu / R^3; only the horizon is affordable this way)
    return Spacecraft("tree", hub, (b1, b2, b3), orbit=OrbitSpec(period=600.0),
                      options=Options(stiffening=True, gravity=True, quadrature=8))


def gravity_potential(model, t, x, n2):
    """-1/2 sum m r^T G r over the points + 1/2 tr(G I_c) for the rigid hub's
    own inertia (docs/model.md), computed from the point positions, not from J."""
    lay = model.layout
    kin = kinematics(model, t, x[lay.p], x[lay.p_dot])
    r = kin.rho - (kin.m @ kin.rho) / kin.m.sum()
    o = quat_to_dcm(x[lay.quaternion])[1, :]                 # local vertical in B
    G = n2 * (3.0 * np.outer(o, o) - np.eye(3))
    return -0.5 * float(np.einsum("j,ja,ab,jb->", kin.m, r, G, r)) + 0.5 * float(np.trace(G @ model.I_c))


def _jacobi_run():
    sc = flexible_tree()
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    _, thd, _, _, n2 = orbit.state_scalar(0.0)
    lay = model.layout
    C = euler_to_dcm(0.3, 0.2, -0.25)                       # large libration, off equilibrium
    x0 = np.zeros(lay.size)
    x0[lay.quaternion] = dcm_to_quat(C)
    x0[lay.omega] = thd * C[0, :] + np.array([0.002, -0.001, 0.003])
    x0[lay.p] = 0.02 * np.array([1.0, -1.0, 1.0, 0.5, -1.0, 1.0])
    x0[lay.p_dot] = 0.01 * np.array([1.0, 1.0, -1.0, 1.0, 1.0, -1.0])
    u = Inputs.zero(model)
    f = rhs_function(model)
    sol = solve_ivp(lambda t, y: f(t, y, u, thd, n2)[0], (0.0, 30.0), x0, method="DOP853",
                    rtol=1e-11, atol=1e-13, dense_output=True)
    assert sol.success
    return model, thd, n2, sol


@pytest.fixture(scope="module")
def jacobi_run():
    return _jacobi_run()


def _jacobi_terms(model, thd, n2, t, x, potential):
    inv = invariants(model, t, x, n2)
    Hx_O = (quat_to_dcm(x[0:4]) @ inv.H_B)[0]
    V = gravity_potential(model, t, x, n2) if potential == "independent" else inv.U_gg
    return inv.T - thd * Hx_O + inv.U_el + V, inv


# "invariants.U_gg": regression for a sign error found by this test (U_gg was
# n^2/2 (tr J - 3 o.J o); with it E_J drifted by 2e-2 relative here)
@pytest.mark.parametrize("potential", ["independent", "invariants.U_gg"])
def test_jacobi_integral_flexible_circular_orbit(jacobi_run, potential):
    model, thd, n2, sol = jacobi_run
    ts = np.linspace(0.0, sol.t[-1], 31)
    EJ, T, Uel, Ugg = [], [], [], []
    for t in ts:
        e, inv = _jacobi_terms(model, thd, n2, t, sol.sol(t), potential)
        EJ.append(e)
        T.append(inv.T)
        Uel.append(inv.U_el)
        Ugg.append(gravity_potential(model, t, sol.sol(t), n2))
    EJ = np.array(EJ)
    # the parts exchange energy (each varies by > 1 % of E_J; observed up to
    # 8 E_J, U_gg alone by ~0.1 E_J) ...
    for part in (T, Uel, Ugg):
        assert np.ptp(part) > 1e-2 * abs(EJ[0])
    # ... while E_J stays constant: DOP853 rtol 1e-11 gives ~1e-10; a wrong
    # gravity or centrifugal term gives 1e-3 or more.  Tolerance 1e-7 (brief).
    assert np.max(np.abs(EJ - EJ[0])) < 1e-7 * abs(EJ[0])


# regression: invariants.U_gg had the sign reversed (n^2/2 (tr J - 3 o.J o));
# the potential of the torque 3 n^2 o x J o used in eom is n^2/2 (3 o.J o - tr J)
def test_gravity_gradient_potential_value_and_sign():
    sc = rigid()
    model = build(sc)
    _, _, _, _, n2 = sc.orbit.to_orbit().state_scalar(0.0)
    lay = model.layout

    def state(C):
        x = np.zeros(lay.size)
        x[lay.quaternion] = dcm_to_quat(C)
        return x

    nominal = state(np.eye(3))                  # min-inertia axis (y_B, Iyy) on the local vertical
    flipped = state(rot_z(math.pi / 2))         # x_B (max inertia) on the local vertical
    u_nom = invariants(model, 0.0, nominal, n2).U_gg
    u_flip = invariants(model, 0.0, flipped, n2).U_gg
    # exact values n^2/2 (3 I_vertical - tr I)
    tr = IXX + IYY + IZZ
    assert u_nom == pytest.approx(0.5 * n2 * (3 * IYY - tr), rel=1e-12)
    assert u_flip == pytest.approx(0.5 * n2 * (3 * IXX - tr), rel=1e-12)
    # the stable gravity-gradient equilibrium (min axis vertical) is the minimum
    assert u_nom < u_flip


def test_U_gg_equals_point_sum_for_deformed_tree(jacobi_run):
    # J-based U_gg of invariants against -1/2 sum m r^T G r over the deformed
    # points (round-off: 1e-12 relative to the size of the terms)
    model, thd, n2, sol = jacobi_run
    for t in (0.0, 7.3, 21.1):
        x = sol.sol(t)
        ref = gravity_potential(model, t, x, n2)
        assert invariants(model, t, x, n2).U_gg == pytest.approx(ref, rel=1e-11)
