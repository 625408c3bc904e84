"""The co-simulation participants (units) the master drives: FMI 2.0 co-simulation
FMUs through fmpy, or plain Python models (for tests and glue), behind one small
interface.

Variables are addressed by name; value references are resolved once, when the
unit is created, never hard-coded.  An FMU unit turns each list of names it is
asked for into ctypes value-reference and value arrays once and keeps them, so a
master that reads and writes the same names every step pays one C call per list.
"""
from __future__ import annotations

import copy
import itertools
import os
import shutil
import tempfile
import weakref
from ctypes import byref, c_double, c_uint, c_void_p
from dataclasses import dataclass
from typing import Optional, Sequence

from ..fmi.fmufile import FMUFileError, binary_platform, read_description


class UnitError(RuntimeError):
    """A unit failed: names the instance, the time [s] and the unit's message."""

    def __init__(self, instance: str, time: float, message: str):
        self.instance, self.time, self.detail = instance, time, message
        super().__init__(f"{instance} at t = {time:.9g} s: {message}")


@dataclass(frozen=True)
class Variable:
    """A scalar variable: name, FMI value reference, causality (input, output,
    parameter, local, ...), type (Real, Integer, Boolean, String), unit, and for
    outputs the inputs it depends on directly (None: unknown = all inputs)."""

    name: str
    vr: int
    causality: str
    type: str = "Real"
    unit: str = ""
    start: Optional[float] = None
    depends_on: Optional[tuple] = ()


class Unit:
    """Interface of a co-simulation unit (an FMU instance or a Python model)."""

    name: str
    variables: dict                 # name -> Variable
    can_get_set_state: bool = False
    can_interpolate_inputs: bool = False

    def instantiate(self) -> None: ...
    def setup(self, start_time: float, stop_time: Optional[float]) -> None: ...
    def enter_initialization(self) -> None: ...
    def exit_initialization(self) -> None: ...
    def get(self, names: Sequence[str]) -> list: ...
    def set(self, names: Sequence[str], values: Sequence) -> None: ...
    def set_input_derivatives(self, names: Sequence[str], order: int, values: Sequence[float]) -> None: ...
    def do_step(self, t: float, h: float) -> None: ...
    def get_state(self): ...
    def set_state(self, state) -> None: ...
    def free_state(self, state) -> None: ...
    def terminate(self) -> None: ...

    def inputs(self) -> list[str]:
        return [v.name for v in self.variables.values() if v.causality == "input"]

    def outputs(self) -> list[str]:
        return [v.name for v in self.variables.values() if v.causality == "output"]


_PLANS = 64                  # name lists an FMU unit keeps arrays for (a master uses a handful)
_SINKS: dict = {}            # componentEnvironment key -> (message list, limit) of one instance
_KEYS = itertools.count(1)
_LOGGER = None               # the one ctypes logger of the process (see _log_callbacks)


def _dispatch(env, instance, status, category, message):
    messages, limit = _SINKS.get(env or 0, (None, None))
    if messages is not None:
        messages.append((int(status), (category or b"").decode("utf-8", "replace"),
                         (message or b"").decode("utf-8", "replace")))
        if limit is not None:
            del messages[:-limit]


def _log_callbacks(messages: list, limit: Optional[int] = 50):
    """fmi2CallbackFunctions whose logger appends (status, category, message) to
    ``messages`` (the last ``limit``).

    fmpy's ``addLoggerProxy`` formats the variadic messages in C but keeps a single,
    process-wide Python logger: every instance gets the same module-level callback
    (never freed, so the proxy cannot dangle) and its own ``componentEnvironment``
    key, by which the callback finds the instance's message list."""
    global _LOGGER
    from fmpy.fmi1 import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    if _LOGGER is None:
        _LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
    key = next(_KEYS)
    _SINKS[key] = (messages, limit)
    cb = fmi2CallbackFunctions()
    cb.logger = _LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = c_void_p(key)
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(cb))          # formats variadic messages
    except ImportError:  # pragma: no cover
        pass
    cb._sink_key = key
    return cb


