"""FMI statuses of the FMUs through the status shim (src/flexfmu/fmi/status_shim.c): a logged
error is fmi2Error, a logged discard fmi2Discard, the messages reach the host even with debug
logging off, the host process survives, the numbers and the GUID do not change."""
from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmi_helpers import Runner, make_callbacks
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

import pythonfmu
from flexfmu.fmi import shim

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
PYTHONFMU_BIN = Path(pythonfmu.__file__).parent / "resources" / "binaries"

pytestmark = pytest.mark.skipif(shim.compiled_shim()[0] is None, reason="no status shim here: " + shim.compiled_shim()[1])


def status_of(fn, *args):
    """The fmi2Status of an fmpy call (0 when it returns normally)."""
    try:
        fn(*args)
    except FMICallException as e:
        return e.status
    return OK


class Quiet(Runner):
    """A Runner instantiated with loggingOn = false (default); ``calls``: fmpy's FMI call log."""

    def __init__(self, path, instance_name="quiet", logging_on=False, unzipdir=None):
        self.md = read_model_description(str(path))
        self.unzipdir = unzipdir or extract(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages = []
        self.calls = []
        self._cb = make_callbacks(self.messages)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name,
                             fmiCallLogger=self.calls.append)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=logging_on)
        self.t = 0.0
        self.closed = False
        self.initialized = False


def init_status(r, **values):
    r.fmu.setupExperiment(startTime=0.0)
    r.fmu.enterInitializationMode()
    r.set(**values)
    return status_of(r.fmu.exitInitializationMode)


def alive(fmus):
    """Another FMU still runs in this process."""
    r = Runner(fmus["orbit"], "after")
    try:
        r.init()
        r.step(10.0)
        return r.get("theta")[0] > 0.0
    finally:
        r.close()


@pytest.fixture(scope="module")
def stock_fmus(tmp_path_factory):
    """sfu and orbit built without the shim (as without a C compiler)."""
    from flexfmu.fmi.build import build_orbit_fmu, build_spacecraft_fmu

    out = tmp_path_factory.mktemp("stock")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(shim, "_CACHE", {})
        mp.setattr(shim, "compiler", lambda: None)
        with pytest.warns(shim.ShimWarning, match="without the FMI status shim.*no C compiler"):
            paths = [build_spacecraft_fmu("sfu", out), build_orbit_fmu(out)]
    return {p.stem: p for p in paths}


# ------------------------------------------------------------------------------- the FMU files
@pytest.mark.parametrize("name", ["sfu", "pmc", "orbit", "controller"])
def test_linux_library_is_the_shim_and_pythonfmu_is_kept_beside_it(fmus, name):
    mi = read_model_description(str(fmus[name])).coSimulation.modelIdentifier
    with zipfile.ZipFile(fmus[name]) as z:
        binaries = sorted(n for n in z.namelist() if n.startswith("binaries/"))
        assert binaries == [f"binaries/linux64/{mi}.so", f"binaries/linux64/{mi}_pythonfmu.so",
                            f"binaries/win64/{mi}.dll"]
        assert z.read(f"binaries/linux64/{mi}.so") == shim.compiled_shim()[0]
        assert z.read(f"binaries/linux64/{mi}_pythonfmu.so") == \
            (PYTHONFMU_BIN / "linux64" / "libpythonfmu-export.so").read_bytes()
        assert z.read(f"binaries/win64/{mi}.dll") == (PYTHONFMU_BIN / "win64" / "pythonfmu-export.dll").read_bytes()


def test_shim_exports_the_fmi2_functions_and_reports_a_missing_inner_library(fmus):
    md = read_model_description(str(fmus["orbit"]))
    mi = md.coSimulation.modelIdentifier
    d = Path(extract(str(fmus["orbit"])))
    lib = ctypes.CDLL(str(d / "binaries" / "linux64" / f"{mi}.so"))
    for f in ("fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
              "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
              "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
              "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
              "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
              "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
              "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
              "fmi2GetBooleanStatus", "fmi2GetStringStatus"):
        assert hasattr(lib, f), f
    lib.fmi2GetVersion.restype = lib.fmi2GetTypesPlatform.restype = ctypes.c_char_p
    assert (lib.fmi2GetVersion(), lib.fmi2GetTypesPlatform()) == (b"2.0", b"default")

    d2 = Path(extract(str(fmus["orbit"])))                     # a copy without the pythonfmu library
    (d2 / "binaries" / "linux64" / f"{mi}_pythonfmu.so").unlink()
    messages = []
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(d2), modelIdentifier=mi, instanceName="lonely")
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=make_callbacks(messages), loggingOn=False)
    assert [(s, m) for s, _, m in messages if "cannot load the pythonfmu library" in m and f"{mi}_pythonfmu.so" in m]
    assert messages[0][0] == FATAL


