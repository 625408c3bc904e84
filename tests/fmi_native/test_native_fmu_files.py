"""The native FMU files: fmpy's validation, the binary's dependencies and exports, the
interface (the pythonfmu spacecraft FMU's variables and ModelStructure, plus the states of model
exchange), the GUID hashed from the content, and a rebuild of the binary from sources/."""
from __future__ import annotations

import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.validation import validate_fmu

from flexfmu.config import ConfigError

WRAPPER = Path(__file__).resolve().parents[2] / "src" / "flexfmu" / "native" / "c" / "fmi2"
ALLOWED_NEEDED = {"libc.so.6", "libm.so.6", "ld-linux-x86-64.so.2"}


def _so(path) -> tuple[bytes, str]:
    with zipfile.ZipFile(path) as z:
        name = next(n for n in z.namelist() if n.startswith("binaries/linux64/") and n.endswith(".so"))
        return z.read(name), name


@pytest.mark.parametrize("fmu", ["sfu", "pmc"])
def test_fmpy_validation_finds_no_problem(native_fmus, fmu):
    assert validate_fmu(str(native_fmus[fmu])) == []


@pytest.mark.skipif(shutil.which("readelf") is None, reason="readelf (binutils) is not installed")
def test_the_binary_needs_only_libc_and_libm_and_exports_only_fmi2(native_fmus, tmp_path):
    data, _ = _so(native_fmus["sfu"])
    so = tmp_path / "fmu.so"
    so.write_bytes(data)
    dyn = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dyn))
    assert "libc.so.6" in needed and needed <= ALLOWED_NEEDED, needed
    syms = subprocess.run(["readelf", "--dyn-syms", "-W", str(so)], capture_output=True, text=True, check=True).stdout
    exported = {f[7] for f in (line.split() for line in syms.splitlines())
                if len(f) >= 8 and f[3] in ("FUNC", "OBJECT") and f[4] == "GLOBAL" and f[6] != "UND"}
    header = (WRAPPER / "fmi2Functions.h").read_text()
    declared = set(re.findall(r"FMI2_Export\s+\w+TYPE\s+(fmi2\w+);", header))
    assert len(declared) == 44
    assert exported == declared


def _by_name(root):
    return {sv.get("name"): sv for sv in root.iter("ScalarVariable")}


def _unknowns(root, section, names=None):
    svs = list(root.iter("ScalarVariable"))
    out = {}
    for u in root.find("ModelStructure").find(section):
        name = svs[int(u.get("index")) - 1].get("name")
        deps = u.get("dependencies")
        out[name] = None if deps is None else sorted(svs[int(d) - 1].get("name") for d in deps.split())
    return out if names is None else {n: out[n] for n in names}


def test_the_interface_is_the_pythonfmu_fmus(native_fmus, tmp_path):
    """Every variable of the pythonfmu spacecraft FMU (the modelDescription the pythonfmu
    builder writes from the same slave) with the same value reference, causality,
    variability, initial, start, unit and description; the same Outputs (inputs) and
    InitialUnknowns."""
    from flexfmu.fmi.build import model_description_xml
    from flexfmu.fmi.native_build import _slave, _source_text

    text, _, _ = _source_text("sfu", None, None)
    slave = _slave(text, tmp_path)
    ref = ET.fromstring(model_description_xml(
        model_name="x", model_identifier="x", guid="{0}", description="x", variables=slave.variable_table(),
        initial_deps=slave.initial_dependencies(), output_deps=slave.output_dependencies(), log_categories=[],
        default_experiment={"startTime": 0.0},
        generation_tool="x"))
    with zipfile.ZipFile(native_fmus["sfu"]) as z:
        nat = ET.fromstring(z.read("modelDescription.xml"))
    a, b = _by_name(ref), _by_name(nat)
    assert len(a) > 60 and set(a) <= set(b)
    for name, sv in a.items():
        assert sv.attrib == b[name].attrib, name
        ta, tb = sv[0], b[name][0]
        assert ta.tag == tb.tag and ta.attrib == tb.attrib, name
    outputs = [n for n, sv in a.items() if sv.get("causality") == "output"]
    # the same inputs per output; the native FMU lists the model-exchange states as well
    nat_inputs = {n: [d for d in deps if not d.startswith("state.")] for n, deps in _unknowns(nat, "Outputs").items()}
    assert nat_inputs == _unknowns(ref, "Outputs") and "torque_ctrl_y" in nat_inputs["alpha_y"]
    assert _unknowns(nat, "InitialUnknowns", outputs) == _unknowns(ref, "InitialUnknowns", outputs)


