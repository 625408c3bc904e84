"""Build the native orbit and controller FMUs: FMI 2.0 (or, ``fmi_version=3``, FMI 3.0)
co-simulation, compiled C (no Python at run time), with the variables, units, descriptions and
``<ModelStructure>`` of their pythonfmu twins (``orbit_slave.py``, ``controller_slave.py``).
FMI 3.0: the layer ``simple_fmu/sfm_fmi3.c`` over the same models, the model description by
:func:`model_description_3` (plus the independent ``time``), ``sources/buildDescription.xml``,
``binaries/x86_64-linux/``.

    from flexfmu.fmi.native_small import build_native_orbit_fmu, build_native_controller_fmu
    build_native_orbit_fmu("fmus/native")                  # -> fmus/native/orbit.fmu
    build_native_controller_fmu("fmus/native", "sfu")      # -> fmus/native/controller.fmu

The builder instantiates the pythonfmu slave and takes its variable table, initial and output
dependencies, description and log categories; the model description is written by the
pythonfmu builder's own ``build.model_description_xml`` (so the two kinds cannot drift apart),
with ``needsExecutionTool = false`` and the ``<SourceFiles>`` of ``sources/``.  The C code is
the generic FMI 2.0 layer ``native/c/simple_fmu/sfm_fmi2.c`` over the version-independent core
``sfm_common.c`` and the helpers of every wrapper ``native/c/fmi_common/fmi_common.c``, and the model
(``native/c/orbit_fmu/orbit_model.c``: the Kepler solve of flexfmu.orbit; or
``native/c/controller_fmu/controller_model.c``: PD / LQR); the generated ``sources/sfm_data.c``
holds the variable table and, for the controller, the LQR gain computed here from the linear
model (the slave's own Riccati design, ``ControllerSlave._lqr``), K (3 x nx), x_op, u_op.  The
LQR weights are fixed at build time: ``weights={"q_angle": ...}`` builds another gain; the
FMU refuses other weight values at initialization with that advice.
"""
from __future__ import annotations

import hashlib
import json
import platform
import shutil
import tempfile
import uuid
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Mapping, Optional, Union
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, fromstring, tostring

import numpy as np

from ..config import builtin_names, builtin_path, load_spacecraft
from ..native import build as core_build
from .build import BUILD_INFO, UNITS, _build_lock, _fmt, _ident, _units_xml, _write_atomically, model_description_xml
from .build import read_build_info
from .native_md3 import build_description_3
from .native_build import (CORE_DIR, NativeBuildError, _c_array, _c_double, _c_string, _platform_dir, _run,
                           _zip_fmu, compile_flags)

SIMPLE_DIR = CORE_DIR / "simple_fmu"
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "fmi2_cosim.h")
FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h", "fmi3_absent.h")
LAYER = {2: "sfm_fmi2.c", 3: "sfm_fmi3.c"}         # the FMI layer of each version, over the same models
CORE_FILES = ("sfm_common.c", "sfm.h")            # the version-independent core under both layers
COMMON_DIR = CORE_DIR / "fmi_common"                # what every native FMU's FMI wrapper shares
COMMON_FILES = ("fmi_common.c", "fmi_common.h")
LAYER_FILES = ("sfm_fmi2.c", "sfm_fmi3.c") + CORE_FILES
HEADERS = {2: ("fmi2", FMI2_HEADERS), 3: ("fmi3", FMI3_HEADERS)}
FMI3_CATEGORIES = (("logStatusWarning", "warnings"), ("logStatusDiscard", "fmi3Discard"),
                   ("logStatusError", "errors"), ("logStatusFatal", "fatal errors"), ("logAll", "every message"))
