"""The FMI status shim of the Linux FMUs (``status_shim.c``).

pythonfmu 0.7's C++ layer returns only fmi2OK, fmi2Discard or fmi2Fatal, and its
exception path crashes the host later, so the flexfmu slaves log errors instead
of raising.  The shim, a small C library compiled here with the system C
compiler, becomes ``binaries/linux64/<modelIdentifier>.so``; pythonfmu's library
is kept beside it as ``<modelIdentifier>_pythonfmu.so``.  It forwards every FMI
call and turns a message logged at fmi2Error (fmi2Discard) during a call into that
call's status (see docs/fmu-status.md).  It also enforces what pythonfmu does not:
the FMI 2.0 co-simulation calling sequence (a call in the wrong state is fmi2Error
with a message), the GUID at fmi2Instantiate, the header of a serialized FMU state,
refusal of calls on a freed instance; and it defuses pythonfmu's use-after-free at
process exit (the comment at the top of status_shim.c).  The win64 DLL stays stock
pythonfmu.

The shim does not depend on the FMU: it is compiled once per process (cached by
the hash of the C source), and the compiler output is byte-identical across
builds, so a rebuild gives the same FMU GUID.  Without a C compiler (or on another
platform than Linux x86_64) the FMU is built stock, with a :class:`ShimWarning`.
"""
from __future__ import annotations

import hashlib
import platform
import shutil
import subprocess
import sys
import tempfile
import warnings
import zipfile
from pathlib import Path
from typing import Optional

SOURCE = Path(__file__).resolve().parent / "status_shim.c"
INNER_SUFFIX = "_pythonfmu"          # binaries/linux64/<modelIdentifier>_pythonfmu.so: the pythonfmu library
CFLAGS = ["-shared", "-fPIC", "-O2"]

_CACHE: dict = {}                    # sha256 of the C source -> (shim bytes or None, reason)


class ShimWarning(UserWarning):
    """The FMU was built without the status shim."""


def compiler() -> Optional[str]:
    return shutil.which("cc") or shutil.which("gcc")


def _compile(source: bytes) -> tuple[Optional[bytes], str]:
    if not (sys.platform.startswith("linux") and platform.machine().lower() in ("x86_64", "amd64")):
        return None, f"the shim is built on Linux x86_64 only (this is {sys.platform} {platform.machine()})"
    cc = compiler()
    if cc is None:
        return None, "no C compiler (cc or gcc) found"
    with tempfile.TemporaryDirectory(prefix="flexfmu_shim_") as td:
        # fixed relative names and no debug info: the same compiler gives the same bytes
        (Path(td) / "status_shim.c").write_bytes(source)
        cmd = [cc, *CFLAGS, "-o", "status_shim.so", "status_shim.c", "-ldl"]
        try:
            proc = subprocess.run(cmd, cwd=td, capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.SubprocessError) as e:
            return None, f"{' '.join(cmd)} failed: {e}"
        if proc.returncode != 0:
            return None, f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()[-2000:]}"
        return (Path(td) / "status_shim.so").read_bytes(), ""


def compiled_shim() -> tuple[Optional[bytes], str]:
    """(the shim library's bytes, "") or (None, why not); compiled once per process."""
    source = SOURCE.read_bytes()
    key = hashlib.sha256(source).hexdigest()
    if key not in _CACHE:
        _CACHE[key] = _compile(source)
    return _CACHE[key]


def install_status_shim(raw: Path, dest: Path, model_identifier: str) -> Path:
    """Copy of the FMU ``raw`` at ``dest`` with pythonfmu's linux64 library renamed to
    ``<modelIdentifier>_pythonfmu.so`` and the shim added as ``<modelIdentifier>.so``
    (entry order and dates are normalized later by the builder).  Returns ``dest``, or
    ``raw`` unchanged (with a :class:`ShimWarning`) when the shim cannot be built."""
    lib = f"binaries/linux64/{model_identifier}.so"
    inner = f"binaries/linux64/{model_identifier}{INNER_SUFFIX}.so"
    with zipfile.ZipFile(raw) as zin:
        names = zin.namelist()
        if lib not in names:
            return raw                       # no Linux binary to wrap
        if inner in names:
            raise RuntimeError(f"{raw}: already has {inner}")
        blob, why = compiled_shim()
        if blob is None:
            warnings.warn(f"{model_identifier}: FMU built without the FMI status shim ({why}); its errors "
                          "then show only as logged messages, with fmi2OK/fmi2Discard statuses",
                          ShimWarning, stacklevel=3)
            return raw
        with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
            for info in zin.infolist():
                data = zin.read(info.filename)
                if info.filename == lib:
                    zi = zipfile.ZipInfo(inner, date_time=info.date_time)
                    zi.external_attr = info.external_attr
                    zi.compress_type = zipfile.ZIP_DEFLATED
                    zout.writestr(zi, data)
                    zi = zipfile.ZipInfo(lib, date_time=info.date_time)
                    zi.external_attr = info.external_attr
                    zi.compress_type = zipfile.ZIP_DEFLATED
                    zout.writestr(zi, blob)
                else:
                    zout.writestr(info, data)
    return dest
