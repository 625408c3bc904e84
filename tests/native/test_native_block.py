"""The data block between Python and C: the packer's layout is the C header's, and a
malformed block is refused by fc_model_init with a message naming the field."""
from __future__ import annotations

import pytest

from flexfmu import native
from flexfmu.config.model import CentralBody, Distribution, Member, Modes, Options, Point, Profile, Spacecraft, Wheel
from flexfmu.dynamics.structure import build
from flexfmu.native import block as blk
from flexfmu.native import build as native_build

U = Distribution.uniform


@pytest.fixture(scope="module")
def model():
    if not native.available():
        if native_build.find_compiler() is None:
            pytest.skip("no C compiler: the compiled core cannot be built here")
        pytest.fail(f"a C compiler exists but the core is unavailable: {native.unavailable_reason()}")
    members = (
        Member("D", "Bc", "plate", 9.0, U(2.0), position=(0.0, 1.0, 0.0), axis=(0, 1, 0), normal=(0, 0, 1), width=1.0,
               EI_z=U(2e3), modes=Modes(z=2), deploy=Profile(3.0, 9.0, 200.0, 10.0)),
        Member("B", "Bc", "beam", 5.0, U(3.0), position=(1.0, 0.0, 0.0), axis=(1, 0, 0), normal=(0, 0, 1),
               EI_z=U(5e3), modes=Modes(z=1)),
    )
    sc = Spacecraft("b", CentralBody(600.0, (300.0, 250.0, 280.0, 0.0, 0.0, 0.0)), members,
                    wheels=(Wheel("w", (0, 0, 1), 0.2, 30.0),), options=Options(quadrature=4),
                    points=(Point("tip", "B", (4.0, 0.0, 0.0)),))
    return build(sc)


def test_layout_fields_agree_with_the_header():
    """block.py writes the rows in the order flexcore.h declares them (FC_LAYOUT_FIELDS)."""
    assert native.library().fc_layout_fields().decode() == blk.layout_fields()
    assert native.library().fc_version() == blk.VERSION


def test_good_block_summary(model):
    b = native.pack(model)
    h = b.header()
    assert (h["magic"], h["version"], h["n"], h["n_wheels"], h["n_dep"]) == (blk.MAGIC, blk.VERSION, 3, 1, 1)
    assert (h["n_ints"], h["n_doubles"]) == (b.iv.size, b.dv.size)
    # the fixed beam's points (one group, its own coordinate; the hub is rigid), the plate's deploying points
    n_beam = model.static.m.size - 1
    assert sorted(b.groups) == [(blk.GROUP_GRAM, 1, n_beam), (blk.GROUP_DGRAM, 2, model.deploy_points.xi.size)]
    native.Core(model, b)                         # accepted
    per_point = native.pack(model, gram=False)
    assert sorted(per_point.groups) == [(blk.GROUP_POINTS, 1, n_beam), (blk.GROUP_DEPLOY, 2, model.deploy_points.xi.size)]
    native.Core(model, per_point)


def _row(b, which: str, index: int = 0) -> int:
    """Offset in iv of row ``index`` of the group ('group') or deploying-member ('dep') table."""
    h = b.header()
    if which == "group":
        return h["off_groups_i"] + index * len(blk.GROUP_FIELDS)
    return h["off_deps_i"] + index * len(blk.DEP_FIELDS)


def _set(field: str, value):
    def mutate(b):
        iv = b.iv.copy()
        iv[blk.HEADER_FIELDS.index(field)] = value
        return iv, b.dv
    return mutate


def _set_row(which: str, field: str, value, index: int = 0, kind=None):
    def mutate(b):
        iv = b.iv.copy()
        fields = blk.GROUP_FIELDS if which == "group" else blk.DEP_FIELDS
        i = index
        if kind is not None:                    # the first group of that kind
            i = [g[0] for g in b.groups].index(kind)
        off = _row(b, which, i)
        iv[off + fields.index(field)] = value(iv[off:off + len(fields)], b) if callable(value) else value
        return iv, b.dv
    return mutate


def _set_gram_int(table: str, index: int, value):
    """Set int ``index`` of the first Gram group's table (off_feat_i, off_psi_i or off_pairs_i)."""
    def mutate(b):
        iv = b.iv.copy()
        off = _row(b, "group", [g[0] for g in b.groups].index(blk.GROUP_GRAM))
        iv[iv[off + blk.GROUP_FIELDS.index(table)] + index] = value
        return iv, b.dv
    return mutate