def test_guid_is_stable_across_builds_and_processes(fmus, tmp_path):
    """Two builds in fresh processes (each compiles the shim) give byte-identical FMUs, and the
    shim is the one of this process; fmpy still validates them."""
    script = textwrap.dedent("""
        import sys
        from flexfmu.fmi.build import build_orbit_fmu
        print(build_orbit_fmu(sys.argv[1]))
    """)
    paths = []
    for k in ("a", "b"):
        p = subprocess.run([sys.executable, "-c", script, str(tmp_path / k)], capture_output=True, text=True,
                           timeout=300)
        assert p.returncode == 0, p.stderr[-2000:]
        paths.append(Path(p.stdout.strip().splitlines()[-1]))
    guids = [read_model_description(str(p)).guid for p in paths]
    assert guids[0] == guids[1]
    assert paths[0].read_bytes() == paths[1].read_bytes()
    with zipfile.ZipFile(paths[0]) as z:
        assert z.read("binaries/linux64/FlexfmuOrbit.so") == shim.compiled_shim()[0]
        assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in z.infolist())
    assert validate_fmu(str(paths[0])) == []


# ------------------------------------------------------------------------------- bad parameters
@pytest.mark.parametrize("param, value, words", [
    ("B1.deploy_duration", -5.0, ["duration", "B1.deploy_duration"]),
    ("rtol", -1.0, ["rtol"]),
    ("pitch0", math.inf, ["pitch0"]),
])
def test_bad_spacecraft_parameter_is_fmi2error_at_exit_initialization(fmus, param, value, words):
    r = Runner(fmus["sfu"])
    try:
        assert init_status(r, **{param: value}) == ERROR
        errors = [m for s, _, m in r.messages if s == ERROR]
        assert len(errors) == 1 and "initialization failed" in errors[0] and all(w in errors[0] for w in words)
        assert status_of(r.fmu.doStep, 0.0, 1.0) == ERROR
        assert "refused" in r.messages[-1][2] and r.messages[-1][0] == ERROR
    finally:
        r.close(terminate=False)                 # fmi2FreeInstance after fmi2Error
    assert alive(fmus)


@pytest.mark.parametrize("name, param, value, word", [
    ("orbit", "eccentricity", 2.0, "eccentricity"),
    ("orbit", "period", -1.0, "period"),
    ("controller", "law", 7, "law"),
    ("controller", "r_torque", -1.0, "r_torque"),
])
def test_bad_orbit_and_controller_parameter_is_fmi2error(fmus, name, param, value, word):
    r = Runner(fmus[name])
    try:
        assert init_status(r, **{param: value}) == ERROR
        assert any(s == ERROR and "initialization failed" in m and word in m for s, _, m in r.messages), r.messages
        assert status_of(r.fmu.doStep, 0.0, 1.0) == ERROR
    finally:
        r.close(terminate=False)
    assert alive(fmus)