MODEL_FILES = {"orbit": ("orbit_fmu", "orbit_model.c"), "controller": ("controller_fmu", "controller_model.c")}
DATA_SOURCE = "sfm_data.c"
GUID_PLACEHOLDER = "@FLEXFMU-NATIVE-GUID@"
FINGERPRINT_PLACEHOLDER = "0x0123456789abcdefULL /* @FINGERPRINT@ */"
WEIGHTS = ("q_angle", "q_rate", "q_modal", "q_modal_rate", "r_torque")
N_AUX = {"orbit": 8, "controller": 1}
EXPERIMENT = {"orbit": {"startTime": 0.0, "stopTime": 5400.0, "stepSize": 10.0},
              "controller": {"startTime": 0.0, "stopTime": 600.0, "stepSize": 1.0}}


def _resources(work: Path, toml_text: Optional[str]) -> Path:
    res = work / "slave" / "resources"          # its parent holds no modelDescription.xml
    res.mkdir(parents=True)
    if toml_text is not None:
        (res / "spacecraft.toml").write_text(toml_text, encoding="utf-8")
    return res


def _orbit_slave(work: Path):
    from .orbit_slave import OrbitSlave  # lazy: it imports pythonfmu (heavy, optional) and runs the FMU bootstrap

    slave = OrbitSlave(instance_name="flexfmu-native-build", resources=str(_resources(work, None)))
    slave.setup_experiment(0.0)
    slave.exit_initialization_mode()
    return slave


def _controller_slave(work: Path, toml_text: str, weights: Mapping[str, float]):
    """The pythonfmu controller slave with ``weights`` set, and the messages it logged."""
    from .controller_slave import ControllerSlave  # lazy: as orbit_slave (pythonfmu)

    slave = ControllerSlave(instance_name="flexfmu-native-build", resources=str(_resources(work, toml_text)))
    notes: list[str] = []
    slave.log = lambda msg, *args, **kwargs: notes.append(str(msg))       # the slave's warnings, kept
    for name, value in weights.items():
        if name not in WEIGHTS:
            raise NativeBuildError(f"weights: {name!r} is not an LQR weight of the controller ({', '.join(WEIGHTS)})")
        value = float(value)
        if not (value >= 0.0) or (name == "r_torque" and not value > 0.0):
            raise NativeBuildError(f"weights: {name} = {value!r} must be {'> 0' if name == 'r_torque' else '>= 0'}")
        slave._p[name] = value
        for v in slave._variables:              # the model description's start value: the built weight
            if v["name"] == name:
                v["start"] = value
    slave.setup_experiment(0.0)
    slave.exit_initialization_mode()
    return slave, notes


def _var_rows(variables: list[dict]) -> list[tuple]:
    kinds = {"parameter": "SFM_PARAMETER", "input": "SFM_INPUT", "output": "SFM_OUTPUT"}
    rows = []
    for i, v in enumerate(sorted(variables, key=lambda v: v["valueReference"])):
        if v["valueReference"] != i:
            raise NativeBuildError("the slave's value references are not 0 .. N-1")
        if v["type"] not in ("Real", "Integer") or v["causality"] not in kinds:
            raise NativeBuildError(f"variable {v['name']!r} ({v['type']} {v['causality']}) has no native equivalent")
        start = "NAN" if v.get("start") is None else _c_double(float(v["start"]))
        rows.append((v["name"], "SFM_REAL" if v["type"] == "Real" else "SFM_INTEGER", kinds[v["causality"]],
                     int(v["variability"] == "tunable"), start))
    return rows


