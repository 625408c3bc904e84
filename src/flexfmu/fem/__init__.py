"""Finite-element numerics for modal analysis of space structures.

Pure numerics (no I/O): long trusses and panels are modelled as equivalent
continua (Timoshenko beams) and assembled into sparse K and M for modal
analysis.  SI units throughout.

Modules (one job each):

* :mod:`~flexfmu.fem.errors`    - :class:`FEMError` and its collector ``Problems``
  (defined in :mod:`flexfmu.problems`, the one Problem / ConfigError family)
* :mod:`~flexfmu.fem.sections`  - :class:`BeamSection` resultants
* :mod:`~flexfmu.fem.plate`     - equivalent-beam idealisation of a panel
* :mod:`~flexfmu.fem.elements`  - element matrices (Timoshenko plane, frame,
  lumped mass, rigid offset)
* :mod:`~flexfmu.fem.structure` - structure description dataclasses
* :mod:`~flexfmu.fem.assembly`  - sparse assembly and constraints
* :mod:`~flexfmu.fem.modal`     - dense and sparse eigen solution
"""

import importlib

#: public name -> submodule; imported on first use (PEP 562) so that importing
#: the `flexfmu modes` parser (flexfmu.cli.modes) does not import scipy.sparse
_EXPORTS = {
    "AssembledSystem": "assembly", "assemble": "assembly", "FEMError": "errors",
    "ModalResult": "modal", "classify_rigid": "modal", "modes": "modal", "modes_dense": "modal",
    "modes_sparse": "modal", "PlateStrip": "plate", "chordwise_limit_hz": "plate",
    "plate_strip_section": "plate", "BeamSection": "sections", "DOF_NAMES": "structure", "Member": "structure",
    "Node": "structure", "PointMass": "structure", "RigidLink": "structure", "Structure": "structure",
    "Support": "structure",
}

__all__ = [
    "FEMError", "BeamSection", "PlateStrip", "plate_strip_section", "chordwise_limit_hz",
    "DOF_NAMES", "Node", "Member", "PointMass", "RigidLink", "Support", "Structure",
    "AssembledSystem", "assemble", "ModalResult", "modes", "modes_dense", "modes_sparse",
    "classify_rigid",
]


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
