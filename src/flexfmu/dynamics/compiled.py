"""The compiled right-hand side that code of the dynamics can run on (issue 15: no import cycles).

:mod:`flexfmu.native` (the kernel) is fed by the dynamics: it packs a
:class:`~flexfmu.dynamics.structure.SystemModel`, so it imports them, and the dynamics do not
import it.  It registers itself here when it is imported (:func:`register`), and
:func:`core_for` gives a model's core to the code of this package that runs on it (the
linearization, :class:`flexfmu.dynamics.linear.EulerForm`).  Every flexfmu entry point that
integrates (flexfmu.propagate, flexfmu.simulate, the FMU slaves) imports flexfmu.native.
"""
from __future__ import annotations

import importlib
from typing import Callable, Optional

ENGINES = ("auto", "c", "python")

_KERNEL: dict = {}          # "available" () -> bool, "core" (model) -> core, "reason" () -> str or None
#: the module that registers the kernel when imported: loaded by name on first need, so that a
#: user of the dynamics alone gets the compiled core as before, while no module of this package
#: imports it (the kernel depends on the dynamics, not the reverse)
PROVIDER = "flexfmu.native"


def _load_provider() -> None:
    """Import :data:`PROVIDER` (it calls :func:`register`); nothing when it cannot be imported
    (then "auto" runs the Python equations and "c" says why)."""
    try:
        importlib.import_module(PROVIDER)
    except ImportError:
        pass


def register(available: Callable[[], bool], core: Callable, reason: Callable[[], Optional[str]]) -> None:
    """Make the compiled core known: ``available()`` whether it loads, ``core(model)`` a model's
    core (with ``derivative(t, x, inputs, theta_dot, n2, lengths)``), ``reason()`` why it does not load."""
    _KERNEL.update(available=available, core=core, reason=reason)


def core_for(model, engine: str):
    """The compiled core of ``model`` for ``engine`` "auto" (when the core is registered and
    loads) or "c" (required: an error says why there is none); None for "python" or when
    "auto" finds no core."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be 'auto', 'c' or 'python', got {engine!r}")
    if engine == "python":
        return None
    if not _KERNEL:
        _load_provider()
    if not _KERNEL:
        if engine == "auto":
            return None
        raise RuntimeError("engine 'c': the compiled core is not loaded (import flexfmu.native, which "
                           "registers it in flexfmu.dynamics.compiled)")
    if engine == "auto" and not _KERNEL["available"]():
        return None
    return _KERNEL["core"](model)          # engine "c" without a core: the kernel's error says why
