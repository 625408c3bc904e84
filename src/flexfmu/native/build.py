"""Compile the C core (``c/*.c``: flexcore, dop853, propagate) into a shared library
with the system C compiler.

Standard library only: ``setup.py`` loads this file by path at install time,
before numpy or flexfmu are importable.

Flags: ``-O3 -ffp-contract=off`` and no ``-ffast-math``, and on x86-64 the
generic ``-march=x86-64`` (never ``-march=native``), so the arithmetic is
plain IEEE double on every x86-64 CPU: results do not depend on FMA or AVX
availability.  The library records the hash of its sources and flags
(``fc_source_hash``); a library whose hash differs from the sources beside
it is stale and is not used.
"""
from __future__ import annotations

import os
import platform
import sys

try:        # the interpreter's own SHA-256: hashlib would load OpenSSL (_hashlib, ~3 ms of every
    from _sha256 import sha256    # process, for the hash of the sources checked at each import)
except ImportError:               # pragma: no cover - Python >= 3.12 names it _sha2, others lack it
    try:
        from _sha2 import sha256
    except ImportError:
        from hashlib import sha256

# shutil, subprocess and tempfile are imported where a compiler is looked for or run: every
# ``import flexfmu.native`` loads this module to check the library's source hash, and those
# three cost ~3 ms of each process that never compiles

HERE = os.path.dirname(os.path.abspath(__file__))
SRC_DIR = os.path.join(HERE, "c")
#: the translation units of the library: equations and outputs, the DOP853 integrator, the
#: integration loop of one chunk, results as text (CSV rows)
SOURCES = ("flexcore.c", "dop853.c", "propagate.c", "textout.c")
HEADERS = ("flexcore.h", "dop853.h", "propagate.h", "textout.h")
#: the environment and actuator loads (c/loads/: fl_loads.c the assembly and registry, one
#: fl_<kind>.c per kind), every C file there, part of every build of the core (library and native
#: FMUs); their header is found by name
LOAD_SOURCES = tuple(f"loads/{f}" for f in sorted(os.listdir(os.path.join(SRC_DIR, "loads"))) if f.endswith(".c"))
LOAD_HEADERS = tuple(f"loads/{f}" for f in sorted(os.listdir(os.path.join(SRC_DIR, "loads"))) if f.endswith(".h"))
SOURCES += LOAD_SOURCES
HEADERS += LOAD_HEADERS
INCLUDE_DIRS = (".", "loads")
#: where ``pip install`` puts the prebuilt library, inside the package
PREBUILT_DIR = os.path.join(HERE, "_lib")


class CompileError(RuntimeError):
    """No usable C compiler, or the compiler rejected the sources."""


def library_filename() -> str:
    return "libflexcore.dylib" if sys.platform == "darwin" else "libflexcore.so"


def flags() -> list[str]:
    f = ["-std=c99", "-O3", "-fPIC", "-shared", "-ffp-contract=off", "-fno-math-errno"]
    if platform.machine().lower() in ("x86_64", "amd64"):
        f += ["-march=x86-64", "-mtune=generic"]
    return f


def source_hash(src_dir: str = SRC_DIR) -> str:
    """sha256 (20 hex digits) of the sources, headers and flags."""
    h = sha256()
    for name in SOURCES + HEADERS:
        with open(os.path.join(src_dir, name), "rb") as f:
            h.update(name.encode() + b"\0" + f.read() + b"\0")
    h.update(" ".join(flags()).encode())
    return h.hexdigest()[:20]


def find_compiler() -> str | None:
    """$CC if set, else the first of cc, gcc, clang on PATH."""
    import shutil  # lazy: only where a compiler is looked for (see the note on the imports)

    cc = os.environ.get("CC")
    if cc:
        if shutil.which(cc.split()[0]) is None:
            raise CompileError(f"CC={cc!r}: no such compiler on PATH")
        return cc
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def compile_library(dest_dir: str, src_dir: str = SRC_DIR) -> str:
    """Compile the library into ``dest_dir`` (created if needed), atomically:
    written under a temporary name, then renamed.  Returns its path."""
    import subprocess  # lazy: only where the compiler runs (see the note on the imports)
    import tempfile  # lazy: as subprocess

    cc = find_compiler()
    if cc is None:
        raise CompileError("no C compiler found (set CC, or install cc/gcc/clang)")
    digest = source_hash(src_dir)
    os.makedirs(dest_dir, exist_ok=True)
    target = os.path.join(dest_dir, library_filename())
    fd, tmp = tempfile.mkstemp(prefix=".flexcore-", suffix=".tmp", dir=dest_dir)
    os.close(fd)
    cmd = (cc.split() + flags() + [f'-DFC_SOURCE_HASH="{digest}"']
           + [a for d in INCLUDE_DIRS for a in ("-I", os.path.normpath(os.path.join(src_dir, d)))]
           + [os.path.join(src_dir, s) for s in SOURCES] + ["-o", tmp, "-lm"])
    try:
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode != 0:
            raise CompileError(f"{' '.join(cmd)} failed ({res.returncode}):\n{res.stderr.strip()}")
        os.chmod(tmp, 0o755)
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return target


def cache_dir(digest: str) -> str:
    """$XDG_CACHE_HOME/flexfmu/native/<hash> (default ~/.cache)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "flexfmu", "native", digest)


if __name__ == "__main__":          # python src/flexfmu/native/build.py [DEST]: compile by hand
    print(compile_library(sys.argv[1] if len(sys.argv) > 1 else PREBUILT_DIR))
