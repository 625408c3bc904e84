"""The linear model (flexfmu.dynamics.linear) against the nonlinear equations.

Flexible spacecraft in a circular orbit with gravity gradient: a vertical
boom (in- and out-of-plane bending) and a horizontal plate on a hub whose
inertia makes the gravity-gradient equilibrium stable.  The boom and plate
shift the CM off the hub axes, so the equilibrium has a nonzero pitch and
static deflection: the linearisation point is nontrivial.

Orbit period 200 s (n = 0.031 rad/s): the equations hold for any mu / R^3,
and this keeps attitude and structural time scales within a factor ~40 so
that two pitch periods are affordable, while making the gravity-gradient and
orbital-rate coupling of the modes (~n^2 / omega^2 ~ 1e-2) visible.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from flexfmu.config.model import CentralBody, Distribution, Member, Modes, Options, OrbitSpec, Spacecraft
from flexfmu.dynamics.attitude import dcm_to_quat, euler_rate_matrix, euler_to_dcm
from flexfmu.dynamics.linear import linearize
from flexfmu.dynamics.structure import build
from flexfmu.simulate import simulate

U = Distribution.uniform


def spacecraft() -> Spacecraft:
    boom = Member("B1", "Bc", "beam", 8.0, U(1.0), position=(0.0, 0.5, 0.0), axis=(0, 1, 0), normal=(0, 0, 1),
                  EI_y=U(150.0), EI_z=U(250.0), modes=Modes(y=1, z=1))
    plate = Member("B2", "Bc", "plate", 5.0, U(2.0), position=(0.0, 0.0, 0.6), axis=(0, 0, 1), normal=(0, 1, 0),
                   width=1.0, EI_z=U(400.0), modes=Modes(z=1))
    return Spacecraft("gg", CentralBody(150.0, (120.0, 40.0, 100.0, 0.0, 0.0, 0.0)), (boom, plate),
                      orbit=OrbitSpec(period=200.0), options=Options(stiffening=True, gravity=True, quadrature=8))


@pytest.fixture(scope="module")
def setup():
    sc = spacecraft()
    model = build(sc)
    orbit = sc.orbit.to_orbit()
    return model, orbit, linearize(model, orbit)


def test_eigenvalues_are_imaginary_pairs(setup):
    model, orbit, lm = setup
    ev = lm.eigenvalues()
    n = model.layout.n
    assert ev.size == 2 * (3 + n)
    # undamped, stable: Re(lambda) is central-difference noise (observed
    # 7e-11 |lambda|); an unstable or dissipative term gives O(n) or more
    assert np.max(np.abs(ev.real) / np.abs(ev)) < 1e-7
    # in conjugate pairs, all oscillatory (no zero eigenvalue: gravity
    # gradient stiffens all three libration axes)
    assert np.min(np.abs(ev)) > 0.5 * orbit.n
    assert np.count_nonzero(ev.imag > 0) == 3 + n
    # the equilibrium is not trivial (CM offset -> pitch bias, sag of the plate)
    assert abs(lm.x_op[0]) > 1e-2
    assert abs(lm.x_op[3 + model.layout.index("B2.z1")]) > 1e-4


def _compare(model, orbit, lm, amp, t_end):
    """Max |nonlinear - linear| per state component, divided by amp."""
    lay = model.layout
    n = lay.n
    thd = orbit.state_scalar(0.0)[1]
    d = np.zeros(lm.A.shape[0])
    d[0:3] = amp                         # rad
    d[3:3 + n] = amp                     # m
    xe = lm.x_op + d
    ang = xe[0:3]
    C = euler_to_dcm(*ang)
    x0 = np.zeros(lay.size)
    x0[lay.quaternion] = dcm_to_quat(C)
    x0[lay.omega] = euler_rate_matrix(ang[1], ang[2]) @ xe[3 + n:6 + n] + thd * C[0, :]
    x0[lay.p] = xe[3:3 + n]
    x0[lay.p_dot] = xe[6 + n:6 + 2 * n]
    res = simulate(model, orbit, t_end, output_interval=t_end / 200, rtol=1e-9, x0=x0)
    assert res.success
    nonlinear = np.column_stack([res.column(name) for name in lm.state_names])
    linear = np.array([lm.x_op + expm(lm.A * t) @ d for t in res.t])
    return np.max(np.abs(nonlinear - linear), axis=0) / amp


def test_linear_response_matches_nonlinear(setup):
    model, orbit, lm = setup
    # pitch period from the eigenvector with the largest pitch share
    ev, V = np.linalg.eig(lm.A)
    up = ev.imag > 0
    share = np.abs(V[0]) / np.linalg.norm(V[:3 + model.layout.n], axis=0)
    k = np.flatnonzero(up)[np.argmax(share[up])]
    t_end = 2.0 * 2 * np.pi / ev[k].imag
    assert t_end > 1.0 * 200.0                        # about two pitch periods ~ 1.6 orbits
    err_small = _compare(model, orbit, lm, 1e-4, t_end)
    # ~1 % of the perturbation on every angle, coordinate and rate over two
    # pitch periods (observed 1.2e-3: the O(amp^2) nonlinearity; DOP853 at
    # rtol 1e-9 contributes < 1e-5 of amp)
    assert err_small.max() < 1e-2, err_small
    # the residual is the nonlinearity, not a linearisation error: it grows
    # ~ amp^2, i.e. the error relative to the amplitude grows ~ 10x for a
    # 10x larger perturbation (a wrong A entry would give a ratio ~1)
    err_big = _compare(model, orbit, lm, 1e-3, t_end)
    ratio = err_big.max() / err_small.max()
    assert 5.0 < ratio < 20.0, ratio


class _FakeForm:
    """An EulerForm stand-in (n = 1, no wheels) whose accelerations are
    ``accel(z)`` for z = (pitch, roll, yaw, p): the equilibrium solve's logic
    on a problem with a known answer."""

    def __init__(self, accel):
        self.n, self.nw, self.accel = 1, 0, accel

        class _Layout:
            names = ["B1.z1"]

        class _Model:
            layout = _Layout()
        self.model = _Model()

    def __call__(self, xe, u):
        out = np.zeros(8)
        out[4:8] = self.accel(xe[0:4])
        return out


Z_STAR = np.array([0.3, -0.02, 0.01, 1e-3])


def test_equilibrium_is_judged_by_the_residual_not_the_solver_flag(monkeypatch):
    import scipy.optimize
    from flexfmu.dynamics import linear as lin

    form = _FakeForm(lambda z: (z - Z_STAR) + 0.5 * (z - Z_STAR) ** 3)

    class _Flagged:                      # converged to round-off, but flagged as failed
        x = Z_STAR + 1e-15
        success = False
        message = "The iteration is not making good progress"
    monkeypatch.setattr(lin, "root", lambda *a, **k: _Flagged())
    xe = lin.equilibrium(form)
    np.testing.assert_allclose(xe[0:4], Z_STAR, rtol=0, atol=1e-12)
    assert np.all(xe[4:] == 0)
    # a solver result that is simply wrong is polished by Newton steps, not returned as is
    monkeypatch.setattr(lin, "root", scipy.optimize.root)
    _Flagged.x = Z_STAR + 1e-3
    monkeypatch.setattr(lin, "root", lambda *a, **k: _Flagged())
    np.testing.assert_allclose(lin.equilibrium(form)[0:4], Z_STAR, rtol=0, atol=1e-12)


def test_no_equilibrium_is_an_error_naming_the_coordinate():
    from flexfmu.dynamics.linear import EquilibriumError, equilibrium

    # the roll acceleration never vanishes: 1 + roll^2 > 0
    form = _FakeForm(lambda z: np.array([z[0] - 0.3, 1.0 + z[1] ** 2, z[2], z[3]]))
    with pytest.raises(EquilibriumError, match=r"no static equilibrium.*roll") as err:
        equilibrium(form)
    assert err.value.names[1] == "roll" and abs(err.value.residual[1]) >= 1.0


def test_neutral_equilibrium_is_accepted():
    from flexfmu.dynamics.linear import equilibrium

    # yaw has no restoring acceleration at all (free flight): a neutral direction, zero residual
    form = _FakeForm(lambda z: np.array([z[0] - 0.3, z[1], 0.0, z[3] - 1e-3]))
    np.testing.assert_allclose(equilibrium(form)[0:4], [0.3, 0.0, 0.0, 1e-3], rtol=0, atol=1e-12)
