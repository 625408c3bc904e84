"""Absolute tolerances scaled with each coordinate's physical size (issue 14).

Rule (docs/model.md "Absolute tolerances"): ``atol`` on the quaternion; every
other component's bound carries the energy of an attitude-rate error atol x
OMEGA_REF, eps^2 = J_mean (atol OMEGA_REF)^2:

    1/2 J_aa tol(omega_a)^2 = 1/2 M_kk tol(p_dot_k)^2 = 1/2 K_kk tol(p_k)^2 = eps^2 / 2,

except that tol(p_k) is at least atol x RESOLUTION (a very stiff coordinate), with
tol(p_dot_k) = tol(p_k) omega_k.

Consequence checked on the symmetric out-of-plane SFU deployment (study B2):
every output that the mirror symmetry keeps at zero stays below 1e-12 (SI
units) over half an orbit; with one elastic tolerance of 1e-10 for all
coordinates the pedal tips reached 1.2e-10 m.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu import native
from flexfmu.config import load_spacecraft
from flexfmu.dynamics.eom import kinematics, lengths_at, mass_terms, stiffness_damping
from flexfmu.dynamics.structure import build
from flexfmu.propagate import OMEGA_REF, RESOLUTION, absolute_tolerances
from flexfmu.simulate import run


@pytest.mark.parametrize("name", ["sfu", "pmc"])
def test_every_bound_carries_the_same_energy(name):
    model = build(load_spacecraft(name))
    lay = model.layout
    atol = 1e-12
    a = absolute_tolerances(model, atol)
    L = lengths_at(model, 0.0) if model.deploying else None
    mt = mass_terms(model, kinematics(model, 0.0, model.p0, np.zeros(lay.n), L))
    K, _ = stiffness_damping(model, L[0] if L is not None else None)
    J = np.diag(mt.J)
    e2 = J.mean() * (atol * OMEGA_REF) ** 2
    np.testing.assert_array_equal(a[lay.quaternion], atol)
    np.testing.assert_allclose(J * a[lay.omega] ** 2, e2, rtol=1e-13)
    # above the resolution floor atol x RESOLUTION (no floored coordinate in these two)
    assert a[lay.p].min() > atol * RESOLUTION
    np.testing.assert_allclose(np.diag(mt.M_pp) * a[lay.p_dot] ** 2, e2, rtol=1e-13)
    np.testing.assert_allclose(np.diag(K) * a[lay.p] ** 2, e2, rtol=1e-13)
    # a light stiff mode is bounded tighter than a heavy soft one, unlike the old single 1e-10 m
    assert a[lay.p].max() / a[lay.p].min() > 2.0 if lay.n > 2 else True
    assert a[lay.p].max() < 1e-10


def test_a_stiff_coordinate_is_floored_at_the_resolution():
    """pmc's B2 radiator 1e9 times stiffer (3.18 kHz): eps / sqrt(K) would be 2e-17 m, below the
    round-off of its quasi-static value; the bound is atol x RESOLUTION and its rate's that times
    omega_k (an oscillation of that size)."""
    model = build(load_spacecraft("pmc", overrides={"B2.EI_z": 67752600000000}))
    lay = model.layout
    a = absolute_tolerances(model, 1e-12)
    k = lay.index("B2.z1")
    K, _ = stiffness_damping(model, None)
    mt = mass_terms(model, kinematics(model, 0.0, model.p0, np.zeros(lay.n)))
    w = math.sqrt(K[k, k] / mt.M_pp[k, k])
    assert w / (2 * math.pi) == pytest.approx(3.18e3, rel=0.01)
    assert a[lay.p][k] == 1e-12 * RESOLUTION
    assert a[lay.p_dot][k] == pytest.approx(1e-12 * RESOLUTION * w, rel=1e-14)


def test_coordinate_without_stiffness_uses_the_reference_rate():
    """A free hinge (k = 0): tol(p) = tol(p_dot) / OMEGA_REF."""
    from flexfmu.config.model import CentralBody, Distribution, Joint, Member, Spacecraft

    bar = Member("P", "Bc", "rigid", 4.0, Distribution.uniform(2.0), joint=Joint("hinge", (0, 0, 1), 0.0))
    model = build(Spacecraft("free_hinge", CentralBody(100.0, (10.0, 20.0, 30.0, 0, 0, 0)), (bar,)))
    a = absolute_tolerances(model, 1e-12)
    assert a[model.layout.p][0] == pytest.approx(a[model.layout.p_dot][0] / OMEGA_REF, rel=1e-15)
    assert math.isfinite(a[model.layout.p][0])


# outputs the out-of-plane symmetry keeps at zero, in SI units (the ug/m forms are these x 1e5)
ZERO_BY_SYMMETRY = ("pitch", "roll", "yaw", "pitch_rate", "roll_rate", "yaw_rate", "q1", "q2", "q3",
                    "omega_y", "omega_z", "omega_rel_x", "omega_rel_y", "omega_rel_z", "alpha_x", "alpha_y",
                    "alpha_z", "B1.z1", "B2.z1", "B1.z1_rate", "B2.z1_rate", "B1.tip", "B2.tip", "H_y", "H_z",
                    "elastic_energy")


@pytest.mark.skipif(not native.available(), reason="compiled core unavailable")
def test_symmetric_out_of_plane_deployment_stays_at_zero():
    sc = load_spacecraft("sfu", overrides={"orientation": "out-of-plane"})
    res = run(sc, 2700.0, output_interval=1.0)
    assert res.status == 0, res.message
    worst = {c: float(np.abs(res.column(c)).max()) for c in ZERO_BY_SYMMETRY}
    assert max(worst.values()) < 1e-12, {c: f"{v:.2e}" for c, v in worst.items() if v >= 1e-12}
    # the run is not trivially at rest: the orbital rate spins it about the pedal axes and they deploy
    assert res.column("omega_x").min() > 1e-3 and res.column("B1.length")[-1] == pytest.approx(9.7)
