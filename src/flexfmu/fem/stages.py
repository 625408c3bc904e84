"""Moved: the stage-file reader is :mod:`flexfmu.config.stages` (the one schema reader).

This name is kept for existing imports; it imports :mod:`flexfmu.config` only when one
of its names is used (PEP 562), so that :mod:`flexfmu.fem` (pure numerics) does not
import ``config`` at module level and the packages form no import cycle.
"""
import importlib

__all__ = ["StageError", "Stage", "load_stage", "load_stage_model", "stage_from_dict", "stage_names", "stage_path"]


def __getattr__(name: str):
    if name in __all__:
        return getattr(importlib.import_module("..config.stages", __package__), name)   # relative: an FMU's copy
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
