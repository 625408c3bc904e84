"""Drive an FMU through fmpy's FMU2Slave API and capture its log messages."""
from __future__ import annotations

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from flexfmu.cosim.participants import _log_callbacks


def make_callbacks(messages: list):
    """fmi2CallbackFunctions whose logger appends (status, category, message) to ``messages``
    (the master's, which routes each instance's messages to its own list)."""
    return _log_callbacks(messages, limit=None)


class Runner:
    """One instance of an FMU: ``init(**parameters)``, ``set``, ``get``, ``step``, ``close``."""

    def __init__(self, path, instance_name="inst", unzipdir=None):
        self.md = read_model_description(str(path))
        self.unzipdir = unzipdir or extract(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list = []
        self._cb = make_callbacks(self.messages)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=instance_name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        self.t = 0.0
        self.closed = False
        self.initialized = False

    def set(self, **values):
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(value)])
            elif v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(value)])
            else:
                self.fmu.setReal([v.valueReference], [float(value)])

    def init(self, start_time=0.0, **values):
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()
        self.initialized = True
        self.t = start_time

    def get(self, *names):
        return self.fmu.getReal([self.vars[n].valueReference for n in names])

    def step(self, dt):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=dt)
        self.t += dt

    def text(self) -> str:
        return "\n".join(m for _, _, m in self.messages)

    def close(self, terminate=None):
        """fmi2Terminate (by default when ``init`` succeeded: FMI 2.0 allows it only after
        initialization), then fmi2FreeInstance."""
        if self.closed:
            return
        self.closed = True
        try:
            if terminate or (terminate is None and self.initialized):
                self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