def test_errors_reach_the_host_with_debug_logging_off_or_filtered(fmus):
    """cppfmu drops every message when loggingOn is false (or its category is not enabled); the
    shim still sees the errors and forwards them (until fmi2SetDebugLogging(false)), and applies
    the host's settings to the other messages (here the warning that a tolerance given to
    fmi2SetupExperiment is not the parameter rtol, which sets the integration tolerance)."""
    r = Quiet(fmus["sfu"])
    try:
        assert init_status(r, rtol=-1.0) == ERROR
        assert [s for s, _, m in r.messages if "rtol" in m] == [ERROR]
    finally:
        r.close(terminate=False)

    def warned(categories):
        q = Quiet(fmus["sfu"], unzipdir=r.unzipdir)
        try:
            if categories is not None:
                q.fmu.setDebugLogging(True, categories)
            q.fmu.setupExperiment(tolerance=1e-6, startTime=0.0)
            q.fmu.enterInitializationMode()
            assert status_of(q.fmu.exitInitializationMode) == OK          # a warning keeps fmi2OK
            return [(s, c) for s, c, m in q.messages if "tolerance 1e-06" in m and "rtol = 1e-09" in m]
        finally:
            q.close()

    assert warned(None) == []                                   # not forwarded with logging off
    assert warned(["logStatusError"]) == []                     # a category the host did not ask for
    assert warned(["logStatusWarning"]) == [(WARNING, "logStatusWarning")]
    r = Quiet(fmus["sfu"], unzipdir=r.unzipdir)
    try:
        assert init_status(r) == OK and r.messages == []
        r.set(torque_dist_x=math.nan)
        assert status_of(r.fmu.doStep, 0.0, 1.0) == ERROR
        assert r.messages[-1][0] == ERROR and "non-finite input torque_dist_x" in r.messages[-1][2]
        n = len(r.messages)
        r.fmu.setDebugLogging(False, [])         # switched off explicitly: the status only
        assert status_of(r.fmu.doStep, 0.0, 1.0) == ERROR
        assert len(r.messages) == n
    finally:
        r.close()


# ------------------------------------------------------------------------------- doStep
def test_nan_input_is_fmi2error_and_the_fmu_steps_again(fmus):
    names = ["pitch", "B1.tip", "B1.length"]
    ref = Runner(fmus["sfu"], "ref")
    try:
        ref.init(pitch0=0.01)
        for _ in range(3):
            ref.step(1.0)
        expected = ref.get(*names)
    finally:
        ref.close()
    r = Runner(fmus["sfu"])
    try:
        r.init(pitch0=0.01)
        r.step(1.0)
        saved = r.fmu.getFMUstate()
        r.set(torque_dist_y=math.nan)
        assert status_of(r.fmu.doStep, 1.0, 1.0) == ERROR
        assert r.messages[-1][0] == ERROR and "non-finite input torque_dist_y" in r.messages[-1][2]
        r.set(torque_dist_y=0.0)                 # a valid input: the FMU steps again from t = 1
        assert status_of(r.fmu.doStep, 1.0, 1.0) == OK
        r.t = 2.0
        r.step(1.0)
        assert r.get(*names) == expected
        r.set(torque_dist_y=math.nan)            # again, then back to the saved state (it holds the inputs)
        assert status_of(r.fmu.doStep, 3.0, 1.0) == ERROR
        r.fmu.setFMUstate(saved)
        r.fmu.freeFMUstate(saved)
        r.t = 1.0
        r.step(1.0)
        r.step(1.0)
        assert r.get(*names) == expected
    finally:
        r.close()


def test_a_good_run_is_ok_and_the_numbers_are_those_of_the_stock_fmu(fmus, stock_fmus):
    def run(path):
        r = Quiet(path, logging_on=True)
        try:
            r.init(pitch0=0.01, **{"B1.tip0": 0.005})
            outs = [v.valueReference for v in r.md.modelVariables if v.causality == "output"]
            ys = [r.fmu.getReal(outs)]
            for dt in (0.5, 1.0, 2.5, 1.0):
                r.step(dt)
                ys.append(r.fmu.getReal(outs))
            state = r.fmu.getFMUstate()
            blob = r.fmu.serializeFMUstate(state)
            r.fmu.freeFMUstate(state)
            assert not [m for m in r.messages if m[0] >= DISCARD], r.messages
            statuses = [c.rsplit(" -> ", 1)[1] for c in r.calls if " -> " in c and not c.startswith("fmi2Instantiate")]
            assert len(statuses) > 10 and set(statuses) == {"OK"}, statuses
            return ys, blob
        finally:
            r.close()

    ys, blob = run(fmus["sfu"])
    ys0, blob0 = run(stock_fmus["sfu"])
    assert ys == ys0 and np.all(np.isfinite(ys))
    # the serialized states: the same payload; the headers name each FMU's GUID (flexfmu/fmi/slavebase.py)
    (head, payload), (head0, payload0) = (b.split(b"\n", 1) for b in (blob, blob0))
    guid, guid0 = (read_model_description(str(p)).guid for p in (fmus["sfu"], stock_fmus["sfu"]))
    assert guid != guid0
    assert head.decode().split(" ")[:4] == ["FLEXFMU-STATE", "1", guid, "initialized"]
    assert head0.decode().split(" ")[:4] == ["FLEXFMU-STATE", "1", guid0, "initialized"]
    assert payload.replace(guid.encode(), b"G") == payload0.replace(guid0.encode(), b"G")


