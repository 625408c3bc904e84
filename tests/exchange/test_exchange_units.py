"""Issue 13, units of SSP connections: affine conversions between units of one dimension,
their composition, the error between dimensions, and the input wrapper that applies them."""
import math

import pytest

from flexfmu.cosim import PythonUnit, Variable
from flexfmu.ssp.run import TransformedInputs
from flexfmu.ssp.units import UnitDef, UnitMismatch, compose, conversion

RAD = UnitDef("rad", (0, 0, 0, 0, 0, 0, 0, 1))
DEG = UnitDef("deg", (0, 0, 0, 0, 0, 0, 0, 1), math.pi / 180)
K = UnitDef("K", (0, 0, 0, 0, 1, 0, 0, 0))
DEGC = UnitDef("degC", (0, 0, 0, 0, 1, 0, 0, 0), 1.0, 273.15)
DEGF = UnitDef("degF", (0, 0, 0, 0, 1, 0, 0, 0), 5 / 9, 273.15 - 32 * 5 / 9)


def test_conversions():
    assert conversion(DEG, RAD) == (math.pi / 180, 0.0)
    a, b = conversion(DEGC, DEGF)                      # 100 degC = 212 degF, 0 degC = 32 degF
    assert a * 100 + b == pytest.approx(212.0, rel=1e-14) and b == pytest.approx(32.0, rel=1e-14)
    a, b = compose(conversion(K, DEGC), (2.0, 1.0))    # (T - 273.15) * 2 + 1
    assert a * 300.0 + b == pytest.approx(2 * 26.85 + 1, rel=1e-13)
    assert conversion(RAD, RAD) == (1.0, 0.0)


def test_dimension_mismatch_is_named():
    with pytest.raises(UnitMismatch, match=r"unit 'deg' \(rad\) cannot be converted to 'K' \(K\)"):
        conversion(DEG, K)
    with pytest.raises(ValueError, match="factor must be a non-zero number"):
        UnitDef("x", factor=0.0)


class _Echo(PythonUnit):
    def __init__(self):
        super().__init__("e", [Variable("u", 0, "input"), Variable("v", 1, "input")])
        self.derivs = None

    def advance(self, t, h):
        pass

    def set_input_derivatives(self, names, order, values):
        self.derivs = (list(names), order, list(values))


def test_wrapper_applies_maps_during_the_run_only():
    inner = _Echo()
    w = TransformedInputs(inner, {"u": (2.0, 0.5)}, {"u": "rad/s"})
    assert w.variables["u"].unit == "rad/s" and w.variables["v"] is inner.variables["v"]
    w.set(["u", "v"], [1.0, 1.0])                      # a start value: as it is
    assert inner.values == {"u": 1.0, "v": 1.0}
    w.enter_initialization()
    w.set(["u", "v"], [1.0, 3.0])
    assert inner.values == {"u": 2.5, "v": 3.0}
    w.set_input_derivatives(["u", "v"], 1, [4.0, 4.0])  # d(2 x + 0.5)/dt = 2 dx/dt
    assert inner.derivs == (["u", "v"], 1, [8.0, 4.0])
    assert w.get(["u"]) == [2.5] and w.name == "e"     # everything else goes to the unit
