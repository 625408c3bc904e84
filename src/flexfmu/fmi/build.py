"""Build the FMI 2.0 co-simulation FMUs with pythonfmu and fix what it gets wrong.

    from flexfmu.fmi.build import build_fmus
    paths = build_fmus(["sfu", "pmc"], "fmus")   # + the orbit FMU

Steps per FMU:

1. stage: the slave script copied under a unique module and class name
   (``flexfmu_sfu_spacecraft.py`` / ``FlexfmuSfuSpacecraft``; the pythonfmu
   binary finds the class with the regex ``^class (\\w+)\\(\\s*Fmi2Slave\\s*\\)\\s*:``
   and imports the module by name, so distinct names let different FMUs share
   one Python process), ``spacecraft.toml`` and a copy of the ``flexfmu``
   package (the FMU runs with numpy + scipy only) with the compiled core: its C
   sources and the shared library ``native/_lib/libflexcore.so`` built here for
   this platform (libc and libm only, loaded with ctypes: the FMU never compiles),
   and ``flexfmu_build.json`` (the sources' fingerprint: ``flexfmu run`` rebuilds
   FMUs of other sources);
2. ``pythonfmu.builder.FmuBuilder.build_FMU`` (zip, binaries, resources), then
   the status shim (:mod:`flexfmu.fmi.shim`) as the linux64 library, so that a
   logged fmi2Error or fmi2Discard is the status the call returns;
3. rewrite ``modelDescription.xml``: causality/variability/initial valid for
   every variable, descriptions, SI ``<UnitDefinitions>`` (rad with a ``deg``
   display unit), ``<DefaultExperiment>``, ``<ModelStructure>`` with
   ``<Outputs>`` (the inputs each output depends on, from the slave's ``output_dependencies``) and
   ``<InitialUnknowns>`` (true dependencies), state get/set/serialize
   capabilities, and a GUID hashed from the content (script, resources,
   variable list) so that rebuilding the same source gives the same GUID;
   the zip is rewritten with sorted entries and fixed timestamps, with the GUID also in
   ``resources/flexfmu_guid.txt`` (the status shim checks the host's GUID against it);
4. write it atomically (a temporary file in the FMU folder, then ``os.replace``) under an
   exclusive ``fcntl.flock`` on ``<folder>/.<name>.fmu.lock``: concurrent builds and runs
   sharing one FMU folder never read a half-written FMU, and a build that waited while
   another wrote the same current FMU reuses it.
"""
from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import re
import shutil
import sys
import tempfile
import uuid
import zipfile
from contextlib import contextmanager, suppress
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Iterable, Optional, Union
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, fromstring, tostring

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no build lock (see _build_lock)
    fcntl = None

from .. import native
from ..config import builtin_names, builtin_path, load_spacecraft, loads_spacecraft
from ..loads.registry import refuse_in_fmu
from ..native import build as native_build
from .shim import install_status_shim

HERE = Path(__file__).resolve().parent
PACKAGE_DIR = HERE.parent                 # src/flexfmu
DEG = 57.29577951308232
G0U = 9.80665e-6

# unit -> (base-unit exponents, factor, [(display unit, factor)])
UNITS = {
    "rad": ({"rad": 1}, 1.0, [("deg", DEG)]),
    "rad/s": ({"rad": 1, "s": -1}, 1.0, [("deg/s", DEG)]),
    "rad/s2": ({"rad": 1, "s": -2}, 1.0, [("deg/s2", DEG)]),
    "m": ({"m": 1}, 1.0, [("km", 1e-3)]),
    "m/s": ({"m": 1, "s": -1}, 1.0, []),
    "m/s2": ({"m": 1, "s": -2}, 1.0, []),
    "s": ({"s": 1}, 1.0, [("min", 1.0 / 60.0)]),
    "1/s2": ({"s": -2}, 1.0, []),
    "m3/s2": ({"m": 3, "s": -2}, 1.0, []),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0, []),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, 1.0, []),
    "N.m.s": ({"kg": 1, "m": 2, "s": -1}, 1.0, []),
    "J": ({"kg": 1, "m": 2, "s": -2}, 1.0, []),
    "ug": ({"m": 1, "s": -2}, G0U, []),
    "ug/m": ({"s": -2}, G0U, []),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, 1.0, []),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0, []),
    "1/rad2": ({"rad": -2}, 1.0, []),
    "s2/rad2": ({"s": 2, "rad": -2}, 1.0, []),
    "1/m2": ({"m": -2}, 1.0, []),
    "s2/m2": ({"s": 2, "m": -2}, 1.0, []),
    "1/(N.m)2": ({"kg": -2, "m": -4, "s": 4}, 1.0, []),
    # the environment and actuator loads' FMU variables (flexfmu.loads: density, dipole, field, pressure, curvature)
    "kg/m3": ({"kg": 1, "m": -3}, 1.0, []),
    "A.m2": ({"A": 1, "m": 2}, 1.0, []),
    "T": ({"kg": 1, "s": -2, "A": -1}, 1.0, []),
    "N/m2": ({"kg": 1, "m": -1, "s": -2}, 1.0, []),
    "1/m": ({"m": -1}, 1.0, []),
}

