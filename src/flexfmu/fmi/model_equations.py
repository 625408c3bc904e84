"""The equations of one spacecraft model as the spacecraft FMU uses them (embedded in every
spacecraft FMU): outputs, state-only outputs, the start state, one communication step (the
propagator over the ``[[loads]]`` time-table segments, or the linear equations) and the
environment and actuator loads' inputs and parameters, on one engine - "c", the compiled core
(:class:`flexfmu.native.Core`, the loads attached, :class:`flexfmu.propagate.Propagator`), or
"python", the reference equations (:mod:`flexfmu.dynamics.outputs`,
:class:`flexfmu.propagate.PythonPropagator`; no loads: they are evaluated in C only).
:func:`model_for` and :func:`environment_of` keep the models and their loads of a process.
:class:`FmuEquations` is the spacecraft FMU's model side: its variable tables and the map from
the FMU's input and parameter values to the equations, so that the slave only registers the
variables, holds the values, calls it and reports the status.

The FMU holds theta_dot and mu / R^3 (its inputs) while the loads see the centre of mass on
the configuration's orbit (:class:`HeldOnOrbit`, as the C loop does); the loads' auxiliary
states (a thermal lag's curvature, a thruster's delta-v: ``StateLayout.aux``) are the last
states, integrated, output and carried in the FMU state like the others.
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from flexfmu.config import loads_spacecraft
from flexfmu.dynamics.attitude import dcm_to_euler, quat_to_dcm
from flexfmu.dynamics.linear import HeldInputStepper
from flexfmu.dynamics.outputs import evaluate_outputs, evaluate_state_outputs, needs_dynamics, output_specs
from flexfmu.dynamics.structure import build
from flexfmu.fmi import dependencies
from flexfmu.fmi.parameters import (EquationInputs, LoadVariables, changed_parameters, check_run_settings,
                                    overrides, spacecraft_inputs, spacecraft_parameters)
from flexfmu.loads import registry, schedule
from flexfmu.loads.envbase import context
from flexfmu.loads.native import NativeLoads
from flexfmu.native import Core
from flexfmu.propagate import (MIN_RTOL, Propagator, PythonPropagator, breakpoint_eps, deployment_breakpoints,
                               lengths_one_sided, start_state)

ENGINES = ("c", "python")
CACHE_MAX = 8             # models kept per process (parameter variants of one FMU)
_MODELS: dict = {}        # (toml text, overrides) -> SystemModel, shared by the instances of a process
_ENVIRONMENTS: dict = {}  # id(model) -> (model, Environment or None): the loads resolved on a model
ANGLES = ("pitch", "roll", "yaw")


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
        hit = _put(_ENVIRONMENTS, id(model), (model, registry.resolve(model)))
    return hit[1]


class HeldOnOrbit:
    """Duck-typed orbit of an FMU: the equations' theta_dot [rad/s] and n2 = mu / R^3 [1/s^2] held
    (the FMU inputs), the true anomaly, R and the velocity the loads see from ``orbit`` (the
    configuration's KeplerOrbit or FreeFlight): what the C loop does with loads and held rates."""

    def __init__(self, orbit, theta_dot: float, n2: float):
        self._orbit, self._thd, self._n2 = orbit, float(theta_dot), float(n2)

    def state_scalar(self, t):
        theta, _, theta_ddot, R, _ = self._orbit.state_scalar(t)
        return theta, self._thd, theta_ddot, R, self._n2

    def __getattr__(self, name):           # mu, h, e, ...: the orbit's (the loads' velocity on it)
        if name.startswith("_"):           # not the orbit's internals (and no recursion before __init__)
            raise AttributeError(name)
        return getattr(self._orbit, name)


def fmu_start_state(model, orbit, theta_dot: float, n2: float, t0: float, load_inputs: Optional[dict] = None,
                    load_parameters: Optional[dict] = None) -> np.ndarray:
    """The state at t0 [s] of the FMU with theta_dot and n2 held, after any velocity jump there;
    the loads' auxiliary states (:func:`aux_start`) at t0 on the loads' view of ``orbit``, with the
    FMU's ``load_inputs`` and ``load_parameters`` (offset -> value; None: the configuration's)."""
    held = HeldOnOrbit(orbit, theta_dot, n2)
    x = start_state(model, held, t0)
    if model.layout.n_aux:           # initial_state takes them at t = 0 with the configuration's values
        x[model.layout.aux] = aux_start(environment_of(model), x, held, t0, load_inputs or {}, load_parameters or {})
    return x


def aux_start(env, x: np.ndarray, orbit, t: float, inputs: dict, parameters: dict) -> np.ndarray:
    """The loads' auxiliary states (n_aux,) at the start t [s] from state x: each load module's
    ``aux_initial`` (a thermal lag: the quasi-static curvature) with the FMU's values of the load
    ``inputs`` (Environment.fmu_inputs offset -> value, e.g. the Sun direction) and main
    ``parameters`` (Environment.fmu_parameters offset in the packed doubles -> value, e.g. the
    curvature) in place of the configuration's.  Parameters held in a load's facets (a thrust)
    are not read by any aux_initial and are left."""
    u = np.array(env.defaults, float)
    for off, value in inputs.items():
        u[off] = value
    dv = np.array(env.packed(lambda k: 0)[1], float)
    for off, value in parameters.items():
        dv[off] = value
    ctx = context(env.model, t, x, orbit)
    out = np.zeros(env.model.layout.size)
    off = 0
    for i, ld in enumerate(env.loads):
        off += ld.facets.packed().size if ld.facets is not None else 0     # Environment.packed: facets, then par
        if ld.aux is not None:
            tuned = dataclasses.replace(ld, par=dv[off:off + len(ld.par)])
            out[ld.aux] = registry.kinds()[ld.kind][0].aux_initial(tuned, ctx, env.inputs_of(u, i))
        off += len(ld.par)
    return out[env.model.layout.aux]


def libration_angles(x: np.ndarray) -> np.ndarray:
    """(pitch, roll, yaw) [rad] of the state's quaternion q_OB (normalized)."""
    q = x[0:4]
    return np.array(dcm_to_euler(quat_to_dcm(q / math.sqrt(float(q @ q)))))


def tumble_problem(angles, limit: float, t: float, where: str = "") -> Optional[str]:
    """Why the libration ``angles`` [rad] at t [s] end the step (non-finite, or beyond ``limit``
    [rad]), None when they do not."""
    if not np.all(np.isfinite(angles[:3])):
        return f"non-finite libration angles at t = {t:.9g} s{where}"
    for k, name in enumerate(ANGLES):
        if abs(angles[k]) > limit:
            return (f"tumbling: |{name}| = {abs(angles[k]):.6g} rad exceeds tumble_limit = {limit:.6g} rad at "
                    f"t = {t:.9g} s{where}")
    return None


def linear_stepper(model, load_names, theta_dot: float, n2: float) -> HeldInputStepper:
    """The linear equations about the gravity-gradient equilibrium of ``model`` (parameter
    ``linear``); ValueError when they do not apply: a deployment, ``[[loads]]`` time tables, or
    environment and actuator loads (``load_names``: their names)."""
    if any(d.profile is not None for d in model.deploying):
        raise ValueError("parameter linear = true needs fixed lengths: disable the deployment "
                         "(<member>.deploy_enabled = false)")
    if model.spacecraft.loads:
        raise ValueError(f"parameter linear = true: the linear equations do not apply the [[loads]] time "
                         f"tables ({len(model.spacecraft.loads)}): drive the torque and force inputs instead")
    if load_names:
        raise ValueError("parameter linear = true: the linear equations do not include the environment and "
                         f"actuator loads ({', '.join(sorted(load_names))})")
    return HeldInputStepper.about_equilibrium(model, theta_dot, n2)


@dataclass(frozen=True)
class StepResult:
    """One communication step: ``ok``, the end state ``x``, the integrator step to carry ``h``
    [s], right-hand sides ``nfev``; ``message`` why not ok (the failure time and reason);
    ``angles`` (pitch, roll, yaw) [rad] at the end when the stepper gives them (the linear
    equations; None: from x), ``where`` what stepped, for the messages ("": the propagator)."""

    ok: bool
    x: np.ndarray
    h: float
    nfev: int
    message: str = ""
    angles: Optional[np.ndarray] = None
    where: str = ""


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
            self.core = Core(model)
            if self.env is not None:
                self.loads = NativeLoads(self.env, orbit)
                self.loads.attach(self.core)
        self._prop = None

    # ------------------------------------------------------------------ loads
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

    def orbit_mismatch(self, t: float, theta_dot: float) -> Optional[str]:
        """Why the held ``theta_dot`` [rad/s] at t [s] is not the rate of the orbit the loads see
        (their centre of mass then does not follow the master's orbit); None when it is."""
        rate = self.orbit.state_scalar(t)[1]
        if abs(theta_dot - rate) <= 1e-6 * abs(rate) + 1e-12:
            return None
        return (f"the input theta_dot = {theta_dot:.9g} rad/s at t = {t:.9g} s is not the rate {rate:.9g} rad/s "
                "of the orbit the environment and actuator loads see (the configuration's [orbit]): their "
                "centre of mass does not follow the master's orbit")

    # ------------------------------------------------------------------ [[loads]] time tables
    def _tables(self, base):
        """The Schedule of the [[loads]] time tables over the held inputs ``base`` (flexfmu.loads.schedule)."""
        return schedule(self.model, self.model.spacecraft.loads, base)

    def inputs_at(self, inp, t: float):
        """The equations' inputs at t [s]: the held ``inp`` plus the [[loads]] time tables."""
        return self._tables(inp).inputs_at(t) if self.model.spacecraft.loads else inp

    def pieces(self, t: float, t_end: float, inp) -> list:
        """(a, b, inputs, rates or None) of [t, t_end] cut at the [[loads]] break times strictly inside it."""
        if not self.model.spacecraft.loads:
            return [(t, t_end, inp, None)]
        sched = self._tables(inp)
        inner = sorted({float(b) for ld in self.model.spacecraft.loads for b in ld.breaks()
                        if t + _eps(t) < b < t_end - _eps(t_end)})
        edges = [t] + inner + [t_end]
        return [(a, b, sched.inputs_on(a, b), None if sched.piecewise_constant else sched.rates_on(a, b))
                for a, b in zip(edges[:-1], edges[1:])]

    # ------------------------------------------------------------------ evaluation and stepping
    def outputs(self, t, x, inp, theta_dot, n2) -> np.ndarray:
        """Every output at (t [s], x) with the inputs ``inp`` (flexfmu.dynamics.eom.Inputs); at a
        deployment breakpoint x is the state after its jump, so the profiles' right limit there."""
        lengths = self._after_breakpoint(t)
        if self.core is not None:
            return self.core.outputs(t, x, inp, theta_dot, n2, lengths)
        return np.asarray(evaluate_outputs(self.model, t, x, inp, theta_dot, n2, lengths), float)

    def _after_breakpoint(self, t: float):
        """The profiles' right limit at a deployment breakpoint within breakpoint_eps of t [s], else None."""
        for tb, _ in deployment_breakpoints(self.model, math.inf):
            if abs(tb - t) <= breakpoint_eps(tb):
                return lengths_one_sided(self.model, tb, 1.0)
        return None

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

    def step(self, x, t: float, t_end: float, inp, theta_dot: float, n2: float, rtol: float, h: float) -> StepResult:
        """[t, t_end] [s] from x: one advance per [[loads]] table segment with ``inp``, theta_dot and
        n2 held (the propagator handles breakpoints and jumps inside), starting with the step ``h``
        [s] carried from the last one (0: selected anew)."""
        prop = self.propagator(rtol)
        prop.step = h
        nfev = 0
        for a, b, u, rates in self.pieces(t, t_end, inp):
            if rates is not None:
                prop.set_input_rates(a, *rates)
            r = prop.advance(x, a, b, u, theta_dot=theta_dot, n2=n2)
            nfev += r.stats.nfev
            if r.status != "ok":
                break
            x = r.x
        prop.set_input_rates(0.0)
        if r.status == "ok" and np.all(np.isfinite(r.x)):
            return StepResult(True, r.x, r.stats.h_next, nfev)
        why = r.message if r.status != "ok" else "non-finite state"
        if why.startswith("integration failed at t = ") and ": " in why:   # keep the reason, not the head
            why = why.split(": ", 1)[1]
        return StepResult(False, r.x, h, nfev, f"integration failed at t = {r.t:.9g} s (step from {t:.9g} s, "
                                                f"size {t_end - t:.6g} s): {why}")


class EquationsCache:
    """The ModelEquations of the models an FMU instance uses (parameter variants), one per model
    and engine, the oldest dropped past CACHE_MAX; ``orbit`` where the loads see the CM."""

    def __init__(self, orbit):
        self.orbit = orbit
        self._eqs: dict = {}

    def get(self, model, engine: str) -> ModelEquations:
        key = (id(model), engine)
        eq = self._eqs.get(key)
        if eq is None or eq.model is not model:
            eq = _put(self._eqs, key, ModelEquations(model, engine, self.orbit, environment_of(model)))
        return eq


def _eps(t: float) -> float:
    """Half-width [s] of a break time: 1e-9 max(1, |t|) (simulate's)."""
    return 1e-9 * max(1.0, abs(t))


class FmuEquations:
    """The spacecraft FMU's model side: the spacecraft TOML text ``toml_text`` (the FMU's
    spacecraft.toml) built as ``model`` with the overrides of the parameter values last applied
    (:meth:`configure`), on ``engine`` ("c" or "python"); its variable tables ``inputs`` and
    ``parameters`` (name -> Parameter, :mod:`flexfmu.fmi.parameters`), ``specs`` the outputs,
    ``loads`` the environment and actuator loads' variables; ``linear`` the linear equations'
    stepper when the parameter linear is true (set by :meth:`initialize`).  Everywhere ``u`` is
    the FMU input values and ``p`` the parameter values (name -> value), which the slave holds;
    ``warn(message)`` says what is used instead of what was asked (once each)."""

    def __init__(self, toml_text: str, engine: str, warn: Callable[[str], None]):
        if engine not in ENGINES:
            raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
        self.toml, self.engine, self._warn = toml_text, engine, warn
        model = self.model = model_for(toml_text, {})
        env = environment_of(model)
        self.orbit = model.spacecraft.orbit.to_orbit()      # where the loads see the centre of mass
        self.specs = output_specs(model)
        self.needs_dynamics = needs_dynamics(model)
        self.inputs = spacecraft_inputs(model, env)
        self.parameters = {p.name: p for p in spacecraft_parameters(model, env)}
        self.loads = LoadVariables(env, self.inputs)
        self._to_equations = EquationInputs(model, self.inputs)    # resolved once: step runs per doStep
        self._eqs = EquationsCache(self.orbit)    # per model and engine: outputs, propagator, loads
        self.linear: Optional[HeldInputStepper] = None
        self._preview_key = self._preview = None
        self._rtol_warned = None                  # the rtol below 100 eps last said
        self._orbit_warned = False                # the theta_dot input left the loads' orbit: said once

    # ------------------------------------------------------------------ the model of the parameters
    def configure(self, ov: dict) -> None:
        """The model with the configuration overrides ``ov`` (model_for: built once per process)."""
        self.model = model_for(self.toml, ov)

    def overrides(self, p: dict) -> dict:
        """The configuration overrides of the parameter values ``p`` (parameters.overrides)."""
        return overrides(self.parameters.values(), p)

    def changed(self, p: dict) -> str:
        """The parameter values of ``p`` that differ from their start (parameters.changed_parameters)."""
        return changed_parameters(self.parameters.values(), p)

    def load_parameter_problems(self, p: dict) -> list:
        """What is wrong with the load parameters' values in ``p`` (ModelEquations.parameter_problems)."""
        loads = self.loads.parameter_values(p)
        return self.equations().parameter_problems(loads) if loads else []

    def check(self, p: dict) -> None:
        """ValueError naming what is wrong with the parameter values ``p``: non-finite values,
        rtol, tumble_limit (parameters.check_run_settings), the load parameters."""
        check_run_settings(p)
        bad = self.load_parameter_problems(p)
        if bad:
            raise ValueError("; ".join(bad))

    def initialize(self, u: dict, p: dict, t0: float, engine_note: str) -> np.ndarray:
        """The state at t0 [s] of the model of ``p`` (applied) with the inputs ``u`` held, and the
        linear stepper when ``p["linear"]``; ValueError when the loads need the compiled core and
        it is not in use (``engine_note``: why not) or the linear equations do not apply."""
        self.configure(self.overrides(p))
        if self.loads and self.engine != "c":
            raise ValueError(f"the environment and actuator loads ({', '.join(self.loads.inputs)}) are "
                             f"evaluated by the compiled core only, which is not in use here ({engine_note})")
        x = self.start(u, p, t0)
        self.linear = self.linear_stepper(u) if p["linear"] else None
        return x

    def linear_stepper(self, u: dict) -> HeldInputStepper:
        """The linear equations about the gravity-gradient equilibrium of the current configuration
        at the orbit inputs of ``u`` (:func:`linear_stepper`: ValueError when they do not apply)."""
        return linear_stepper(self.model, self.loads.names(), u["theta_dot"], u["mu_over_R3"])

    # ------------------------------------------------------------------ evaluation
    def equations(self) -> ModelEquations:
        """The equations of the current model on the current engine."""
        return self._eqs.get(self.model, self.engine)

    def with_loads(self, u: dict, p: dict, t=None) -> ModelEquations:
        """The equations with the load inputs of ``u`` and the load parameters of ``p`` written in
        (the centre of mass on the orbit at t [s], when given)."""
        eq = self.equations()
        eq.set_loads(self.loads.input_values(u), self.loads.parameter_values(p), t)
        return eq

    def start(self, u: dict, p: dict, t0: float) -> np.ndarray:
        """The state at t0 [s] with the theta_dot and mu_over_R3 inputs of ``u`` held (the loads'
        auxiliary states from their inputs in ``u`` and the load parameters of ``p``)."""
        return fmu_start_state(self.model, self.orbit, u["theta_dot"], u["mu_over_R3"], t0,
                               self.loads.input_offsets(u), self.loads.parameter_values(p))

    def evaluate(self, x: np.ndarray, u: dict, p: dict, t: float) -> np.ndarray:
        """Every output at (t [s], x) with the FMU inputs ``u`` (and the [[loads]] time tables at t)."""
        inp, thd, n2 = self._to_equations(u)
        eq = self.with_loads(u, p, t)
        return eq.outputs(t, x, eq.inputs_at(inp, t), thd, n2)

    def state_outputs(self, x: np.ndarray, u: dict, t: float) -> np.ndarray:
        """The outputs the state alone gives (angles, rates, tips) at t [s], NaN elsewhere."""
        return self.equations().state_outputs(t, x, u["theta_dot"])

    def preview(self, u: dict, p: dict, t0: float) -> np.ndarray:
        """Every output at the start t0 [s] of the parameter values ``p`` and inputs ``u`` before
        initialization (what a master propagating values in initialization mode reads; NaN when
        they are bad: initialization says why); the model is left as it was, the last one kept."""
        key = json.dumps([p, u, t0], sort_keys=True, default=repr)
        if key != self._preview_key:
            self._preview_key, model = key, self.model
            try:
                self.check(p)
                self.configure(self.overrides(p))
                self._preview = self.evaluate(self.start(u, p, t0), u, p, t0)
            except Exception:  # noqa: BLE001 - reported by the initialization
                self._preview = np.full(len(self.specs), np.nan)
            finally:
                self.model = model
        return self._preview

    # ------------------------------------------------------------------ stepping
    def rtol(self, p: dict) -> float:
        """The parameter rtol (tunable), clamped to 100 eps as scipy does, said once."""
        rtol = p["rtol"]
        if rtol < MIN_RTOL and rtol != self._rtol_warned:
            self._rtol_warned = rtol
            self._warn(f"parameter rtol = {rtol!r} is below 100 eps: {MIN_RTOL:.3g} is used")
        return max(rtol, MIN_RTOL)

    def propagator(self, u: dict, p: dict):
        """The propagator of the current model and engine at the parameter rtol."""
        return self.with_loads(u, p).propagator(self.rtol(p))

    def step(self, x: np.ndarray, t: float, dt: float, u: dict, p: dict, h: float) -> StepResult:
        """The communication step [t, t + dt] [s] from x with the inputs ``u`` held: the linear
        equations when ``p["linear"]``, else :meth:`ModelEquations.step` at the parameter rtol
        from the integrator step ``h`` [s] carried from the last one."""
        inp, thd, n2 = self._to_equations(u)
        if p["linear"]:
            x1, angles = self.linear.advance(x, dt, np.concatenate([inp.torque, inp.Q, inp.wheel]))
            return StepResult(True, x1, h, 0, angles=angles, where=" (linear equations)")
        rtol = self.rtol(p)
        eq = self.with_loads(u, p)            # this step's load inputs and parameters
        self._check_loads_orbit(eq, t, thd)
        return eq.step(x, t, t + dt, inp, thd, n2, rtol, h)

    def _check_loads_orbit(self, eq: ModelEquations, t: float, theta_dot: float) -> None:
        """Warn once when theta_dot leaves the orbit the loads see (ModelEquations.orbit_mismatch)."""
        if self._orbit_warned or not self.loads:
            return
        why = eq.orbit_mismatch(t, theta_dot)
        if why:
            self._orbit_warned = True
            self._warn(why)

    # ------------------------------------------------------------------ dependencies (the builder's)
    def initial_dependencies(self, x0: np.ndarray, u0: dict, p: dict, t0: float) -> dict:
        """Output name -> the inputs and parameters its value after initialization depends on
        (dependencies.initial_dependencies from the start state x0 at t0 [s])."""
        pars = [n for n, q in self.parameters.items() if q.key is not None or n in self.loads.parameters]
        return dependencies.initial_dependencies([s.name for s in self.specs],
                                                 lambda x, u, t: self.evaluate(x, u, p, t),
                                                 lambda u: self.start(u, p, t0), x0, dict(u0), t0, pars)

    def output_dependency_table(self, x0: np.ndarray, u0: dict, p: dict, t0: float) -> dict:
        """Output name -> (state indices, input names) its value depends on at fixed time
        (dependencies.output_dependency_table about x0 at t0 [s])."""
        return dependencies.output_dependency_table(self.model, [s.name for s in self.specs],
                                                    lambda x, u, t: self.evaluate(x, u, p, t), x0, u0, t0)
