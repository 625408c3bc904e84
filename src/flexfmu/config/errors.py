"""Configuration errors: every problem with its location, reported together.

The one definition lives in :mod:`flexfmu.config.schema` (with the table reader);
this module keeps the historical import path."""
from __future__ import annotations

from .schema import Collector, ConfigError, Problem

__all__ = ["Problem", "ConfigError", "Collector"]
