"""Headline numbers of the built-in configurations against the study's tables."""
import math

import numpy as np
import pytest

from flexfmu.config import load_spacecraft
from flexfmu.config.model import Options, Spacecraft
from flexfmu.dynamics import shapes
from flexfmu.dynamics.eom import lengths_at
from flexfmu.dynamics.linear import linearize
from flexfmu.dynamics.structure import build


def _clamped_frequency(mu, EI, l):
    """First clamped-free frequency [Hz] of a uniform member from the model's own integrals."""
    xg, wg = shapes.gauss01(16)
    phi, _, d2 = shapes.bending(1, xg)
    K = EI * np.sum(wg * d2 * d2) / l**3
    M = mu * l * np.sum(wg * phi * phi)
    return math.sqrt(K / M) / (2 * math.pi)


def test_sfu_table2():
    sc = load_spacecraft("sfu")
    model = build(sc)
    assert model.mass == pytest.approx(3886.0 + 2 * 57.0, rel=1e-12)     # Table 2: before = after
    assert model.layout.names == ["B1.z1", "B2.z1"]                       # q = [psi, phi, lambda, e1, e2]
    for m in sc.members:
        mu, EI = m.mass_per_length.mean(), m.EI_z.mean()
        assert _clamped_frequency(mu, EI, 3.0) == pytest.approx(1.934, rel=2e-3)    # Table 2, before
        assert _clamped_frequency(mu, EI, 9.7) == pytest.approx(0.185, rel=2e-3)    # Table 2, after
    # the roots at B_c's faces (l_c = 4.9 m), the stowed stacks on B's y axis at 2.0 m
    for d, sgn in zip(model.deploying, (1.0, -1.0)):
        np.testing.assert_allclose(d.root, [0.0, sgn * 4.9 / 2, 0.0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(d.stowage, [0.0, sgn * 2.0, 0.0], rtol=0, atol=1e-15)
    # B_c with the stowed material (stacks and channels) as the model builds it: after the
    # deployment Table 2's B_c exactly (the channels are booked out of the central body),
    # before it B_c plus 2 (57 - 17.6) kg stowed on the y axis
    m_after, I_after = _body_with_stowed(model, 601.0)
    assert m_after == pytest.approx(3886.0, rel=1e-12)
    np.testing.assert_allclose(np.diag(I_after), [7524.0, 4410.0, 5764.0], rtol=1e-12)
    m_before, I_before = _body_with_stowed(model, 0.0)
    assert m_before == pytest.approx(3964.8, rel=1e-4)
    assert I_before[0, 0] == pytest.approx(7839.2, rel=1e-4)
    # the width spread of the stack (2.4 m plates) adds m_s w^2/12 to I_yy (Table 2: a point)
    assert I_before[1, 1] - 4410.0 == pytest.approx((m_before - 3886.0) * 2.4**2 / 12, rel=1e-9)
    assert lengths_at(model, 300.0)[0] == pytest.approx([3.0 + 6.7 / 2] * 2)  # 10 min at constant speed


def _body_with_stowed(model, t):
    """(mass, inertia about O_c) of the central body, stowed stacks and channels at t: every
    point of the model's kinematics but the deployed parts, p = 0."""
    from flexfmu.dynamics.eom import kinematics

    n = model.layout.n
    kin = kinematics(model, t, np.zeros(n), np.zeros(n))
    keep = np.ones(kin.m.size, bool)
    ns = model.static.m.size
    keep[ns:ns + model.deploy_points.xi.size] = False
    m, r = kin.m[keep], kin.rho[keep]
    P = r.T @ (m[:, None] * r)
    return float(m.sum()), np.trace(P) * np.eye(3) - P + model.I_c


def test_pmc_table1():
    sc = load_spacecraft("pmc")
    model = build(sc)
    assert model.layout.n + 3 == 15                                   # the study's 15 coordinates
    assert model.mass == pytest.approx(154583 + 270 + 2 * 1395 + 2 * 450 + 4 * 444, rel=1e-9)
    table = {"B1": (26.7, 270, 0.5), "B2": (11.5, 1395, 0.1), "B4": (11.5, 450, 0.1), "B6": (33.0, 444, 0.1)}
    for name, (l, mass, f) in table.items():
        m = sc.member(name)
        EI = (m.EI_z or m.EI_y).mean()
        assert _clamped_frequency(mass / l, EI, l) == pytest.approx(f, rel=1e-3)
    # the power boom alone (cluster + truss), free-free: first elastic frequency 0.193 Hz
    boom = Spacecraft("boom", sc.central, options=Options(gravity=False, quadrature=12))
    lin = linearize(build(boom), boom.orbit.to_orbit())
    f = lin.frequencies_hz()
    f = f[f > 0.01]                      # above the orbital-rate libration (no gravity gradient)
    assert f[0] == pytest.approx(0.193, rel=2e-3)
