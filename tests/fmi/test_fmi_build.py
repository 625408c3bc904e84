"""The built FMUs: fmpy validation, model structure, units, GUID, unique module names, self-containment."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from flexfmu.config import load_spacecraft
from flexfmu.dynamics.outputs import output_specs
from flexfmu.dynamics.structure import build


def test_build_makes_the_three_fmus(fmus):
    assert set(fmus) == {"sfu", "pmc", "orbit", "controller"}


@pytest.mark.parametrize("name", ["sfu", "pmc", "orbit", "controller"])
def test_fmu_passes_fmpy_validation(fmus, name):
    assert validate_fmu(str(fmus[name])) == []


@pytest.mark.parametrize("name", ["sfu", "pmc", "orbit", "controller"])
def test_model_description_is_complete(fmus, name):
    md = read_model_description(str(fmus[name]))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.defaultExperiment is not None and md.defaultExperiment.stepSize is not None
    units = {u.name: u for u in md.unitDefinitions}
    assert [d.name for d in units["rad"].displayUnits] == ["deg"]
    for v in md.modelVariables:
        assert v.description, v.name
        assert v.variability != "continuous" or v.type == "Real"
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert {u.variable.name for u in md.outputs} == {v.name for v in outputs}
    if name == "orbit":
        assert all(u.dependencies == [] for u in md.outputs)      # no direct feed-through
    assert {u.variable.name for u in md.initialUnknowns} == {v.name for v in outputs}


@pytest.mark.parametrize("name", ["sfu", "pmc"])
def test_spacecraft_outputs_are_the_kernel_outputs(fmus, name):
    md = read_model_description(str(fmus[name]))
    model = build(load_spacecraft(name))
    specs = output_specs(model)
    outs = [v for v in md.modelVariables if v.causality == "output"]
    assert [v.name for v in outs] == [s.name for s in specs]
    assert [v.unit for v in outs] == [None if s.unit == "1" else s.unit for s in specs]
    ins = {v.name for v in md.modelVariables if v.causality == "input"}
    assert ins == {"torque_dist_x", "torque_dist_y", "torque_dist_z", "torque_ctrl_x", "torque_ctrl_y",
                   "torque_ctrl_z", "theta_dot", "mu_over_R3"} | {f"{c.name}.Q" for c in model.layout.coordinates}
    pars = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    for p in ("pitch0", "roll0", "yaw0", "pitch_rate0", "stiffening", "rtol", "tumble_limit"):
        assert p in pars
    assert pars["stiffening"].type == "Boolean"


def test_sfu_parameters_and_initial_dependencies(fmus):
    md = read_model_description(str(fmus["sfu"]))
    names = {v.name for v in md.modelVariables}
    for m in ("B1", "B2"):
        assert f"{m}.tip0" in names
        for k in ("start", "duration", "from", "to", "enabled"):
            assert f"{m}.deploy_{k}" in names
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert "pitch0" in deps["pitch"] and "theta_dot" not in deps["pitch"]
    assert {"torque_dist_x", "torque_ctrl_x"} <= deps["alpha_x"]
    assert "theta_dot" in deps["pitch_rate"]


def test_pmc_tip_parameters(fmus):
    md = read_model_description(str(fmus["pmc"]))
    names = {v.name for v in md.modelVariables}
    assert {"Bc.tip_y0", "Bc.tip_z0", "B1.tip_y0", "B1.tip_z0", "B2.tip0"} <= names
    assert not any(".deploy_" in n for n in names)


def test_guid_is_a_content_hash(fmus, tmp_path):
    """Rebuilding the same source gives the same GUID (two builds back to back: other files of the
    package may be edited while the session runs, and the GUID hashes the embedded copy too)."""
    from flexfmu.fmi.build import build_spacecraft_fmu

    g = lambda p: read_model_description(str(p)).guid  # noqa: E731
    a = build_spacecraft_fmu("sfu", tmp_path / "a")
    b = build_spacecraft_fmu("sfu", tmp_path / "b")
    assert g(a) == g(b)
    assert len({g(p) for p in fmus.values()}) == len(fmus)


def test_module_and_class_names_are_unique(fmus):
    seen = set()
    for p in fmus.values():
        with zipfile.ZipFile(p) as z:
            module = z.read("resources/slavemodule.txt").decode().strip()
            script = z.read(f"resources/{module}.py").decode()
        md = read_model_description(str(p))
        assert f"class {md.coSimulation.modelIdentifier}(Fmi2Slave):" in script
        seen.add((module, md.coSimulation.modelIdentifier))
    assert len({m for m, _ in seen}) == len({c for _, c in seen}) == len(fmus)


# preamble of a fresh process: no flexfmu outside an FMU's resources, so an FMU runs on its own copy
HIDE_FLEXFMU = textwrap.dedent("""
    import sys, importlib.abc, os
    class Hide(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name == "flexfmu" and not any("resources" in p and os.path.isfile(os.path.join(p, "flexfmu_manifest.json"))
                                             for p in sys.path if os.path.isdir(p or ".")):
                raise ModuleNotFoundError("hidden")
            return None
    sys.meta_path.insert(0, Hide())
    sys.path[:] = [p for p in sys.path if not p.rstrip("/").endswith("src")]
""")


def test_fmu_carries_flexfmu_and_runs_without_it(fmus, tmp_path):
    """In a fresh process where the installed flexfmu is hidden, the FMU runs on its own copy."""
    with zipfile.ZipFile(fmus["sfu"]) as z:
        names = z.namelist()
        manifest = json.loads(z.read("resources/flexfmu_manifest.json"))
    assert "resources/flexfmu/dynamics/eom.py" in names and "resources/spacecraft.toml" in names
    assert all(f"resources/flexfmu/{k}" in names for k in manifest)
    script = HIDE_FLEXFMU + textwrap.dedent(f"""
        from fmpy import simulate_fmu
        r = simulate_fmu({str(fmus["sfu"])!r}, stop_time=3.0, step_size=1.0, output_interval=1.0,
                         start_values={{"pitch0": 0.01}}, output=["pitch"])
        import flexfmu
        print("FLEXFMU", flexfmu.__file__)
        print("PITCH", r["pitch"][-1])
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    lines = dict(line.split(" ", 1) for line in p.stdout.splitlines() if line.startswith(("FLEXFMU", "PITCH")))
    assert "/resources/flexfmu/" in lines["FLEXFMU"]
    assert abs(float(lines["PITCH"]) - 0.01) < 1e-4


def test_controller_and_orbit_fmus_run_on_their_own_copy(fmus, tmp_path):
    """The embedded set (flexfmu.fmi.build.EMBEDDED) holds what the controller slave imports
    (flexfmu.fmi.controller_law, flexfmu.control) and the orbit slave: both run with flexfmu hidden."""
    script = HIDE_FLEXFMU + textwrap.dedent(f"""
        from fmpy import simulate_fmu
        ctl = simulate_fmu({str(fmus["controller"])!r}, stop_time=2.0, step_size=1.0, output_interval=1.0,
                           start_values={{"law": 1, "kp_x": 3.0, "pitch": 0.01}}, output=["torque_x"])
        orb = simulate_fmu({str(fmus["orbit"])!r}, stop_time=2.0, step_size=1.0, output_interval=1.0,
                           output=["theta"])
        import json, sys
        print("FLEXFMU", json.dumps(sorted({{m.__file__.split("/flexfmu/")[0] for n, m in sys.modules.items()
                                             if n.startswith("flexfmu.") and getattr(m, "__file__", None)}})))
        print("TORQUE", repr(float(ctl["torque_x"][-1])))
        print("THETA", repr(float(orb["theta"][-1])))
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    lines = dict(line.split(" ", 1) for line in p.stdout.splitlines()
                 if line.startswith(("FLEXFMU", "TORQUE", "THETA")))
    roots = json.loads(lines["FLEXFMU"])                # the folders the flexfmu modules came from
    assert roots and all(r.endswith("/resources") for r in roots), roots
    assert float(lines["TORQUE"]) == pytest.approx(-3.0 * 0.01, rel=1e-12)     # PD: -kp_x pitch (rates 0)
    assert float(lines["THETA"]) == pytest.approx(2.0 * 2 * math.pi / 5400.0, rel=1e-12)


def test_fmu_carries_the_compiled_core(fmus, tmp_path):
    """The embedded copy has the C sources, the binding and the library built from exactly those
    sources (its recorded hash is the sources' hash), listed in the manifest."""
    import ctypes

    from flexfmu.native import build as native_build

    lib = f"native/_lib/{native_build.library_filename()}"          # manifest keys: relative to flexfmu/
    with zipfile.ZipFile(fmus["sfu"]) as z:
        manifest = json.loads(z.read("resources/flexfmu_manifest.json"))
        data = z.read(f"resources/flexfmu/{lib}")
    assert lib in manifest and "propagate.py" in manifest and "native/block.py" in manifest
    assert {f"native/c/{f}" for f in native_build.SOURCES + native_build.HEADERS} <= set(manifest)
    assert not any(k.startswith("native/c/fmi2/") for k in manifest)     # the native FMU's wrapper
    path = tmp_path / "fmu-lib.so"
    path.write_bytes(data)
    handle = ctypes.CDLL(str(path))
    handle.fc_source_hash.restype = ctypes.c_char_p
    assert handle.fc_source_hash().decode() == native_build.source_hash()


# a fresh process running the SFU FMU from its own copy: the slave's log and a few outputs
ENGINE_SCRIPT = HIDE_FLEXFMU + textwrap.dedent("""
    import json
    from fmpy import simulate_fmu
    log = []
    r = simulate_fmu(FMU, stop_time=30.0, step_size=1.0, output_interval=1.0,
                     start_values={"pitch0": 0.01, "B1.tip0": 0.01}, output=["pitch", "B1.tip", "alpha_x"],
                     debug_logging=True, logger=lambda env, inst, status, cat, msg: log.append([status, msg.decode()]))
    import flexfmu
    print("RESULT", json.dumps({"flexfmu": flexfmu.__file__, "log": log,
                                "y": {k: r[k].tolist() for k in ("pitch", "B1.tip", "alpha_x")}}))
""")


def _run_engine(fmu, tmp_path, **env):
    e = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"), CC="/nonexistent/cc")
    e.pop("FLEXFMU_NATIVE", None)
    e.update(env)
    p = subprocess.run([sys.executable, "-c", f"FMU = {str(fmu)!r}\n" + ENGINE_SCRIPT], capture_output=True,
                       text=True, timeout=300, env=e, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    line = [x for x in p.stdout.splitlines() if x.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT "):])


def test_embedded_copy_runs_on_its_library_and_falls_back_to_python(fmus, tmp_path):
    """From its own copy, with no compiler (CC points nowhere) and an empty user cache, the
    slave logs that it runs on the compiled core loaded from the FMU's extraction directory and
    compiles nothing; with FLEXFMU_NATIVE=0 it logs a warning, runs the Python equations and
    gives the same outputs to the tolerance of the comparison against flexfmu simulate."""
    c = _run_engine(fmus["sfu"], tmp_path)
    pkg = os.path.dirname(c["flexfmu"])
    assert "/resources/flexfmu" in pkg
    on_core = [m for s, m in c["log"] if "dynamics on the compiled core" in m]
    assert len(on_core) == 1 and os.path.join(pkg, "native", "_lib") in on_core[0], c["log"]
    assert not any(s >= 1 for s, _ in c["log"]), c["log"]           # no warning or worse
    assert not (tmp_path / "cache").exists()                            # nothing compiled into the cache

    py = _run_engine(fmus["sfu"], tmp_path, FLEXFMU_NATIVE="0")
    warned = [m for s, m in py["log"] if s == 1 and "Python equations" in m]
    assert len(warned) == 1 and "FLEXFMU_NATIVE=0" in warned[0], py["log"]
    assert not any("compiled core (flexfmu.native" in m for _, m in py["log"])
    for name in ("pitch", "B1.tip", "alpha_x"):
        a, b = np.array(c["y"][name]), np.array(py["y"][name])
        assert a.shape == b.shape == (31,)
        assert np.max(np.abs(a - b)) <= 1e-6 * np.max(np.abs(b)), name       # REL of test_fmi_spacecraft
