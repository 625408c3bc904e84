"""Drive the FMI 3.0 native FMUs through fmpy's low-level API (co-simulation and model exchange)."""
from __future__ import annotations

import ctypes

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Model, FMU3Slave

OK, WARNING, DISCARD, ERROR, FATAL = range(5)


class Inst3:
    """One FMI 3.0 instance: ``kind`` "cs" or "me"; ``messages`` its log (status, category,
    message); ``status(call, ...)`` the fmi3Status a call returned."""

    def __init__(self, extracted, fmu="sfu", kind="cs", name="i", token=None, logging=True, event_mode=False):
        self.md, self.unzipdir = extracted[fmu]
        self.kind = kind
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list = []

        def log(env, status, category, message):
            self.messages.append((status, (category or b"").decode(), (message or b"").decode()))

        self._log = log
        cls = FMU3Slave if kind == "cs" else FMU3Model
        ident = (self.md.coSimulation if kind == "cs" else self.md.modelExchange).modelIdentifier
        self.fmu = cls(guid=self.md.guid if token is None else token, unzipDirectory=self.unzipdir,
                       modelIdentifier=ident, instanceName=name)
        self.freed = False
        if kind == "cs":
            self.fmu.instantiate(loggingOn=logging, logMessage=log, eventModeUsed=event_mode)
        else:
            self.fmu.instantiate(loggingOn=logging, logMessage=log)
        self.nx = self.md.numberOfContinuousStates
        self.t = 0.0

    def vr(self, *names):
        return [self.vars[n].valueReference for n in names]

    def set(self, **values):
        for n, x in values.items():
            if self.vars[n].type == "Boolean":
                self.fmu.setBoolean(self.vr(n), [bool(x)])
            else:
                self.fmu.setFloat64(self.vr(n), [float(x)])

    def get(self, *names):
        return self.fmu.getFloat64(self.vr(*names))

    def outputs(self):
        return [v.name for v in self.md.modelVariables if v.causality == "output"]

    def status(self, fn, *args, **kwargs):
        try:
            fn(*args, **kwargs)
        except FMICallException as e:
            return e.status
        return OK

    def last(self) -> str:
        return self.messages[-1][2] if self.messages else ""

    def text(self) -> str:
        return "\n".join(m for _, _, m in self.messages)

    def init(self, start=0.0, **values):
        self.fmu.enterInitializationMode(startTime=start)
        self.set(**values)
        self.fmu.exitInitializationMode()
        self.t = start
        return self

    def step(self, dt):
        """doStep from the instance's time: (eventHandlingNeeded, terminateSimulation, earlyReturn,
        lastSuccessfulTime)."""
        out = self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=dt)
        self.t += dt
        return out

    # model exchange
    def _ptr(self, a):
        return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def states(self):
        x = np.zeros(self.nx)
        self.fmu.fmi3GetContinuousStates(self.fmu.component, self._ptr(x), self.nx)
        return x

    def set_states(self, x):
        x = np.ascontiguousarray(x, float)
        self.fmu.fmi3SetContinuousStates(self.fmu.component, self._ptr(x), self.nx)

    def derivatives(self):
        dx = np.zeros(self.nx)
        self.fmu.fmi3GetContinuousStateDerivatives(self.fmu.component, self._ptr(dx), self.nx)
        return dx

    def indicator(self):
        z = np.zeros(1)
        self.fmu.fmi3GetEventIndicators(self.fmu.component, self._ptr(z), 1)
        return float(z[0])

    def free(self):
        if not self.freed:
            self.freed = True
            self.fmu.fmi3FreeInstance(self.fmu.component)      # not freeInstance: no dlclose per instance


class Factory3:
    """FMI 3.0 instances made in a test, all freed at its end."""

    def __init__(self, extracted):
        self.extracted = extracted
        self.made: list[Inst3] = []

    def __call__(self, fmu="sfu", kind="cs", **kwargs) -> Inst3:
        self.made.append(Inst3(self.extracted, fmu, kind, **kwargs))
        return self.made[-1]

    def close(self):
        for i in self.made:
            i.free()