def test_without_the_shim_errors_are_only_logged(stock_fmus):
    """The fallback (no C compiler): the stock pythonfmu statuses."""
    with zipfile.ZipFile(stock_fmus["orbit"]) as z:
        assert not [n for n in z.namelist() if "_pythonfmu" in n]
        assert z.read("binaries/linux64/FlexfmuOrbit.so") == \
            (PYTHONFMU_BIN / "linux64" / "libpythonfmu-export.so").read_bytes()
    r = Runner(stock_fmus["orbit"])
    try:
        assert init_status(r, eccentricity=2.0) == OK
        assert any(s == ERROR and "eccentricity" in m for s, _, m in r.messages)
        assert status_of(r.fmu.doStep, 0.0, 1.0) == DISCARD
    finally:
        r.close()


# ------------------------------------------------------------------------------- hosts
def test_simulate_fmu_raises_on_a_bad_start_value_with_the_message(fmus, tmp_path):
    """fmpy.simulate_fmu (debug_logging off) raises FMICallException(fmi2Error); the message
    reaches its logger.  An explicit logger here: fmpy's default callbacks go through its
    process-global logger proxy, which the Runners of the other tests have re-pointed (to
    loggers freed since); a fresh process with the default logger below."""
    messages = []

    def logger(component, instance, status, category, message):
        messages.append((int(status), message.decode()))

    with pytest.raises(FMICallException) as e:
        simulate_fmu(str(fmus["sfu"]), stop_time=2.0, step_size=1.0, start_values={"B1.deploy_duration": -5.0},
                     output=["pitch"], logger=logger)
    assert e.value.status == ERROR and "fmi2ExitInitializationMode" in str(e.value)
    assert [s for s, m in messages if "initialization failed" in m and "B1.deploy_duration" in m] == [ERROR]
    res = simulate_fmu(str(fmus["sfu"]), stop_time=2.0, step_size=1.0, output=["pitch"], logger=logger)
    assert res["time"][-1] == 2.0

    script = textwrap.dedent(f"""
        from fmpy import simulate_fmu
        try:
            simulate_fmu({str(fmus["sfu"])!r}, stop_time=2.0, step_size=1.0, start_values={{"rtol": -1.0}})
        except Exception as e:
            print("RAISED", type(e).__name__, e.status)
        print("TIME", simulate_fmu({str(fmus["sfu"])!r}, stop_time=2.0, step_size=1.0)["time"][-1])
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "RAISED FMICallException 3" in p.stdout and "TIME 2.0" in p.stdout
    assert "initialization failed" in p.stdout and "rtol = -1.0" in p.stdout    # fmpy's default logger prints


def test_a_fatal_python_exception_does_not_crash_the_host(fmus):
    """pythonfmu 0.7 turns a Python exception into fmi2Fatal and has then already released the
    instance's Python objects; the shim refuses every later call and does not free the instance
    a second time.  The slaves raise nothing (a wrong type or an unknown value reference is
    fmi2Error, the instance lives on), so the exception is planted here: the host and the FMU
    share one interpreter, and the controller's exit_initialization_mode is replaced by one that
    raises.  Run in a subprocess: without the shim the process crashes.

    The process also loads eight FMU libraries and must exit with 0: pythonfmu's library
    corrupts the heap at exit without the shim's exit handler (see status_shim.c; it made this
    test fail in about 1 run of 10, and test_pythonfmu_exit_use_after_free_is_defused shows it)."""
    script = textwrap.dedent(f"""
        import sys
        from pathlib import Path
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from fmi_helpers import Runner
        from fmpy.fmi1 import FMICallException

        def status(fn, *a):
            try:
                fn(*a)
            except FMICallException as e:
                return e.status
            return 0

        c = Runner({str(fmus["controller"])!r})
        c.fmu.setupExperiment(startTime=0.0)
        c.fmu.enterInitializationMode()
        law = c.vars["law"].valueReference
        print("SET", status(c.fmu.setReal, [law], [1.0]))
        module = (Path(c.unzipdir) / "resources" / "slavemodule.txt").read_text().strip()
        cls = getattr(sys.modules[module], c.md.coSimulation.modelIdentifier)

        def boom(self):
            raise ZeroDivisionError("planted")

        original = cls.__dict__.get("exit_initialization_mode")     # None: inherited
        cls.exit_initialization_mode = boom
        print("EXIT", status(c.fmu.exitInitializationMode))
        if original is None:
            del cls.exit_initialization_mode
        else:
            cls.exit_initialization_mode = original                  # the later instances initialize
        print("STEP", status(c.fmu.doStep, 0.0, 1.0), status(c.fmu.getReal, [law]))
        c.fmu.freeInstance()
        u = Runner({str(fmus["orbit"])!r}, "unknown")
        u.fmu.setupExperiment(startTime=0.0)
        u.fmu.enterInitializationMode()
        print("UNKNOWN", status(u.fmu.setReal, [99999], [1.0]), status(u.fmu.exitInitializationMode))
        u.fmu.freeInstance()
        for k in range(3):                       # other instances run on
            r = Runner({str(fmus["controller"])!r}, f"c{{k}}")
            r.init(law=1)
            r.step(1.0)
            r.close()
            o = Runner({str(fmus["orbit"])!r}, f"o{{k}}")
            o.init()
            o.step(10.0)
            o.close()
        print("MESSAGES", [m for _, _, m in c.messages + u.messages])
        print("ALIVE")
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, (p.returncode, p.stdout[-2000:], p.stderr[-2000:])
    lines = dict(line.split(" ", 1) for line in p.stdout.splitlines() if " " in line)
    assert (lines["SET"], lines["EXIT"], lines["STEP"], lines["UNKNOWN"]) == ("3", "4", "4 4", "3 0")
    assert "law (value reference" in lines["MESSAGES"] and "is an Integer variable, not Real" in lines["MESSAGES"]
    assert "ZeroDivisionError('planted')" in lines["MESSAGES"] and "fmi2DoStep refused" in lines["MESSAGES"]
    assert "no variable has value reference 99999" in lines["MESSAGES"]
    assert "ALIVE" in p.stdout


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
def test_pythonfmu_exit_use_after_free_is_defused(tmp_path):
    """The cause of the flaky crash at exit: pythonfmu's library destroys its static
    std::shared_ptr<PyState> (an exit handler) and later, in its ELF destructor, assigns
    nullptr to it, decrementing (and possibly deleting) the freed control block.  valgrind sees
    that read of freed memory deterministically.  One process loads a minimal pythonfmu FMU
    twice, once stock (the probe finds the bug) and once behind the shim (whose exit handler
    empties the pointer first: no invalid access)."""
    host = textwrap.dedent(f"""
        import ctypes, shutil, sys
        from pathlib import Path
        root = Path(sys.argv[1])
        LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                                  ctypes.c_char_p)
        class CB(ctypes.Structure):
            _fields_ = [("logger", LOGGER), ("alloc", ctypes.c_void_p), ("free", ctypes.c_void_p),
                        ("step", ctypes.c_void_p), ("env", ctypes.c_void_p)]
        messages = []
        cb = CB(LOGGER(lambda e, i, s, c, m: messages.append(m)), None, None, None, None)
        for kind in ("stock", "shim"):
            d = root / kind
            lib = ctypes.CDLL(str(d / "binaries" / "linux64" / "Tiny.so"))
            lib.fmi2Instantiate.restype = ctypes.c_void_p
            lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                            ctypes.POINTER(CB), ctypes.c_int, ctypes.c_int]
            lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
            c = lib.fmi2Instantiate(b"tiny", 1, b"{{tiny}}", (d / "resources").as_uri().encode(), ctypes.byref(cb), 0, 0)
            assert c, messages
            lib.fmi2FreeInstance(c)
        print("LOADED")
    """)
    pfmu = PYTHONFMU_BIN / "linux64" / "libpythonfmu-export.so"
    for kind in ("stock", "shim"):
        d = tmp_path / kind
        (d / "binaries" / "linux64").mkdir(parents=True)
        (d / "resources").mkdir()
        (d / "modelDescription.xml").write_text('<fmiModelDescription fmiVersion="2.0" modelName="Tiny" '
                                                'guid="{tiny}"/>\n')
        (d / "resources" / "slavemodule.txt").write_text("tinyslave")
        (d / "resources" / "tinyslave.py").write_text("from pythonfmu import Fmi2Slave\n\n\nclass Tiny(Fmi2Slave):\n"
                                                      "    def do_step(self, t, dt):\n        return True\n")
        lib = d / "binaries" / "linux64" / "Tiny.so"
        if kind == "shim":
            lib.write_bytes(shim.compiled_shim()[0])
            shutil.copy(pfmu, d / "binaries" / "linux64" / "Tiny_pythonfmu.so")
        else:
            shutil.copy(pfmu, lib)
    env = dict(os.environ, PYTHONMALLOC="malloc")
    p = subprocess.run(["valgrind", "--error-exitcode=0", sys.executable, "-c", host, str(tmp_path)],
                       capture_output=True, text=True, timeout=600, env=env)
    assert p.returncode == 0 and "LOADED" in p.stdout, (p.returncode, p.stdout[-1000:], p.stderr[-3000:])
    libs = re.findall(r"Invalid (?:read|write) of size \d+\n==\d+==\s+at 0x[0-9A-Fa-f]+: finalizePythonInterpreter "
                      r"\(in ([^)]+)\)", p.stderr)
    assert [lib for lib in libs if "/stock/binaries/" in lib], p.stderr[-3000:]    # the probe sees pythonfmu's bug
    assert [lib for lib in libs if "/shim/binaries/" in lib] == [], p.stderr[-3000:]


