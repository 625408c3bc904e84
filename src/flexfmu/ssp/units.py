"""Units of SSP files and FMUs (SI base-unit exponents, factor, offset) and the
affine conversion between two units of one dimension.

A value x in unit U is ``U.factor * x + U.offset`` in the SI base units
(``kg m s A K mol cd rad``, the exponents of :attr:`UnitDef.exponents`), as in
FMI 2.0 and SSP 1.0 (ssc:BaseUnit)."""
from __future__ import annotations

from dataclasses import dataclass

BASES = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class UnitMismatch(ValueError):
    """Two units of different dimensions (no conversion exists)."""


@dataclass(frozen=True)
class UnitDef:
    """A unit: ``name``, ``exponents`` (one int per :data:`BASES`), ``factor`` and ``offset``."""

    name: str
    exponents: tuple = (0,) * len(BASES)
    factor: float = 1.0
    offset: float = 0.0

    def __post_init__(self):
        if len(self.exponents) != len(BASES) or not all(isinstance(e, int) for e in self.exponents):
            raise ValueError(f"unit {self.name!r}: exponents must be {len(BASES)} integers ({' '.join(BASES)})")
        if not (isinstance(self.factor, float) and self.factor != 0.0 and self.factor == self.factor):
            raise ValueError(f"unit {self.name!r}: factor must be a non-zero number, got {self.factor!r}")

    def dimension(self) -> str:
        parts = [f"{b}^{e}" if e != 1 else b for b, e in zip(BASES, self.exponents) if e]
        return " ".join(parts) or "1"


def conversion(src: UnitDef, dst: UnitDef) -> tuple[float, float]:
    """(a, b) with x_dst = a * x_src + b; UnitMismatch when the dimensions differ."""
    if src.exponents != dst.exponents:
        raise UnitMismatch(f"unit {src.name!r} ({src.dimension()}) cannot be converted to {dst.name!r} "
                           f"({dst.dimension()})")
    if src == dst or (src.factor == dst.factor and src.offset == dst.offset):
        return 1.0, 0.0
    return src.factor / dst.factor, (src.offset - dst.offset) / dst.factor


def compose(first: tuple[float, float], then: tuple[float, float]) -> tuple[float, float]:
    """The affine map ``then(first(x))`` as (a, b)."""
    a1, b1 = first
    a2, b2 = then
    return a2 * a1, a2 * b1 + b2


def from_fmi(unit_definitions) -> dict[str, UnitDef]:
    """fmpy's ``modelDescription.unitDefinitions`` as UnitDefs by name (a unit without
    a BaseUnit is dimensionless with factor 1)."""
    out = {}
    for u in unit_definitions or ():
        b = u.baseUnit
        if b is None:
            out[u.name] = UnitDef(u.name)
        else:
            out[u.name] = UnitDef(u.name, tuple(int(getattr(b, k)) for k in BASES), float(b.factor),
                                  float(b.offset))
    return out
