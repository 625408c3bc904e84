"""The public API: flexfmu.__version__ and the names of flexfmu.dynamics."""
from __future__ import annotations

import importlib.metadata
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import flexfmu
import flexfmu.dynamics as dynamics

ROOT = Path(__file__).resolve().parents[1]


def test_version_is_pyprojects_and_the_installed_distributions():
    with open(ROOT / "pyproject.toml", "rb") as f:
        declared = tomllib.load(f)["project"]["version"]
    assert flexfmu.__version__ == declared == importlib.metadata.version("flexfmu")


@pytest.mark.parametrize("name", dynamics.__all__)
def test_each_dynamics_name_is_the_object_its_module_defines(name):
    module = importlib.import_module(f"flexfmu.dynamics.{dynamics._API[name]}")
    assert getattr(dynamics, name) is getattr(module, name)
    assert name in dir(dynamics)


def test_an_unknown_name_is_an_attribute_error_naming_it():
    with pytest.raises(AttributeError, match="'flexfmu.dynamics' has no attribute 'nonsense'"):
        dynamics.nonsense  # noqa: B018


def test_importing_one_module_does_not_import_the_others():
    code = ("import sys, flexfmu.dynamics.structure; "
            "print(sorted(m for m in sys.modules if m.startswith('flexfmu.dynamics.linear')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
