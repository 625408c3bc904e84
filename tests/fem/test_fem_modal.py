"""Dense and sparse eigen solvers: agreement, mass normalisation, rigid-mode split."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from flexfmu.fem import (BeamSection, FEMError, Member, Node, PlateStrip, PointMass, RigidLink, Structure,
                         Support, assemble, classify_rigid, modes, modes_dense, modes_sparse,
                         plate_strip_section)
from flexfmu.fem.modal import normalize_signs


def _frame(supports=()):
    sec = BeamSection(EA=5e6, GJ=2e3, EI_y=4e3, EI_z=3e3, kGA_y=1e6, kGA_z=8e5, mass_per_length=2.0,
                      polar_inertia=0.05, rotary_inertia_y=0.01, rotary_inertia_z=0.02)
    panel = plate_strip_section(PlateStrip(width=0.6, thickness=0.02, youngs_modulus=7e10, poisson_ratio=0.3,
                                           density=2700.0))
    nodes = [Node("A", (0, 0, 0)), Node("B", (4, 0, 0)), Node("C", (4, 3, 0)), Node("D", (4, 3, 2)),
             Node("E", (4.5, 3.2, 2.3)), Node("F", (0, 0, 3))]
    members = [Member("A", "B", sec, (0, 0, 1), 8), Member("B", "C", sec, (0, 0, 1), 6),
               Member("C", "D", sec, (1, 0, 0), 4), Member("A", "F", panel, (1, 1, 0), 6)]
    return Structure(nodes, members, point_masses=[PointMass("E", 5.0, np.diag([1.0, 2.0, 3.0]))],
                     rigid_links=[RigidLink("D", "E")], supports=supports)


@pytest.mark.parametrize("supports", [(), (Support("A"),)], ids=["free-free", "clamped"])
def test_dense_and_sparse_agree(supports):
    system = assemble(_frame(supports))
    count = 14
    dense = modes_dense(system.K, system.M, count)
    sparse = modes_sparse(system.K, system.M, count)
    assert dense.n_rigid == sparse.n_rigid == (0 if supports else 6)
    np.testing.assert_array_equal(dense.rigid, sparse.rigid)
    np.testing.assert_allclose(sparse.elastic_omega, dense.elastic_omega, rtol=1e-9)
    for res in (dense, sparse):
        gram = res.shapes.T @ system.M @ res.shapes
        np.testing.assert_allclose(gram, np.eye(count), atol=1e-10)
        kk = res.shapes.T @ system.K @ res.shapes
        np.testing.assert_allclose(np.diag(kk), res.eigenvalues, rtol=1e-8, atol=1e-6)
        np.testing.assert_allclose(res.frequency_hz, res.omega / (2 * np.pi))
    # identical elastic shapes up to sign (frequencies are distinct here, so each mode
    # is determined up to sign); the sign rule itself is tested separately below
    assert np.all(np.diff(dense.elastic_omega) / dense.elastic_omega[1:] > 1e-6)
    s = np.sign(np.einsum("ik,ik->k", sparse.elastic_shapes, system.M @ dense.elastic_shapes))
    np.testing.assert_allclose(sparse.elastic_shapes * s, dense.elastic_shapes, atol=1e-6)
    # identical rigid-body subspaces
    if dense.n_rigid:
        cross = dense.rigid_shapes.T @ system.M @ sparse.rigid_shapes
        np.testing.assert_allclose(np.linalg.svd(cross, compute_uv=False), 1.0, atol=1e-8)


def test_sign_rule_is_decided_by_a_margin_not_by_round_off():
    # a column with a +-tie at its largest magnitude (a symmetric mode): round-off on
    # either tied entry must not flip the sign, nor may scaling or the solver's sign
    v = np.array([0.1, 0.14344, -0.03, -0.14344, 0.02])
    ref = normalize_signs(v[:, None])[:, 0]
    assert ref[1] > 0                                   # first entry >= half the maximum
    for eps in (1e-15, -1e-15):
        for flip in (1.0, -1.0):
            w = flip * v.copy()
            w[3] *= 1 + eps
            np.testing.assert_array_equal(np.sign(normalize_signs(w[:, None])[:, 0]), np.sign(ref))
    # the dense solver applies the rule: in every mode the first entry of at least half
    # the maximum magnitude is positive
    res = modes_dense(assemble(_frame()).K, assemble(_frame()).M, 12)
    mag = np.abs(res.shapes)
    first = np.argmax(mag >= 0.5 * mag.max(axis=0), axis=0)
    assert np.all(res.shapes[first, np.arange(12)] > 0)


def test_modes_dispatches_by_size_and_takes_a_custom_shift():
    system = assemble(_frame())
    small = modes(system.K, system.M, 10)
    large = modes(system.K, system.M, 10, dense_limit=10, sigma=-1e-2)
    np.testing.assert_allclose(large.elastic_omega, small.elastic_omega, rtol=1e-9)
    assert large.n_rigid == 6


def test_classify_rigid_uses_the_gap_to_the_first_elastic_mode():
    assert classify_rigid([1e-7, 3e-6, 2e-7, 5.0, 9.0]).tolist() == [True, True, True, False, False]
    assert classify_rigid([1.0, 2.0, 50.0]).tolist() == [False, False, False]
    assert classify_rigid([1e-4, 1.0], rigid_ratio=1e-3).tolist() == [True, False]
    assert classify_rigid([1e-2, 1.0], rigid_ratio=1e-3).tolist() == [False, False]


def test_solver_input_errors_name_the_field():
    system = assemble(_frame())
    with pytest.raises(FEMError) as e:
        modes(system.K, system.M, 0)
    assert e.value.fields == ("count",)
    with pytest.raises(FEMError) as e:
        modes_sparse(system.K, system.M, 5, sigma=1.0)
    assert e.value.fields == ("sigma",)
    with pytest.raises(FEMError) as e:
        modes_dense(system.K, system.M[:-1, :-1], 3)
    assert e.value.fields == ("M",)
    with pytest.raises(FEMError) as e:
        modes_dense(system.K + sp.triu(system.K, 1), system.M, 3)
    assert e.value.fields == ("K",)
    with pytest.raises(FEMError) as e:
        modes_dense(system.K, sp.csr_matrix(system.M.shape), 3)
    assert "M" in e.value.fields
