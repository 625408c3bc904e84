"""FMI 2.0 co-simulation slave of a sampled attitude controller (pythonfmu ``Fmi2Slave``).

Built for one spacecraft (``resources/spacecraft.toml``, like the spacecraft
FMU).  Inputs: the spacecraft's Euler-form state with the spacecraft FMU's
output names (``pitch``, ``roll``, ``yaw``, each generalized coordinate,
``pitch_rate`` ..., ``<coordinate>_rate``, wheel speeds) and the set points
``pitch_ref``, ``roll_ref``, ``yaw_ref`` [rad].  Outputs ``torque_x/y/z``
[N.m] (connect to the spacecraft's ``torque_ctrl_x/y/z``).

``law`` (Integer): 0 off, 1 PD per axis (``kp_*``, ``kd_*``; defaults from the
central body inertia for a natural frequency 0.1 rad/s, damping 0.7),
2 LQR: u = u_op - K (x - x_op - x_ref) with K from the continuous algebraic
Riccati equation of :func:`flexfmu.dynamics.linear.linearize` about the
gravity-gradient equilibrium at t = 0 (weights ``q_angle``, ``q_rate``,
``q_modal``, ``q_modal_rate``, ``r_torque``); when the full model is not
stabilizable by the torques (e.g. a symmetric bending mode), the gain is
designed on the rigid libration (angles and rates) alone, with a warning.
``torque_max`` > 0 saturates each axis.  ``sample_period`` > 0: the torque is
computed from the inputs at the first communication point at or after each
sample instant t0 + k Ts and held (zero-order hold); 0: at every
communication point.  The outputs depend directly on the inputs (declared
in ``<ModelStructure>``); the spacecraft FMU has no feed-through, so a
master evaluates spacecraft -> controller -> spacecraft without a loop.
"""
from __future__ import annotations

import math
import os

_HERE = os.path.dirname(os.path.abspath(__file__))


# BOOTSTRAP: the build inlines flexfmu/fmi/bootstrap.py here (an FMU runs this before flexfmu is importable)
from flexfmu.fmi.bootstrap import _bootstrap_flexfmu  # noqa: E402
# END BOOTSTRAP
_FLEXFMU_NOTE = _bootstrap_flexfmu(_HERE)

import numpy as np  # noqa: E402

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from flexfmu.fmi.slavebase import SlaveChecks, pack_state, unpack_state  # noqa: E402

from flexfmu.config import loads_spacecraft  # noqa: E402
from flexfmu.dynamics.linear import linearize, state_names  # noqa: E402
from flexfmu.dynamics.structure import build  # noqa: E402

_STATE_KEYS = ("_t", "_t0", "_k", "_u_in", "_p", "_torque", "_initialized", "_error")


def _unit(name: str, coord_units: dict) -> str | None:
    if name in ("pitch", "roll", "yaw"):
        return "rad"
    if name in ("pitch_rate", "roll_rate", "yaw_rate") or name.endswith(".speed"):
        return "rad/s"
    if name.endswith("_rate"):
        u = coord_units.get(name[:-5])
        return None if u is None else u + "/s"
    return coord_units.get(name)


