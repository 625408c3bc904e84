"""What the three slaves share (embedded in every FMU): their variable table, the check
that the flexfmu code in use matches the FMU's modelDescription.xml, the checks of the
values a host gets and sets, and the identity and serialized form of their FMU states.

pythonfmu 0.7 checks nothing of FMI's calling rules and turns every Python exception into
fmi2Fatal; here a bad call is logged at fmi2Error (the status shim, status_shim.c, returns
that status) and changes nothing:

- ``fmi2Get*`` / ``fmi2Set*`` of an unknown value reference or of a variable of another
  type, ``fmi2Set*`` of an output, and of a fixed parameter after initialization (FMI 2.0:
  only inputs and tunable parameters in Step Complete);
- ``fmi2SetFMUstate`` of a state made by another FMU (each state carries the FMU's GUID
  and model class);
- a serialized state is ``FLEXFMU-STATE 1 <guid> <phase> <length> <crc32>\\n`` and the JSON
  payload: the shim refuses another FMU's, a truncated or a corrupted one at
  ``fmi2DeSerializeFMUstate``, the slave (hosts without the shim) at ``fmi2SetFMUstate``.

Also shared: the registration of a variable with its metadata (:meth:`SlaveChecks._register_var`;
inputs and parameters from their declaration tables, the setting of a parameter), the status
helpers (:meth:`SlaveChecks._fail`: fmi2Error, :meth:`SlaveChecks._discard`: fmi2Discard, why a
doStep is refused, the non-finite inputs, the notes on the engine and the host's tolerance), the
compiled core's verdict (:func:`compiled_core_engine`) and the copy of named attributes into and
out of an FMU state.  A slave module
imports :class:`Fmi2Slave` from here under pythonfmu's name: its class line stays
``class X(Fmi2Slave):``, the line ``flexfmu build`` renames.
"""
from __future__ import annotations

import ctypes
import json
import math
import os
import xml.etree.ElementTree as ET
import zlib

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real
from pythonfmu import Fmi2Slave as _PythonfmuSlave
from pythonfmu.enums import Fmi2Status

import flexfmu
from flexfmu import native
from flexfmu.native import build as native_build

STATE_MAGIC = "FLEXFMU-STATE 1 "
_SETTABLE = ("input", "parameter")
_FILLER = {"Real": math.nan, "Integer": 0, "Boolean": False, "String": ""}
_CONVERT = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


def pack_state(state: dict) -> bytes:
    """The serialized FMU state: header line (GUID, phase, payload length and CRC-32) + JSON."""
    # json writes floats with repr: exact round trip, so a restored state is bitwise identical;
    # "_local_*" entries are process-local objects (a built model), not serialized
    payload = json.dumps({k: v for k, v in state.items() if not k.startswith("_local_")},
                         default=_jsonable).encode("utf-8")
    phase = "initialized" if state.get("_initialized") else "instantiated"
    head = f"{STATE_MAGIC}{state.get('_guid') or 'none'} {phase} {len(payload)} {zlib.crc32(payload):08x}\n"
    return head.encode("ascii") + payload


def unpack_state(blob: bytes) -> dict:
    """The state of :func:`pack_state`; ``{"_invalid": why}`` when ``blob`` is not one (never raises)."""
    try:
        head, sep, payload = bytes(blob).partition(b"\n")
        text = head.decode("ascii")
        if not sep or not text.startswith(STATE_MAGIC):
            return {"_invalid": f"the {len(blob)} bytes are not a serialized flexfmu FMU state "
                                "(no 'FLEXFMU-STATE 1' header)"}
        guid, _phase, length, crc = text[len(STATE_MAGIC):].split(" ")
        if int(length) != len(payload):
            return {"_invalid": f"the serialized FMU state has {len(payload)} payload bytes, its header says "
                                f"{int(length)} (truncated or padded)"}
        if zlib.crc32(payload) != int(crc, 16):
            return {"_invalid": "the serialized FMU state is corrupted (CRC-32 mismatch)"}
        state = json.loads(payload.decode("utf-8"))
        if not isinstance(state, dict) or (state.get("_guid") or "none") != guid:
            return {"_invalid": "the serialized FMU state's payload does not match its header"}
        return state
    except Exception as e:  # noqa: BLE001 - never raised into pythonfmu
        return {"_invalid": f"cannot decode a serialized FMU state: {type(e).__name__}: {e}"}