def _set_probe(index: int, value):
    """Set int ``index`` (0 k, 1 off_loc_i, 2 off_data) of the first probe row."""
    def mutate(b):
        iv = b.iv.copy()
        iv[b.header()["off_probes_i"] + index] = value
        return iv, b.dv
    return mutate


def _truncate_dv(b):
    return b.iv, b.dv[:-1]


def _nonpositive_mass(b):
    dv = b.dv.copy()
    dv[b.header()["off_mass"]] = 0.0
    return b.iv, dv


def _bad_loc(b):
    iv = b.iv.copy()
    off = _row(b, "group", 0)
    iv[iv[off + blk.GROUP_FIELDS.index("off_loc_i")]] = 99
    return iv, b.dv


# (per-point groups instead of Gram groups, mutation, message fragment)
CASES = {
    "wrong-version": (False, _set("version", blk.VERSION + 1), f"version {blk.VERSION + 1}, this library reads version {blk.VERSION}"),
    "wrong-magic": (False, _set("magic", 12345), "not a flexcore block"),
    "header-size": (False, _set("header_ints", 3), "sizes disagree: header_ints 3"),
    "n-ints": (False, _set("n_ints", 7), "n_ints 7 (given"),
    "truncated-doubles": (False, _truncate_dv, "sizes disagree"),
    "negative-n": (False, _set("n", -1), "negative or inconsistent counts: n -1"),
    "K-outside": (False, _set("off_K", 10 ** 8), "header: table off_K [100000000"),
    "groups-outside": (False, _set("off_groups_i", 10 ** 7), "header: table off_groups_i"),
    "zero-mass": (False, _nonpositive_mass, "total mass 0 is not positive"),
    "group-kind": (False, _set_row("group", "kind", 7), "group 0 (kind 7): unknown kind"),
    "group-k-over-kmax": (False, _set_row("group", "k", 50), "k = 50 (k_max"),
    "group-loc-outside-p": (True, _bad_loc, "group 0 (kind 0): local coordinate 0 is 99, outside [0, n = 3)"),
    "group-H-outside": (True, _set_row("group", "off_H", 10 ** 8, kind=blk.GROUP_POINTS), "table off_H [100000000"),
    "deploy-member": (True, _set_row("group", "member", 5, kind=blk.GROUP_DEPLOY), "member 5 is not a deploying member"),
    "deploy-xi-outside": (True, _set_row("group", "off_xi", -1, kind=blk.GROUP_DEPLOY), "table off_xi [-1"),
    "dep-par-outside": (False, _set_row("dep", "off_par", lambda row, b: b.dv.size - 3), "deploying member 0: table off_par"),
    "dep-Khat-outside": (False, _set_row("dep", "off_Khat", 10 ** 8), "deploying member 0: table off_Khat"),
    "probe-k": (False, _set_probe(0, 99), "probe 0: k = 99 outside [0, n_u = 3]"),
    "probe-data-outside": (False, _set_probe(2, 10 ** 8), "probe 0: table off_data [100000000"),
    "outputs-count": (False, _set("n_outputs", 3), "n_outputs 3 is not 30 + 2 n"),
    "dgram-member": (False, _set_row("group", "member", 3, kind=blk.GROUP_DGRAM), "member 3 is not a deploying member"),
    "gram-feature": (False, _set_gram_int("off_feat_i", 5 + 1, 9), "feature 0 (a 0, kind 9"),
    "gram-blocks": (False, _set_gram_int("off_feat_i", 3, 1000), "feature blocks"),
    "gram-psi-entry": (False, _set_gram_int("off_psi_i", 1, 42), ", c 42, terms "),
    "gram-mpp-term": (False, _set_gram_int("off_pairs_i", 3, 10 ** 6), "M_pp term 0 ("),
    "gram-tables-outside": (False, _set_row("group", "off_mom", 10 ** 8, kind=blk.GROUP_GRAM), "table off_mom [100000000"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_block_is_refused(model, case):
    per_point, mutate, fragment = CASES[case]
    good = native.pack(model, gram=not per_point)
    iv, dv = mutate(good)
    with pytest.raises(ValueError) as err:
        native.Core(model, blk.Block(iv, dv, good.groups))
    msg = str(err.value)
    assert msg.startswith("flexcore data block: ")
    assert fragment in msg


def test_block_of_another_model_is_refused(model):
    other = build(Spacecraft("o", CentralBody(100.0, (10.0, 10.0, 10.0, 0.0, 0.0, 0.0)), ()))
    with pytest.raises(ValueError, match=r"Core: the block describes n = 3, 1 wheels, 1 deploying members; "
                                         r"the model has 0, 0, 0"):
        native.Core(other, native.pack(model))