def _native_files() -> tuple[str, ...]:
    return (("native/__init__.py", "native/block.py", "native/build.py")
            + tuple(f"native/c/{f}" for f in native_build.SOURCES + native_build.HEADERS))


# the parts of the flexfmu package an FMU carries (the kernels and the compiled core's binding and
# sources, not the CLI, the FMI builder or the native FMU's C wrapper); the library is added by
# _stage_library (it is built from these sources, which the fingerprint covers)
EMBEDDED = ("__init__.py", "config", "data", "dynamics", "fem", "orbit.py", "propagate.py",
            "problems.py",         # Problem / ConfigError / Collector (every checking layer imports them)
            "control.py",          # the controller slave's laws (flexfmu.control)
            "loads",               # the load tables and the environment and actuator loads (config imports them)
            "fmi/__init__.py", "fmi/slavebase.py",
            "fmi/parameters.py", "fmi/model_equations.py",   # the spacecraft slave's tables and equations
            "fmi/dependencies.py",                            # its output dependencies (measured at build)
            "fmi/controller_law.py",                          # the controller slave's variables and law
            ) + _native_files()

BUILTIN_TEMPLATES = {"spacecraft": ("spacecraft_slave.py", "SpacecraftSlave"),
                     "orbit": ("orbit_slave.py", "OrbitSlave"),
                     "controller": ("controller_slave.py", "ControllerSlave")}


def _ident(name: str) -> str:
    s = re.sub(r"[^0-9a-zA-Z_]", "_", name).strip("_").lower() or "spacecraft"
    return ("s_" + s) if s[0].isdigit() else s


def _camel(module: str) -> str:
    return "".join(p[:1].upper() + p[1:] for p in module.split("_") if p)


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def _units_xml(root: Element, used: Iterable[str], units: Optional[dict] = None) -> None:
    """<UnitDefinitions> of the units in ``used``, from ``units`` (default UNITS);
    ValueError naming the units without a definition."""
    units = UNITS if units is None else units
    used = sorted(set(u for u in used if u))
    unknown = [u for u in used if u not in units]
    if unknown:
        raise ValueError(f"no unit definition for {unknown}")
    ud = SubElement(root, "UnitDefinitions")
    for u in used:
        exps, factor, displays = units[u]
        un = SubElement(ud, "Unit", name=u)
        attrs = {k: str(v) for k, v in exps.items()}
        if factor != 1.0:
            attrs["factor"] = repr(factor)
        SubElement(un, "BaseUnit", attrs)
        for dname, dfac in displays:
            SubElement(un, "DisplayUnit", name=dname, factor=repr(dfac))


