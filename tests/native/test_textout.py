"""c/textout.c: Grisu2 digits of doubles and CSV rows (native/textout.py).

The oracle is Python: ``float(text)`` must give back the same double bit for bit, the
layout must be repr's, and the digits repr's in all but a small fraction of arbitrary
doubles (Grisu2 is not always shortest: ~0.1 % of doubles here get a longer or a
different digit string; we allow 0.5 %)."""
from __future__ import annotations

import struct

import numpy as np
import pytest

from flexfmu import native
from flexfmu.native import textout

pytestmark = pytest.mark.skipif(not native.available(), reason="the compiled core is not available")


def _bits(x: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def _formatted(values: np.ndarray) -> list[str]:
    text = textout.csv_rows(np.asarray(values, float).reshape(-1, 1)).decode("ascii")
    lines = text.split("\r\n")
    assert lines[-1] == ""
    return lines[:-1]


def test_cached_powers_are_ten_to_the_k_rounded_to_64_bits():
    """Every entry 10^(-348 + 8 i) ~= f 2^e: f normalized to 64 bits and within half a unit
    of its last place of the exact power (exact rational arithmetic)."""
    import ctypes
    from fractions import Fraction

    lib = native.library()
    f, e = ctypes.c_uint64(), ctypes.c_int()
    for i in range(87):
        k = -348 + 8 * i
        assert lib.ft_cached_power(i, ctypes.byref(f), ctypes.byref(e)) == 0
        assert 1 << 63 <= f.value < 1 << 64
        two_e = Fraction(2) ** e.value
        assert abs(f.value * two_e - Fraction(10) ** k) <= two_e / 2, f"10^{k}"
    assert lib.ft_cached_power(87, ctypes.byref(f), ctypes.byref(e)) == -1


@pytest.mark.parametrize("x, text", [
    (0.0, "0.0"), (-0.0, "-0.0"), (1.0, "1.0"), (0.1, "0.1"), (1 / 3, "0.3333333333333333"),
    (123.0, "123.0"), (1e15, "1000000000000000.0"), (1e16, "1e+16"), (0.0001, "0.0001"),
    (1e-05, "1e-05"), (1.5e-05, "1.5e-05"), (5e-324, "5e-324"), (1.7976931348623157e308, "1.7976931348623157e+308"),
    (2.2250738585072014e-308, "2.2250738585072014e-308"), (-2700.5, "-2700.5"), (1e100, "1e+100"),
    (float("inf"), "inf"), (float("-inf"), "-inf"), (float("nan"), "nan"),
])
def test_layout_is_reprs(x, text):
    assert textout.format_double(x) == text == repr(x)


def test_arbitrary_doubles_read_back_bit_for_bit():
    """300k doubles: random bit patterns (every exponent, subnormals), normal samples at
    simulation scales; every text reads back to the same bits, is never shorter than
    repr's (repr is the shortest), and equals repr's for >= 99.5 %."""
    rng = np.random.default_rng(20261216)
    raw = rng.integers(0, 2 ** 64, size=150_000, dtype=np.uint64).view(np.float64)
    raw = raw[np.isfinite(raw)]
    scales = rng.standard_normal(150_000) * 10.0 ** rng.integers(-12, 6, size=150_000)
    values = np.concatenate([raw, scales])
    texts = _formatted(values)
    same = 0
    for x, s in zip(values.tolist(), texts):
        assert _bits(float(s)) == _bits(x), (repr(x), s)
        r = repr(x)
        assert len(s) >= len(r), (r, s)
        same += s == r
    assert same >= 0.995 * len(values), f"{len(values) - same} of {len(values)} differ from repr"


def test_csv_rows_read_back_as_the_table():
    rng = np.random.default_rng(7)
    a = rng.standard_normal((50, 7)) * 1e-3
    a[3, 2], a[4, 4], a[5, 0] = np.nan, -np.inf, -0.0
    text = textout.csv_rows(a).decode("ascii")
    assert text.count("\r\n") == 50 and text.endswith("\r\n")
    back = np.array([[float(v) for v in line.split(",")] for line in text.split("\r\n")[:-1]])
    np.testing.assert_array_equal(back, a)
    assert np.signbit(back[5, 0])
    assert textout.csv_rows(a[:0]) == b""


def test_capacity_too_small_writes_nothing():
    import ctypes

    lib = native.library()
    a = np.full((2, 3), -2.2250738585072014e-308)
    cap = lib.ft_csv_capacity(2, 3)
    buf = ctypes.create_string_buffer(cap)
    assert lib.ft_csv_rows(a.ctypes.data, 2, 3, buf, cap - 1) == -1
    assert buf.raw == b"\0" * cap
    n = lib.ft_csv_rows(a.ctypes.data, 2, 3, buf, cap)
    assert n == 2 * (3 * 24 + 2 + 2)                # the worst case: 24 characters a value


def test_without_the_core_the_same_text_comes_from_repr(monkeypatch):
    a = np.array([[0.1, 2700.0, -0.0, 1e-17], [np.nan, np.inf, 5e-324, 1 / 3]])
    with_core = textout.csv_rows(a)
    monkeypatch.setattr(textout, "_lib", lambda: None)
    assert textout.csv_rows(a) == with_core
    assert textout.format_double(1e16) == "1e+16"
