"""The one "is a real number" check of the package (issue 15): flexfmu.config.schema.is_real.

A table of values with the two answers (any real; a finite real).  The check replaced five
copies (config.schema, config.loader, cosim.master, cosim.run, batch.spec); the last three
took ``(int, float)`` only and raised OverflowError for an int beyond the float range.
"""
import decimal
import fractions
import math

import numpy as np
import pytest

from flexfmu.config.schema import BadValue, is_real, number, numbers_, vector

BIG = 10 ** 400          # tomllib reads integers of any size; float(BIG) overflows

# (id, value, is_real(value), is_real(value, finite=True))
CASES = [
    ("int", 3, True, True),
    ("negative-int", -7, True, True),
    ("float", 0.25, True, True),
    ("float-zero", 0.0, True, True),
    ("float-max", 1.7976931348623157e308, True, True),
    ("numpy-float64", np.float64(2.5), True, True),
    ("numpy-float32", np.float32(1.5), True, True),
    ("numpy-int64", np.int64(5), True, True),
    ("numpy-uint8", np.uint8(3), True, True),
    ("fraction", fractions.Fraction(1, 3), True, True),
    ("nan", math.nan, True, False),
    ("inf", math.inf, True, False),
    ("minus-inf", -math.inf, True, False),
    ("numpy-float32-nan", np.float32("nan"), True, False),
    ("numpy-float64-inf", np.float64("inf"), True, False),
    ("int-beyond-float-range", BIG, True, False),
    ("negative-int-beyond-float-range", -BIG, True, False),
    ("bool-true", True, False, False),
    ("bool-false", False, False, False),
    ("numpy-bool", np.bool_(True), False, False),
    ("string-number", "1.5", False, False),
    ("none", None, False, False),
    ("list", [1.0], False, False),
    ("numpy-0d-array", np.array(1.0), False, False),
    ("complex", 1 + 0j, False, False),
    ("decimal", decimal.Decimal("1.5"), False, False),
]


@pytest.mark.parametrize("value, real, finite", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_is_real_table(value, real, finite):
    assert is_real(value) is real
    assert is_real(value, finite=True) is finite


def test_the_converters_refuse_an_int_beyond_the_float_range_with_a_message():
    """Before: float(10**400) raised OverflowError out of the reader (no file, no key)."""
    with pytest.raises(BadValue, match=r"must be a finite number \(\|x\| < 1.8e308\), got an integer of 401 digits"):
        number()(BIG)
    with pytest.raises(BadValue, match="must be an array of 3 finite numbers"):
        vector(3)([1.0, 2.0, BIG])
    with pytest.raises(BadValue, match="must be an array of finite numbers"):
        numbers_([1.0, -BIG])
    # the float range itself is legal, and +inf only where the field allows it
    assert number()(2 ** 1000) == float(2 ** 1000)
    assert number(allow_inf=True)(math.inf) == math.inf
    with pytest.raises(BadValue, match="must be a finite number, got inf"):
        number()(math.inf)
