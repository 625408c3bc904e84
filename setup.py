"""Build hook: compile flexfmu's C core (src/flexfmu/native/c) at install time.

Everything else is declared in pyproject.toml.  The library goes into the
package (``flexfmu/native/_lib/``): into the build tree for a wheel, into the
source tree for an editable install (``pip install -e .``).  Without a
working C compiler the install still succeeds with a warning; flexfmu then
compiles the core on first use, or falls back to the Python path.
"""
import importlib.util
import os
import sys

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))


def _native_build():
    """src/flexfmu/native/build.py, loaded by path (flexfmu itself is not importable yet)."""
    path = os.path.join(HERE, "src", "flexfmu", "native", "build.py")
    spec = importlib.util.spec_from_file_location("_flexfmu_native_build", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class build_py_with_core(build_py):
    """build_py, then the C core into the package's _lib directory."""

    def run(self):
        super().run()
        nb = _native_build()
        if getattr(self, "editable_mode", False):
            dest = nb.PREBUILT_DIR
        else:
            dest = os.path.join(self.build_lib, "flexfmu", "native", "_lib")
        try:
            path = nb.compile_library(dest)
            print(f"flexfmu: compiled the C core into {path}")
        except nb.CompileError as e:
            sys.stderr.write(f"WARNING: flexfmu: the C core was not compiled ({e}); it will be compiled on first "
                             f"use if a compiler appears, else the Python path is used\n")


setup(cmdclass={"build_py": build_py_with_core})
