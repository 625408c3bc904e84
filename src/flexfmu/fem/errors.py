"""The error type and problem collector of :mod:`flexfmu.fem`, which live in
:mod:`flexfmu.problems` (one Problem / ConfigError family); this module keeps
``from flexfmu.fem.errors import FEMError, Problems`` working."""

from __future__ import annotations

from ..problems import FEMError, Problems

__all__ = ["FEMError", "Problems"]