class FMUUnit(Unit):
    """An FMI 2.0 co-simulation FMU instance through fmpy's ``FMU2Slave``;
    its log is kept and the latest warnings/errors go into failure messages.

    A file that is no usable FMU (see :mod:`flexfmu.fmi.fmufile`) raises :class:`UnitError`
    whose ``detail`` says what is wrong and whose ``path`` is the file.  The FMU is extracted
    into a temporary folder (unless ``unzip_dir`` is given), removed by :meth:`terminate` or
    :meth:`close`, at the latest when the unit is garbage or the process exits."""

    def __init__(self, name: str, path: str, unzip_dir: Optional[str] = None, logger=None):
        self.name = name
        self.path = str(path)
        self._fmu = None
        self._instantiated = self._initialized = self._terminated = False
        self._cleanup = None
        self.md = self._description()
        cs = self.md.coSimulation
        if unzip_dir is None:
            unzip_dir = self._extract()
            # removed with the unit, whatever happens to it (also at exit after a crash of the run)
            self._cleanup = weakref.finalize(self, shutil.rmtree, unzip_dir, True)
        self.unzip_dir = str(unzip_dir)
        self.can_get_set_state = bool(cs.canGetAndSetFMUstate)
        self.can_interpolate_inputs = bool(cs.canInterpolateInputs)
        deps = {}
        for u in self.md.outputs:
            deps[u.variable.name] = None if u.dependencies is None else tuple(d.name for d in u.dependencies)
        self.variables = {
            v.name: Variable(v.name, v.valueReference, v.causality, v.type,
                             (v.declaredType.unit if v.unit is None and v.declaredType is not None else v.unit) or "",
                             _num(v.start), deps.get(v.name, ()))
            for v in self.md.modelVariables
        }
        cwd = os.getcwd()
        try:
            from fmpy.fmi2 import FMU2Slave

            self._fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                                  modelIdentifier=cs.modelIdentifier, instanceName=name)
        except Exception as e:  # noqa: BLE001 - OSError of dlopen, a missing function, ...
            os.chdir(cwd)                 # fmpy leaves the process in the binaries folder when the load fails
            self._remove_folder()
            lib = f"binaries/{_binary_platform()}/{cs.modelIdentifier}"
            why = str(e).replace(self.unzip_dir + os.sep, "")          # the folder is gone: member names
            raise self._file_error(f"its binary {lib} cannot be loaded: {why}") from None
        self._t = 0.0
        self.messages = []
        self._plans: dict = {}          # names (tuple) -> their value references by type (_plan)
        self._raw_get_real = self._raw("fmi2GetReal")
        self._raw_set_real = self._raw("fmi2SetReal")
        self._raw_do_step = self._raw("fmi2DoStep")

    def _raw(self, function: str):
        """fmpy's ctypes function ``function`` (argument and result types declared), to be
        called without fmpy's two Python layers; None when fmpy logs its calls or keeps its
        functions elsewhere (then its methods are used)."""
        if getattr(self._fmu, "fmiCallLogger", None) is not None:
            return None
        return getattr(self._fmu, "_functions", {}).get(function)

    def _file_error(self, detail: str) -> UnitError:
        e = UnitError(self.name, 0.0, detail)
        e.path = self.path
        return e

    def _description(self):
        try:
            md = read_description(self.path, need_co_simulation=False)
        except FMUFileError as e:
            raise self._file_error("; ".join(e.problems)) from None
        if md.coSimulation is None:
            raise self._file_error("is not a co-simulation FMU")
        return md

    def _extract(self) -> str:
        from fmpy import extract

        d = tempfile.mkdtemp(prefix="flexfmu_fmu_")
        try:
            return str(extract(self.path, unzipdir=d))
        except Exception as e:  # noqa: BLE001 - zipfile, OS errors (disk full), fmpy's path checks
            shutil.rmtree(d, ignore_errors=True)
            raise self._file_error(f"cannot be extracted: {type(e).__name__}: {e}") from None

    def _remove_folder(self) -> None:
        if self._cleanup is not None:
            self._cleanup()               # once: a weakref.finalize runs at most one time

    def _vrs(self, names):
        try:
            return [self.variables[n].vr for n in names], [self.variables[n].type for n in names]
        except KeyError as e:
            raise UnitError(self.name, self._t, f"no variable named {e.args[0]!r}") from None

    def _call(self, what, fn, *args):
        try:
            return fn(*args)
        except Exception as e:          # fmpy raises FMICallException with the status
            raise self._failure(what, e) from e

    def _failure(self, what: str, e: Exception) -> UnitError:
        """The UnitError of a failed FMI call: the call, fmpy's words and the FMU's latest
        warnings and errors (its ``__cause__``, set by the caller, carries the status)."""
        logged = [m for st, _, m in self.messages if st >= 1]       # warnings and worse, newest last
        detail = f"{what} failed: {e}" + (f"; FMU log: {' | '.join(logged[-3:])}" if logged else "")
        return UnitError(self.name, self._t, detail)

    def instantiate(self):
        self.messages: list = []
        self._callbacks = _log_callbacks(self.messages)
        self._call("fmi2Instantiate", lambda: self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True))
        self._instantiated = True

    def setup(self, start_time, stop_time):
        self._t = start_time
        self._call("fmi2SetupExperiment", self._fmu.setupExperiment, None, start_time, stop_time)

    def enter_initialization(self):
        self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)

    def exit_initialization(self):
        self._call("fmi2ExitInitializationMode", self._fmu.exitInitializationMode)
        self._initialized = True

    def get(self, names):
        """Values of the variables ``names`` (a list or tuple), in that order."""
        plan = self._plan(names)
        raw = self._raw_get_real
        if plan[0] is None or raw is None:
            return self._get_typed(len(names), plan[1])
        vr, val, n = plan[0]
        try:                                    # one fmi2GetReal into arrays made once
            status = raw(self._fmu.component, vr, n, val)
            if status > 1:                      # worse than fmi2Warning: fmpy's check
                raise _fmi_call_exception("fmi2GetReal", status)
        except Exception as e:
            raise self._failure("fmi2GetReal", e) from e
        return val[:]

    def set(self, names, values):
        """Set the variables ``names`` to ``values`` (one per name)."""
        plan = self._plan(names)
        _check_lengths(self.name, self._t, names, values)
        raw = self._raw_set_real
        if plan[0] is None or raw is None:
            self._set_typed(plan[1], values)
            return
        vr, val, n = plan[0]
        try:                                    # one fmi2SetReal from arrays made once
            val[:] = values                     # the conversions of fmpy's (fmi2Real * n)(*values)
            status = raw(self._fmu.component, vr, n, val)
            if status > 1:
                raise _fmi_call_exception("fmi2SetReal", status)
        except Exception as e:
            raise self._failure("fmi2SetReal", e) from e

    def _plan(self, names) -> tuple:
        """((vr array, value array, n) when all ``names`` are Real, else None;
        [(type, indices, vrs)] by FMI type), made once per list of names (the arrays are
        plain data: no reference back to the unit, which stays free of cycles)."""
        key = names if type(names) is tuple else tuple(names)
        plan = self._plans.get(key)
        if plan is None:
            plan = self._make_plan(key)         # UnitError for an unknown name: nothing kept
            if len(self._plans) < _PLANS:
                self._plans[key] = plan
        return plan

    def _make_plan(self, names: tuple) -> tuple:
        vrs, types = self._vrs(names)
        groups = []
        for typ in ("Real", "Integer", "Boolean", "String"):
            idx = [i for i, t in enumerate(types) if t == typ]
            if idx:
                groups.append((typ, idx, [vrs[i] for i in idx]))
        n = len(vrs)
        real = ((c_uint * n)(*vrs), (c_double * n)(), n) if n and all(t == "Real" for t in types) else None
        return real, groups

    def _get_typed(self, n: int, groups) -> list:
        """Through fmpy's typed getters, one call per FMI type."""
        out = [None] * n
        for typ, idx, vrs in groups:
            getter = getattr(self._fmu, f"get{typ}")
            for i, v in zip(idx, self._call(f"fmi2Get{typ}", getter, vrs)):
                out[i] = v
        return out

    def _set_typed(self, groups, values) -> None:
        for typ, idx, vrs in groups:
            setter = getattr(self._fmu, f"set{typ}")
            self._call(f"fmi2Set{typ}", setter, vrs, [values[i] for i in idx])

    def set_input_derivatives(self, names, order, values):
        vrs, _ = self._vrs(names)
        self._call("fmi2SetRealInputDerivatives", self._fmu.setRealInputDerivatives, vrs, [order] * len(vrs), values)

    def do_step(self, t, h):
        self._t = t
        raw = self._raw_do_step
        if raw is None:
            self._call("fmi2DoStep", self._fmu.doStep, t, h)
        else:
            try:                                # fmpy's doStep without its two Python layers
                status = raw(self._fmu.component, t, h, 1)      # noSetFMUStatePriorToCurrentPoint
                if status > 1:
                    raise _fmi_call_exception("fmi2DoStep", status)
            except Exception as e:
                raise self._failure("fmi2DoStep", e) from e
        self._t = t + h

    def get_state(self):
        return self._call("fmi2GetFMUstate", self._fmu.getFMUstate)

    def set_state(self, state):
        self._call("fmi2SetFMUstate", self._fmu.setFMUstate, state)

    def free_state(self, state):
        self._call("fmi2FreeFMUstate", self._fmu.freeFMUstate, state)

    def terminate(self):
        """fmi2Terminate (when initialized: FMI 2.0 allows it only then), fmi2FreeInstance,
        and the extraction folder removed; a failing fmi2Terminate raises after all that."""
        try:
            if self._initialized and not self._terminated:
                self._terminated = True
                self._call("fmi2Terminate", self._fmu.terminate)
        finally:
            self.close()

    def close(self) -> None:
        """Free the instance (without fmi2Terminate) and remove the extraction folder; for
        units that never ran, or after a failure.  Idempotent."""
        try:
            if self._instantiated:
                self._instantiated = False
                self._fmu.freeInstance()
        finally:
            _SINKS.pop(getattr(getattr(self, "_callbacks", None), "_sink_key", None), None)
            self._remove_folder()


