"""Free-free structures: analytic beam frequencies and rigid-body mode identification."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexfmu.fem import (BeamSection, Member, Node, PlateStrip, PointMass, RigidLink, Structure, assemble,
                         chordwise_limit_hz, modes, plate_strip_section)

FREE_FREE_BETA_L = (4.7300, 7.8532)


def test_free_free_beam_frequencies(beam_line):
    length, ei, rhoa = 4.0, 2.0e5, 6.0
    section = BeamSection(EA=1e9, GJ=1e5, EI_y=3 * ei, EI_z=ei, mass_per_length=rhoa, polar_inertia=0.1)
    system = beam_line(section, length, 30)
    result = modes(system.K, system.M, 4)
    # planar free-free beam: translation along y and rotation about z
    assert result.n_rigid == 2
    assert np.all(result.omega[:2] < 1e-5 * result.elastic_omega[0])
    beta_l = length * np.sqrt(result.elastic_omega) * (rhoa / ei) ** 0.25
    np.testing.assert_allclose(beta_l, FREE_FREE_BETA_L, atol=1e-4)


def _space_frame():
    """An L-shaped free-flying frame with a rigidly attached off-axis body."""
    sec = BeamSection(EA=5e6, GJ=2e3, EI_y=4e3, EI_z=3e3, kGA_y=1e6, kGA_z=8e5, mass_per_length=2.0,
                      polar_inertia=0.05, rotary_inertia_y=0.01, rotary_inertia_z=0.02)
    nodes = [Node("A", (0, 0, 0)), Node("B", (4, 0, 0)), Node("C", (4, 3, 0)), Node("D", (4, 3, 2)),
             Node("E", (4.5, 3.2, 2.3))]
    members = [Member("A", "B", sec, (0, 0, 1), 6), Member("B", "C", sec, (0, 0, 1), 5),
               Member("C", "D", sec, (1, 0, 0), 4)]
    masses = [PointMass("E", 5.0, np.diag([1.0, 2.0, 3.0]), (0.1, 0.0, 0.0)), PointMass("A", 2.0)]
    return Structure(nodes, members, point_masses=masses, rigid_links=[RigidLink("D", "E")])


def test_free_free_space_frame_has_exactly_six_rigid_body_modes():
    system = assemble(_space_frame())
    result = modes(system.K, system.M, 10)
    assert result.n_rigid == 6
    assert result.rigid.tolist() == [True] * 6 + [False] * 4
    assert result.omega[:6].max() < 1e-5 * result.elastic_omega[0]
    assert result.elastic_omega[0] > 1.0  # clearly elastic
    # the rigid modes span exactly the six rigid-body motions of the structure
    r = system.rigid_body_vectors()
    u = system.expand(result.rigid_shapes)
    coef = np.linalg.lstsq(r, u, rcond=None)[0]
    assert np.abs(r @ coef - u).max() < 1e-9 * np.abs(u).max()
    assert np.linalg.matrix_rank(coef, tol=1e-8) == 6
    # elastic modes carry no net momentum: M-orthogonal to every rigid motion
    p = r.T @ system.M_full @ system.expand(result.elastic_shapes)
    assert np.abs(p).max() < 1e-8
    # total mass from the rigid-body mass matrix
    total = 2.0 * (4 + 3 + 2) + 5.0 + 2.0
    np.testing.assert_allclose(np.diag((r.T @ system.M_full @ r)[:3, :3]), total, rtol=1e-12)


def test_panel_33m_equivalent_beam_free_free():
    plate = PlateStrip(width=6.0, thickness=0.25, youngs_modulus=70e9, poisson_ratio=0.33, density=2700.0)
    sec = plate_strip_section(plate)
    b, t, g = 6.0, 0.25, 70e9 / (2 * 1.33)
    assert sec.EI_y == pytest.approx(70e9 * b * t ** 3 / 12)
    assert sec.EI_z == pytest.approx(70e9 * t * b ** 3 / 12)
    assert sec.GJ == pytest.approx(g * b * t ** 3 / 3 * (1 - 0.63 * t / b))
    assert sec.mass_per_length == pytest.approx(2700 * b * t)
    length = 33.0
    system = assemble(Structure([Node("root", (0, 0, 0)), Node("tip", (length, 0, 0))],
                                [Member("root", "tip", sec, (0, 1, 0), n_elements=40)]))
    result = modes(system.K, system.M, 9)
    assert result.n_rigid == 6
    f = result.elastic_frequency_hz
    c = math.sqrt(sec.EI_y / sec.mass_per_length) / (2 * math.pi * length ** 2)
    # out-of-plane bending: Euler-Bernoulli up to shear / rotary inertia, which
    # lower the frequency by O((beta L)^2 (t/L)^2) ~ 1e-4 here
    f_eb = np.array([4.730040744862704, 7.853204624095838]) ** 2 * c
    assert np.all(f[:2] < f_eb)
    np.testing.assert_allclose(f[:2], f_eb, rtol=1e-3)
    f_torsion = math.sqrt(sec.GJ / sec.polar_inertia) / (2 * length)
    assert f[2] == pytest.approx(f_torsion, rel=1e-3)
    assert f.max() < chordwise_limit_hz(plate) / 3  # inside the validity range of the idealisation


@pytest.mark.parametrize("count", [1, 3, 6])
def test_a_small_count_on_a_free_body_gives_rigid_modes_only(count):
    """Fewer modes asked for than the six rigid-body modes: all are rigid (the solver still finds
    the gap to the first elastic mode), none is reported as a 0 Hz elastic mode."""
    system = assemble(_space_frame())
    result = modes(system.K, system.M, count)
    assert result.rigid.size == count and result.n_rigid == count and result.n_elastic == 0
    full = modes(system.K, system.M, 10)
    assert result.omega.max() < 1e-5 * full.elastic_omega[0]
