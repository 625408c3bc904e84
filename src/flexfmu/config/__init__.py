"""Spacecraft descriptions: validated dataclasses and the TOML loader.

>>> from flexfmu.config import load_spacecraft
>>> sc = load_spacecraft("sfu", overrides={"pitch": "0.01"})   # doctest: +SKIP

The file format is documented in ``docs/spacecraft-toml.md``.
"""
from ..problems import Collector, ConfigError, Problem
from .loader import (
    DEFAULT_ORBIT_PERIOD,
    builtin_names,
    builtin_path,
    load_spacecraft,
    loads_spacecraft,
    override_names,
    spacecraft_from_dict,
)
from .model import (
    CENTRAL,
    JOINT_TYPES,
    MEMBER_TYPES,
    ORIENTATIONS,
    CentralBeam,
    CentralBody,
    Distribution,
    Initial,
    Joint,
    Member,
    Modes,
    Options,
    OrbitSpec,
    Point,
    Profile,
    Spacecraft,
    SystemModes,
    Wheel,
)
from .schema import parse_value

__all__ = [
    # dataclasses
    "Spacecraft", "CentralBody", "CentralBeam", "Member", "Distribution", "Modes", "Profile", "Joint",
    "Wheel", "Point", "OrbitSpec", "Initial", "Options", "SystemModes",
    "CENTRAL", "MEMBER_TYPES", "JOINT_TYPES", "ORIENTATIONS",
    # errors
    "ConfigError", "Problem", "Collector",
    # loader
    "load_spacecraft", "loads_spacecraft", "spacecraft_from_dict", "builtin_names", "builtin_path",
    "parse_value", "override_names", "DEFAULT_ORBIT_PERIOD",
]