def _check_lengths(instance: str, t: float, names, values) -> None:
    """UnitError unless there is one value per name."""
    if len(values) != len(names):
        raise UnitError(instance, t, f"{len(names)} variable(s) {list(names)!r} but {len(values)} value(s) to set")


def _fmi_call_exception(function: str, status: int) -> Exception:
    """fmpy's exception for an FMI call that returned ``status`` (its ``status`` attribute
    is what :func:`flexfmu.cosim.master.tumble_reason` reads)."""
    from fmpy.fmi1 import FMICallException

    return FMICallException(function, status)


def _binary_platform() -> str:
    return binary_platform()[0]


def _num(s):
    if s is None:
        return None
    try:
        return float(s)
    except (TypeError, ValueError):
        return None


class PythonUnit(Unit):
    """A unit written in Python: subclass and implement ``derivative``-free
    ``advance(t, h)`` on ``self.values`` (a dict of variable values).  Its state
    for rollback is a deep copy of ``self.values`` and ``self.memory``."""

    can_get_set_state = True

    def __init__(self, name: str, variables: Sequence[Variable]):
        self.name = name
        self.variables = {v.name: v for v in variables}
        self.values = {v.name: (v.start if v.start is not None else 0.0) for v in variables}
        self.memory: dict = {}
        self.t = 0.0

    def setup(self, start_time, stop_time):
        self.t = start_time

    def get(self, names):
        try:
            return [self.values[n] for n in names]
        except KeyError as e:
            raise UnitError(self.name, self.t, f"no variable named {e.args[0]!r}") from None

    def set(self, names, values):
        _check_lengths(self.name, self.t, names, values)
        for n, v in zip(names, values):
            if n not in self.variables:
                raise UnitError(self.name, self.t, f"no variable named {n!r}")
            self.values[n] = v

    def do_step(self, t, h):
        self.advance(t, h)
        self.t = t + h

    def advance(self, t: float, h: float) -> None:
        raise NotImplementedError

    def get_state(self):
        return copy.deepcopy((self.values, self.memory, self.t))

    def set_state(self, state):
        self.values, self.memory, self.t = copy.deepcopy(state)

    def free_state(self, state):
        pass

    def instantiate(self):
        pass

    def enter_initialization(self):
        pass

    def exit_initialization(self):
        self.initialize()

    def initialize(self) -> None:
        """Compute initial outputs from parameters and inputs (override)."""

    def terminate(self):
        pass
