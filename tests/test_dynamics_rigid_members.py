"""A rigid member with ``width`` and ``thickness`` is a uniform box (issue 14).

A 9.7 m x 2.4 m x 0.1 m, 57 kg rigid panel has, about its own CM and in its own
axes, the box inertia m/12 diag(w^2 + t^2, L^2 + t^2, L^2 + w^2); as a line mass
(width 0) it lost m w^2/12 = 27.4 kg m^2 about its axis-normal and axis.  The
system inertia about the common CM then follows from the parallel-axis theorem
(J = sum_i [J_i + m_i (|d_i|^2 I - d_i d_i^T)], d_i from the system CM).
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu.config import ConfigError
from flexfmu.config.model import CentralBody, Distribution, Member, Options, Spacecraft
from flexfmu.dynamics import eom
from flexfmu.dynamics.structure import build

L, W, TH, MASS = 9.7, 2.4, 0.1, 57.0


def panel(width=W, thickness=TH, **kw) -> Member:
    # along y_B from (0, 1.5, 0), normal x_B: member y = normal x axis = x_B x y_B = z_B
    return Member("P", "Bc", "rigid", L, Distribution.uniform(MASS / L), position=(0.0, 1.5, 0.0), axis=(0, 1, 0),
                  normal=(1, 0, 0), width=width, thickness=thickness, **kw)


def system_inertia(member: Member) -> np.ndarray:
    sc = Spacecraft("box", CentralBody(750.0, (900.0, 800.0, 600.0, 0.0, 0.0, 0.0)), (member,),
                    options=Options(gravity=False, quadrature=4))
    model = build(sc)
    kin = eom.kinematics(model, 0.0, np.zeros(0), np.zeros(0))
    return eom.mass_terms(model, kin).J


def expected_inertia(w: float, t: float) -> np.ndarray:
    m, M_h = MASS, 750.0
    # the panel's axes in B: x (member) = y_B, y = z_B, z (normal) = x_B
    J_box = m / 12 * np.diag([L * L + w * w,           # about x_B = member z (the normal)
                              w * w + t * t,           # about y_B = member x (the axis)
                              L * L + t * t])          # about z_B = member y (across the width)
    r_p = np.array([0.0, 1.5 + L / 2, 0.0])
    r_c = m * r_p / (m + M_h)
    J = np.diag([900.0, 800.0, 600.0]) + J_box
    for mass, r in ((M_h, np.zeros(3)), (m, r_p)):
        d = r - r_c
        J += mass * (d @ d * np.eye(3) - np.outer(d, d))
    return J


@pytest.mark.parametrize("w,t", [(W, TH), (W, 0.0), (0.0, TH), (0.0, 0.0)],
                         ids=["box", "plate", "strip", "line"])
def test_rigid_member_gets_the_full_box_inertia(w, t):
    J = system_inertia(panel(w, t))
    np.testing.assert_allclose(J, expected_inertia(w, t), rtol=1e-13, atol=1e-10)


def test_width_is_not_ignored():
    """The issue's figure: the width adds m w^2 / 12 = 27.36 kg m^2 about the member's normal
    (x_B) and its axis (y_B), nothing about the width direction (z_B)."""
    dJ = system_inertia(panel(W, 0.0)) - system_inertia(panel(0.0, 0.0))
    assert dJ[0, 0] == pytest.approx(MASS * W * W / 12, rel=1e-13)
    assert dJ[1, 1] == pytest.approx(MASS * W * W / 12, rel=1e-13)
    assert abs(dJ[2, 2]) < 1e-10
    assert MASS * W * W / 12 == pytest.approx(27.36, abs=0.005)


@pytest.mark.parametrize("kw,key,fragment", [
    (dict(type="beam", width=1.0), "width", "applies to plates only and to rigid members"),
    (dict(type="plate", thickness=0.1), "thickness", "applies to rigid members only"),
    (dict(thickness=-0.1), "thickness", "must be >= 0"),
    (dict(polar_inertia_per_length=Distribution.uniform(1.0)), "polar_inertia_per_length", "not both"),
], ids=["beam-width", "plate-thickness", "negative-thickness", "box-and-polar"])
def test_cross_section_keys_that_do_not_apply_are_refused(kw, key, fragment):
    base = dict(name="P", parent="Bc", type="rigid", length=L, mass_per_length=Distribution.uniform(MASS / L),
                axis=(0, 1, 0), normal=(1, 0, 0), width=W, thickness=TH)
    base.update(kw)
    if base["type"] != "rigid":
        base.update(EI_z=Distribution.uniform(1e4))
        base.setdefault("width", 0.0)
        if base["type"] == "beam":
            base["thickness"] = 0.0
        if base["type"] == "plate":
            base["width"] = W
    with pytest.raises(ConfigError) as e:
        Member(**base)
    assert any(p.key == key and fragment in p.message for p in e.value.problems), str(e.value)
