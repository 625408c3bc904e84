"""Member kinds are a registry (issue 15): a new ``type`` is registered from this module,
without editing flexfmu, and is loaded, validated and built through it.

The kind here is a tip mass: a massless stick of length L carrying all of the member's
mass m at its tip.  With the hub (mass M_h, inertia I_h about its CM at O_c) and the
tip at r_p = position + L axis, the system inertia about the common CM is
I_h + sum_i m_i (|d_i|^2 I - d_i d_i^T), d_i from r_c = m r_p / (m + M_h); on a hinge
about an axis a perpendicular to the stick the hinge's generalized mass is m L^2 (the
tip on a circle of radius L about the hinge).
"""
from __future__ import annotations

import numpy as np
import pytest

from flexfmu.config import ConfigError, loads_spacecraft
from flexfmu.config import members as member_kinds
from flexfmu.config.model import Distribution, Member, Modes
from flexfmu.dynamics import eom
from flexfmu.dynamics.structure import build

M_HUB, I_HUB = 750.0, (900.0, 800.0, 600.0)
L, MASS = 2.5, 12.0
POS, AXIS = np.array([0.3, 1.0, -0.2]), np.array([0.0, 1.0, 0.0])


def tip_stations(m, xg, wg, length):
    """All of the member's mass [kg] at its tip (fraction 1)."""
    return np.array([1.0]), np.array([m.mass()])


TIP_MASS = member_kinds.MemberKind(
    "tip_mass", "a point mass on a massless stick", directions=(), section_keys=frozenset(),
    section=lambda m: ([np.zeros(3)], [1.0]), stations=tip_stations, deployable=False)
# a bending-only ribbon: modes in member z only, a strip of a width
RIBBON = member_kinds.MemberKind(
    "ribbon", "a strip bending out of its plane only", directions=("bending_z",), section_keys=frozenset({"width"}),
    section=lambda m: member_kinds.box_section(m, m.width, 0.0))


@pytest.fixture
def kinds():
    """TIP_MASS and RIBBON registered for one test, removed after it."""
    for k in (TIP_MASS, RIBBON):
        member_kinds.register(k)
    yield
    for k in (TIP_MASS, RIBBON):
        member_kinds.unregister(k.name)


def toml(member: str, hinge: bool = False) -> str:
    joint = '\n[members.joint]\ntype = "hinge"\naxis = [0, 0, 1]\nstiffness = 40.0\n' if hinge else ""
    return f"""
name = "stick"
[central]
mass = {M_HUB}
inertia = [{I_HUB[0]}, {I_HUB[1]}, {I_HUB[2]}, 0.0, 0.0, 0.0]
[options]
gravity = false
[[members]]
name = "S"
position = {POS.tolist()}
axis = {AXIS.tolist()}
length = {L}
mass = {MASS}
{member}{joint}"""


def closed_form_inertia() -> np.ndarray:
    r_p = POS + L * AXIS
    r_c = MASS * r_p / (MASS + M_HUB)
    J = np.diag(I_HUB)
    for mass, r in ((M_HUB, np.zeros(3)), (MASS, r_p)):
        d = r - r_c
        J = J + mass * (d @ d * np.eye(3) - np.outer(d, d))
    return J


def test_a_registered_kind_builds_its_closed_form_inertia(kinds):
    model = build(loads_spacecraft(toml('type = "tip_mass"'), file="stick.toml"))
    assert model.layout.n == 0                            # no coordinates of its own
    np.testing.assert_allclose(model.static.m, [M_HUB, MASS], rtol=0, atol=0)
    np.testing.assert_allclose(model.static.rho0[1], POS + L * AXIS, rtol=1e-15, atol=1e-15)
    assert model.mass == pytest.approx(M_HUB + MASS, rel=1e-15)
    kin = eom.kinematics(model, 0.0, np.zeros(0), np.zeros(0))
    np.testing.assert_allclose(eom.mass_terms(model, kin).J, closed_form_inertia(), rtol=1e-13, atol=1e-10)


