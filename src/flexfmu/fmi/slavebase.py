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
"""
from __future__ import annotations

import json
import math
import os
import zlib

STATE_MAGIC = "FLEXFMU-STATE 1 "
_SETTABLE = ("input", "parameter")
_FILLER = {"Real": math.nan, "Integer": 0, "Boolean": False, "String": ""}
_CONVERT = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


def pack_state(state: dict) -> bytes:
    """The serialized FMU state: header line (GUID, phase, payload length and CRC-32) + JSON."""
    payload = json.dumps(state).encode("utf-8")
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


def _article(word: str) -> str:
    return "an" if word[:1].lower() in "aeiou" else "a"


class SlaveChecks:
    """Mixin for the pythonfmu slaves (assigned attribute by attribute: the pythonfmu binary
    needs ``class X(Fmi2Slave):`` literally); ``self._variables`` is the list of variable
    metadata dicts in value-reference order, ``self._initialized`` whether
    ``fmi2ExitInitializationMode`` succeeded."""

    def _flush_notes(self) -> None:
        """Log the notes the constructor could not (see _check_model_description)."""
        from pythonfmu.enums import Fmi2Status

        for note in getattr(self, "_deferred_notes", ()):
            self.log(note, Fmi2Status.warning)
        self._deferred_notes = []

    def _check_model_description(self, here: str, note: str) -> None:
        """Inside an extracted FMU: the registered variables must be those of its modelDescription.xml;
        keeps its GUID (``self._md_guid``, None outside an FMU) for the FMU states."""
        from pythonfmu.enums import Fmi2Status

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
        import xml.etree.ElementTree as ET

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
        from pythonfmu.enums import Fmi2Status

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

    def _refuse_foreign_state(self, state) -> bool:
        """Log and return True when ``state`` is another FMU's (the instance is left as it was)."""
        why = self._foreign_state(state)
        if why:
            self._refuse([f"fmi2SetFMUstate refused: {why}"])
        return why is not None