def _c_data(kind: str, model_identifier: str, variables: list[dict], idata: list[int], data: list[float],
            note: str) -> str:
    parts = [f"/* Generated by flexfmu.fmi.native_small for {model_identifier}: the model of this FMU (sfm.h).\n"
             " * Do not edit: rebuild the FMU.  Doubles are hex-float literals (exact). */\n",
             '#include <math.h>\n#include <stdint.h>\n\n#include "sfm.h"\n\n']
    rows = _var_rows(variables)
    parts.append(_c_array("sfm_var", "VARS", rows,
                          lambda r: f"{{{_c_string(r[0])}, {r[1]}, {r[2]}, {r[3]}, {r[4]}}}", 1))
    parts.append(_c_array("int32_t", "IDATA", idata, str, 12))
    parts.append(_c_array("double", "DATA", data, _c_double, 4))
    fields = [("version", "SFM_DESC_VERSION"), ("guid", _c_string(GUID_PLACEHOLDER)),
              ("model_identifier", _c_string(model_identifier)), ("fingerprint", FINGERPRINT_PLACEHOLDER),
              ("n_vars", str(len(rows))), ("vars", "VARS"), ("n_aux", str(N_AUX[kind])),
              ("idata", "IDATA"), ("n_idata", str(len(idata))), ("data", "DATA"), ("n_data", str(len(data))),
              ("note", _c_string(note))]
    parts.append("\nconst sfm_desc sfm_model = {\n" + ",\n".join(f"    .{k} = {v}" for k, v in fields) + "\n};\n")
    return "".join(parts)


