"""The equations of one spacecraft model as the spacecraft FMU uses them (embedded in every
spacecraft FMU): outputs, state-only outputs, the propagator of a step and the environment and
actuator loads' inputs and parameters, on one engine - "c", the compiled core
(:class:`flexfmu.native.Core`, the loads attached, :class:`flexfmu.propagate.Propagator`), or
"python", the reference equations (:mod:`flexfmu.dynamics.outputs`,
:class:`flexfmu.propagate.PythonPropagator`; no loads: they are evaluated in C only).
:func:`model_for` and :func:`environment_of` keep the models and their loads of a process.
"""
from __future__ import annotations

import json

import numpy as np

from flexfmu.config import loads_spacecraft
from flexfmu.dynamics.structure import build
from flexfmu.dynamics.outputs import evaluate_outputs, evaluate_state_outputs
from flexfmu.propagate import Propagator, PythonPropagator

ENGINES = ("c", "python")
CACHE_MAX = 8             # models kept per process (parameter variants of one FMU)
_MODELS: dict = {}        # (toml text, overrides) -> SystemModel, shared by the instances of a process
_ENVIRONMENTS: dict = {}  # id(model) -> (model, Environment or None): the loads resolved on a model


def _put(cache: dict, key, value):
    if len(cache) >= CACHE_MAX:
        cache.pop(next(iter(cache)))
    cache[key] = value
    return value


def model_for(toml_text: str, overrides: dict):
    """The SystemModel of the spacecraft TOML text with the configuration ``overrides`` (built once
    per process; ConfigError naming the file "spacecraft.toml" and the key)."""
    key = (toml_text, json.dumps(overrides, sort_keys=True))
    model = _MODELS.get(key)
    if model is None:
        model = _put(_MODELS, key, build(loads_spacecraft(toml_text, file="spacecraft.toml",
                                                          overrides=overrides or None)))
    return model


def environment_of(model):
    """The environment and actuator loads of ``model`` (flexfmu.loads.registry.Environment), None without."""
    hit = _ENVIRONMENTS.get(id(model))
    if hit is None or hit[0] is not model:
        from flexfmu.loads import registry

        hit = _put(_ENVIRONMENTS, id(model), (model, registry.resolve(model)))
    return hit[1]


class ModelEquations:
    """``model`` (a SystemModel) on ``engine``; ``orbit`` (a KeplerOrbit) is where the loads see
    the centre of mass; ``env`` the model's loads (``flexfmu.loads.registry.resolve(model)``:
    an Environment, None without); ``loads`` their compiled form (NativeLoads, "c" only)."""

    def __init__(self, model, engine: str, orbit, env=None):
        if engine not in ENGINES:
            raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
        self.model, self.engine, self.orbit = model, engine, orbit
        self.env = env
        self.core = self.loads = None
        if engine == "c":
            from flexfmu.native import Core

            self.core = Core(model)
            if self.env is not None:
                from flexfmu.loads.native import NativeLoads

                self.loads = NativeLoads(self.env, orbit)
                self.loads.attach(self.core)
        self._prop = None

    def set_loads(self, inputs, parameters: dict, t=None) -> None:
        """The loads' ``inputs`` (in Environment.fmu_inputs order) and ``parameters`` (packed-doubles
        offset -> value) for the next evaluations; the centre of mass on the orbit at t [s] when given."""
        if self.loads is None:
            return
        self.loads.set_inputs(list(inputs))
        for off, value in parameters.items():
            self.loads.dv[off] = value
        if t is not None:
            theta, _, _, R, _ = self.orbit.state_scalar(t)
            self.loads.set_orbit_state(theta, R)

    def parameter_problems(self, parameters: dict) -> list:
        """What is wrong with the load parameter values (offset -> value): Environment.parameter_problems."""
        if self.env is None:
            return []
        dv = np.array(self.env.packed(lambda k: 0)[1], float)
        for off, value in parameters.items():
            dv[off] = value
        return self.env.parameter_problems(dv)

    def outputs(self, t, x, inp, theta_dot, n2) -> np.ndarray:
        """Every output at (t [s], x) with the inputs ``inp`` (flexfmu.dynamics.eom.Inputs)."""
        if self.core is not None:
            return self.core.outputs(t, x, inp, theta_dot, n2)
        return np.asarray(evaluate_outputs(self.model, t, x, inp, theta_dot, n2), float)

    def state_outputs(self, t, x, theta_dot) -> np.ndarray:
        """The outputs the state alone gives (angles, rates, tips), NaN elsewhere."""
        if self.core is not None:
            return self.core.state_outputs(t, x, theta_dot)
        return evaluate_state_outputs(self.model, t, x, theta_dot)

    def propagator(self, rtol: float):
        """The propagator at ``rtol`` (>= 100 eps; rebuilt when it changes), no tumble limit: with
        loads the orbit is set (the C loop moves their centre of mass on it; theta_dot, n2 stay held)."""
        if self._prop is None or self._prop.rtol != rtol:
            if self.core is None:
                self._prop = PythonPropagator(self.model, rtol)
            else:
                self._prop = Propagator(self.model, rtol, core=self.core,
                                        orbit=self.orbit if self.loads is not None else None)
                if self.loads is not None:
                    self._prop.set_loads(self.loads)
        return self._prop
