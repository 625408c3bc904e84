"""Drive the native FMUs through fmpy's low-level API (co-simulation and model exchange), and
the flexfmu.simulate reference they are compared with."""
from __future__ import annotations

import ctypes

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2EventInfo

from flexfmu.config import load_spacecraft
from flexfmu.cosim.participants import _log_callbacks
from flexfmu.dynamics.structure import build
from flexfmu.simulate import simulate

OK, WARNING, DISCARD, ERROR, FATAL = range(5)

# the SFU deployment of the study's B1 (3 m -> 9.7 m in 600 s from t = 0), shortened: 3 m -> 3.5 m
# in 10 s from t = 2 s, so that a 20 s run holds both breakpoints (velocity jumps)
SHORT = {"start": 2.0, "duration": 10.0, "to": 3.5}


def short_deploy_values(members=("B1", "B2")) -> dict:
    """The FMU parameters of the shortened deployment."""
    return {f"{m}.deploy_{k}": v for m in members for k, v in SHORT.items()}


def short_deploy_overrides(members=("B1", "B2")) -> dict:
    """The same as configuration overrides (flexfmu simulate --set)."""
    return {f"{m}.deploy.{k}": v for m in members for k, v in SHORT.items()}


def reference(name, overrides, stop, interval, rtol=1e-12):
    """flexfmu.simulate.simulate of the built-in ``name`` with ``overrides``."""
    sc = load_spacecraft(name, overrides=overrides)
    return simulate(build(sc), sc.orbit.to_orbit(), float(stop), output_interval=interval, rtol=rtol)


def peak_error(values, ref_column) -> float:
    """max |values - ref| / max |ref|."""
    ref_column = np.asarray(ref_column)
    return float(np.max(np.abs(np.asarray(values) - ref_column)) / np.max(np.abs(ref_column)))


def at_times(result, times):
    """Rows of an fmpy result at ``times`` (the last row at each: after the events there)."""
    return [int(np.flatnonzero(np.abs(result["time"] - t) < 1e-9)[-1]) for t in times]


class Inst:
    """One instance of a native FMU through fmpy: ``kind`` "cs" or "me"; ``status(call, ...)``
    is the fmi2Status a call returned, ``messages`` its log (status, category, message)."""

    def __init__(self, extracted, fmu, kind="cs", name="i", guid=None, logging=True):
        self.md, self.unzipdir = extracted[fmu]
        self.kind = kind
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list = []
        self._cb = _log_callbacks(self.messages, limit=None)
        cls = FMU2Slave if kind == "cs" else FMU2Model
        ident = (self.md.coSimulation if kind == "cs" else self.md.modelExchange).modelIdentifier
        self.fmu = cls(guid=self.md.guid if guid is None else guid, unzipDirectory=self.unzipdir,
                       modelIdentifier=ident, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=logging)
        self.nx = self.md.numberOfContinuousStates
        self.t = 0.0
        self.freed = False

    # values
    def vr(self, *names):
        return [self.vars[n].valueReference for n in names]

    def set(self, **values):
        for n, x in values.items():
            if self.vars[n].type == "Boolean":
                self.fmu.setBoolean(self.vr(n), [bool(x)])
            else:
                self.fmu.setReal(self.vr(n), [float(x)])

    def get(self, *names):
        return self.fmu.getReal(self.vr(*names))

    def outputs(self):
        return [v.name for v in self.md.modelVariables if v.causality == "output"]

    # calls
    def status(self, fn, *args):
        try:
            fn(*args)
        except FMICallException as e:
            return e.status
        return OK

    def call(self, method, *args):
        return self.status(getattr(self.fmu, method), *args)

    def last(self) -> str:
        return self.messages[-1][2] if self.messages else ""

    def text(self) -> str:
        return "\n".join(m for _, _, m in self.messages)

    def init(self, start=0.0, **values):
        self.fmu.setupExperiment(startTime=start)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()
        self.t = start
        return self

    def step(self, dt):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=dt)
        self.t += dt

    # model exchange
    def _ptr(self, a):
        return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def states(self):
        x = np.zeros(self.nx)
        self.fmu.getContinuousStates(self._ptr(x), self.nx)
        return x

    def set_states(self, x):
        x = np.ascontiguousarray(x, float)
        self.fmu.setContinuousStates(self._ptr(x), self.nx)

    def derivatives(self):
        dx = np.zeros(self.nx)
        self.fmu.getDerivatives(self._ptr(dx), self.nx)
        return dx

    def indicator(self):
        z = np.zeros(1)
        self.fmu.getEventIndicators(self._ptr(z), 1)
        return float(z[0])

    def new_discrete_states(self) -> fmi2EventInfo:
        info = fmi2EventInfo()
        self.fmu.fmi2NewDiscreteStates(self.fmu.component, ctypes.byref(info))
        return info

    def free(self):
        if not self.freed:
            self.freed = True
            self.fmu.fmi2FreeInstance(self.fmu.component)      # not freeInstance: no dlclose per instance


class Factory:
    """Instances made in a test, all freed at its end."""

    def __init__(self, extracted):
        self.extracted = extracted
        self.made: list[Inst] = []

    def __call__(self, fmu="sfu", kind="cs", name="i", guid=None, logging=True) -> Inst:
        self.made.append(Inst(self.extracted, fmu, kind, name, guid, logging))
        return self.made[-1]

    def close(self):
        for i in self.made:
            i.free()