def _native_md(md: bytes, sources: list[str]) -> bytes:
    """The pythonfmu builder's model description, as a native FMU: no execution tool, the sources."""
    root = fromstring(md)
    cs = root.find("CoSimulation")
    cs.set("needsExecutionTool", "false")
    sf = SubElement(cs, "SourceFiles")
    for name in sources:
        SubElement(sf, "File", name=name)
    return parseString(tostring(root, "UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _fingerprint(kind: str, toml_text: Optional[str], weights: Mapping[str, float], fmi_version: int = 2) -> str:
    """sha256 of what the FMU is built from: the C files, this builder, the slave and the TOML."""
    h = hashlib.sha256(f"native-{kind}\0{' '.join(compile_flags())}\0".encode()
                       + (f"fmi{fmi_version}\0".encode() if fmi_version != 2 else b""))
    h.update((toml_text or "").encode() + b"\0" + json.dumps(dict(weights), sort_keys=True).encode())
    here = Path(__file__).resolve().parent
    files = [SIMPLE_DIR / f for f in LAYER_FILES] + [CORE_DIR / MODEL_FILES[kind][0] / MODEL_FILES[kind][1]]
    files += [COMMON_DIR / f for f in COMMON_FILES] + [CORE_DIR / "fmi2" / "fmi2_cosim.h",
                                                       CORE_DIR / "fmi3" / "fmi3_absent.h"]
    files += [here / "native_small.py", here / "build.py", here / f"{kind}_slave.py", here / "slavebase.py"]
    if kind == "orbit":
        files.append(here.parent / "orbit.py")
    else:
        files.append(here.parent / "control.py")        # the LQR design (control.lqr_design)
        files += sorted(p for d in ("dynamics", "config", "data") for p in (here.parent / d).rglob("*")
                        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc")
    for f in files:
        h.update(f.name.encode() + b"\0" + hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


def native_small_is_current(path: Union[str, Path], kind: str, toml_text: Optional[str] = None,
                            weights: Optional[Mapping[str, float]] = None, fmi_version: int = 2) -> bool:
    """Whether the native ``kind`` ("orbit" or "controller") FMU at ``path`` was built by these
    sources for ``fmi_version``, with ``weights`` (default: none, the slave's own) and, given
    ``toml_text``, for that spacecraft description.  False for another kind, an FMU without build
    information or unreadable."""
    read = read_build_info(path)
    if read is None:
        return False
    info, embedded = read
    if info.get("kind") != f"{kind}-native" or info.get("weights", {}) != dict(weights or {}):
        return False
    if info.get("fmi_version", 2) != fmi_version or (toml_text is not None and embedded != toml_text):
        return False
    return info.get("fingerprint") == _fingerprint(kind, embedded, dict(weights or {}), fmi_version)


def _build(kind: str, dest: Path, model_identifier: str, model_name: str, slave, idata, data, note: str,
           toml_text: Optional[str], weights: Mapping[str, float], work: Path, fmi_version: int = 2) -> Path:
    try:
        ff_version = version("flexfmu")
    except PackageNotFoundError:  # pragma: no cover - an uninstalled tree
        ff_version = "unknown"
    variables = slave.variable_table()
    initial_deps = slave.initial_dependencies()
    output_deps = slave.output_dependencies() if hasattr(slave, "output_dependencies") else None
    description = slave.description or type(slave).description or model_name
    log_categories = list(slave.log_categories.items())
    stage = work / "fmu"
    src = stage / "sources"
    src.mkdir(parents=True)
    for f in (LAYER[fmi_version],) + CORE_FILES:
        shutil.copy2(SIMPLE_DIR / f, src / f)
    for f in COMMON_FILES:
        shutil.copy2(COMMON_DIR / f, src / f)
    header_dir, headers = HEADERS[fmi_version]
    for f in headers:
        shutil.copy2(CORE_DIR / header_dir / f, src / f)
    folder, model_c = MODEL_FILES[kind]
    shutil.copy2(CORE_DIR / folder / model_c, src / model_c)
    sources = [LAYER[fmi_version], "sfm_common.c", "fmi_common.c", model_c, DATA_SOURCE]
    data_text = _c_data(kind, model_identifier, variables, idata, data, note)
    (src / DATA_SOURCE).write_text(data_text, encoding="utf-8")
    md_args = dict(model_name=model_name, model_identifier=model_identifier, description=description,
                   variables=variables, initial_deps=initial_deps, output_deps=output_deps,
                   default_experiment=EXPERIMENT[kind], generation_tool=f"flexfmu {ff_version} (native, C)")

    def md_of(guid: str) -> bytes:
        if fmi_version == 3:
            return model_description_3(token=guid, **md_args)
        return _native_md(model_description_xml(guid=guid, log_categories=log_categories, **md_args), sources)

    if fmi_version == 3:
        (src / "buildDescription.xml").write_bytes(build_description_3(model_identifier, sources))
    h = hashlib.sha256()
    for p in sorted(src.iterdir()):
        h.update(p.name.encode() + b"\0" + hashlib.sha256(p.read_bytes()).digest())
    h.update(md_of(GUID_PLACEHOLDER))
    digest = h.digest()
    guid = "{" + str(uuid.UUID(bytes=digest[:16])) + "}"
    fingerprint = int.from_bytes(digest[16:24], "little")
    (src / DATA_SOURCE).write_text(data_text.replace(GUID_PLACEHOLDER, guid).replace(
        FINGERPRINT_PLACEHOLDER, f"0x{fingerprint:016x}ULL"), encoding="utf-8")
    (stage / "modelDescription.xml").write_bytes(md_of(guid))
    res = stage / "resources"
    res.mkdir()
    if toml_text is not None:
        (res / "spacecraft.toml").write_text(toml_text, encoding="utf-8")
    info = {"kind": f"{kind}-native", "guid": guid, "weights": dict(weights),
            "fingerprint": _fingerprint(kind, toml_text, weights, fmi_version)}
    if fmi_version != 2:        # an FMU without the key is FMI 2.0 (as the spacecraft FMUs' build info)
        info["fmi_version"] = fmi_version
    (res / BUILD_INFO).write_text(json.dumps(info, indent=1, sort_keys=True), encoding="utf-8")
    bindir = stage / "binaries" / _platform_dir(fmi_version)
    bindir.mkdir(parents=True)
    cc = core_build.find_compiler()
    if cc is None:
        raise NativeBuildError("no C compiler found (set CC, or install cc/gcc/clang): a native FMU is compiled")
    exports = work / "exports.map"
    exports.write_text(f"{{\n  global: fmi{fmi_version}*;\n  local: *;\n}};\n", encoding="ascii")
    link = [f"-Wl,--version-script={exports}", "-Wl,-z,defs", "-Wl,--as-needed"] if platform.system() == "Linux" else []
    suffix = {"Darwin": ".dylib", "Windows": ".dll"}.get(platform.system(), ".so")
    _run(cc.split() + compile_flags() + ["-I", str(src)] + [str(src / s) for s in sources] + link
         + ["-o", str(bindir / f"{model_identifier}{suffix}"), "-lm"])
    _write_atomically(dest, lambda f: _zip_fmu(stage, f))
    return dest


def model_description_3(*, model_name: str, model_identifier: str, token: str, description: str,
                        variables: list[dict], initial_deps: dict, output_deps: Optional[dict],
                        default_experiment: dict, generation_tool: str) -> bytes:
    """The FMI 3.0 modelDescription.xml (bytes) of a small native co-simulation FMU: the pythonfmu
    slave's variables (Real as ``<Float64>``, Integer as ``<Int32>``, value references kept), the
    independent ``time`` after them (FMI 3.0 requires one), and the FMI 2.0 ``<ModelStructure>``
    as ``<Output>`` / ``<InitialUnknown>`` by value reference."""
    root = Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": model_name, "instantiationToken": token, "description": description,
        "author": "flexfmu", "generationTool": generation_tool, "variableNamingConvention": "structured"})
    SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true", "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false", "providesPerElementDependencies": "false",
        "canHandleVariableCommunicationStepSize": "true", "maxOutputDerivativeOrder": "0",
        "providesIntermediateUpdate": "false", "mightReturnEarlyFromDoStep": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false", "hasEventMode": "false",
        "providesEvaluateDiscreteStates": "false"})
    _units_xml(root, [v.get("unit") for v in variables] + ["s"])
    lc = SubElement(root, "LogCategories")
    for name, text in FMI3_CATEGORIES:
        SubElement(lc, "Category", name=name, description=text)
    SubElement(root, "DefaultExperiment", {k: _fmt(v) for k, v in default_experiment.items()})
    mv = SubElement(root, "ModelVariables")
    ordered = sorted(variables, key=lambda v: v["valueReference"])
    vr = {v["name"]: v["valueReference"] for v in ordered}
    for v in ordered:
        if v["type"] not in ("Real", "Integer"):
            raise NativeBuildError(f"variable {v['name']!r} ({v['type']}) has no native FMI 3.0 equivalent")
        attrs = {"name": v["name"], "valueReference": str(v["valueReference"]), "description": v["description"],
                 "causality": v["causality"], "variability": v["variability"]}
        if v.get("initial"):
            attrs["initial"] = v["initial"]
        if v.get("start") is not None:
            attrs["start"] = _fmt(int(v["start"]) if v["type"] == "Integer" else float(v["start"]))
        if v["type"] == "Real" and v.get("unit"):
            attrs["unit"] = v["unit"]
            if UNITS[v["unit"]][2] and v["unit"].startswith("rad"):
                attrs["displayUnit"] = UNITS[v["unit"]][2][0][0]
        SubElement(mv, "Float64" if v["type"] == "Real" else "Int32", attrs)
    SubElement(mv, "Float64", {"name": "time", "valueReference": str(len(ordered)), "description": "simulation time",
                               "causality": "independent", "variability": "continuous", "unit": "s"})
    ms = SubElement(root, "ModelStructure")
    outs = [v for v in ordered if v["causality"] == "output"]
    for v in outs:
        deps = sorted(vr[d] for d in (output_deps or {}).get(v["name"], []))
        SubElement(ms, "Output", valueReference=str(v["valueReference"]), dependencies=" ".join(map(str, deps)))
    for v in outs:
        deps = sorted(vr[d] for d in initial_deps.get(v["name"], []))
        SubElement(ms, "InitialUnknown", valueReference=str(v["valueReference"]), dependencies=" ".join(map(str, deps)))
    return parseString(tostring(root, "UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _check_version(fmi_version: int) -> None:
    if fmi_version not in LAYER:
        raise ValueError(f"fmi_version = {fmi_version!r}: the native orbit and controller FMUs are FMI 2.0 or 3.0 "
                         "(2 or 3)")


def build_native_orbit_fmu(out_dir: Union[str, Path] = "fmus/native", fmi_version: int = 2) -> Path:
    """The native Keplerian orbit FMU -> ``out_dir/orbit.fmu`` (FMI 2.0 co-simulation, or FMI 3.0
    with ``fmi_version=3``)."""
    _check_version(fmi_version)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dest = out / "orbit.fmu"
    with _build_lock(out, "orbit"), tempfile.TemporaryDirectory(prefix="flexfmu_native_orbit_") as td:
        work = Path(td)
        slave = _orbit_slave(work)
        ident = "flexfmu_orbit_native" + ("3" if fmi_version == 3 else "")
        return _build("orbit", dest, ident, "flexfmu_orbit", slave, [0], [0.0], "", None, {}, work, fmi_version)


def lqr_tables(slave) -> tuple[list[int], list[float], str]:
    """(idata, data, note) of the controller model (controller_model.c): nx, n, fallback and the
    value references of the state inputs; K (3 x nx), x_op, u_op and the weights; the slave's
    warning when the gain was designed on the rigid libration only."""
    notes: list[str] = []
    log = slave.log
    slave.log = lambda msg, *args, **kwargs: notes.append(str(msg))
    try:
        K, x_op, u_op = slave._lqr()
    finally:
        slave.log = log
    K, x_op, u_op = np.asarray(K, float), np.asarray(x_op, float), np.asarray(u_op, float)
    names = list(slave._xnames)
    nx = len(names)
    if K.shape != (3, nx) or x_op.shape != (nx,) or u_op.shape != (3,):
        raise NativeBuildError(f"LQR tables of shapes {K.shape}, {x_op.shape}, {u_op.shape} for {nx} state inputs")
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(x_op)) and np.all(np.isfinite(u_op))):
        raise NativeBuildError("the LQR gain is not finite: the controller cannot be built")
    vr = {v["name"]: v["valueReference"] for v in slave.variable_table()}
    idata = [nx, int(slave._model.layout.n), int(bool(notes))] + [vr[n] for n in names]
    data = list(K.ravel()) + list(x_op) + list(u_op) + [float(slave._p[w]) for w in WEIGHTS]
    return idata, data, (notes[-1] if notes else "")


