"""What a non-Python host needs to run this Python's pythonfmu FMUs (``flexfmu fmu-env``,
docs/fmus.md)."""
from __future__ import annotations

import os
import sys
import sysconfig


def pythonfmu_host_environment() -> dict:
    """What a non-Python host needs to run this Python's pythonfmu FMUs (docs/fmus.md):
    ``{"LD_PRELOAD": path or None, "PYTHONHOME": path, "PYTHONPATH": path, "problems": [...]}``.

    * ``LD_PRELOAD``: this Python's shared libpython (sysconfig LIBDIR / INSTSONAME): pythonfmu's
      library does not link it, and without it the status shim reports ``undefined symbol:
      _Py_NoneStruct`` (fmi2Fatal at fmi2Instantiate); None when this Python has none;
    * ``PYTHONHOME``: ``sys.base_prefix``, the standard library of that libpython;
    * ``PYTHONPATH``: the site-packages folders that hold numpy and scipy (a venv's are not
      on the embedded interpreter's path; the FMU carries flexfmu and pythonfmu itself)."""
    problems = []
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    lib = os.path.join(libdir, soname) if libdir and soname else None
    if lib is None or not os.path.isfile(lib) or not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        problems.append(f"this Python ({sys.executable}) has no shared libpython (LIBDIR {libdir!r}, INSTSONAME "
                        f"{soname!r}): its pythonfmu FMUs run only inside a Python process (fmpy)")
        lib = None
    folders = []
    for name in ("numpy", "scipy"):
        try:
            mod = __import__(name)
        except ImportError:
            problems.append(f"{name} is not installed in this Python: the pythonfmu FMUs import it")
            continue
        folder = os.path.dirname(os.path.dirname(os.path.abspath(mod.__file__)))
        if folder not in folders:
            folders.append(folder)
    return {"LD_PRELOAD": lib, "PYTHONHOME": sys.base_prefix, "PYTHONPATH": os.pathsep.join(folders),
            "problems": problems}
