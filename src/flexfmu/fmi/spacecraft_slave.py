"""FMI 2.0 co-simulation slave of a flexible spacecraft (pythonfmu ``Fmi2Slave``).

A thin layer: the spacecraft description is ``resources/spacecraft.toml`` of the FMU; each
``do_step(t, dt)`` is one :meth:`flexfmu.propagate.Propagator.advance` over [t, t + dt] in the
compiled core the FMU carries (tolerances, deployment breakpoints, velocity jumps and the step
size carried between doSteps are the propagator's), the inputs held (zero-order hold); the
outputs come from the core, evaluated when first read.  Without a usable library in the FMU
(none, a stale one, ``FLEXFMU_NATIVE=0``) the slave logs a warning and steps the Python twin,
:class:`flexfmu.propagate.PythonPropagator` (the same results to the tolerance, ~100x slower);
``engine`` ("c" or "python") says which; :class:`flexfmu.fmi.model_equations.ModelEquations`
holds the model's outputs, propagator and loads on it.  ``linear = true`` steps the linear
equations (:class:`flexfmu.dynamics.linear.HeldInputStepper`).

``flexfmu build`` copies this file into the FMU under a unique module and class name
(``flexfmu_<name>_spacecraft.FlexfmuSfuSpacecraft``, ...) with a copy of the ``flexfmu``
package in ``resources/``.

Variables (``docs/fmus.md``): inputs ``torque_dist_x/y/z``, ``torque_ctrl_x/y/z`` [N.m],
``theta_dot`` [rad/s], ``mu_over_R3`` [1/s2], ``<coordinate>.Q`` [N or N.m], ``<wheel>.torque``
[N.m], the environment and actuator loads' ``<load>.<input>`` (the table of
:func:`flexfmu.fmi.parameters.spacecraft_inputs`); parameters: the table of
:func:`flexfmu.fmi.parameters.spacecraft_parameters`; outputs: every
:func:`flexfmu.dynamics.outputs.output_specs` name, each declared (``<ModelStructure><Outputs>``)
with the inputs it depends on (:meth:`SpacecraftSlave.output_dependency_table`, measured; the
native FMU adds the states).  The loads are evaluated by the compiled
core only (the Python path refuses them at initialization); the ``[[loads]]`` time tables are
added to the torque and force inputs, the steps cut at their break times.

Failures are logged with what and the time at the status the call returns through the status
shim (``docs/fmu-status.md``): a bad parameter at ``fmi2ExitInitializationMode`` and a
non-finite input at ``fmi2DoStep`` are fmi2Error; an integrator failure or libration beyond
``tumble_limit`` is fmi2Discard.  No Python exception is let through to pythonfmu, whose 0.7
exception path releases the Python objects of the instance twice and crashes the host later.
"""
from __future__ import annotations

import json
import math
import os

_HERE = os.path.dirname(os.path.abspath(__file__))


# BOOTSTRAP: the build inlines flexfmu/fmi/bootstrap.py here (an FMU runs this before flexfmu is importable)
from flexfmu.fmi.bootstrap import _bootstrap_flexfmu  # noqa: E402
# END BOOTSTRAP
_FLEXFMU_NOTE = _bootstrap_flexfmu(_HERE)

import numpy as np  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from flexfmu.fmi.slavebase import Fmi2Slave, compiled_core_engine  # noqa: E402
from flexfmu.fmi.model_equations import CACHE_MAX, ModelEquations, environment_of, model_for  # noqa: E402
from flexfmu.fmi.parameters import EquationInputs, overrides, spacecraft_inputs, spacecraft_parameters  # noqa: E402

from flexfmu.dynamics.attitude import dcm_to_euler, quat_to_dcm  # noqa: E402
from flexfmu.dynamics.linear import HeldInputStepper  # noqa: E402
from flexfmu.dynamics.outputs import needs_dynamics, output_specs  # noqa: E402
from flexfmu.orbit import HeldRates  # noqa: E402
from flexfmu.propagate import MIN_RTOL, start_state  # noqa: E402

_ENGINE: dict = {}        # the process's verdict on the compiled core: "engine", "note"


