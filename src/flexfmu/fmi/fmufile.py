"""Checks of an FMU file before anything else reads it (``flexfmu validate``, ``inspect``,
and the master's units): whatever the file is (missing, a folder, empty, random bytes, a
truncated or corrupted zip, a zip with absolute or ``..`` member paths, without or with a
broken ``modelDescription.xml``, without a binary for this platform), the result is a list
of problems that name the part and say what is wrong, never an exception from zipfile,
the XML parser or fmpy.

    from flexfmu.fmi.fmufile import check_fmu_file, fmu_problems
    problems = fmu_problems("fmus/sfu.fmu")        # [] when usable
    check_fmu_file("fmus/sfu.fmu")                 # raises FMUFileError (a ValueError) otherwise
"""
from __future__ import annotations

import re
import zipfile
import zlib
from pathlib import Path
from typing import Union
from xml.etree import ElementTree as ET

MODEL_DESCRIPTION = "modelDescription.xml"
_ZIP_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, ValueError, OSError,
               RuntimeError)   # what reading a damaged or exotic (encrypted, unknown compression) member raises


class FMUFileError(ValueError):
    """An FMU file is unusable: ``path`` and its ``problems`` (each says what is wrong)."""

    def __init__(self, path: Union[str, Path], problems: list[str]):
        self.path = str(path)
        self.problems = list(problems)
        super().__init__(f"{self.path}: " + "; ".join(self.problems))


def binary_platform() -> tuple[str, str]:
    """(the ``binaries/`` folder, the library extension) of this platform, as fmpy loads them."""
    from fmpy import platform, sharedLibraryExtension

    return platform, sharedLibraryExtension


def member_path_problems(names: list[str]) -> list[str]:
    """Member paths an extraction must not write: absolute (``/x``, ``C:x``), leaving the
    FMU's folder (a ``..`` component) or with backslashes (FMI: forward slashes only)."""
    problems = []
    for name in names:
        parts = name.replace("\\", "/").split("/")
        if name.startswith(("/", "\\")) or re.match(r"^[A-Za-z]:", name):
            problems.append(f"member {name!r} has an absolute path")
        elif ".." in parts:
            problems.append(f"member {name!r} leaves the FMU's folder ('..' in its path)")
        if "\\" in name:
            problems.append(f"member {name!r} has backslashes (FMI requires forward slashes)")
    return problems


def _corrupted_member(z: zipfile.ZipFile):
    """The first member whose data cannot be read or fails its CRC-32, with the error, or None."""
    for info in z.infolist():
        try:
            with z.open(info) as f:
                while f.read(1 << 20):
                    pass
        except _ZIP_ERRORS as e:
            return info.filename, e
    return None


def inspect_archive(path: Union[str, Path], *, need_binary: bool = True, need_co_simulation: bool = True,
                    check_data: bool = False) -> tuple[list[str], bool]:
    """(problems, whether modelDescription.xml was read and parsed).  ``check_data`` reads
    every member (CRC-32), ``need_binary``: this platform's library must be in the archive."""
    p = Path(path)
    if not p.exists():
        return ["no such file"], False
    if p.is_dir():
        return ["is a directory, not an FMU file (an FMU is a zip archive)"], False
    if not p.is_file():
        return ["is not a regular file"], False
    try:
        size = p.stat().st_size
        z = zipfile.ZipFile(p)
    except zipfile.BadZipFile as e:
        return [f"is not a zip archive ({e}): a truncated or damaged file, or not an FMU"
                if size else "is empty (0 bytes), not an FMU (a zip archive)"], False
    except OSError as e:
        return [f"cannot be read: {e.strerror or e}"], False
    with z:
        names = z.namelist()
        problems = member_path_problems(names)
        if check_data:
            bad = _corrupted_member(z)
            if bad:
                problems.append(f"member {bad[0]!r} is damaged ({type(bad[1]).__name__}: {bad[1]})")
        if MODEL_DESCRIPTION not in names:
            return problems + [f"has no {MODEL_DESCRIPTION} (not an FMU)"], False
        try:
            root = ET.fromstring(z.read(MODEL_DESCRIPTION))
        except ET.ParseError as e:
            return problems + [f"{MODEL_DESCRIPTION} is not well-formed XML: {e}"], False
        except _ZIP_ERRORS as e:
            return problems + [f"{MODEL_DESCRIPTION} cannot be read from the archive ({type(e).__name__}: {e})"], False
        def head(name: str) -> bytes:
            try:
                with z.open(name) as f:
                    return f.read(4)
            except _ZIP_ERRORS:
                return b""            # a damaged member: reported by check_data, or when extracted

        if root.tag != "fmiModelDescription" or root.get("fmiVersion") != "2.0":
            # not an FMI 2.0 description: nothing more to check (fmpy would only add noise)
            return problems + _description_problems(root, names, False, False), False
        problems += _description_problems(root, names, need_binary, need_co_simulation, head)
    return problems, True


