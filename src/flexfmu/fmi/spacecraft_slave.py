"""FMI 2.0 co-simulation slave of a flexible spacecraft (pythonfmu ``Fmi2Slave``).

A thin adapter of :class:`flexfmu.fmi.model_equations.FmuEquations` (the variable tables, the
start state, the outputs, the steps): the spacecraft is ``resources/spacecraft.toml``; each
``do_step(t, dt)`` is one :meth:`FmuEquations.step` over [t, t + dt] with the inputs held
(the propagator of the compiled core the FMU carries, or, without a usable library, the Python
twin ``PythonPropagator`` with a warning; ``engine`` "c" or "python"), or with ``linear = true``
one step of the linear equations; the outputs are evaluated when first read.  Variables
(``docs/fmus.md``): the inputs and parameters declared in :mod:`flexfmu.fmi.parameters`, every
``output_specs`` name as an output (the loads' auxiliary states ``<load>.kappa_*``, ``<load>.dv_*``
last), with the dependencies measured by :mod:`flexfmu.fmi.dependencies`.  ``flexfmu build``
copies this file into the FMU under a unique module and class name with a copy of ``flexfmu``.

Failures are logged with what and the time at the status the call returns through the status
shim (``docs/fmu-status.md``): a bad parameter at ``fmi2ExitInitializationMode`` and a
non-finite input at ``fmi2DoStep`` are fmi2Error; an integrator failure or libration beyond
``tumble_limit`` is fmi2Discard.  No Python exception is let through to pythonfmu, whose 0.7
exception path releases the Python objects of the instance twice and crashes the host later.
"""
from __future__ import annotations

import os

_HERE = os.path.dirname(os.path.abspath(__file__))


# BOOTSTRAP: the build inlines flexfmu/fmi/bootstrap.py here (an FMU runs this before flexfmu is importable)
from flexfmu.fmi.bootstrap import _bootstrap_flexfmu  # noqa: E402
# END BOOTSTRAP
_FLEXFMU_NOTE = _bootstrap_flexfmu(_HERE)

import numpy as np  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from flexfmu.fmi.model_equations import FmuEquations, libration_angles, tumble_problem  # noqa: E402
from flexfmu.fmi.slavebase import Fmi2Slave, compiled_core_engine, nonfinite  # noqa: E402

_ENGINE: dict = {}        # the process's verdict on the compiled core: "engine", "note"