class SpacecraftSlave(Fmi2Slave):
    """Flexible spacecraft libration with deployment, FMI 2.0 co-simulation."""

    author = "flexfmu"
    description = "Flexible orbiting spacecraft: libration, elastic modes and deployment (flexfmu)"
    _STATE_KEYS = ("_t", "_t0", "_x", "_y", "_u", "_p", "_initialized", "_init_error", "_n_steps", "_n_rhs", "_h",
                   "_u_out", "_y_full")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        with open(os.path.join(self.resources or _HERE, "spacecraft.toml"), encoding="utf-8") as f:
            self._toml = f.read()
        model = self._model = model_for(self._toml, {})
        sc = model.spacecraft
        self.description = f"flexfmu spacecraft '{sc.name}': {sc.description}"
        self._specs = output_specs(model)
        env = environment_of(model)
        self._orbit = sc.orbit.to_orbit()          # where the loads see the centre of mass
        self._orbit_warned = False                 # the theta_dot input left that orbit: said once
        self._in = spacecraft_inputs(model, env)   # flexfmu.fmi.parameters, as the parameters
        self._load_inputs = tuple(i.name for i in self._in if i.role == "FFM_IN_LOAD")
        self._load_pars = {v.name: v.offset for v in env.fmu_parameters()} if env is not None else {}
        self._to_equations = EquationInputs(model, self._in)      # resolved once: _inputs runs per doStep
        self._u = {i.name: i.start for i in self._in}
        self._params = {p.name: p for p in spacecraft_parameters(model, env)}      # flexfmu.fmi.parameters
        self._p = {n: p.start for n, p in self._params.items()}
        self._t0 = self._t = 0.0
        self._initialized, self._init_error = False, ""
        self._preview_key = self._preview = None
        self._n_steps = self._n_rhs = 0
        self._x = start_state(model, self._held(self._u))
        self._y = np.full(len(self._specs), np.nan)
        self._y_full = True            # False: _y holds only the state-only outputs (NaN elsewhere)
        self._dyn = needs_dynamics(model)
        self._h = 0.0                  # last integrator step [s]: the next doStep starts from it
        self._lin = None               # HeldInputStepper when the parameter linear is true
        self._u_out = dict(self._u)    # inputs the current outputs are evaluated with
        self._eqs: dict = {}           # (id(model), engine) -> ModelEquations: outputs, propagator, loads
        self.engine, self._engine_note = compiled_core_engine(_HERE, _ENGINE)   # "c" or "python"
        self._engine_logged = False
        self._variables: list[dict] = []
        self._register_all()
        self._check_model_description(_HERE, _FLEXFMU_NOTE)

    # ----------------------------------------------------------------- variables
    def _register_all(self):
        for i in self._in:
            self._register_var(i.name, "Real", "input", "continuous", unit=i.unit, description=i.description,
                               start=i.start, getter=lambda n=i.name: self._u[n],
                               setter=lambda v, n=i.name: self._set_input(n, v))
        for name, p in self._params.items():
            self._register_var(name, p.type, "parameter", p.variability, unit=p.unit, description=p.description,
                               start=p.start, getter=lambda n=name: self._p[n],
                               setter=lambda v, n=name: self._set_par(n, v))
        for i, s in enumerate(self._specs):
            self._register_var(s.name, "Real", "output", "continuous", unit=None if s.unit == "1" else s.unit,
                               description=s.description, getter=lambda i=i: self._output(i))

    def initial_dependencies(self) -> dict:
        """Output name -> names of the inputs and parameters its value after initialization
        depends on: every model parameter (an over-approximation), and the inputs found by
        perturbing each at the initial state (re-derived for ``theta_dot``) and at a generic one."""
        deps_par = [n for n, p in self._params.items() if p.key is not None or n in self._load_pars]
        x0 = self._x
        xg = x0 + 1e-2 * np.random.default_rng(1).standard_normal(x0.size)
        xg[self._model.layout.quaternion] /= np.linalg.norm(xg[self._model.layout.quaternion])
        u0 = dict(self._u)
        out = {s.name: list(deps_par) for s in self._specs}
        for name in self._u:
            u = dict(u0, **{name: u0[name] * 1.5 if name in ("theta_dot", "mu_over_R3") else u0[name] + 1.0})
            x1 = start_state(self._model, self._held(u), self._t0) if name == "theta_dot" else x0
            changed = np.zeros(len(self._specs), bool)
            for xa, xb in ((x0, x1), (xg, xg)):
                a, b = self._eval(xa, u0, self._t0), self._eval(xb, u, self._t0)
                changed |= ~((a == b) | (np.isnan(a) & np.isnan(b)))
            for s, c in zip(self._specs, changed):
                if c:
                    out[s.name].append(name)
        return out

    def output_dependency_table(self) -> dict:
        """Output name -> (state indices, input names) its value depends on at fixed time
        (``<ModelStructure><Outputs>``: in model exchange outputs are functions of the continuous
        states and inputs).  Found by perturbing each state component and each input at one
        generic state per probe time (start, mid- and end of each deployment), the union kept:
        an output whose value does not change bit for bit does not depend on it."""
        model = self._model
        lay = model.layout
        rng = np.random.default_rng(11)
        times = {self._t0}
        for dm in model.deploying:
            if dm.profile is not None:       # a member's regimes: stowed, deploying, deployed
                p = dm.profile
                times |= {p.start + 0.5 * p.duration, p.start + p.duration + 1.0}
        names = list(self._u)
        dep_x = np.zeros((len(self._specs), lay.size), bool)
        dep_u = np.zeros((len(self._specs), len(names)), bool)

        def changed(a, b):
            return ~((a == b) | (np.isnan(a) & np.isnan(b)))

        for t in sorted(times):
            x = self._x + 0.05 * rng.standard_normal(lay.size)
            x[lay.quaternion] = [1.0, 0.02, -0.03, 0.01] + 0.01 * rng.standard_normal(4)
            x[lay.quaternion] /= np.linalg.norm(x[lay.quaternion])
            x[lay.omega] *= 0.01
            u = {n: (v or 0.1) * (1.0 + 0.1 * rng.standard_normal()) for n, v in self._u.items()}
            y0 = self._eval(x, u, t)
            for j in range(lay.size):
                xp = x.copy()
                xp[j] += 1e-4 * max(1.0, abs(x[j]))
                dep_x[:, j] |= changed(y0, self._eval(xp, u, t))
            for j, n in enumerate(names):
                dep_u[:, j] |= changed(y0, self._eval(x, dict(u, **{n: u[n] * 1.01}), t))   # u[n] != 0
        return {s.name: ([int(j) for j in np.flatnonzero(dep_x[i])], [names[j] for j in np.flatnonzero(dep_u[i])])
                for i, s in enumerate(self._specs)}

    def output_dependencies(self) -> dict:
        """Output name -> the inputs it depends on directly (the inputs of
        :meth:`output_dependency_table`; a co-simulation FMU lists no states)."""
        return {n: inputs for n, (_, inputs) in self.output_dependency_table().items()}

    def _set_input(self, name, value):
        self._u[name] = float(value)

    def _set_par(self, name, value):
        if self._initialized and self._params[name].variability == "fixed":
            self.log(f"parameter {name} is fixed: the value set after initialization ({value!r}) is ignored",
                     Fmi2Status.warning)
            return
        if self._initialized and name in self._load_pars:      # tunable: checked now, the old value kept if bad
            old, self._p[name] = self._p[name], float(value)
            bad = self._load_par_problems()
            if bad:
                self._p[name] = old
                self._fail(f"{'; '.join(bad)}; not applied")
            return
        self._p[name] = self._params[name].convert(value)

    def _load_par_problems(self) -> list:
        """What is wrong with the load parameters' current values (Environment.parameter_problems)."""
        return self._equations().parameter_problems(self._load_values())

    def _load_values(self) -> dict:
        """The load parameters: packed-doubles offset -> current value."""
        return {off: self._p[name] for name, off in self._load_pars.items()}

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _held(u: dict) -> HeldRates:
        """The orbit the equations see: the theta_dot and mu_over_R3 inputs held."""
        return HeldRates(u["theta_dot"], u["mu_over_R3"])

    def _inputs(self, u: dict, t=None):
        """(Inputs of the equations, theta_dot, mu/R^3) from the FMU inputs ``u`` (plus the
        [[loads]] time tables at t, when given)."""
        inp, thd, n2 = self._to_equations(u)
        if t is not None and self._model.spacecraft.loads:
            inp = self._tables(inp).inputs_at(t)
        return inp, thd, n2

    def _tables(self, base):
        """The Schedule of the [[loads]] time tables over the FMU inputs ``base`` (flexfmu.loads.schedule)."""
        from flexfmu.loads import schedule

        return schedule(self._model, self._model.spacecraft.loads, base)

    def _pieces(self, t, t_end, inp):
        """(a, b, inputs, rates or None) of [t, t_end] cut at the [[loads]] break times strictly inside it."""
        if not self._model.spacecraft.loads:
            return [(t, t_end, inp, None)]
        sched = self._tables(inp)
        inner = sorted({float(b) for ld in self._model.spacecraft.loads for b in ld.breaks()
                        if t + self._eps(t) < b < t_end - self._eps(t_end)})
        edges = [t] + inner + [t_end]
        return [(a, b, sched.inputs_on(a, b), None if sched.piecewise_constant else sched.rates_on(a, b))
                for a, b in zip(edges[:-1], edges[1:])]

    def _equations(self) -> ModelEquations:
        """The equations of the current model on the current engine (one per model and engine)."""
        key = (id(self._model), self.engine)
        eq = self._eqs.get(key)
        if eq is None or eq.model is not self._model:
            if len(self._eqs) >= CACHE_MAX:
                self._eqs.pop(next(iter(self._eqs)))
            eq = self._eqs[key] = ModelEquations(self._model, self.engine, self._orbit, environment_of(self._model))
        return eq

    def _with_loads(self, u, t=None) -> ModelEquations:
        """The equations with the load inputs of ``u`` and the load parameters written in (the
        centre of mass on the orbit at t, when given)."""
        eq = self._equations()
        eq.set_loads([u[n] for n in self._load_inputs], self._load_values(), t)
        return eq

    def _check_loads_orbit(self, t, theta_dot):
        """Warn once when the theta_dot input is not the rate at t of the orbit the loads see (the
        configuration's [orbit]): their centre of mass then does not follow the master's orbit."""
        if self._orbit_warned or not (self._load_inputs or self._load_pars):
            return
        rate = self._orbit.state_scalar(t)[1]
        if not abs(theta_dot - rate) <= 1e-6 * abs(rate) + 1e-12:
            self._orbit_warned = True
            self.log(f"{self.instance_name}: the input theta_dot = {theta_dot:.9g} rad/s at t = {t:.9g} s is not the "
                     f"rate {rate:.9g} rad/s of the orbit the environment and actuator loads see (the configuration's "
                     "[orbit]): their centre of mass does not follow the master's orbit", Fmi2Status.warning)

    def _eval(self, x, u, t):
        """Every output at (t, x) with the inputs u."""
        inp, thd, n2 = self._inputs(u, t)
        return self._with_loads(u, t).outputs(t, x, inp, thd, n2)

    def _eval_state(self, x, t, theta_dot):
        """The outputs the state alone gives (angles, rates, tips), NaN elsewhere."""
        return self._equations().state_outputs(t, x, theta_dot)

    def _overrides(self) -> dict:
        return overrides(self._params.values(), self._p)

    def _check_pars(self):
        bad = [f"{n} = {v!r}" for n, v in self._p.items() if isinstance(v, float) and not math.isfinite(v)]
        if bad:
            raise ValueError("non-finite parameter " + ", ".join(bad))
        if not (0.0 < self._p["rtol"] < 1.0):
            raise ValueError(f"parameter rtol = {self._p['rtol']!r}: must be in (0, 1)")
        if not self._p["tumble_limit"] > 0.0:
            raise ValueError(f"parameter tumble_limit = {self._p['tumble_limit']!r}: must be > 0")
        bad = self._load_par_problems() if self._load_pars else []
        if bad:
            raise ValueError("; ".join(bad))

    @staticmethod
    def _eps(t):
        return 1e-9 * max(1.0, abs(t))

    def _set_model(self, ov):
        self._model = model_for(self._toml, ov)

    # --------------------------------------------------------------- FMI calls
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = self._t = float(start_time)
        self._tolerance = tolerance

    def _output(self, i):
        """Output i; before the end of initialization computed from the current parameters and
        inputs (a master propagating values in initialization mode sees the right ones)."""
        if self._initialized or self._init_error:
            # evaluated when first read after a step, with that step's inputs: the state-only
            # outputs (angles, rates, tips) cheaply, the rest (accelerations, H, energies) when read
            if self._y is None:
                self._y, self._y_full = self._eval_state(self._x, self._t, self._u_out["theta_dot"]), False
            if self._dyn[i] and not self._y_full:
                self._y, self._y_full = self._eval(self._x, self._u_out, self._t), True
            return self._y[i]
        key = json.dumps([self._p, self._u, self._t0], sort_keys=True, default=repr)
        if key != self._preview_key:
            self._preview_key, model = key, self._model
            try:
                self._check_pars()
                self._set_model(self._overrides())
                self._preview = self._eval(start_state(self._model, self._held(self._u), self._t0), self._u, self._t0)
            except Exception:  # noqa: BLE001 - reported by exit_initialization_mode
                self._preview = np.full(len(self._specs), np.nan)
            finally:
                self._model = model
        return self._preview[i]

    def _log_engine(self):
        """Say once per instance which equations run (not at instantiation: pythonfmu 0.7 crashes in
        fmi2FreeInstance when a message logged in the constructor is still queued)."""
        if self._engine_logged:
            return
        self._engine_logged = True
        if self.engine == "c":
            self.log(f"{self.instance_name}: dynamics on the compiled core (flexfmu.native, library in "
                     f"{self._engine_note})")
        else:
            self.log(f"{self.instance_name}: {self._engine_note}; the Python equations (flexfmu.dynamics.eom) "
                     "are used instead: the same results to the tolerance, some 100x slower", Fmi2Status.warning)

    def exit_initialization_mode(self):
        self._flush_notes()
        self._log_engine()
        self._init_error = ""
        try:
            self._check_pars()
            bad = [n for n, v in self._u.items() if not math.isfinite(v)]
            if bad:
                raise ValueError("non-finite input " + ", ".join(f"{n} = {self._u[n]!r}" for n in bad))
            self._set_model(self._overrides())
            if (self._load_inputs or self._load_pars) and self.engine != "c":
                raise ValueError(f"the environment and actuator loads ({', '.join(self._load_inputs)}) are "
                                 f"evaluated by the compiled core only, which is not in use here ({self._engine_note})")
            self._x, self._t = start_state(self._model, self._held(self._u), self._t0), self._t0
            self._lin = self._linear_stepper() if self._p["linear"] else None
            self._y, self._y_full, self._u_out = self._eval(self._x, self._u, self._t), True, dict(self._u)
            self._initialized = True
            tol = getattr(self, "_tolerance", None)
            if tol is not None and tol != self._p["rtol"]:     # not silently: the host asked for it
                self.log(f"{self.instance_name}: the tolerance {tol!r} of fmi2SetupExperiment is not used: the "
                         f"parameter rtol = {self._p['rtol']!r} sets the integration tolerance", Fmi2Status.warning)
        except Exception as e:  # noqa: BLE001 - reported to the host
            changed = ", ".join(f"{n} = {v!r}" + (f" (override {self._params[n].key})" if self._params[n].key else "")
                                for n, v in self._p.items() if v != self._params[n].start)
            # not raised: a Python exception reaching pythonfmu 0.7 releases the instance twice
            # (cleanPyObject in handle_py_exception and again in the destructor) and crashes the host
            # later; logged at fmi2Error, which the status shim returns, and every doStep refuses
            self._init_error = (f"{self.instance_name}: initialization failed at t = {self._t0:.9g} s: {e}"
                                + (f"\nparameters set: {changed}" if changed else ""))
            self.log(self._init_error, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        try:
            return self._do_step(float(current_time), float(step_size))
        except Exception as e:  # noqa: BLE001 - the host must not crash
            return self._fail(f"doStep at t = {current_time!r} s failed: {type(e).__name__}: {e}")

    def _do_step(self, t, dt):
        if self._init_error:
            return self._fail(f"doStep at t = {t!r} s refused: {self._init_error}")
        if not self._initialized:
            return self._fail(f"doStep at t = {t!r} s before initialization")
        if not (math.isfinite(t) and math.isfinite(dt) and dt > 0):
            return self._fail(f"doStep at t = {t!r} s: invalid communication step {dt!r}")
        if abs(t - self._t) > self._eps(t):
            return self._fail(f"doStep at t = {t!r} s but the FMU is at t = {self._t!r} s")
        bad = [n for n, v in self._u.items() if not math.isfinite(v)]
        if bad:
            return self._fail(f"doStep at t = {t:.9g} s: non-finite input " +
                              ", ".join(f"{n} = {self._u[n]!r}" for n in bad))
        return self._linear_step(t, dt) if self._p["linear"] else self._step(t, dt)

    def _propagator(self):
        """The propagator of the current model and engine at the parameter rtol (tunable)."""
        rtol = self._p["rtol"]
        if rtol < MIN_RTOL and rtol != getattr(self, "_rtol_warned", None):   # clamped as scipy does, said once
            self._rtol_warned = rtol
            self.log(f"{self.instance_name}: parameter rtol = {rtol!r} is below 100 eps: "
                     f"{MIN_RTOL:.3g} is used", Fmi2Status.warning)
        return self._with_loads(self._u).propagator(max(rtol, MIN_RTOL))

    def _step(self, t, dt):
        """One communication step: one advance per [[loads]] table segment with the inputs,
        theta_dot and mu/R^3 held (the propagator handles breakpoints and jumps inside)."""
        prop = self._propagator()                 # with this step's load inputs and parameters
        inp, thd, n2 = self._inputs(self._u)
        self._check_loads_orbit(t, thd)
        prop.step = self._h                       # the step size carried over (0: selected anew)
        x, t_end = self._x, t + dt
        for a, b, u, rates in self._pieces(t, t_end, inp):
            if rates is not None:
                prop.set_input_rates(a, *rates)
            r = prop.advance(x, a, b, u, theta_dot=thd, n2=n2)
            self._n_rhs += r.stats.nfev
            if r.status != "ok":
                break
            x = r.x
        prop.set_input_rates(0.0)
        if r.status != "ok" or not np.all(np.isfinite(r.x)):
            why = r.message if r.status != "ok" else "non-finite state"
            if why.startswith("integration failed at t = ") and ": " in why:   # keep the reason, not the head
                why = why.split(": ", 1)[1]
            return self._discard(f"integration failed at t = {r.t:.9g} s (step from {t:.9g} s, "
                                 f"size {dt:.6g} s): {why}")
        self._h = r.stats.h_next
        return self._accept(r.x, t_end)

    def _accept(self, x, t_end, angles=None, where=""):
        """The step's end state x at t_end becomes the FMU's; discard when beyond tumble_limit
        (``angles`` pitch, roll, yaw [rad]: computed from x when None)."""
        if angles is None:
            q = x[0:4]
            angles = np.array(dcm_to_euler(quat_to_dcm(q / math.sqrt(float(q @ q)))))
        if not np.all(np.isfinite(angles[:3])):
            return self._discard(f"non-finite libration angles at t = {t_end:.9g} s{where}")
        self._x, self._t, self._y, self._u_out = x, t_end, None, dict(self._u)
        self._n_steps += 1
        lim = self._p["tumble_limit"]
        for k, name in enumerate(("pitch", "roll", "yaw")):
            if abs(angles[k]) > lim:
                return self._discard(f"tumbling: |{name}| = {abs(angles[k]):.6g} rad exceeds tumble_limit = "
                                     f"{lim:.6g} rad at t = {t_end:.9g} s{where}")
        return True

    # ------------------------------------------------------------ linear equations
    def _linear_stepper(self):
        """The linear equations about the gravity-gradient equilibrium of the current configuration."""
        if any(d.profile is not None for d in self._model.deploying):
            raise ValueError("parameter linear = true needs fixed lengths: disable the deployment "
                             "(<member>.deploy_enabled = false)")
        if self._model.spacecraft.loads:
            raise ValueError(f"parameter linear = true: the linear equations do not apply the [[loads]] time "
                             f"tables ({len(self._model.spacecraft.loads)}): drive the torque and force inputs instead")
        if self._load_inputs or self._load_pars:
            raise ValueError("parameter linear = true: the linear equations do not include the environment and "
                             f"actuator loads ({', '.join(sorted({n.split('.')[0] for n in self._load_inputs}))})")
        return HeldInputStepper.about_equilibrium(self._model, self._u["theta_dot"], self._u["mu_over_R3"])

    def _linear_step(self, t, dt):
        inp = self._inputs(self._u)[0]
        x, xe = self._lin.advance(self._x, dt, np.concatenate([inp.torque, inp.Q, inp.wheel]))
        return self._accept(x, t + dt, angles=xe, where=" (linear equations)")

    # ------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        st = self._snapshot()
        st["_model_overrides"] = self._overrides() if self._initialized else {}
        st["_local_model"] = self._model           # not serialized: rebuilt from the overrides
        return st

    def _set_fmu_state_unsafe(self, state):
        self._restore(state)
        self._x, self._y = (None if v is None else np.array(v, dtype=float) for v in (self._x, self._y))
        model = state.get("_local_model")
        if model is not None:
            self._model = model
        else:
            self._set_model(state["_model_overrides"])
        if self._p.get("linear") and self._initialized and self._lin is None:
            self._lin = self._linear_stepper()
