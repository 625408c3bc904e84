"""FMI 2.0 co-simulation slave of a flexible spacecraft (pythonfmu ``Fmi2Slave``).

A thin layer over the kernels: the spacecraft description is the TOML file
``resources/spacecraft.toml`` of the FMU; each ``do_step(t, dt)`` integrates
the equations over [t, t + dt] in one call of the compiled core
(:meth:`flexfmu.propagate.Propagator.advance`: DOP853 in C, the tolerances of
:func:`flexfmu.simulate.absolute_tolerances`, the deployment breakpoints of
:func:`flexfmu.simulate.deployment_breakpoints` and the velocity jumps where a
constant-velocity profile starts or stops handled in the C loop, the step size
carried from one doStep to the next); the outputs come from the core
(``Core.state_outputs`` / ``Core.outputs``), evaluated when first read.  The
inputs are held constant over a step (zero-order hold).

The FMU carries the compiled library (``resources/flexfmu/native/_lib``, libc
and libm only, loaded with ctypes): it never compiles at run time.  Without a
usable library (none in the copy, a stale one, ``FLEXFMU_NATIVE=0``) the slave
logs a warning and runs today's Python path: scipy's ``solve_ivp`` (DOP853)
over :func:`flexfmu.dynamics.eom.derivative`, the same results to the
tolerance, some 100x slower.  ``engine`` ("c" or "python") says which runs.

``flexfmu build`` copies this file into the FMU under a unique module and class
name (``flexfmu_<name>_spacecraft.FlexfmuSfuSpacecraft``, ...) so that FMUs of
different spacecraft load into one process; the FMU also carries a copy of
the ``flexfmu`` package in ``resources/``.

Variables (see ``docs/fmus.md``): inputs ``torque_dist_x/y/z``,
``torque_ctrl_x/y/z`` [N.m], ``theta_dot`` [rad/s], ``mu_over_R3`` [1/s2],
``<coordinate>.Q`` generalized forces [N or N.m], ``<wheel>.torque`` [N.m];
parameters ``pitch0`` ... ``yaw_rate0``, ``<tip>0`` per tip deflection output,
``<m>.deploy_*`` per deploying member, ``stiffening``, ``rtol``,
``tumble_limit``; outputs: every :func:`flexfmu.dynamics.outputs.output_specs` name.

Environment and actuator loads (``[[environment]]``, ``[[actuators]]``, flexfmu.loads): each
load's inputs are FMU inputs ``<load>.<input>`` (the Sun direction, the density, the throttle,
the dipole, the gimbal motion) and its main parameters tunable parameters ``<load>.<parameter>``
(:meth:`flexfmu.loads.registry.Environment.fmu_inputs` / ``fmu_parameters``); they are evaluated
by the compiled core only (the Python path refuses them at initialization), with the centre of
mass on the configuration's ``[orbit]`` at every time, as ``flexfmu simulate`` (the inputs
``theta_dot`` and ``mu_over_R3`` drive the orbital frame and the gravity gradient only).
The time-table loads ``[[loads]]`` (flexfmu.loads.table) are added to the torque and
generalized-force inputs at every time, the steps cut at their break times.

Failures are logged with what and the time, at the status the call returns
through the status shim (``docs/fmu-status.md``): a bad parameter at
``fmi2ExitInitializationMode`` and a non-finite input at ``fmi2DoStep`` are
fmi2Error; an integrator failure or libration beyond ``tumble_limit`` is
fmi2Discard.  No Python exception is ever let through to pythonfmu, whose 0.7
exception path releases the Python objects of the instance twice and crashes
the host later.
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
from scipy.integrate import solve_ivp  # noqa: E402

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from flexfmu.fmi.slavebase import SlaveChecks, pack_state, unpack_state  # noqa: E402

from flexfmu.config import loads_spacecraft  # noqa: E402
from flexfmu.dynamics.attitude import dcm_to_euler, quat_to_dcm  # noqa: E402
from flexfmu.dynamics.eom import Inputs, derivative, lengths_at  # noqa: E402
from flexfmu.dynamics.invariants import velocity_jump  # noqa: E402
from flexfmu.dynamics.outputs import evaluate_outputs, evaluate_state_outputs, needs_dynamics, output_specs  # noqa: E402
from flexfmu.dynamics.structure import build  # noqa: E402
from flexfmu.simulate import MIN_RTOL, absolute_tolerances, deployment_breakpoints, initial_state  # noqa: E402

_MODEL_CACHE: dict = {}   # (toml text, overrides) -> SystemModel, shared by the instances of a process
_MODEL_CACHE_MAX = 8
_INPUTS = (
    ("torque_dist_x", "N.m", "disturbance torque on the central body, body x"),
    ("torque_dist_y", "N.m", "disturbance torque on the central body, body y"),
    ("torque_dist_z", "N.m", "disturbance torque on the central body, body z"),
    ("torque_ctrl_x", "N.m", "control torque on the central body, body x"),
    ("torque_ctrl_y", "N.m", "control torque on the central body, body y"),
    ("torque_ctrl_z", "N.m", "control torque on the central body, body z"),
    ("theta_dot", "rad/s", "orbital rate d(true anomaly)/dt (start: the configuration's orbit at t = 0)"),
    ("mu_over_R3", "1/s2", "mu / R^3 of the orbit, the gravity-gradient n^2 (start: the configuration's orbit at t = 0)"),
)
_INITIAL = (("pitch0", "pitch", "rad"), ("roll0", "roll", "rad"), ("yaw0", "yaw", "rad"),
            ("pitch_rate0", "pitch_rate", "rad/s"), ("roll_rate0", "roll_rate", "rad/s"),
            ("yaw_rate0", "yaw_rate", "rad/s"))
_DEPLOY = (("deploy_start", "start", "s", "start time of the length change"),
           ("deploy_duration", "duration", "s", "duration of the length change"),
           ("deploy_from", "from", "m", "length before the change"),
           ("deploy_to", "to", "m", "length after the change"),
           ("deploy_acceleration", "acceleration", "m/s2",
            "acceleration of a trapezoidal velocity profile; 0 = constant velocity"))
_ENGINE: dict = {}        # the process's verdict on the compiled core: "engine", "note"
_STATE_KEYS = ("_t", "_t0", "_x", "_y", "_u", "_p", "_initialized", "_init_error", "_n_steps", "_n_rhs", "_h", "_u_out", "_y_full")
_ENV_CACHE: dict = {}     # id(model) -> (model, Environment or None): the loads resolved on a model


def _environment_of(model):
    """The environment and actuator loads of ``model`` (flexfmu.loads.registry.Environment), None without."""
    hit = _ENV_CACHE.get(id(model))
    if hit is None or hit[0] is not model:
        from flexfmu.loads import registry

        if len(_ENV_CACHE) >= _MODEL_CACHE_MAX:
            _ENV_CACHE.pop(next(iter(_ENV_CACHE)))
        hit = _ENV_CACHE[id(model)] = (model, registry.resolve(model))
    return hit[1]


def _model_inputs(model) -> tuple:
    """Inputs that depend on the configuration: a generalized force per coordinate
    (``<coordinate>.Q``; N, or N.m for rotations) and a motor torque per torque-mode wheel."""
    out = []
    for c in model.layout.coordinates:
        out.append((f"{c.name}.Q", c.force_unit, f"generalized force on coordinate {c.name} ({c.kind} of {c.member}): "
                                         "actuators, thermal or other loads on the structure"))
    for w, torque_mode in zip(model.layout.wheel_names, model.wheel_torque_mode):
        if torque_mode:
            out.append((f"{w}.torque", "N.m", f"motor torque of wheel {w} about its axis (reaction on the body)"))
    return tuple(out)


class _OrbitAtStart:
    """Duck-typed orbit for :func:`flexfmu.simulate.initial_state`: the orbital
    rate at the start comes from the ``theta_dot`` input."""

    def __init__(self, theta_dot: float, n2: float):
        self._s = (0.0, theta_dot, 0.0, 0.0, n2)

    def state_scalar(self, t):
        return self._s


def _model_for(toml_text: str, overrides: dict):
    key = (toml_text, json.dumps(overrides, sort_keys=True))
    model = _MODEL_CACHE.get(key)
    if model is None:
        sc = loads_spacecraft(toml_text, file="spacecraft.toml", overrides=overrides or None)
        model = build(sc)
        if len(_MODEL_CACHE) >= _MODEL_CACHE_MAX:
            _MODEL_CACHE.pop(next(iter(_MODEL_CACHE)))
        _MODEL_CACHE[key] = model
    return model


def _embedded_library_problem() -> str:
    """Why the FMU's own flexfmu copy cannot use its compiled library ("" when it can, or when
    flexfmu is not the FMU's copy).  Checked before the core is loaded, which would compile
    a missing or stale library: an FMU must never need a compiler at run time."""
    import ctypes

    import flexfmu
    from flexfmu.native import build as native_build

    pkg = os.path.dirname(os.path.abspath(flexfmu.__file__))
    if os.path.normcase(pkg) != os.path.normcase(os.path.join(_HERE, "flexfmu")):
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


def _engine() -> tuple[str, str]:
    """("c", where the library is) or ("python", why not): decided once per process."""
    if not _ENGINE:
        from flexfmu import native
        from flexfmu.native import build as native_build

        problem = _embedded_library_problem()
        if not problem and not native.available():
            problem = f"the compiled core is not available: {native.unavailable_reason()}"
        if problem:
            _ENGINE.update(engine="python", note=problem)
        else:
            _ENGINE.update(engine="c", note=native_build.PREBUILT_DIR)
    return _ENGINE["engine"], _ENGINE["note"]


class SpacecraftSlave(Fmi2Slave):
    """Flexible spacecraft libration with deployment, FMI 2.0 co-simulation."""

    # shared with the other slaves (the pythonfmu binary needs `class X(Fmi2Slave):` literally)
    _check_model_description = SlaveChecks._check_model_description
    variable_table = SlaveChecks.variable_table
    # FMI calling rules pythonfmu does not check (logged at fmi2Error, see slavebase)
    _meta, _refuse, _type_problem = SlaveChecks._meta, SlaveChecks._refuse, SlaveChecks._type_problem
    _set_problem, _checked_set, _checked_get = SlaveChecks._set_problem, SlaveChecks._checked_set, SlaveChecks._checked_get
    get_real, get_integer, get_boolean, get_string = (SlaveChecks.get_real, SlaveChecks.get_integer,
                                                      SlaveChecks.get_boolean, SlaveChecks.get_string)
    set_real, set_integer, set_boolean, set_string = (SlaveChecks.set_real, SlaveChecks.set_integer,
                                                      SlaveChecks.set_boolean, SlaveChecks.set_string)
    _state_identity, _foreign_state = SlaveChecks._state_identity, SlaveChecks._foreign_state
    _refuse_foreign_state = SlaveChecks._refuse_foreign_state

    author = "flexfmu"
    description = "Flexible orbiting spacecraft: libration, elastic modes and deployment (flexfmu)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        res = self.resources or _HERE
        with open(os.path.join(res, "spacecraft.toml"), encoding="utf-8") as f:
            self._toml = f.read()
        model = _model_for(self._toml, {})
        sc = model.spacecraft
        self.description = f"flexfmu spacecraft '{sc.name}': {sc.description}"
        self._model = model
        self._default_model = model
        self._specs = output_specs(model)
        orbit0 = sc.orbit.to_orbit().state_scalar(0.0)
        env = _environment_of(model)
        self._orbit = sc.orbit.to_orbit()          # where the loads see the centre of mass
        self._orbit_warned = False                 # the theta_dot input left that orbit: said once
        self._load_inputs = tuple(v.name for v in env.fmu_inputs()) if env is not None else ()
        self._load_pars = {v.name: v.offset for v in env.fmu_parameters()} if env is not None else {}
        self._inputs_meta = _INPUTS + _model_inputs(model) + tuple(
            (v.name, v.unit, v.description) for v in (env.fmu_inputs() if env is not None else ()))
        # names of the Q and wheel-torque inputs in state order (resolved once: _inputs runs per doStep)
        self._q_names = tuple(f"{c.name}.Q" for c in model.layout.coordinates)
        self._wheel_names = tuple(f"{w}.torque" if tm else None
                                  for w, tm in zip(model.layout.wheel_names, model.wheel_torque_mode))
        self._u = {name: 0.0 for name, _, _ in self._inputs_meta}
        self._u["theta_dot"] = float(orbit0[1])
        self._u["mu_over_R3"] = float(orbit0[4])
        for v in (env.fmu_inputs() if env is not None else ()):
            self._u[v.name] = v.start
        # parameters: name -> value; _par_meta: name -> (override key, unit, description, variability, type)
        self._p: dict = {}
        self._par_meta: dict = {}
        ini = sc.initial
        for name, key, unit in _INITIAL:
            self._add_par(name, float(getattr(ini, key)), key, unit, f"initial libration {key} (Euler angle sequence pitch-roll-yaw relative to the orbital frame)")
        for tip in model.tips:
            member, what = tip.split(".")
            m = None if member == "Bc" else sc.member(member)
            if what == "tip":
                modes = m.modes if m is not None else sc.central.beam.modes
                direction = "y" if modes.y > 0 else "z"
            else:
                direction = what[-1]
            tips = (sc.central.beam.initial_tip if member == "Bc" else m.initial_tip)
            self._add_par(f"{tip}0", float(tips[0 if direction == "y" else 1]), f"{member}.tip_{direction}", "m",
                          f"initial elastic tip deflection of {member} along member {direction}")
        for dm in model.deploying:
            mem = sc.member(dm.name)
            pr = mem.deploy
            if pr is None:
                continue
            for name, key, unit, text in _DEPLOY:
                v = getattr(pr, {"from": "from_length", "to": "to_length"}.get(key, key))
                self._add_par(f"{dm.name}.{name}", 0.0 if v is None else float(v), f"{dm.name}.deploy.{key}", unit,
                              f"{text} of {dm.name}")
            self._add_par(f"{dm.name}.deploy_enabled", bool(pr.enabled), f"{dm.name}.deploy.enabled", None,
                          f"whether {dm.name} changes length (false: it keeps deploy_from)", typ=bool)
        beam = sc.central.beam if sc.central is not None else None
        damped = ([("Bc", beam.damping_ratio)] if beam is not None and beam.modes.total else []) + \
                 [(m.name, m.damping_ratio) for m in sc.members if m.flexible]
        for name, zeta in damped:
            self._add_par(f"{name}.damping_ratio", float(zeta), f"{name}.damping_ratio", None,
                          f"modal damping ratio of the elastic modes of {name}")
        self._add_par("linear", False, None, None,
                      "integrate the linear equations x' = A x + B u about the gravity-gradient equilibrium "
                      "(flexfmu.dynamics.linear) instead of the nonlinear ones; fixed-length configurations only",
                      typ=bool)
        self._add_par("stiffening", bool(sc.options.stiffening), "options.stiffening", None,
                      "second-degree displacement field (foreshortening, geometric stiffening)", typ=bool)
        for v in (env.fmu_parameters() if env is not None else ()):
            self._add_par(v.name, v.start, None, v.unit, v.description, variability=Fmi2Variability.tunable)
        self._add_par("rtol", 1e-9, None, None, "relative tolerance of the DOP853 integration in each step",
                      variability=Fmi2Variability.tunable)
        self._add_par("tumble_limit", math.pi / 2, None, "rad",
                      "doStep fails (discard) when |pitch|, |roll| or |yaw| exceeds this",
                      variability=Fmi2Variability.tunable)
        self._defaults = dict(self._p)
        self._t0 = 0.0
        self._t = 0.0
        self._initialized = False
        self._init_error = ""
        self._preview_key = None
        self._preview = None
        self._n_steps = 0
        self._n_rhs = 0
        self._x = initial_state(model, _OrbitAtStart(self._u["theta_dot"], self._u["mu_over_R3"]))
        self._y = np.full(len(self._specs), np.nan)
        self._y_full = True            # False: _y holds only the state-only outputs (NaN elsewhere)
        self._dyn = needs_dynamics(model)
        self._h = 0.0                  # last integrator step [s]: the next doStep starts from it
        self._lin = None               # linear model when the parameter linear is true
        self._u_out = dict(self._u)    # inputs the current outputs are evaluated with
        self._bps = []
        self._cores: dict = {}         # id(model) -> (model, Core): the compiled right-hand side and outputs
        self._prop = None              # the Propagator of the current model and rtol
        self._prop_key = None
        self.engine, self._engine_note = _engine()   # "c" (compiled core) or "python" (flexfmu.dynamics.eom)
        self._engine_logged = False
        self._variables: list[dict] = []
        self._register_all()
        self._check_model_description(_HERE, _FLEXFMU_NOTE)

    # ----------------------------------------------------------------- variables
    def _add_par(self, name, value, key, unit, description, variability=Fmi2Variability.fixed, typ=float):
        self._p[name] = value
        self._par_meta[name] = (key, unit, description, variability, typ)

    def _register(self, var, meta):
        self.register_variable(var, nested=False)
        meta = dict(meta, name=var.name, valueReference=var.value_reference)
        self._variables.append(meta)

    def _register_all(self):
        for name, unit, text in self._inputs_meta:
            self._register(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                description=text, getter=(lambda n=name: self._u[n]),
                                setter=(lambda v, n=name: self._set_input(n, v))),
                           dict(type="Real", causality="input", variability="continuous", initial=None,
                                start=self._u[name], unit=unit, description=text))
        for name, (key, unit, text, var, typ) in self._par_meta.items():
            cls = Boolean if typ is bool else Real
            self._register(cls(name, causality=Fmi2Causality.parameter, variability=var, initial=Fmi2Initial.exact,
                               description=text, getter=(lambda n=name: self._p[n]),
                               setter=(lambda v, n=name: self._set_par(n, v))),
                           dict(type="Boolean" if typ is bool else "Real", causality="parameter",
                                variability=var.name, initial="exact", start=self._p[name], unit=unit,
                                description=text))
        for i, s in enumerate(self._specs):
            unit = None if s.unit == "1" else s.unit
            self._register(Real(s.name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                initial=Fmi2Initial.calculated, description=s.description,
                                getter=(lambda i=i: self._output(i))),
                           dict(type="Real", causality="output", variability="continuous", initial="calculated",
                                start=None, unit=unit, description=s.description))

    def initial_dependencies(self) -> dict:
        """Output name -> names of the inputs and parameters its value after
        initialization depends on.  Parameters: every model parameter (an
        over-approximation); inputs: detected by perturbing each input at the
        initial state (re-deriving it for ``theta_dot``) and at a generic
        perturbed state."""
        deps_par = [n for n, m in self._par_meta.items() if m[0] is not None or n in self._load_pars]
        lay = self._model.layout
        rng = np.random.default_rng(1)
        x0 = self._x
        xg = x0 + 1e-2 * rng.standard_normal(x0.size)
        xg[lay.quaternion] /= np.linalg.norm(xg[lay.quaternion])
        u0 = dict(self._u)
        out = {s.name: list(deps_par) for s in self._specs}
        for name, _, _ in self._inputs_meta:
            u = dict(u0)
            u[name] = u0[name] * 1.5 if name in ("theta_dot", "mu_over_R3") else u0[name] + 1.0
            x1 = x0
            if name == "theta_dot":      # the initial state is defined with the theta_dot input
                x1 = initial_state(self._model, _OrbitAtStart(u["theta_dot"], u["mu_over_R3"]))
            changed = np.zeros(len(self._specs), bool)
            for xa, xb in ((x0, x1), (xg, xg)):
                a, b = self._eval(xa, u0, self._t0), self._eval(xb, u, self._t0)
                changed |= ~((a == b) | (np.isnan(a) & np.isnan(b)))
            for s, c in zip(self._specs, changed):
                if c:
                    out[s.name].append(name)
        return out

    def _set_input(self, name, value):
        self._u[name] = float(value)

    def _set_par(self, name, value):
        if self._initialized and self._par_meta[name][3] == Fmi2Variability.fixed:
            self.log(f"parameter {name} is fixed: the value set after initialization ({value!r}) is ignored",
                     Fmi2Status.warning)
            return
        if self._initialized and name in self._load_pars:      # tunable: checked now, the old value kept if bad
            old = self._p[name]
            self._p[name] = float(value)
            bad = self._load_par_problems()
            if bad:
                self._p[name] = old
                self.log(f"{self.instance_name}: {'; '.join(bad)}; not applied", Fmi2Status.error)
            return
        self._p[name] = bool(value) if self._par_meta[name][4] is bool else float(value)

    def _load_par_problems(self) -> list:
        """What is wrong with the load parameters' current values (Environment.parameter_problems)."""
        env = _environment_of(self._model)
        dv = np.array(env.packed(lambda k: 0)[1], float)
        for name, off in self._load_pars.items():
            dv[off] = self._p[name]
        return env.parameter_problems(dv)

    # ------------------------------------------------------------------ helpers
    def _error(self, msg: str) -> bool:
        """Refuse the call: logged at fmi2Error (the status shim then returns fmi2Error)."""
        self.log(f"{self.instance_name}: {msg}", Fmi2Status.error)
        return False

    def _discard(self, msg: str) -> bool:
        """The step is not accepted, logged at fmi2Discard: after an integration failure the
        state stays at the step's start; after tumbling it is at the step's end (outputs show it)."""
        self.log(f"{self.instance_name}: {msg}", Fmi2Status.discard)
        return False

    def _inputs(self, u: dict, t=None):
        """(Inputs of the equations, theta_dot, mu/R^3) from the FMU inputs ``u`` (plus the
        [[loads]] time tables at t, when given)."""
        torque = np.array([u["torque_dist_x"] + u["torque_ctrl_x"], u["torque_dist_y"] + u["torque_ctrl_y"],
                           u["torque_dist_z"] + u["torque_ctrl_z"]])
        Q = np.array([u[n] for n in self._q_names], dtype=float)
        wheel = np.array([u[n] if n else 0.0 for n in self._wheel_names], dtype=float)
        inp = Inputs(torque, Q, wheel)
        if t is not None and self._model.spacecraft.loads:
            inp = self._tables(inp).inputs_at(t)
        return inp, u["theta_dot"], u["mu_over_R3"]

    def _tables(self, base):
        """The Schedule of the [[loads]] time tables over the FMU inputs ``base`` (flexfmu.loads.schedule)."""
        from flexfmu.loads import schedule

        return schedule(self._model, self._model.spacecraft.loads, base)

    def _segments(self, t, t_end):
        """[t, t_end] cut at the break times of the [[loads]] time tables strictly inside it."""
        inner = sorted({float(b) for ld in self._model.spacecraft.loads for b in ld.breaks()
                        if t + self._eps(t) < b < t_end - self._eps(t_end)})
        edges = [t] + inner + [t_end]
        return list(zip(edges[:-1], edges[1:]))

    def _core(self):
        """The compiled core of the current model (None on the Python path), built once per model,
        with the model's environment and actuator loads attached."""
        if self.engine != "c":
            return None
        hit = self._cores.get(id(self._model))
        if hit is None or hit[0] is not self._model:
            from flexfmu.native import Core

            if len(self._cores) >= _MODEL_CACHE_MAX:
                self._cores.pop(next(iter(self._cores)))
            core, loads = Core(self._model), None
            env = _environment_of(self._model)
            if env is not None:
                from flexfmu.loads.native import NativeLoads

                loads = NativeLoads(env, self._orbit)
                loads.attach(core)
            hit = self._cores[id(self._model)] = (self._model, core, loads)
        return hit[1]

    def _loads(self, u, t=None):
        """The NativeLoads of the current model with the load inputs of ``u`` and the load parameters
        written in (and the centre of mass on the orbit at t, when given); None without loads."""
        if not self._load_inputs and not self._load_pars:
            return None
        self._core()
        loads = self._cores[id(self._model)][2]
        loads.set_inputs([u[n] for n in self._load_inputs])
        for name, off in self._load_pars.items():
            loads.dv[off] = self._p[name]
        if t is not None:
            theta, _, _, R, _ = self._orbit.state_scalar(t)
            loads.set_orbit_state(theta, R)
        return loads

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
        core = self._core()
        if core is not None:
            self._loads(u, t)
            return core.outputs(t, x, inp, thd, n2)
        return np.asarray(evaluate_outputs(self._model, t, x, inp, thd, n2), float)

    def _eval_state(self, x, t, theta_dot):
        """The outputs the state alone gives (angles, rates, tips), NaN elsewhere."""
        core = self._core()
        if core is not None:
            return core.state_outputs(t, x, theta_dot)
        return evaluate_state_outputs(self._model, t, x, theta_dot)

    def _overrides(self) -> dict:
        ov = {}
        for name, value in self._p.items():
            key = self._par_meta[name][0]
            if key is None or value == self._defaults[name]:
                continue
            if key.endswith(".deploy.acceleration") and value == 0.0:
                value = None
            ov[key] = value
        return ov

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

    def _eps(self, t):
        return 1e-9 * max(1.0, abs(t))

    def _jump(self, x, tb):
        e = self._eps(tb)
        return velocity_jump(self._model, tb, x, lengths_at(self._model, tb - e), lengths_at(self._model, tb + e))

    def _set_model(self, overrides):
        self._model = _model_for(self._toml, overrides)
        self._bps = deployment_breakpoints(self._model, math.inf)

    # --------------------------------------------------------------- FMI calls
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = float(start_time)
        self._t = self._t0
        self._tolerance = tolerance

    def _start_state(self):
        x = initial_state(self._model, _OrbitAtStart(self._u["theta_dot"], self._u["mu_over_R3"]))
        for tb, jump in self._bps:
            if jump and abs(tb - self._t0) <= self._eps(tb):
                x = self._jump(x, tb)
        return x

    def _output(self, i):
        """Output i; before the end of initialization computed from the current parameters and
        inputs (a master propagating values in initialization mode sees the right ones)."""
        if self._initialized or self._init_error:
            # evaluated when first read after a step, with that step's inputs: the state-only
            # outputs (angles, rates, tips) cheaply, the rest (accelerations, H, energies) when read
            if self._y is None:
                self._y = self._eval_state(self._x, self._t, self._u_out["theta_dot"])
                self._y_full = False
            if self._dyn[i] and not self._y_full:
                self._y = self._eval(self._x, self._u_out, self._t)
                self._y_full = True
            return self._y[i]
        key = json.dumps([self._p, self._u, self._t0], sort_keys=True, default=repr)
        if key != self._preview_key:
            self._preview_key = key
            model, bps = self._model, self._bps
            try:
                self._check_pars()
                self._set_model(self._overrides())
                self._preview = self._eval(self._start_state(), self._u, self._t0)
            except Exception:  # noqa: BLE001 - reported by exit_initialization_mode
                self._preview = np.full(len(self._specs), np.nan)
            finally:
                self._model, self._bps = model, bps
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
        SlaveChecks._flush_notes(self)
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
            self._x = self._start_state()
            self._t = self._t0
            self._lin = self._linear_model() if self._p["linear"] else None
            self._y = self._eval(self._x, self._u, self._t)
            self._y_full = True
            self._u_out = dict(self._u)
            self._initialized = True
            tol = getattr(self, "_tolerance", None)
            if tol is not None and tol != self._p["rtol"]:     # not silently: the host asked for it
                self.log(f"{self.instance_name}: the tolerance {tol!r} of fmi2SetupExperiment is not used: the "
                         f"parameter rtol = {self._p['rtol']!r} sets the integration tolerance", Fmi2Status.warning)
        except Exception as e:  # noqa: BLE001 - reported to the host
            changed = ", ".join(f"{n} = {v!r}" + (f" (override {self._par_meta[n][0]})" if self._par_meta[n][0] else "")
                                for n, v in self._p.items() if v != self._defaults[n])
            msg = (f"{self.instance_name}: initialization failed at t = {self._t0:.9g} s: {e}"
                   + (f"\nparameters set: {changed}" if changed else ""))
            # not raised: a Python exception reaching pythonfmu 0.7 releases the instance twice
            # (cleanPyObject in handle_py_exception and again in the destructor) and crashes the host
            # later; logged at fmi2Error, which the status shim returns, and every doStep refuses
            self._init_error = msg
            self.log(msg, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        try:
            return self._do_step(float(current_time), float(step_size))
        except Exception as e:  # noqa: BLE001 - the host must not crash
            return self._error(f"doStep at t = {current_time!r} s failed: {type(e).__name__}: {e}")

    def _do_step(self, t, dt):
        if self._init_error:
            return self._error(f"doStep at t = {t!r} s refused: {self._init_error}")
        if not self._initialized:
            return self._error(f"doStep at t = {t!r} s before initialization")
        if not (math.isfinite(t) and math.isfinite(dt) and dt > 0):
            return self._error(f"doStep at t = {t!r} s: invalid communication step {dt!r}")
        if abs(t - self._t) > self._eps(t):
            return self._error(f"doStep at t = {t!r} s but the FMU is at t = {self._t!r} s")
        bad = [n for n, v in self._u.items() if not math.isfinite(v)]
        if bad:
            return self._error(f"doStep at t = {t:.9g} s: non-finite input " +
                               ", ".join(f"{n} = {self._u[n]!r}" for n in bad))
        if self._p["linear"]:
            return self._linear_step(t, dt)
        if self.engine == "c":
            return self._core_step(t, dt)
        return self._python_step(t, dt)

    def _propagator(self):
        """The Propagator of the current model at the parameter rtol (rebuilt when either
        changes: rtol is tunable); no tumble limit in C: the slave checks it at the step's end."""
        rtol = self._p["rtol"]
        key = (id(self._model), rtol)
        if self._prop is None or self._prop_key != key or self._prop.model is not self._model:
            from flexfmu.propagate import Propagator

            if rtol < MIN_RTOL:                   # as scipy's solve_ivp on the Python path, not silently
                self.log(f"{self.instance_name}: parameter rtol = {rtol!r} is below 100 eps: "
                         f"{MIN_RTOL:.3g} is used", Fmi2Status.warning)
            loads = self._loads(self._u)
            # with loads the orbit is set: the C loop moves their centre of mass on it (theta_dot, n2 stay held)
            self._prop = Propagator(self._model, max(rtol, MIN_RTOL), core=self._core(),
                                    orbit=self._orbit if loads is not None else None)
            if loads is not None:
                self._prop.set_loads(loads)
            self._prop_key = key
        return self._prop

    def _core_step(self, t, dt):
        """One communication step in C: Propagator.advance with the inputs, theta_dot and
        mu/R^3 held; the breakpoints and velocity jumps inside [t, t + dt] and at its end
        are handled in the C loop (the state at t is after any jump at t)."""
        prop = self._propagator()
        self._loads(self._u)                      # this step's load inputs and parameters
        inp, thd, n2 = self._inputs(self._u)
        self._check_loads_orbit(t, thd)
        prop.step = self._h                       # the step size carried over (0: selected anew)
        t_end = t + dt
        if self._model.spacecraft.loads:          # the time tables: one call per segment between their breaks
            sched = self._tables(inp)
            x = self._x
            for a, b in self._segments(t, t_end):
                if not sched.piecewise_constant:
                    prop.set_input_rates(a, *sched.rates_on(a, b))
                r = prop.advance(x, a, b, sched.inputs_on(a, b), theta_dot=thd, n2=n2)
                self._n_rhs += r.stats.nfev
                if r.status != "ok":
                    break
                x = r.x
            prop.set_input_rates(0.0)
        else:
            r = prop.advance(self._x, t, t_end, inp, theta_dot=thd, n2=n2)
            self._n_rhs += r.stats.nfev
        if r.status != "ok" or not np.all(np.isfinite(r.x)):
            why = r.message if r.status != "ok" else "non-finite state"
            head = "integration failed at t = "
            if why.startswith(head) and ": " in why:      # the C message repeats the head: keep its reason
                why = why.split(": ", 1)[1]
            return self._discard(f"integration failed at t = {r.t:.9g} s (step from {t:.9g} s, "
                                 f"size {dt:.6g} s): {why}")
        self._h = r.stats.h_next
        return self._accept(r.x, t_end)

    def _python_step(self, t, dt):
        """One communication step on the Python path (no compiled core): scipy's DOP853 over
        eom.derivative, piecewise between the breakpoints, with the velocity jumps."""
        model = self._model
        inp, thd, n2 = self._inputs(self._u)
        rtol = self._p["rtol"]
        t_end = t + dt
        counter = [0]
        sched = self._tables(inp) if model.spacecraft.loads else None
        seg = [inp, None, 0.0]                   # the segment's inputs at its start, their rates, its start

        def rhs(tt, y):
            counter[0] += 1
            u = seg[0]
            if seg[1] is not None:              # a linear time table: the inputs move along its slope
                u = Inputs(u.torque + seg[1][0] * (tt - seg[2]), u.Q + seg[1][1] * (tt - seg[2]), u.wheel)
            return derivative(model, tt, y, u, thd, n2)[0]

        inner = [(tb, j) for tb, j in self._bps if t + self._eps(t) < tb < t_end - self._eps(t_end)]
        table_breaks = [b for _, b in self._segments(t, t_end)[:-1]] if sched is not None else []
        edges = sorted({t, t_end, *[tb for tb, _ in inner], *table_breaks})
        jumps = {tb for tb, j in inner if j}
        x = self._x
        atol = absolute_tolerances(model)
        for a, b in zip(edges[:-1], edges[1:]):
            if a in jumps:
                x = self._jump(x, a)
            if sched is not None:
                seg[:] = [sched.inputs_on(a, b), None if sched.piecewise_constant else sched.rates_on(a, b), a]
            first = min(self._h, b - a) if self._h > 0 else None
            sol = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=rtol, atol=atol, first_step=first)
            if sol.t.size > 2:         # the last step is cut at b: keep the one before as well
                self._h = float(max(sol.t[-1] - sol.t[-2], sol.t[-2] - sol.t[-3]))
            if sol.status < 0 or not np.all(np.isfinite(sol.y[:, -1])):
                t_fail = sol.t[-1] if sol.t.size else a
                self._n_rhs += counter[0]
                return self._discard(f"integration failed at t = {t_fail:.9g} s (step from {t:.9g} s, "
                                   f"size {dt:.6g} s): {sol.message}")
            x = sol.y[:, -1]
        for tb, j in self._bps:
            if j and abs(tb - t_end) <= self._eps(t_end):
                x = self._jump(x, tb)
        self._n_rhs += counter[0]
        return self._accept(x, t_end)

    def _accept(self, x, t_end):
        """The step's end state x at t_end becomes the FMU's; discard when beyond tumble_limit."""
        q = x[0:4]
        y = np.array(dcm_to_euler(quat_to_dcm(q / math.sqrt(float(q @ q)))))   # for the checks
        if not np.all(np.isfinite(y)):
            return self._discard(f"non-finite libration angles at t = {t_end:.9g} s")
        self._x, self._t, self._y, self._u_out = x, t_end, None, dict(self._u)
        self._n_steps += 1
        lim = self._p["tumble_limit"]
        for k, name in enumerate(("pitch", "roll", "yaw")):
            if abs(y[k]) > lim:
                return self._discard(f"tumbling: |{name}| = {abs(y[k]):.6g} rad exceeds tumble_limit = {lim:.6g} rad "
                                   f"at t = {t_end:.9g} s")
        return True

    # ------------------------------------------------------------ linear equations
    def _linear_model(self):
        """A, B about the gravity-gradient equilibrium of the current configuration."""
        from flexfmu.dynamics.linear import EulerForm, linearize

        if any(d.profile is not None for d in self._model.deploying):
            raise ValueError("parameter linear = true needs fixed lengths: disable the deployment "
                             "(<member>.deploy_enabled = false)")
        if self._model.spacecraft.loads:
            raise ValueError(f"parameter linear = true: the linear equations do not apply the [[loads]] time "
                             f"tables ({len(self._model.spacecraft.loads)}): drive the torque and force inputs instead")
        if self._load_inputs or self._load_pars:
            raise ValueError("parameter linear = true: the linear equations do not include the environment and "
                             f"actuator loads ({', '.join(sorted({n.split('.')[0] for n in self._load_inputs}))})")
        orbit = _OrbitAtStart(self._u["theta_dot"], self._u["mu_over_R3"])
        lin = linearize(self._model, orbit)
        form = EulerForm(self._model, self._u["theta_dot"], 0.0, self._u["mu_over_R3"])
        return {"lin": lin, "form": form, "cache": {}}

    def _euler_state(self, x):
        """Full state -> Euler-angle state of the linear model."""
        from flexfmu.dynamics.attitude import euler_rate_matrix

        lay = self._model.layout
        q = x[0:4] / math.sqrt(float(x[0:4] @ x[0:4]))
        C = quat_to_dcm(q)
        ang = np.array(dcm_to_euler(C))
        w_BO = x[4:7] - self._lin["form"].thd * C[0, :]
        rates = np.linalg.solve(euler_rate_matrix(ang[1], ang[2]), w_BO)
        return np.concatenate([ang, x[lay.p], rates, x[lay.p_dot], x[lay.wheels]])

    def _linear_step(self, t, dt):
        """Exact step of x' = A (x - x_op) + B (u - u_op) with the inputs held (matrix exponential)."""
        from scipy.linalg import expm

        L = self._lin["lin"]
        key = float(dt)
        if key not in self._lin["cache"]:
            n, m = L.A.shape[0], L.B.shape[1]
            E = np.zeros((n + m, n + m))
            E[:n, :n], E[:n, n:] = L.A * dt, L.B * dt
            F = expm(E)
            self._lin["cache"][key] = (F[:n, :n], F[:n, n:])
        Phi, Gam = self._lin["cache"][key]
        inp = self._inputs(self._u)[0]
        u = np.concatenate([inp.torque, inp.Q, inp.wheel])          # the order of linear.input_names
        xe = self._euler_state(self._x)
        xe = L.x_op + Phi @ (xe - L.x_op) + Gam @ (u - L.u_op)
        x = self._lin["form"].to_state(xe)
        t_end = t + dt
        self._x, self._t, self._y, self._u_out = x, t_end, None, dict(self._u)
        self._n_steps += 1
        lim = self._p["tumble_limit"]
        for k, name in enumerate(("pitch", "roll", "yaw")):
            if not abs(xe[k]) <= lim:
                return self._discard(f"tumbling: |{name}| = {abs(xe[k]):.6g} rad exceeds tumble_limit = {lim:.6g} rad "
                                   f"at t = {t_end:.9g} s (linear equations)")
        return True

    # ------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        st = {}
        for k in _STATE_KEYS:
            v = getattr(self, k)
            st[k] = v.copy() if isinstance(v, (np.ndarray, dict)) else v
        st["_model_overrides"] = self._overrides() if self._initialized else {}
        st["_model_obj"] = self._model
        st.update(self._state_identity())
        return st

    def _set_fmu_state(self, state):
        if self._refuse_foreign_state(state):
            return
        try:
            self._set_fmu_state_unsafe(state)
        except Exception as e:  # noqa: BLE001 - never raised into pythonfmu
            self._init_error = f"{self.instance_name}: invalid FMU state: {e}"
            self.log(self._init_error, Fmi2Status.error)

    def _set_fmu_state_unsafe(self, state):
        if "_invalid" in state:
            raise ValueError(state["_invalid"])
        for k in _STATE_KEYS:
            v = state[k]
            if k in ("_x", "_y") and v is not None:
                v = np.array(v, dtype=float)
            elif isinstance(v, dict):
                v = dict(v)
            setattr(self, k, v)
        model = state.get("_model_obj")
        if model is not None:
            self._model = model
            self._bps = deployment_breakpoints(model, math.inf)
        else:
            self._set_model(state["_model_overrides"])
        if self._p.get("linear") and self._initialized and getattr(self, "_lin", None) is None:
            self._lin = self._linear_model()

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        # json writes floats with repr: exact round trip, so a restored state is bitwise identical
        d = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in state.items() if k != "_model_obj"}
        return pack_state(d)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return unpack_state(state)          # {"_invalid": why} for bytes that are not a state (never raises)
