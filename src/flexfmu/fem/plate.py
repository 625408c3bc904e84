r"""Equivalent-beam idealisation of a long rectangular plate (panel).

A long panel (e.g. a 33 m x 6 m x 0.25 m solar-array or radiator panel) is
modelled as a Timoshenko beam along its long side; this module turns the
panel description into a :class:`~flexfmu.fem.sections.BeamSection`.  A
Mindlin plate element was *not* chosen: for panels with aspect ratio
L/b >~ 3 and free long edges the low modes (span-wise out-of-plane bending,
twisting, in-plane bending) are beam-like, and the equivalent beam gets
them with a handful of 1-D elements.

Local axes of the resulting section: x along the length L, y across the
width b (in the plate plane), z normal to the plate (thickness t).

Resultants (homogeneous isotropic plate: E [Pa], nu [-], rho [kg/m^3],
G = E / (2 (1 + nu)), shear factor k = 5/6):

* out-of-plane bending (about y, deflection along z):
  ``EI_y = E b t^3 / 12``.  Plain E, not the plate rigidity
  D b = E b t^3 / (12 (1 - nu^2)): in linear plate theory a strip with free
  long edges in pure bending deforms anticlastically and its moment-
  curvature relation is exactly M = E (b t^3/12) kappa (Timoshenko &
  Woinowsky-Krieger 1959, "Theory of Plates and Shells", Ch. 2, pure
  bending of plates).  D b (cylindrical bending, anticlastic curvature
  suppressed) is the upper bound reached only for wide plates
  (b^2 / (R t) >> 1); the difference is (1 - nu^2)^(-1/2), about 5 % in
  frequency for nu = 0.3.
* in-plane bending (about z, deflection along y): ``EI_z = E t b^3 / 12``;
  for L/b ~ 5 shear deformation matters, hence the Timoshenko element.
* transverse shear: ``kGA_y = kGA_z = k G b t``.
* Saint-Venant torsion of a thin rectangle:
  ``GJ = G b t^3 / 3 (1 - 0.630 t / b)`` (Timoshenko & Goodier 1970,
  "Theory of Elasticity", Ch. 10, narrow rectangle; Roark's Formulas, torsion of a
  rectangle).  Warping restraint of a flat plate is negligible.
* inertias per length: ``rho b t`` [kg/m], ``rho b t (b^2 + t^2) / 12``
  (polar) [kg m], ``rho b t^3 / 12`` and ``rho t b^3 / 12`` (rotary) [kg m].

Validity: the idealisation ignores chord-wise (across the width) plate
deformation, so it is good for modes well below the first chord-wise
bending mode of the free strip,
f_c = (4.730 / b)^2 sqrt(D / (rho t)) / (2 pi) (free-free beam of length b
with plate rigidity D), returned by :func:`chordwise_limit_hz`.  For
sandwich or truss-core panels pass smeared (equivalent) E, nu, rho, or
build a :class:`BeamSection` directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..problems import Problems
from .sections import BeamSection

__all__ = ["PlateStrip", "plate_strip_section", "chordwise_limit_hz"]

#: beta*L of the first free-free bending mode (root of cos(x) cosh(x) = 1).
_FREE_FREE_BETA_L = 4.730040744862704


@dataclass(frozen=True)
class PlateStrip:
    """Homogeneous isotropic rectangular panel cross-section (SI units).

    ``width`` b [m] (across the panel), ``thickness`` t [m],
    ``youngs_modulus`` E [Pa], ``poisson_ratio`` nu [-] (-1 < nu < 0.5),
    ``density`` rho [kg/m^3], ``shear_factor`` k [-] (5/6, Mindlin/Reissner).
    Requires t <= b.  Raises FEMError naming every invalid field.
    """

    width: float
    thickness: float
    youngs_modulus: float
    poisson_ratio: float
    density: float
    shear_factor: float = 5.0 / 6.0

    def __post_init__(self) -> None:
        p = Problems("PlateStrip")
        for name in ("width", "thickness", "youngs_modulus", "density", "shear_factor"):
            p.positive(name, getattr(self, name))
        nu = p.number("poisson_ratio", self.poisson_ratio)
        if nu is not None and not (-1.0 < nu < 0.5):
            p.add("poisson_ratio", f"must satisfy -1 < nu < 0.5, got {nu!r}")
        if not p.problems and self.thickness > self.width:
            p.add("thickness", f"must not exceed width ({self.thickness!r} > {self.width!r})")
        p.raise_if_any()

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def plate_rigidity(self) -> float:
        """D = E t^3 / (12 (1 - nu^2)) [N m]."""
        return self.youngs_modulus * self.thickness ** 3 / (12.0 * (1.0 - self.poisson_ratio ** 2))


def plate_strip_section(plate: PlateStrip) -> BeamSection:
    """Equivalent Timoshenko-beam section of a long panel (formulas in module doc)."""
    b, t = plate.width, plate.thickness
    E, G, rho, k = plate.youngs_modulus, plate.shear_modulus, plate.density, plate.shear_factor
    area = b * t
    return BeamSection(
        EA=E * area,
        GJ=G * b * t ** 3 / 3.0 * (1.0 - 0.630 * t / b),
        EI_y=E * b * t ** 3 / 12.0,
        EI_z=E * t * b ** 3 / 12.0,
        kGA_y=k * G * area,
        kGA_z=k * G * area,
        mass_per_length=rho * area,
        polar_inertia=rho * area * (b * b + t * t) / 12.0,
        rotary_inertia_y=rho * b * t ** 3 / 12.0,
        rotary_inertia_z=rho * t * b ** 3 / 12.0,
    )


def chordwise_limit_hz(plate: PlateStrip) -> float:
    """First chord-wise bending frequency of the free strip [Hz].

    f_c = (4.730 / b)^2 sqrt(D / (rho t)) / (2 pi); beam-idealised modes are
    meaningful only well below f_c.
    """
    b = plate.width
    return (_FREE_FREE_BETA_L / b) ** 2 * math.sqrt(plate.plate_rigidity / (plate.density * plate.thickness)) / (2 * math.pi)