class SpacecraftSlave(Fmi2Slave):
    """Flexible spacecraft libration with deployment, FMI 2.0 co-simulation."""

    author = "flexfmu"
    description = "Flexible orbiting spacecraft: libration, elastic modes and deployment (flexfmu)"
    _STATE_KEYS = ("_t", "_t0", "_x", "_y", "_u", "_p", "_initialized", "_init_error", "_n_steps", "_n_rhs", "_h",
                   "_u_out", "_y_full")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        engine, self._engine_note = compiled_core_engine(_HERE, _ENGINE)   # "c" or "python"
        with open(os.path.join(self.resources or _HERE, "spacecraft.toml"), encoding="utf-8") as f:
            sc = self._sc = FmuEquations(f.read(), engine, warn=self._warn)
        self.description = f"flexfmu spacecraft '{sc.model.spacecraft.name}': {sc.model.spacecraft.description}"
        self._params = sc.parameters                # flexfmu.fmi.parameters, as the inputs
        self._u = {i.name: i.start for i in sc.inputs}
        self._p = {n: p.start for n, p in self._params.items()}
        self._t0 = self._t = 0.0
        self._initialized, self._init_error = False, ""
        self._n_steps = self._n_rhs = 0
        self._x = sc.start(self._u, self._p, self._t0)
        self._y = np.full(len(sc.specs), np.nan)
        self._y_full = True            # False: _y holds only the state-only outputs (NaN elsewhere)
        self._h = 0.0                  # last integrator step [s]: the next doStep starts from it
        self._u_out = dict(self._u)    # inputs the current outputs are evaluated with
        self._variables: list[dict] = []
        self._register_inputs(sc.inputs, "_u")
        self._register_parameters()
        for i, s in enumerate(sc.specs):
            self._register_var(s.name, "Real", "output", "continuous", unit=None if s.unit == "1" else s.unit,
                               description=s.description, getter=lambda i=i: self._output(i))
        self._check_model_description(_HERE, _FLEXFMU_NOTE)

    @property
    def engine(self) -> str:
        """The equations' engine: "c" (the compiled core) or "python" (FmuEquations.engine)."""
        return self._sc.engine

    @engine.setter
    def engine(self, value: str) -> None:
        self._sc.engine = value

    def _warn(self, msg: str) -> None:
        """What the equations use instead of what was asked (FmuEquations' ``warn``): a warning."""
        self.log(f"{self.instance_name}: {msg}", Fmi2Status.warning)

    # ----------------------------------------------------------------- dependencies (the builder's)
    def initial_dependencies(self) -> dict:
        """Output name -> the inputs and parameters its value after initialization depends on."""
        return self._sc.initial_dependencies(self._x, self._u, self._p, self._t0)

    def output_dependency_table(self) -> dict:
        """Output name -> (state indices, input names) its value depends on at fixed time."""
        return self._sc.output_dependency_table(self._x, self._u, self._p, self._t0)

    def output_dependencies(self) -> dict:
        """Output name -> the inputs it depends on directly (a co-simulation FMU lists no states)."""
        return {n: inputs for n, (_, inputs) in self.output_dependency_table().items()}

    # ----------------------------------------------------------------- parameters
    def _set_par(self, name, value):
        if not (self._initialized and name in self._sc.loads.parameters):
            return super()._set_par(name, value)
        old, self._p[name] = self._p[name], float(value)     # a tunable load parameter: checked now
        bad = self._sc.load_parameter_problems(self._p)
        if bad:                                               # the old value kept
            self._p[name] = old
            self._fail(f"{'; '.join(bad)}; not applied")

    # --------------------------------------------------------------- FMI calls
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = self._t = float(start_time)
        self._tolerance = tolerance

    def _output(self, i):
        """Output i; before the end of initialization computed from the current parameters and
        inputs (a master propagating values in initialization mode sees the right ones)."""
        if not (self._initialized or self._init_error):
            return self._sc.preview(self._u, self._p, self._t0)[i]
        # evaluated when first read after a step, with that step's inputs: the state-only
        # outputs (angles, rates, tips) cheaply, the rest (accelerations, H, energies) when read
        if self._y is None:
            self._y, self._y_full = self._sc.state_outputs(self._x, self._u_out, self._t), False
        if self._sc.needs_dynamics[i] and not self._y_full:
            self._y, self._y_full = self._sc.evaluate(self._x, self._u_out, self._p, self._t), True
        return self._y[i]

    def exit_initialization_mode(self):
        self._flush_notes()
        self._log_engine(self.engine, self._engine_note)
        self._init_error = ""
        try:
            self._sc.check(self._p)                   # non-finite values, rtol, tumble_limit, load parameters
            if nonfinite(self._u):
                raise ValueError(nonfinite(self._u))
            self._x, self._t = self._sc.initialize(self._u, self._p, self._t0, self._engine_note), self._t0
            self._y, self._y_full = self._sc.evaluate(self._x, self._u, self._p, self._t), True
            self._u_out = dict(self._u)
            self._initialized = True
            self._tolerance_note(getattr(self, "_tolerance", None), self._p["rtol"])
        except Exception as e:  # noqa: BLE001 - reported to the host (slavebase: never raised into pythonfmu)
            changed = self._sc.changed(self._p)
            self._init_error = (f"{self.instance_name}: initialization failed at t = {self._t0:.9g} s: {e}"
                                + (f"\nparameters set: {changed}" if changed else ""))
            self.log(self._init_error, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        try:
            return self._do_step(float(current_time), float(step_size))
        except Exception as e:  # noqa: BLE001 - the host must not crash
            return self._fail(f"doStep at t = {current_time!r} s failed: {type(e).__name__}: {e}")

    def _do_step(self, t, dt):
        why = self._step_refusal(t, dt, self._t)
        if not why and nonfinite(self._u):
            why = f"doStep at t = {t:.9g} s: {nonfinite(self._u)}"
        if why:
            return self._fail(why)
        r = self._sc.step(self._x, t, dt, self._u, self._p, self._h)
        self._n_rhs += r.nfev
        if not r.ok:
            return self._discard(r.message)
        self._h = r.h
        return self._accept(r.x, t + dt, r.angles, r.where)

    def _accept(self, x, t_end, angles=None, where=""):
        """The step's end state x at t_end becomes the FMU's; discard when beyond tumble_limit
        (``angles`` pitch, roll, yaw [rad]: computed from x when None)."""
        angles = libration_angles(x) if angles is None else angles
        why = tumble_problem(angles, self._p["tumble_limit"], t_end, where)
        if np.all(np.isfinite(angles[:3])):       # taken even when beyond the limit (the discarded step's end)
            self._x, self._t, self._y, self._u_out = x, t_end, None, dict(self._u)
            self._n_steps += 1
        return self._discard(why) if why else True

    # ------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        st = self._snapshot()
        st["_model_overrides"] = self._sc.overrides(self._p) if self._initialized else {}
        st["_local_model"] = self._sc.model        # not serialized: rebuilt from the overrides
        return st

    def _set_fmu_state_unsafe(self, state):
        self._restore(state)
        self._x, self._y = (None if v is None else np.array(v, dtype=float) for v in (self._x, self._y))
        model = state.get("_local_model")
        if model is not None:
            self._sc.model = model
        else:
            self._sc.configure(state["_model_overrides"])
        if self._p.get("linear") and self._initialized and self._sc.linear is None:
            self._sc.linear = self._sc.linear_stepper(self._u)