class ControllerSlave(Fmi2Slave):
    """Sampled PD / LQR attitude controller with saturation, FMI 2.0 co-simulation."""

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
    description = "Attitude controller (PD or LQR from the linear model, set points, saturation, sample period)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        res = self.resources or _HERE
        with open(os.path.join(res, "spacecraft.toml"), encoding="utf-8") as f:
            self._toml = f.read()
        sc = loads_spacecraft(self._toml, file="spacecraft.toml")
        self._sc = sc
        model = build(sc)
        self._model = model
        self.description = f"flexfmu attitude controller for spacecraft '{sc.name}' (PD / LQR, saturation, sampling)"
        self._xnames = state_names(model)
        coord_units = {c.name: ("rad" if c.kind in ("torsion", "hinge") else "m") for c in model.layout.coordinates}
        self._u_in = {n: 0.0 for n in self._xnames}
        for n in ("pitch_ref", "roll_ref", "yaw_ref"):
            self._u_in[n] = 0.0
        J = np.maximum(np.diag(np.asarray(model.I_c, float)), 1e-9)   # central body inertia, body x, y, z
        wn, zeta = 0.1, 0.7
        self._p = {"law": 1}
        meta = {"law": ("Integer", None, "control law: 0 off, 1 PD, 2 LQR", Fmi2Variability.tunable)}
        for i, a in enumerate("xyz"):
            self._p[f"kp_{a}"] = float(J[i] * wn * wn)
            meta[f"kp_{a}"] = ("Real", "N.m/rad", f"PD proportional gain about body {a}", Fmi2Variability.tunable)
        for i, a in enumerate("xyz"):
            self._p[f"kd_{a}"] = float(2 * zeta * wn * J[i])
            meta[f"kd_{a}"] = ("Real", "N.m.s/rad", f"PD derivative gain about body {a}", Fmi2Variability.tunable)
        for n, v, unit, text in (("q_angle", 1e4, "1/rad2", "LQR weight of the libration angles"),
                                 ("q_rate", 0.0, "s2/rad2", "LQR weight of the libration rates"),
                                 ("q_modal", 0.0, "1/m2", "LQR weight of the generalized coordinates"),
                                 ("q_modal_rate", 0.0, "s2/m2", "LQR weight of the generalized coordinate rates"),
                                 ("r_torque", 1.0, "1/(N.m)2", "LQR weight of the torques")):
            self._p[n] = v
            meta[n] = ("Real", unit, text, Fmi2Variability.fixed)
        self._p["torque_max"] = 0.0
        meta["torque_max"] = ("Real", "N.m", "saturation of each torque component; <= 0: none", Fmi2Variability.tunable)
        self._p["sample_period"] = 0.0
        meta["sample_period"] = ("Real", "s", "sample period; 0: sample at every communication point",
                                 Fmi2Variability.fixed)
        self._par_meta = meta
        self._t0 = self._t = 0.0
        self._k = 0
        self._torque = [0.0, 0.0, 0.0]
        self._initialized = False
        self._error = ""
        self._K = None
        self._x_op = None
        self._variables: list[dict] = []
        for n in list(self._u_in):
            ref = n.endswith("_ref")
            unit = "rad" if ref else _unit(n, coord_units)
            text = (f"set point of {n[:-4]}" if ref else f"measured {n} (connect the spacecraft output of that name)")
            self._register(Real(n, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                description=text, getter=(lambda n=n: self._u_in[n]),
                                setter=(lambda v, n=n: self._u_in.__setitem__(n, float(v)))),
                           dict(type="Real", causality="input", variability="continuous", initial=None, start=0.0,
                                unit=unit, description=text))
        for n, (typ, unit, text, var) in meta.items():
            cls = Integer if typ == "Integer" else Real
            self._register(cls(n, causality=Fmi2Causality.parameter, variability=var, initial=Fmi2Initial.exact,
                               description=text, getter=(lambda n=n: self._p[n]),
                               setter=(lambda v, n=n: self._set_par(n, v))),
                           dict(type=typ, causality="parameter", variability=var.name, initial="exact",
                                start=self._p[n], unit=unit, description=text))
        for i, a in enumerate("xyz"):
            text = f"control torque about body {a} (connect to the spacecraft's torque_ctrl_{a})"
            self._register(Real(f"torque_{a}", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
                                initial=Fmi2Initial.calculated, description=text,
                                getter=(lambda i=i: self._output(i))),
                           dict(type="Real", causality="output", variability="discrete", initial="calculated",
                                start=None, unit="N.m", description=text))
        self._check_model_description(_HERE, _FLEXFMU_NOTE)

    # ------------------------------------------------------------ variables
    def _register(self, var, meta):
        self.register_variable(var, nested=False)
        self._variables.append(dict(meta, name=var.name, valueReference=var.value_reference))

    def initial_dependencies(self) -> dict:
        deps = list(self._u_in) + list(self._p)
        return {f"torque_{a}": deps for a in "xyz"}

    def output_dependencies(self) -> dict:
        return {f"torque_{a}": list(self._u_in) for a in "xyz"}

    def _set_par(self, name, value):
        if self._initialized and self._par_meta[name][3] == Fmi2Variability.fixed:
            self.log(f"parameter {name} is fixed: the value set after initialization is ignored", Fmi2Status.warning)
            return
        self._p[name] = int(value) if self._par_meta[name][0] == "Integer" else float(value)

    # ---------------------------------------------------------------- law
    def _lqr(self):
        from scipy.linalg import solve_continuous_are

        lin = linearize(self._model, self._sc.orbit.to_orbit())
        n = self._model.layout.n
        nx = lin.A.shape[0]
        B = lin.B[:, :3]
        q = np.zeros(nx)
        q[0:3] = self._p["q_angle"]
        q[3:3 + n] = self._p["q_modal"]
        q[3 + n:6 + n] = self._p["q_rate"]
        q[6 + n:6 + 2 * n] = self._p["q_modal_rate"]
        R = self._p["r_torque"] * np.eye(3)
        try:
            P = solve_continuous_are(lin.A, B, np.diag(q), R)
            K = np.linalg.solve(R, B.T @ P)
            if not np.all(np.linalg.eigvals(lin.A - B @ K).real < 0):
                raise np.linalg.LinAlgError("closed loop not stable")
        except (np.linalg.LinAlgError, ValueError) as e:
            idx = np.r_[0:3, 3 + n:6 + n]
            Ar, Br = lin.A[np.ix_(idx, idx)], B[idx]
            P = solve_continuous_are(Ar, Br, np.diag(q[idx]), R)
            K = np.zeros((3, nx))
            K[:, idx] = np.linalg.solve(R, Br.T @ P)
            self.log(f"LQR on the full model failed ({e}); gain designed on the rigid libration", Fmi2Status.warning)
        return K, lin.x_op.copy(), lin.u_op[:3].copy()

    def _law(self):
        x = np.array([self._u_in[n] for n in self._xnames])
        ref = np.array([self._u_in["pitch_ref"], self._u_in["roll_ref"], self._u_in["yaw_ref"]])
        if not np.all(np.isfinite(x)) or not np.all(np.isfinite(ref)):
            bad = [n for n, v in self._u_in.items() if not math.isfinite(v)]
            raise ValueError("non-finite input " + ", ".join(bad))
        law = self._p["law"]
        n = self._model.layout.n
        if law == 0:
            u = np.zeros(3)
        elif law == 1:
            e = x[0:3] - ref                               # pitch (x), roll (z), yaw (y): Euler angles
            rates = x[3 + n:6 + n]
            # body axes: pitch about x (orbit normal), roll about z (local horizontal), yaw about y (local vertical)
            kp = np.array([self._p["kp_x"], self._p["kp_z"], self._p["kp_y"]])
            kd = np.array([self._p["kd_x"], self._p["kd_z"], self._p["kd_y"]])
            tau_prs = -kp * e - kd * rates
            u = np.array([tau_prs[0], tau_prs[2], tau_prs[1]])
        elif law == 2:
            dx = x - self._x_op
            dx[0:3] -= ref
            u = self._u_op - self._K @ dx
        else:
            raise ValueError(f"law = {law}: must be 0, 1 or 2")
        lim = self._p["torque_max"]
        if lim > 0:
            u = np.clip(u, -lim, lim)
        return [float(v) for v in u]

    def _output(self, i):
        self._update()
        return self._torque[i]

    def _update(self):
        """Never raises (called from getReal): a failure is logged, the torque held, and the
        next doStep returns False."""
        try:
            self._update_unsafe()
        except Exception as e:  # noqa: BLE001
            if not self._error:
                self._error = f"{self.instance_name}: control law failed at t = {self._t:.9g} s: {e}"
                self.log(self._error, Fmi2Status.error)

    def _update_unsafe(self):
        if not self._initialized or self._error:
            return
        ts = self._p["sample_period"]
        if ts <= 0:
            self._torque = self._law()
            return
        eps = 1e-9 * max(1.0, abs(self._t))
        if self._t >= self._t0 + self._k * ts - eps:
            self._torque = self._law()
            self._k = int(math.floor((self._t - self._t0) / ts + 1e-9)) + 1

    # ------------------------------------------------------------- FMI calls
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = self._t = float(start_time)

    def exit_initialization_mode(self):
        SlaveChecks._flush_notes(self)
        self._error = ""
        try:
            for n, v in self._p.items():
                if not math.isfinite(v):
                    raise ValueError(f"parameter {n} = {v!r} must be finite")
            if self._p["law"] not in (0, 1, 2):
                raise ValueError(f"parameter law = {self._p['law']!r}: must be 0 (off), 1 (PD) or 2 (LQR)")
            if self._p["sample_period"] < 0:
                raise ValueError(f"parameter sample_period = {self._p['sample_period']!r} must be >= 0")
            if self._p["r_torque"] <= 0:
                raise ValueError(f"parameter r_torque = {self._p['r_torque']!r} must be > 0")
            self._K, self._x_op, self._u_op = self._lqr() if self._p["law"] == 2 else (None, None, None)
            self._k = 0
            self._initialized = True
            self._update()
        except Exception as e:  # noqa: BLE001 - logged, never raised (see spacecraft_slave)
            self._error = f"{self.instance_name}: initialization failed at t = {self._t0:.9g} s: {e}"
            self.log(self._error, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        try:
            self._update()                       # the sample at current_time, if due
            if self._error:
                raise ValueError(f"refused: {self._error}")
            if not (math.isfinite(step_size) and step_size > 0):
                raise ValueError(f"invalid communication step {step_size!r}")
            if self._p["law"] == 2 and self._K is None:
                self._K, self._x_op, self._u_op = self._lqr()
            self._t = float(current_time) + float(step_size)
            return True
        except Exception as e:  # noqa: BLE001 - the host must not crash
            self.log(f"{self.instance_name}: doStep at t = {current_time!r} s failed: {e}", Fmi2Status.error)
            return False

    # ------------------------------------------------------------- FMU state
    def _get_fmu_state(self):
        st = {k: (dict(v) if isinstance(v, dict) else (list(v) if isinstance(v, list) else v))
              for k, v in ((k, getattr(self, k)) for k in _STATE_KEYS)}
        st["_gain"] = None if self._K is None else [self._K.tolist(), self._x_op.tolist(), self._u_op.tolist()]
        st.update(self._state_identity())
        return st

    def _set_fmu_state(self, state):
        if self._refuse_foreign_state(state):
            return
        try:
            self._set_fmu_state_unsafe(state)
        except Exception as e:  # noqa: BLE001 - never raised into pythonfmu
            self._error = f"{self.instance_name}: invalid FMU state: {e}"
            self.log(self._error, Fmi2Status.error)

    def _set_fmu_state_unsafe(self, state):
        if "_invalid" in state:
            raise ValueError(state["_invalid"])
        for k in _STATE_KEYS:
            v = state[k]
            setattr(self, k, dict(v) if isinstance(v, dict) else (list(v) if isinstance(v, list) else v))
        g = state.get("_gain")
        self._K, self._x_op, self._u_op = (None, None, None) if g is None else (np.array(g[0]), np.array(g[1]),
                                                                              np.array(g[2]))

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return pack_state(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return unpack_state(state)          # {"_invalid": why} for bytes that are not a state (never raises)
