"""The model: structure tables and the readable reference equations (the test oracle).

    from flexfmu.dynamics import build, Inputs, evaluate
    model = build(spacecraft)                 # SystemModel: the tables (structure.py)
    xdot, extras = derivative(model, t, x, Inputs.zero(model), theta_dot, n2)

The names below are loaded on first use, so that importing one module of the package
(as the FMUs and the compiled core's packer do) does not import the others.
"""
from __future__ import annotations

import importlib

#: public name -> the module of this package that defines it
_API = {
    "build": "structure", "SystemModel": "structure", "coordinates_of": "structure",
    "Inputs": "eom", "evaluate": "eom", "derivative": "eom",
    "StateLayout": "layout",
    "linearize": "linear", "equilibrium": "linear", "LinearModel": "linear", "EquilibriumError": "linear",
    "output_names": "outputs",
}

__all__ = sorted(_API)


def __getattr__(name):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{module}", __name__), name)


def __dir__():
    return sorted(set(globals()) | set(_API))