def test_model_exchange_states_derivatives_and_capabilities(native_fmus):
    md = read_model_description(str(native_fmus["sfu"]))
    assert md.numberOfContinuousStates == 11 and md.numberOfEventIndicators == 1      # 7 + 2 n, n = 2
    states = [v for v in md.modelVariables if v.name.startswith("state.")]
    assert [d.variable.name for d in md.derivatives] == [f"der({s.name})" for s in states]
    assert [d.variable.derivative.name for d in md.derivatives] == [s.name for s in states]
    assert [s.name for s in states][:7] == ["state.q0", "state.q1", "state.q2", "state.q3", "state.omega_x",
                                            "state.omega_y", "state.omega_z"]
    der_p = next(d for d in md.derivatives if d.variable.name == "der(state.B1.z1)")
    assert [v.name for v in der_p.dependencies] == ["state.B1.z1_rate"]        # p' = p_dot, nothing else
    der_w = next(d for d in md.derivatives if d.variable.name == "der(state.omega_x)")
    assert {"torque_dist_x", "torque_ctrl_x", "state.q0"} <= {v.name for v in der_w.dependencies}
    for iface in (md.modelExchange, md.coSimulation):
        assert iface.canGetAndSetFMUstate and iface.canSerializeFMUstate and iface.providesDirectionalDerivative
        assert not iface.needsExecutionTool
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "flexfmu_sfu_native"


def test_the_guid_is_hashed_from_the_content(native_fmus, tmp_path):
    from flexfmu.fmi.native_build import build_native_fmu

    again = build_native_fmu("sfu", tmp_path / "again")
    variant = build_native_fmu("sfu", tmp_path / "variant", overrides={"B1.deploy.to": 5.0}, name="sfu_b1_5m")
    guid = read_model_description(str(native_fmus["sfu"])).guid
    assert read_model_description(str(again)).guid == guid          # a rebuild: the same GUID
    md = read_model_description(str(variant))
    assert md.guid != guid and variant.name == "sfu_b1_5m.fmu"
    assert next(v for v in md.modelVariables if v.name == "B1.deploy_to").start == "5.0"
    with zipfile.ZipFile(variant) as z:
        assert md.guid in z.read("sources/ffm_data.c").decode()     # the binary checks the host's GUID against it


def test_bad_requests_are_refused_with_the_reason(tmp_path):
    from flexfmu.fmi.native_build import build_native_fmu

    with pytest.raises(ValueError, match=r"fmi_version = 4: native FMUs are FMI 2.0 or 3.0 \(2 or 3\)"):
        build_native_fmu("sfu", tmp_path, fmi_version=4)
    with pytest.raises(ConfigError, match="unknown built-in spacecraft 'nosuch'"):
        build_native_fmu("nosuch", tmp_path)
    with pytest.raises(ConfigError, match="B1.deploy.to"):
        build_native_fmu("sfu", tmp_path, overrides={"B1.deploy.to": 20.0})
    assert not list(tmp_path.glob("*.fmu"))


def _run_cs(unzipdir, md, steps=30):
    from fmpy.fmi2 import FMU2Slave

    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    f = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier)
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.setReal([vr["pitch0"], vr["B1.tip0"], vr["B1.deploy_start"]], [0.01, 0.01, 2.0])
    f.exitInitializationMode()
    ys = []
    for k in range(steps):
        f.doStep(0.5 * k, 0.5)
        ys.append(f.getReal(outs))
    f.terminate()
    f.fmi2FreeInstance(f.component)
    return np.array(ys)


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed (fmpy builds sources/ with it)")
def test_sources_rebuild_the_binary_with_bitwise_the_same_results(native_fmus, tmp_path):
    """fmpy.build.build_platform_binary (fmpy's successor of compile_platform_binary) compiles
    sources/ alone (the modelDescription's SourceFiles) into a working binary."""
    from fmpy.build import build_platform_binary

    md = read_model_description(str(native_fmus["sfu"]))
    shipped = extract(str(native_fmus["sfu"]), unzipdir=str(tmp_path / "shipped"))
    rebuilt = extract(str(native_fmus["sfu"]), unzipdir=str(tmp_path / "rebuilt"))
    shutil.rmtree(Path(rebuilt) / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(rebuilt, build_dir=tmp_path / "build")
    assert (Path(rebuilt) / "binaries" / "linux64" / "flexfmu_sfu_native.so").is_file()
    a, b = _run_cs(shipped, md), _run_cs(rebuilt, md)
    assert np.all(np.isfinite(a[:, :6])) and np.array_equal(a, b, equal_nan=True)
