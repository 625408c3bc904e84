"""Cross-section descriptions of beam members (equivalent-continuum properties).

A long truss of a space structure is idealised as an equivalent Timoshenko
beam (Noor, Anderson & Greene 1978, "Continuum models for beam- and platelike
lattice structures", AIAA J. 16(12)); only the *resultant* rigidities and
inertias per unit length enter the element matrices, so the section is
described by those resultants directly.

Local member axes (see :func:`flexfmu.fem.elements.frame_rotation`):
``x`` along the member, ``y`` and ``z`` the principal section axes.

=====================  ==========  =============================================
field                  unit        meaning
=====================  ==========  =============================================
``EA``                 N           axial rigidity
``GJ``                 N m^2       Saint-Venant torsional rigidity
``EI_y``               N m^2       bending rigidity about local y (w along z)
``EI_z``               N m^2       bending rigidity about local z (v along y)
``kGA_y``              N           effective shear rigidity k_y G A for shear
                                   along y (bending in the x-y plane)
``kGA_z``              N           effective shear rigidity k_z G A for shear
                                   along z (bending in the x-z plane)
``mass_per_length``    kg/m        rho A
``polar_inertia``      kg m        mass moment of inertia per length about x,
                                   integral of rho (y^2 + z^2) dA
``rotary_inertia_y``   kg m        rho I_y, rotary inertia per length about y
``rotary_inertia_z``   kg m        rho I_z, rotary inertia per length about z
=====================  ==========  =============================================

``kGA_y = kGA_z = math.inf`` (the defaults) is the shear-rigid
(Euler-Bernoulli) limit; ``rotary_inertia_* = 0`` (the default) neglects
rotary inertia.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..problems import Problems

__all__ = ["BeamSection"]


@dataclass(frozen=True)
class BeamSection:
    """Resultant stiffness and inertia of a beam cross-section (SI units).

    See the module docstring for the meaning and unit of every field.
    Validated at construction: rigidities must be > 0 and finite (the shear
    rigidities may be ``math.inf``); inertias must be >= 0 and finite.
    Invalid input raises :class:`~flexfmu.problems.FEMError` naming every
    offending field.
    """

    EA: float
    GJ: float
    EI_y: float
    EI_z: float
    mass_per_length: float
    polar_inertia: float
    kGA_y: float = math.inf
    kGA_z: float = math.inf
    rotary_inertia_y: float = 0.0
    rotary_inertia_z: float = 0.0

    def __post_init__(self) -> None:
        p = Problems("BeamSection")
        for name in ("EA", "GJ", "EI_y", "EI_z"):
            p.positive(name, getattr(self, name))
        for name in ("kGA_y", "kGA_z"):
            p.positive(name, getattr(self, name), allow_inf=True)
        for name in ("mass_per_length", "polar_inertia", "rotary_inertia_y", "rotary_inertia_z"):
            p.non_negative(name, getattr(self, name))
        p.raise_if_any()
        for name in self.__dataclass_fields__:
            object.__setattr__(self, name, float(getattr(self, name)))

    @classmethod
    def from_material(
        cls,
        *,
        youngs_modulus: float,
        shear_modulus: float,
        density: float,
        area: float,
        I_y: float,
        I_z: float,
        J: float,
        shear_factor_y: float | None = None,
        shear_factor_z: float | None = None,
    ) -> "BeamSection":
        """Section of a homogeneous prismatic beam.

        Parameters (SI): ``youngs_modulus`` E [Pa], ``shear_modulus`` G [Pa],
        ``density`` rho [kg/m^3], ``area`` A [m^2], second moments of area
        ``I_y``, ``I_z`` [m^4], torsion constant ``J`` [m^4], shear
        correction factors ``shear_factor_y``, ``shear_factor_z`` [-]
        (``None`` = shear rigid, Euler-Bernoulli; 5/6 for a solid rectangle,
        Cowper 1966).  Rotary and polar inertias are rho I_y, rho I_z and
        rho (I_y + I_z) (polar moment of area, not the torsion constant J).
        """
        p = Problems("BeamSection.from_material")
        for name, value in (("youngs_modulus", youngs_modulus), ("shear_modulus", shear_modulus),
                            ("density", density), ("area", area), ("I_y", I_y), ("I_z", I_z),
                            ("J", J)):
            p.positive(name, value)
        for name, value in (("shear_factor_y", shear_factor_y), ("shear_factor_z", shear_factor_z)):
            if value is not None:
                p.positive(name, value)
        p.raise_if_any()
        kgy = math.inf if shear_factor_y is None else shear_factor_y * shear_modulus * area
        kgz = math.inf if shear_factor_z is None else shear_factor_z * shear_modulus * area
        return cls(
            EA=youngs_modulus * area,
            GJ=shear_modulus * J,
            EI_y=youngs_modulus * I_y,
            EI_z=youngs_modulus * I_z,
            kGA_y=kgy,
            kGA_z=kgz,
            mass_per_length=density * area,
            polar_inertia=density * (I_y + I_z),
            rotary_inertia_y=density * I_y,
            rotary_inertia_z=density * I_z,
        )