def build_native_controller_fmu(out_dir: Union[str, Path] = "fmus/native", spacecraft: Union[str, Path] = "sfu",
                                weights: Optional[Mapping[str, float]] = None, fmi_version: int = 2) -> Path:
    """The native attitude controller FMU of a spacecraft -> ``out_dir/controller.fmu`` (built-in
    ``sfu``) or ``out_dir/<name>_controller.fmu``; ``weights`` (q_angle, q_rate, q_modal,
    q_modal_rate, r_torque) replace the slave's defaults in the LQR design and become the
    parameters' start values; ``fmi_version=3``: FMI 3.0 co-simulation.  ConfigError for an unknown
    spacecraft, NativeBuildError otherwise."""
    _check_version(fmi_version)
    src = str(spacecraft)
    sc = load_spacecraft(src)
    path = builtin_path(src) if src in builtin_names() else Path(src)
    text = Path(path).read_text(encoding="utf-8")
    ident = _ident(sc.name)
    fmu_name = "controller" if src == "sfu" else f"{ident}_controller"
    weights = dict(weights or {})
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dest = out / f"{fmu_name}.fmu"
    with _build_lock(out, fmu_name), tempfile.TemporaryDirectory(prefix="flexfmu_native_ctrl_") as td:
        work = Path(td)
        slave, _ = _controller_slave(work, text, weights)
        idata, data, note = lqr_tables(slave)
        model_identifier = f"flexfmu_{ident}_controller_native" + ("3" if fmi_version == 3 else "")
        return _build("controller", dest, model_identifier, f"flexfmu_{ident}_controller", slave,
                      idata, data, note, text, weights, work, fmi_version)