def _description_problems(root, names: list[str], need_binary: bool, need_co_simulation: bool,
                          magic=None) -> list[str]:
    if root.tag != "fmiModelDescription":
        return [f"{MODEL_DESCRIPTION}: the root element is <{root.tag}>, not <fmiModelDescription>"]
    problems = []
    version = root.get("fmiVersion")
    if version != "2.0":
        problems.append(f"{MODEL_DESCRIPTION}: fmiVersion = {version!r}: flexfmu runs FMI 2.0 FMUs")
    if not root.get("guid"):
        problems.append(f"{MODEL_DESCRIPTION} has no guid")
    cs = root.find("CoSimulation")
    if cs is None:
        if need_co_simulation:
            problems.append(f"{MODEL_DESCRIPTION} has no <CoSimulation>: not a co-simulation FMU")
        return problems
    ident = cs.get("modelIdentifier")
    if not ident:
        return problems + [f"{MODEL_DESCRIPTION}: <CoSimulation> has no modelIdentifier"]
    if need_binary:
        plat, ext = binary_platform()
        lib = f"binaries/{plat}/{ident}{ext}"
        if lib not in names:
            present = sorted({n for n in names if n.startswith("binaries/") and not n.endswith("/")})
            problems.append(f"has no binary for this platform: {lib} is missing ("
                            + (f"the archive has {', '.join(present)}" if present else "the archive has no binaries")
                            + ")")
        elif magic is not None:
            problems.append(_library_problem(lib, magic(lib)))
    return [p for p in problems if p]


_MAGIC = {".so": (b"\x7fELF", "ELF"), ".dylib": ((b"\xcf\xfa\xed\xfe", b"\xca\xfe\xba\xbe"), "Mach-O"),
          ".dll": (b"MZ", "PE (MZ)")}


def _library_problem(lib: str, head: bytes):
    """A library whose first bytes are not those of this platform's shared libraries."""
    for ext, (sig, kind) in _MAGIC.items():
        if lib.endswith(ext):
            if not head.startswith(sig if isinstance(sig, tuple) else (sig,)):
                return f"{lib} is not a shared library (no {kind} header)"
    return None


def fmu_problems(path: Union[str, Path], *, need_binary: bool = True, check_data: bool = False) -> list[str]:
    """The problems of the FMU file at ``path`` ([] when usable here), see :func:`inspect_archive`."""
    return inspect_archive(path, need_binary=need_binary, check_data=check_data)[0]


def check_fmu_file(path: Union[str, Path], *, need_binary: bool = True, need_co_simulation: bool = True) -> None:
    """Raise :class:`FMUFileError` naming ``path`` and its problems when it is not a usable FMU."""
    problems, _ = inspect_archive(path, need_binary=need_binary, need_co_simulation=need_co_simulation)
    if problems:
        raise FMUFileError(path, problems)


def read_description(path: Union[str, Path], *, need_binary: bool = True, need_co_simulation: bool = True):
    """fmpy's ``ModelDescription`` of a checked FMU file; :class:`FMUFileError` otherwise
    (also for what only fmpy finds, e.g. a variable without a type)."""
    from fmpy import read_model_description

    check_fmu_file(path, need_binary=need_binary, need_co_simulation=need_co_simulation)
    try:
        return read_model_description(str(path))
    except Exception as e:  # noqa: BLE001 - fmpy raises plain Exceptions, lxml errors, ...
        raise FMUFileError(path, [f"fmpy cannot read its {MODEL_DESCRIPTION}: {type(e).__name__}: {e}"]) from None


def validation_problems(path) -> list[str]:
    """Every problem of the FMU file at ``path``: flexfmu's checks of the archive (readable,
    member paths, modelDescription.xml, this platform's binary, every member's CRC), then,
    when its model description could be read, fmpy's validation (schema, variables, model
    structure).  Never raises."""
    problems, readable = inspect_archive(path, need_binary=True, check_data=True)
    if not readable:
        return problems
    try:
        from fmpy.validation import validate_fmu      # here: fmpy is slow to import (a fast --help)

        more = validate_fmu(str(path))
    except Exception as e:  # noqa: BLE001 - fmpy's own failure is one more problem, not a traceback
        more = [f"fmpy's validation failed: {type(e).__name__}: {e}"]
    return problems + [p for p in more if p not in problems]