def test_a_failing_compiler_gives_the_stock_fmu_with_a_warning(tmp_path, monkeypatch):
    from flexfmu.fmi.build import build_orbit_fmu

    monkeypatch.setattr(shim, "_CACHE", {})
    monkeypatch.setattr(shim, "compiler", lambda: shutil.which("false"))
    with pytest.warns(shim.ShimWarning, match="failed"):
        path = build_orbit_fmu(tmp_path)
    with zipfile.ZipFile(path) as z:
        assert z.read("binaries/linux64/FlexfmuOrbit.so") == \
            (PYTHONFMU_BIN / "linux64" / "libpythonfmu-export.so").read_bytes()


def test_status_mapping_can_be_switched_off_at_run_time(fmus, monkeypatch):
    """FLEXFMU_STATUS_SHIM=off: pythonfmu's statuses (exitInitialization fmi2OK, doStep
    fmi2Discard), the messages still forwarded."""
    monkeypatch.setenv("FLEXFMU_STATUS_SHIM", "off")
    r = Quiet(fmus["orbit"])
    try:
        assert init_status(r, eccentricity=2.0) == OK
        assert status_of(r.fmu.doStep, 0.0, 1.0) == DISCARD
        assert [s for s, _, m in r.messages if "eccentricity" in m] == [ERROR, ERROR]
    finally:
        r.close()


def test_libcosim_with_a_bad_parameter(fmus, tmp_path):
    """libcosimpy 0.0.6 aborts the process (std::terminate) when fmi2ExitInitializationMode
    returns fmi2Error; with FLEXFMU_STATUS_SHIM=off it reports a failed step and lives on."""
    pytest.importorskip("libcosimpy")
    script = textwrap.dedent(f"""
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimSlave import CosimLocalSlave
        ex = CosimExecution.from_step_size(step_size=int(1e9))
        orb = ex.add_local_slave(CosimLocalSlave(fmu_path={str(fmus["orbit"])!r}, instance_name="orbit"))
        vr = [v.reference for v in ex.slave_variables(orb) if v.name.decode() == "eccentricity"][0]
        ex.real_initial_value(orb, vr, 2.0)
        print("STEP", ex.step())
    """)
    env = dict(os.environ, FLEXFMU_STATUS_SHIM="off")
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, env=env,
                       cwd=tmp_path)
    assert p.returncode == 0 and "STEP False" in p.stdout, (p.returncode, p.stdout[-1000:], p.stderr[-2000:])
    assert "eccentricity e must satisfy" in p.stdout + p.stderr