def _jsonable(v):
    """numpy arrays and scalars in a state as lists and floats (json's ``default``)."""
    if hasattr(v, "tolist"):
        return v.tolist()
    raise TypeError(f"an FMU state entry of type {type(v).__name__} is not serializable")


def _copy(v):
    """A copy of a state value that later changes of the slave do not reach."""
    if isinstance(v, dict):
        return dict(v)
    if isinstance(v, list):
        return list(v)
    return v.copy() if hasattr(v, "copy") and hasattr(v, "tolist") else v


def _embedded_library_problem(here: str) -> str:
    """Why the FMU's own flexfmu copy (beside the slave, in ``here``) cannot use its compiled
    library ("" when it can, or when flexfmu is not the FMU's copy).  Checked before the core
    is loaded, which would compile a missing or stale library: an FMU must never need a
    compiler at run time."""
    pkg = os.path.dirname(os.path.abspath(flexfmu.__file__))
    if os.path.normcase(pkg) != os.path.normcase(os.path.join(here, "flexfmu")):
        return ""                                     # an installed flexfmu: its own rules (it may compile)
    lib = os.path.join(native_build.PREBUILT_DIR, native_build.library_filename())
    if not os.path.isfile(lib):
        return f"the FMU carries no compiled core ({lib} is missing)"
    try:
        handle = ctypes.CDLL(lib)
        handle.fc_source_hash.restype = ctypes.c_char_p
        built = handle.fc_source_hash().decode()
    except (OSError, AttributeError) as e:
        return f"{lib} does not load: {e}"
    want = native_build.source_hash()
    if built != want:
        return f"{lib} was built from other sources (hash {built}, the FMU's C sources {want})"
    return ""


def compiled_core_engine(here: str, verdict: dict) -> tuple:
    """("c", where the library is) or ("python", why not) for a slave in ``here``; decided once
    per process and kept in ``verdict`` (the slave module's dict: keys "engine", "note")."""
    if not verdict:
        problem = _embedded_library_problem(here)
        if not problem and not native.available():
            problem = f"the compiled core is not available: {native.unavailable_reason()}"
        if problem:
            verdict.update(engine="python", note=problem)
        else:
            verdict.update(engine="c", note=native_build.PREBUILT_DIR)
    return verdict["engine"], verdict["note"]


def nonfinite(values: dict) -> str:
    """"non-finite input a = nan, ..." for the non-finite entries of ``values`` (name -> float), "" when none."""
    bad = [n for n, v in values.items() if not math.isfinite(v)]
    return ("non-finite input " + ", ".join(f"{n} = {values[n]!r}" for n in bad)) if bad else ""


def _article(word: str) -> str:
    return "an" if word[:1].lower() in "aeiou" else "a"