def model_description_xml(*, model_name: str, model_identifier: str, guid: str, description: str,
                          variables: list[dict], initial_deps: dict, output_deps: Optional[dict] = None,
                          log_categories: list[tuple[str, str]],
                          default_experiment: dict, generation_tool: str) -> bytes:
    """The full FMI 2.0 modelDescription.xml (bytes).  ``output_deps``: output name -> the
    inputs it depends on directly (default none: no feed-through)."""
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_name, "guid": guid, "description": description,
        "author": "flexfmu", "generationTool": generation_tool,
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "needsExecutionTool": "true",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false"})
    _units_xml(root, [v.get("unit") for v in variables])
    if log_categories:
        lc = SubElement(root, "LogCategories")
        for name, text in log_categories:
            SubElement(lc, "Category", name=name, description=text)
    SubElement(root, "DefaultExperiment", {k: _fmt(v) for k, v in default_experiment.items()})
    mv = SubElement(root, "ModelVariables")
    index = {}
    for i, v in enumerate(sorted(variables, key=lambda v: v["valueReference"])):
        index[v["name"]] = i + 1
        attrs = {"name": v["name"], "valueReference": str(v["valueReference"]), "description": v["description"],
                 "causality": v["causality"], "variability": v["variability"]}
        if v.get("initial"):
            attrs["initial"] = v["initial"]
        sv = SubElement(mv, "ScalarVariable", attrs)
        t = {}
        if v.get("start") is not None:
            t["start"] = _fmt(v["start"])
        if v["type"] == "Real" and v.get("unit"):
            t["unit"] = v["unit"]
            if UNITS[v["unit"]][2] and v["unit"].startswith("rad"):
                t["displayUnit"] = UNITS[v["unit"]][2][0][0]
        SubElement(sv, v["type"], t)
    ms = SubElement(root, "ModelStructure")
    outs = [v for v in variables if v["causality"] == "output"]
    if outs:
        o = SubElement(ms, "Outputs")
        for v in outs:
            deps = sorted(index[d] for d in (output_deps or {}).get(v["name"], []))
            kinds = {"dependenciesKind": " ".join(["dependent"] * len(deps))} if deps else {}   # no structure
            SubElement(o, "Unknown", index=str(index[v["name"]]), dependencies=" ".join(map(str, deps)), **kinds)
        iu = SubElement(ms, "InitialUnknowns")
        for v in outs:
            deps = sorted(index[d] for d in initial_deps.get(v["name"], []))
            SubElement(iu, "Unknown", index=str(index[v["name"]]), dependencies=" ".join(map(str, deps)))
    return parseString(tostring(root, "UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _stage(tmp: Path, kind: str, module: str, cls: str, toml_text: Optional[str]) -> Path:
    src_name, src_cls = BUILTIN_TEMPLATES[kind]
    text = (HERE / src_name).read_text(encoding="utf-8")
    pattern = rf"^class {src_cls}\(Fmi2Slave\):"
    if not re.search(pattern, text, flags=re.M):
        raise RuntimeError(f"{src_name}: class {src_cls}(Fmi2Slave) not found")
    text = re.sub(pattern, f"class {cls}(Fmi2Slave):", text, count=1, flags=re.M)
    boot = (HERE / "bootstrap.py").read_text(encoding="utf-8")
    text, k = re.subn(r"^# BOOTSTRAP:.*?^# END BOOTSTRAP\n", lambda _m: boot + "\n", text, count=1,
                      flags=re.S | re.M)
    if k != 1:
        raise RuntimeError(f"{src_name}: BOOTSTRAP markers not found")
    stage = tmp / "stage"
    stage.mkdir()
    script = stage / f"{module}.py"
    script.write_text(text, encoding="utf-8")
    if toml_text is not None:
        (stage / "spacecraft.toml").write_text(toml_text, encoding="utf-8")
    pkg = stage / "flexfmu"
    pkg.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for item in EMBEDDED:
        srcp = PACKAGE_DIR / item
        if srcp.is_dir():
            shutil.copytree(srcp, pkg / item, ignore=ignore)
        else:
            (pkg / item).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(srcp, pkg / item)
    _stage_library(pkg)
    manifest = {p.relative_to(pkg).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
                for p in sorted(pkg.rglob("*")) if p.is_file()}
    (stage / "flexfmu_manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True), encoding="utf-8")
    info = {"kind": kind, "fingerprint": source_fingerprint(kind, toml_text)}
    (stage / BUILD_INFO).write_text(json.dumps(info, indent=1, sort_keys=True), encoding="utf-8")
    return script


BUILD_INFO = "flexfmu_build.json"       # in resources/: what the FMU was built from


def _stage_library(pkg: Path) -> None:
    """The compiled core into the staged copy ``pkg/native/_lib``: the library of this flexfmu
    when it was built from the same sources (the installed one, or the one compiled on first
    use into the user cache), else compiled here.  Raises RuntimeError when there is none and
    no compiler: an FMU without its library would run ~100x slower, so that is not silent."""
    digest = native_build.source_hash(str(pkg / "native" / "c"))
    if digest != native_build.source_hash():
        raise RuntimeError(f"{pkg / 'native' / 'c'}: the staged C sources differ from {native_build.SRC_DIR}")
    name = native_build.library_filename()
    dest = pkg / "native" / "_lib"
    dest.mkdir(parents=True, exist_ok=True)
    for cand in (Path(native_build.PREBUILT_DIR) / name, Path(native_build.cache_dir(digest)) / name):
        if native._open(str(cand), digest) is not None:        # exists, loads, built from these sources
            shutil.copy2(cand, dest / name)
            return
    try:
        native_build.compile_library(str(dest), str(pkg / "native" / "c"))
    except (native_build.CompileError, OSError) as e:
        raise RuntimeError(f"the FMU needs the compiled core (flexfmu/native) and it could not be built: {e}") from None


def source_fingerprint(kind: str, toml_text: Optional[str]) -> str:
    """sha256 of everything an FMU of ``kind`` is built from: the spacecraft TOML, the
    embedded package, the slave template and the builder (fmi/), and pythonfmu's version."""
    from pythonfmu import __version__ as pfmu_version  # lazy: pythonfmu is optional (the native FMUs need none)

    h = hashlib.sha256(f"{kind}\0{pfmu_version}\0".encode())
    h.update((toml_text or "").encode() + b"\0")
    files = set()
    for item in EMBEDDED + ("fmi",):          # not native/_lib: the library is built from native/c
        p = PACKAGE_DIR / item
        files |= {f for f in p.rglob("*") if f.is_file()} if p.is_dir() else {p}
    for f in sorted(files):
        if "__pycache__" in f.parts or f.suffix == ".pyc":
            continue
        h.update(f.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0" + hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


def read_build_info(path: Union[str, Path]) -> Optional[tuple]:
    """(build information dict, embedded spacecraft description text or None) of the FMU at
    ``path`` (any kind flexfmu builds); None when it has no build information or is unreadable."""
    try:
        with zipfile.ZipFile(path) as z:
            info = json.loads(z.read(f"resources/{BUILD_INFO}"))
            names = set(z.namelist())
            embedded = (z.read("resources/spacecraft.toml").decode("utf-8")
                        if "resources/spacecraft.toml" in names else None)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return (info, embedded) if isinstance(info, dict) else None


def fmu_is_current(path: Union[str, Path], toml_text: Optional[str] = None) -> bool:
    """Whether the FMU at ``path`` was built by this flexfmu's sources (and, given
    ``toml_text``, from that spacecraft description).  False for FMUs of other
    flexfmu sources, without build information, or unreadable."""
    read = read_build_info(path)
    if read is None:
        return False
    info, embedded = read
    if toml_text is not None and embedded != toml_text:
        return False
    return info.get("fingerprint") == source_fingerprint(str(info.get("kind")), embedded)


def _load_slave(script: Path, cls: str, resources: Path):
    spec = importlib.util.spec_from_file_location(f"_flexfmu_build_{script.stem}", script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return getattr(mod, cls)(instance_name="flexfmu-build", resources=str(resources))


GUID_FILE = "resources/flexfmu_guid.txt"    # the GUID where every host extracts it (the status shim checks it)


def _rewrite_zip(src: Path, dest: Path, md: bytes, guid: str) -> None:
    """``src`` with the new modelDescription.xml ``md`` and the GUID file, into the open
    file or path ``dest``: sorted entries, fixed timestamps (a rebuild gives the same bytes)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in sorted(zin.infolist(), key=lambda i: i.filename):
            if info.filename in ("modelDescription.xml", GUID_FILE) or info.is_dir():
                continue
            zi = zipfile.ZipInfo(info.filename.replace("\\", "/"), date_time=(1980, 1, 1, 0, 0, 0))
            zi.external_attr = info.external_attr
            zi.compress_type = zipfile.ZIP_DEFLATED
            zout.writestr(zi, zin.read(info.filename))
        for name, data in ((GUID_FILE, (guid + "\n").encode("ascii")), ("modelDescription.xml", md)):
            zi = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            zi.compress_type = zipfile.ZIP_DEFLATED
            zout.writestr(zi, data)


@contextmanager
def _build_lock(out: Path, fmu_name: str):
    """Exclusive lock (``fcntl.flock``) on ``out/.<fmu_name>.fmu.lock`` while an FMU is built:
    concurrent builds of one FMU into one folder take turns.  Without fcntl (Windows) no lock;
    the atomic replace still keeps readers from a half-written file."""
    if fcntl is None:  # pragma: no cover - not POSIX
        yield
        return
    with open(out / f".{fmu_name}.fmu.lock", "a+b") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def _write_atomically(dest: Path, write) -> None:
    """``write(file)`` into a temporary file beside ``dest``, flushed to disk, then renamed
    over ``dest`` (``os.replace``): a reader sees the old FMU or the new one, never a part."""
    tmp = dest.parent / f".{dest.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
    fd = os.open(tmp, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o666)      # the umask applies, as to a plain open
    try:
        with os.fdopen(fd, "w+b") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, dest)
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise


def _stat_key(p: Path):
    try:
        st = p.stat()
    except OSError:
        return None
    return (st.st_ino, st.st_mtime_ns, st.st_size)


def _content_guid(zip_path: Path, variables: list[dict]) -> str:
    h = hashlib.sha256()
    with zipfile.ZipFile(zip_path) as z:
        for name in sorted(z.namelist()):
            if name == "modelDescription.xml" or name.endswith("/"):
                continue
            h.update(name.encode() + b"\0" + hashlib.sha256(z.read(name)).digest())
    h.update(json.dumps(variables, sort_keys=True, default=repr).encode())
    return "{" + str(uuid.UUID(bytes=h.digest()[:16])) + "}"


def _build(kind: str, module: str, out: Path, fmu_name: str, toml_text: Optional[str],
           default_experiment: dict, model_name: str) -> Path:
    """Build ``out/<fmu_name>.fmu`` under the folder's build lock, written atomically; a build
    that waited for the lock while another process wrote a current FMU there reuses it."""
    try:
        ff_version = version("flexfmu")
    except PackageNotFoundError:          # a source tree without an installed distribution
        ff_version = "unknown"

    cls = _camel(module)
    out.mkdir(parents=True, exist_ok=True)
    dest = out / f"{fmu_name}.fmu"
    before = _stat_key(dest)
    with _build_lock(out, fmu_name):
        if _stat_key(dest) != before and fmu_is_current(dest, toml_text):
            return dest                  # built by a concurrent build while this one waited for the lock
        return _build_locked(kind, module, cls, dest, toml_text, default_experiment, model_name, ff_version)


def _build_locked(kind: str, module: str, cls: str, dest: Path, toml_text: Optional[str], default_experiment: dict,
                  model_name: str, ff_version: str) -> Path:
    from pythonfmu import __version__ as pfmu_version  # lazy: pythonfmu is optional (the native FMUs need none)
    from pythonfmu.builder import FmuBuilder  # lazy: as above

    path_before = list(sys.path)
    with tempfile.TemporaryDirectory(prefix="flexfmu_build_") as td:
        tmp = Path(td)
        script = _stage(tmp, kind, module, cls, toml_text)
        project = [script.parent / "flexfmu", script.parent / "flexfmu_manifest.json", script.parent / BUILD_INFO] + ([script.parent / "spacecraft.toml"] if toml_text is not None else [])
        try:
            raw = FmuBuilder.build_FMU(script, dest=tmp / "raw", project_files=project,
                                       canGetAndSetFMUstate=True, canSerializeFMUstate=True)
            slave = _load_slave(script, cls, script.parent)
            slave.setup_experiment(0.0)
            slave.exit_initialization_mode()
            variables = slave.variable_table()
            deps = slave.initial_dependencies()
            out_deps = slave.output_dependencies() if hasattr(slave, "output_dependencies") else None
            description = slave.description or type(slave).description or model_name
            log_categories = list(slave.log_categories.items())
        finally:
            sys.path[:] = path_before
            sys.modules.pop(module, None)
        with zipfile.ZipFile(raw) as z:
            old = fromstring(z.read("modelDescription.xml"))
        model_identifier = old.find("CoSimulation").get("modelIdentifier")
        if model_identifier != cls:
            raise RuntimeError(f"pythonfmu named the model {model_identifier!r}, expected {cls!r}")
        # the status shim (flexfmu/fmi/shim.py) becomes the linux64 library, before the GUID is hashed
        raw = install_status_shim(raw, tmp / "shimmed.fmu", model_identifier)
        guid = _content_guid(raw, variables)
        md = model_description_xml(
            model_name=model_name, model_identifier=model_identifier, guid=guid, description=description,
            variables=variables, initial_deps=deps, output_deps=out_deps, log_categories=log_categories,
            default_experiment=default_experiment,
            generation_tool=f"flexfmu {ff_version} (PythonFMU {pfmu_version})")
        _write_atomically(dest, lambda f: _rewrite_zip(raw, f, md, guid))
    return dest


def build_spacecraft_fmu(source: Union[str, Path], out: Union[str, Path] = "fmus") -> Path:
    """One spacecraft FMU from a built-in name or a TOML path -> ``out/<name>.fmu``."""
    src = str(source)
    load_spacecraft(src)                       # ConfigError (unknown name, missing file, invalid) before building
    path = builtin_path(src) if src in builtin_names() else Path(src)
    text = Path(path).read_text(encoding="utf-8")
    sc = loads_spacecraft(text, file=str(path))          # validate before building
    if sc.name == "spacecraft" and src not in builtin_names():
        text = f'name = "{Path(path).stem}"\n' + text if not re.search(r"^name\s*=", text, re.M) else text
        sc = loads_spacecraft(text, file=str(path))
    refuse_in_fmu(sc, str(path))                         # load schedules (on): not in FMUs
    ident = _ident(sc.name)
    deploying = [m for m in sc.members if m.deploy is not None]
    stop = 2700.0 if deploying else 600.0
    return _build("spacecraft", f"flexfmu_{ident}_spacecraft", Path(out), ident, text,
                  {"startTime": 0.0, "stopTime": stop, "stepSize": 1.0, "tolerance": 1e-9}, f"flexfmu_{ident}")


def build_orbit_fmu(out: Union[str, Path] = "fmus") -> Path:
    """The Keplerian orbit FMU -> ``out/orbit.fmu``."""
    return _build("orbit", "flexfmu_orbit", Path(out), "orbit", None,
                  {"startTime": 0.0, "stopTime": 5400.0, "stepSize": 10.0}, "flexfmu_orbit")


def build_controller_fmu(out: Union[str, Path] = "fmus", spacecraft: Union[str, Path] = "sfu") -> Path:
    """The attitude controller FMU for a spacecraft -> ``out/controller.fmu`` (built-in ``sfu``,
    the default) or ``out/<name>_controller.fmu``."""
    src = str(spacecraft)
    sc = load_spacecraft(src)
    path = builtin_path(src) if src in builtin_names() else Path(src)
    text = Path(path).read_text(encoding="utf-8")
    ident = _ident(sc.name)
    fmu_name = "controller" if src == "sfu" else f"{ident}_controller"
    return _build("controller", f"flexfmu_{ident}_controller", Path(out), fmu_name, text,
                  {"startTime": 0.0, "stopTime": 600.0, "stepSize": 1.0}, f"flexfmu_{ident}_controller")


FMU_KINDS = ("native", "python")      # compiled C (no Python at run time) | pythonfmu (this module)
_warned_no_compiler = False


def default_fmu_kind() -> str:
    """The kind of FMU built and run when none is asked for: ``"native"`` when a C compiler is
    present (``$CC``, cc, gcc or clang), else ``"python"`` (pythonfmu), said once per process on
    stderr: the pythonfmu FMUs need Python at run time and are ~50x slower per step."""
    global _warned_no_compiler
    try:
        cc = native_build.find_compiler()
    except native_build.CompileError as e:     # $CC names no compiler: said, not hidden behind a fallback
        raise ValueError(f"native FMUs need a C compiler: {e}") from None
    if cc is not None:
        return "native"
    if not _warned_no_compiler:
        _warned_no_compiler = True
        print("flexfmu: warning: no C compiler found (set CC, or install cc, gcc or clang): using the pythonfmu "
              "FMUs instead of the native ones (they need Python, numpy and scipy at run time and are slower; "
              "docs/fmus.md)", file=sys.stderr)
    return "python"


def fmu_kind_of(kind: Optional[str]) -> str:
    """``kind`` checked (one of FMU_KINDS), or the default (:func:`default_fmu_kind`) for None."""
    if kind is None:
        return default_fmu_kind()
    if kind not in FMU_KINDS:
        raise ValueError(f"FMU kind {kind!r}: expected one of {', '.join(FMU_KINDS)}")
    return kind


def build_fmus(spacecraft: Optional[Iterable[Union[str, Path]]] = None, out: Union[str, Path] = "fmus",
               orbit: bool = True, controller: bool = True) -> list[Path]:
    """FMUs of the given spacecraft (default: every built-in configuration), the orbit FMU and
    the controller FMU ``controller.fmu`` (for ``sfu``, when it is among them)."""
    names = list(spacecraft) if spacecraft else builtin_names()
    paths = [build_spacecraft_fmu(s, out) for s in names]
    if orbit:
        paths.append(build_orbit_fmu(out))
    if controller and "sfu" in [str(n) for n in names]:
        paths.append(build_controller_fmu(out))
    return paths