def test_a_registered_kind_on_a_hinge_has_the_point_mass_hinge_inertia(kinds):
    model = build(loads_spacecraft(toml('type = "tip_mass"', hinge=True), file="stick.toml"))
    assert list(model.layout.names) == ["S.hinge"]
    assert model.K[0, 0] == 40.0
    kin = eom.kinematics(model, 0.0, np.zeros(1), np.zeros(1))
    mt = eom.mass_terms(model, kin)
    # about the hinge (z through the root, perpendicular to the stick), less the part of the
    # tip's motion that moves the system CM: m L^2 - (m L)^2 / (M_h + m)
    expected = MASS * L * L - (MASS * L) ** 2 / (M_HUB + MASS)
    assert mt.M_pp[0, 0] == pytest.approx(expected, rel=1e-13)


def test_a_partly_elastic_kind_has_only_its_directions(kinds):
    sc = loads_spacecraft(toml('type = "ribbon"\nwidth = 0.4\nEI_z = 800.0\nmodes = { z = 2 }'), file="r.toml")
    model = build(sc)
    assert list(model.layout.names) == ["S.z1", "S.z2"]
    assert model.static.m.size == 1 + 2 * 12              # hub + 12 Gauss stations x 2 across the width
    with pytest.raises(ConfigError) as e:
        loads_spacecraft(toml('type = "ribbon"\nEI_y = 800.0\nmodes = { y = 1 }'), file="r.toml")
    assert any(p.key == "members[0] (S).modes" and "a ribbon member has no y modes" in p.message
               for p in e.value.problems), str(e.value)


@pytest.mark.parametrize("member,key,fragment", [
    ('type = "tip_mass"\nwidth = 0.5', "width", "applies to rigid and plate and ribbon members only"),
    ('type = "tip_mass"\nEI_z = 100.0\nmodes = { z = 1 }', "modes", "a tip_mass member has no modes"),
    ('type = "tip_mass"\ninitial_tip = [0.0, 0.01]', "initial_tip", "a tip_mass member has no elastic deflection"),
    ('type = "tip_mass"\n[members.deploy]\nfrom = 1.0\nto = 2.0\nduration = 10.0', "deploy",
     "a tip_mass member cannot deploy"),
    ('type = "stick"', "type", "must be one of ('rigid', 'beam', 'plate', 'tip_mass', 'ribbon')"),
], ids=["width", "modes", "initial-tip", "deploy", "unknown-type"])
def test_a_registered_kind_refuses_what_it_does_not_have(kinds, member, key, fragment):
    with pytest.raises(ConfigError) as e:
        loads_spacecraft(toml(member), file="stick.toml")
    assert any(p.key == f"members[0] (S).{key}" and fragment in p.message and p.file == "stick.toml"
               for p in e.value.problems), str(e.value)


def test_an_unregistered_kind_is_an_unknown_type():
    assert "tip_mass" not in member_kinds.names()
    with pytest.raises(ConfigError) as e:
        Member("S", "Bc", "tip_mass", L, Distribution.uniform(MASS / L))
    assert any(p.key == "type" and "got 'tip_mass'" in p.message for p in e.value.problems)


def test_registration_is_checked():
    with pytest.raises(ValueError, match="'beam' exists already"):
        member_kinds.register(member_kinds.get("beam"))
    with pytest.raises(ConfigError, match="directions"):
        member_kinds.MemberKind("twisty", "", directions=("torsion", "bending_y"), section_keys=frozenset(),
                                section=lambda m: ([np.zeros(3)], [1.0]))
    with pytest.raises(ConfigError, match="section_keys"):
        member_kinds.MemberKind("fat", "", directions=(), section_keys=frozenset({"radius"}),
                                section=lambda m: ([np.zeros(3)], [1.0]))
    with pytest.raises(KeyError, match="no member type 'nothing'"):
        member_kinds.unregister("nothing")


def test_the_builtin_kinds_keep_their_coordinates():
    assert member_kinds.names()[:3] == ("rigid", "beam", "plate")
    assert member_kinds.get("rigid").directions == ()
    assert member_kinds.get("plate").directions == ("bending_y", "bending_z", "torsion", "axial")
    m = Member("P", "Bc", "plate", 4.0, Distribution.uniform(2.0), width=1.0, EI_z=Distribution.uniform(1e3),
               GJ=Distribution.uniform(1e2), modes=Modes(z=1, torsion=1))
    offs, wts = member_kinds.kind_of(m).section(m)
    # the 2-point rule across the width: second moment w^2 / 12 per kg
    assert sum(w * o[1] ** 2 for o, w in zip(offs, wts)) == pytest.approx(1.0 / 12, rel=1e-15)