class SlaveChecks:
    """Mixin for the pythonfmu slaves (through :class:`Fmi2Slave`); ``self._variables`` is the
    list of variable metadata dicts in value-reference order, ``self._initialized`` whether
    ``fmi2ExitInitializationMode`` succeeded; ``_STATE_KEYS`` the attributes an FMU state
    copies, ``_STATE_ERROR`` the attribute that holds why the instance refuses its steps."""

    _STATE_KEYS: tuple = ()
    _STATE_ERROR = "_init_error"

    # ------------------------------------------------------------ variables
    def _register_var(self, name: str, typ: str, causality: str, variability: str, *, unit=None,
                      description: str = "", start=None, getter=None, setter=None) -> None:
        """Register one variable with pythonfmu and its metadata (what the builder writes into
        modelDescription.xml); ``typ`` "Real", "Integer" or "Boolean", ``causality`` "input",
        "parameter" or "output" (initial: none, exact, calculated), ``variability`` an FMI name."""
        initial = {"input": None, "parameter": "exact", "output": "calculated"}[causality]
        cls = {"Real": Real, "Integer": Integer, "Boolean": Boolean}[typ]
        kw = dict(causality=Fmi2Causality[causality], variability=Fmi2Variability[variability],
                  description=description, getter=getter)
        if initial is not None:
            kw["initial"] = Fmi2Initial[initial]
        if setter is not None:
            kw["setter"] = setter
        var = cls(name, **kw)
        self.register_variable(var, nested=False)
        self._variables.append(dict(type=typ, causality=causality, variability=variability, initial=initial,
                                    start=None if causality == "output" else start, unit=unit,
                                    description=description, name=name, valueReference=var.value_reference))

    def _register_inputs(self, rows, attr: str) -> None:
        """Register each input row (``name``, ``unit``, ``description``, ``start``) as a continuous
        Real input whose value is ``getattr(self, attr)[name]`` (looked up at each call: an FMU
        state replaces the dict)."""
        for r in rows:
            self._register_var(r.name, "Real", "input", "continuous", unit=r.unit, description=r.description,
                               start=r.start, getter=lambda n=r.name: getattr(self, attr)[n],
                               setter=lambda v, n=r.name: getattr(self, attr).__setitem__(n, float(v)))

    def _register_parameters(self) -> None:
        """Register ``self._params`` (name -> a declaration with ``type``, ``variability``, ``unit``,
        ``description``, ``start``), the values in ``self._p``, set through ``self._set_par``."""
        for n, p in self._params.items():
            self._register_var(n, p.type, "parameter", p.variability, unit=p.unit, description=p.description,
                               start=p.start, getter=lambda n=n: self._p[n], setter=lambda v, n=n: self._set_par(n, v))

    def _set_par(self, name: str, value) -> None:
        """Parameter ``name`` := ``value`` (its declaration's type); a fixed one after initialization
        is not set (a warning: fmi2Set* refuses it before it gets here)."""
        p = self._params[name]
        if self._initialized and p.variability == "fixed":
            self.log(f"parameter {name} is fixed: the value set after initialization ({value!r}) is ignored",
                     Fmi2Status.warning)
            return
        self._p[name] = p.convert(value)

    # ------------------------------------------------------------ statuses
    def _fail(self, msg: str) -> bool:
        """Refuse the call: logged at fmi2Error (the status shim then returns fmi2Error); False."""
        self.log(f"{self.instance_name}: {msg}", Fmi2Status.error)
        return False

    def _discard(self, msg: str) -> bool:
        """The step is not accepted: logged at fmi2Discard (the shim's status); False."""
        self.log(f"{self.instance_name}: {msg}", Fmi2Status.discard)
        return False

    def _step_refusal(self, t: float, dt: float, t_now: float) -> str:
        """Why a doStep from t [s] of size dt [s] is refused ("" when it is not): a failed
        initialization, none yet, an invalid step, or t not the FMU's time ``t_now`` [s]."""
        error = getattr(self, self._STATE_ERROR)
        if error:
            return f"doStep at t = {t!r} s refused: {error}"
        if not self._initialized:
            return f"doStep at t = {t!r} s before initialization"
        if not (math.isfinite(t) and math.isfinite(dt) and dt > 0):
            return f"doStep at t = {t!r} s: invalid communication step {dt!r}"
        if abs(t - t_now) > 1e-9 * max(1.0, abs(t)):
            return f"doStep at t = {t!r} s but the FMU is at t = {t_now!r} s"
        return ""

    def _log_engine(self, engine: str, note: str) -> None:
        """Say once per instance which equations run (not at instantiation: pythonfmu 0.7 crashes in
        fmi2FreeInstance when a message logged in the constructor is still queued): ``engine`` "c"
        (``note``: where the library is) or "python" (``note``: why not the compiled core)."""
        if getattr(self, "_engine_logged", False):
            return
        self._engine_logged = True
        if engine == "c":
            self.log(f"{self.instance_name}: dynamics on the compiled core (flexfmu.native, library in {note})")
        else:
            self.log(f"{self.instance_name}: {note}; the Python equations (flexfmu.dynamics.eom) are used instead: "
                     "the same results to the tolerance, some 100x slower", Fmi2Status.warning)

    def _tolerance_note(self, tolerance, rtol: float) -> None:
        """Warn when the host's fmi2SetupExperiment ``tolerance`` is not the parameter ``rtol`` that is used."""
        if tolerance is not None and tolerance != rtol:     # not silently: the host asked for it
            self.log(f"{self.instance_name}: the tolerance {tolerance!r} of fmi2SetupExperiment is not used: the "
                     f"parameter rtol = {rtol!r} sets the integration tolerance", Fmi2Status.warning)

    def _flush_notes(self) -> None:
        """Log the notes the constructor could not (see _check_model_description)."""
        for note in getattr(self, "_deferred_notes", ()):
            self.log(note, Fmi2Status.warning)
        self._deferred_notes = []

    def _check_model_description(self, here: str, note: str) -> None:
        """Inside an extracted FMU: the registered variables must be those of its modelDescription.xml;
        keeps its GUID (``self._md_guid``, None outside an FMU) for the FMU states."""
        self._md_guid = None
        # logged at exitInitializationMode, not here: pythonfmu 0.7 crashes in fmi2FreeInstance
        # (PySlaveInstance::clearLogBuffer) when the constructor logged and the instance is freed
        # without being initialized
        self._deferred_notes = [note] if note else []
        res = self.resources or here
        try:        # written by the builder beside the slave (fmpy's simulate_fmu extracts no modelDescription.xml)
            with open(os.path.join(res, "flexfmu_guid.txt"), encoding="ascii") as f:
                self._md_guid = f.read().strip() or None
        except OSError:
            pass
        path = os.path.join(res, os.pardir, "modelDescription.xml")
        if not os.path.isfile(path):
            return
        root = ET.parse(path).getroot()
        self._md_guid = self._md_guid or root.get("guid")
        expected = [sv.get("name") for sv in root.iter("ScalarVariable")]
        actual = [v["name"] for v in self._variables]
        if expected != actual:
            raise RuntimeError(f"the flexfmu code in use ({note or 'the FMU copy'}) does not match this "
                               f"FMU's modelDescription.xml ({len(actual)} variables instead of {len(expected)}); "
                               "rebuild the FMU")

    def variable_table(self) -> list[dict]:
        """Metadata of every variable in value-reference order (used by the builder)."""
        return [dict(v) for v in self._variables]

    # ------------------------------------------------------------ get and set
    def _meta(self, vr):
        table = self.__dict__.get("_meta_by_vr")
        if table is None:
            table = self._meta_by_vr = {v["valueReference"]: v for v in self._variables}
        return table.get(vr)

    def _refuse(self, problems: list) -> None:
        self.log(f"{self.instance_name}: " + "; ".join(problems), Fmi2Status.error)

    def _type_problem(self, function: str, typ: str, vr):
        v = self._meta(vr)
        if v is None:
            return f"{function}: no variable has value reference {vr}"
        if v["type"] != typ:
            return f"{function}: {v['name']} (value reference {vr}) is {_article(v['type'])} {v['type']} variable, not {typ}"
        return None

    def _set_problem(self, function: str, typ: str, vr, value):
        why = self._type_problem(function, typ, vr)
        if why:
            return why
        v = self._meta(vr)
        if v["causality"] not in _SETTABLE:
            return f"{function}: {v['name']} is {_article(v['causality'])} {v['causality']}: it cannot be set"
        if v["causality"] == "parameter" and v["variability"] in ("fixed", "constant") and self._initialized:
            return (f"{function}: parameter {v['name']} is {v['variability']}: it cannot be set after initialization "
                    f"(FMI 2.0 allows only inputs and tunable parameters then); {value!r} not applied")
        return None

    def _checked_set(self, function: str, typ: str, vrs, values) -> None:
        vrs, values = list(vrs), list(values)
        problems = [p for p in (self._set_problem(function, typ, vr, x) for vr, x in zip(vrs, values)) if p]
        if problems:
            self._refuse(problems + ["nothing set"])
            return
        for vr, x in zip(vrs, values):
            self.vars[vr].setter(x)

    def _checked_get(self, function: str, typ: str, vrs) -> list:
        out, problems = [], []
        for vr in vrs:
            why = self._type_problem(function, typ, vr)
            if why is None:
                try:
                    out.append(_CONVERT[typ](self.vars[vr].getter()))
                    continue
                except Exception as e:  # noqa: BLE001 - pythonfmu would make it fmi2Fatal
                    why = f"{function}: {self._meta(vr)['name']}: {type(e).__name__}: {e}"
            problems.append(why)
            out.append(_FILLER[typ])
        if problems:
            self._refuse(problems)
        return out

    def get_real(self, vrs):
        return self._checked_get("fmi2GetReal", "Real", vrs)

    def get_integer(self, vrs):
        return self._checked_get("fmi2GetInteger", "Integer", vrs)

    def get_boolean(self, vrs):
        return self._checked_get("fmi2GetBoolean", "Boolean", vrs)

    def get_string(self, vrs):
        return self._checked_get("fmi2GetString", "String", vrs)

    def set_real(self, vrs, values):
        self._checked_set("fmi2SetReal", "Real", vrs, values)

    def set_integer(self, vrs, values):
        self._checked_set("fmi2SetInteger", "Integer", vrs, values)

    def set_boolean(self, vrs, values):
        self._checked_set("fmi2SetBoolean", "Boolean", vrs, values)

    def set_string(self, vrs, values):
        self._checked_set("fmi2SetString", "String", vrs, values)

    # ------------------------------------------------------------ FMU states
    def _state_identity(self) -> dict:
        """What an FMU state carries to be recognised: the FMU's GUID and the slave class."""
        return {"_guid": getattr(self, "_md_guid", None), "_model": type(self).__name__}

    def _foreign_state(self, state):
        """Why ``state`` cannot be set into this instance (another FMU's), or None."""
        if not isinstance(state, dict):
            return f"the FMU state is {_article(type(state).__name__)} {type(state).__name__}, not a flexfmu FMU state"
        if "_invalid" in state:
            return None                      # the slave reports it (and refuses the instance's steps)
        if "_guid" not in state or "_model" not in state:
            return "the FMU state was not made by a flexfmu FMU (it carries no GUID)"
        mine = self._state_identity()
        if (state["_guid"], state["_model"]) != (mine["_guid"], mine["_model"]):
            return (f"the FMU state was made by another FMU ({state['_model']}, GUID {state['_guid']}); this is "
                    f"{mine['_model']}, GUID {mine['_guid']}")
        return None

    def _snapshot(self) -> dict:
        """The attributes ``_STATE_KEYS`` (copies) and the identity: the slave's FMU state."""
        st = {k: _copy(getattr(self, k)) for k in self._STATE_KEYS}
        st.update(self._state_identity())
        return st

    def _restore(self, state: dict) -> None:
        """The attributes ``_STATE_KEYS`` from ``state`` (copies; KeyError names a missing one)."""
        for k in self._STATE_KEYS:
            setattr(self, k, _copy(state[k]))

    def _get_fmu_state(self):
        return self._snapshot()

    def _set_fmu_state(self, state):
        """Set ``state`` (another FMU's refused); a state that cannot be set is logged at fmi2Error
        and every later doStep refused (never raised into pythonfmu)."""
        if self._refuse_foreign_state(state):
            return
        try:
            if "_invalid" in state:
                raise ValueError(state["_invalid"])
            self._set_fmu_state_unsafe(state)
        except Exception as e:  # noqa: BLE001 - never raised into pythonfmu
            setattr(self, self._STATE_ERROR, f"{self.instance_name}: invalid FMU state: {e}")
            self.log(getattr(self, self._STATE_ERROR), Fmi2Status.error)

    def _set_fmu_state_unsafe(self, state: dict) -> None:
        self._restore(state)

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return pack_state(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return unpack_state(state)          # {"_invalid": why} for bytes that are not a state (never raises)

    def _refuse_foreign_state(self, state) -> bool:
        """Log and return True when ``state`` is another FMU's (the instance is left as it was)."""
        why = self._foreign_state(state)
        if why:
            self._refuse([f"fmi2SetFMUstate refused: {why}"])
        return why is not None


class Fmi2Slave(SlaveChecks, _PythonfmuSlave):
    """pythonfmu's ``Fmi2Slave`` with the checks, registration, statuses and FMU states above
    (a slave module imports it as ``Fmi2Slave``: see the module docstring)."""
