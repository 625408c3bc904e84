"""FMI 2.0 co-simulation slave of a sampled attitude controller (pythonfmu ``Fmi2Slave``).

Built for one spacecraft (``resources/spacecraft.toml``, like the spacecraft
FMU).  Inputs: the spacecraft's Euler-form state with the spacecraft FMU's
output names (``pitch``, ``roll``, ``yaw``, each generalized coordinate,
``pitch_rate`` ..., ``<coordinate>_rate``, wheel speeds) and the set points
``pitch_ref``, ``roll_ref``, ``yaw_ref`` [rad].  Outputs ``torque_x/y/z``
[N.m] (connect to the spacecraft's ``torque_ctrl_x/y/z``).

A thin wrapper of :mod:`flexfmu.control` (the laws, the LQR design, the sample clock):
``law`` (Integer): 0 off, 1 PD per axis (``kp_*``, ``kd_*``; defaults
:func:`flexfmu.control.pd_defaults`: the central body inertia for a natural frequency
0.1 rad/s, damping 0.7), 2 LQR: u = u_op - K (x - x_op - x_ref) with K from
:func:`flexfmu.control.lqr_design` (weights ``q_angle``, ``q_rate``, ``q_modal``,
``q_modal_rate``, ``r_torque``); when the full model is not stabilizable by the torques
(e.g. a symmetric bending mode), the gain is designed on the rigid libration (angles and
rates) alone, with a warning.  A ``[control]`` table in the spacecraft description sets
the parameters' start values (law, gains or weights, torque_max, sample_period).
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

from pythonfmu.enums import Fmi2Status  # noqa: E402

from flexfmu.fmi.slavebase import Fmi2Slave  # noqa: E402

from flexfmu.config import loads_spacecraft  # noqa: E402
from flexfmu.config.control import REFS  # noqa: E402
from flexfmu.control import Controller, LQRGain, LQRLaw, PDLaw, SampleClock, law_of, lqr_design, pd_defaults  # noqa: E402
from flexfmu.dynamics.linear import state_names  # noqa: E402
from flexfmu.dynamics.structure import build  # noqa: E402

_TUNABLE, _FIXED = "tunable", "fixed"
_LAWS = {"pd": 1, "lqr": 2}


def _unit(name: str, coord_units: dict) -> str | None:
    if name in ("pitch", "roll", "yaw"):
        return "rad"
    if name in ("pitch_rate", "roll_rate", "yaw_rate") or name.endswith(".speed"):
        return "rad/s"
    if name.endswith("_rate"):
        u = coord_units.get(name[:-5])
        return None if u is None else u + "/s"
    return coord_units.get(name)


def _parameters(model, spec) -> tuple[dict, dict]:
    """(start values, {name: (type, unit, description, variability)}) of the parameters:
    control.py's defaults, or the spacecraft's ``[control]`` table ``spec`` (None: none)."""
    pd, lqr = (law_of(spec, model) if spec is not None and spec.kind == k else None for k in ("pd", "lqr"))
    pd, lqr = pd or pd_defaults(model), lqr or LQRLaw()
    p = {"law": _LAWS[spec.kind] if spec is not None else 1}
    meta = {"law": ("Integer", None, "control law: 0 off, 1 PD, 2 LQR", _TUNABLE)}
    for g, unit, what in (("kp", "N.m/rad", "proportional"), ("kd", "N.m.s/rad", "derivative")):
        for i, a in enumerate("xyz"):
            p[f"{g}_{a}"] = float(getattr(pd, g)[i])
            meta[f"{g}_{a}"] = ("Real", unit, f"PD {what} gain about body {a}", _TUNABLE)
    for n, unit, text in (("q_angle", "1/rad2", "LQR weight of the libration angles"),
                          ("q_rate", "s2/rad2", "LQR weight of the libration rates"),
                          ("q_modal", "1/m2", "LQR weight of the generalized coordinates"),
                          ("q_modal_rate", "s2/m2", "LQR weight of the generalized coordinate rates"),
                          ("r_torque", "1/(N.m)2", "LQR weight of the torques")):
        p[n] = float(getattr(lqr, n))
        meta[n] = ("Real", unit, text, _FIXED)
    p["torque_max"] = float(spec.torque_max) if spec is not None else 0.0
    meta["torque_max"] = ("Real", "N.m", "saturation of each torque component; <= 0: none", _TUNABLE)
    p["sample_period"] = float(spec.sample_period) if spec is not None else 0.0
    meta["sample_period"] = ("Real", "s", "sample period; 0: sample at every communication point", _FIXED)
    return p, meta


class ControllerSlave(Fmi2Slave):
    """Sampled PD / LQR attitude controller with saturation, FMI 2.0 co-simulation."""

    author = "flexfmu"
    description = "Attitude controller (PD or LQR from the linear model, set points, saturation, sample period)"
    _STATE_KEYS = ("_t", "_t0", "_k", "_u_in", "_p", "_torque", "_initialized", "_error")
    _STATE_ERROR = "_error"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        res = self.resources or _HERE
        with open(os.path.join(res, "spacecraft.toml"), encoding="utf-8") as f:
            self._toml = f.read()
        sc = self._sc = loads_spacecraft(self._toml, file="spacecraft.toml")
        model = self._model = build(sc)
        self.description = f"flexfmu attitude controller for spacecraft '{sc.name}' (PD / LQR, saturation, sampling)"
        self._xnames = state_names(model)
        coord_units = {c.name: ("rad" if c.kind in ("torsion", "hinge") else "m") for c in model.layout.coordinates}
        self._u_in = {n: 0.0 for n in self._xnames + list(REFS)}
        self._p, self._par_meta = _parameters(model, getattr(sc, "control", None))
        self._t0 = self._t = 0.0
        self._k = 0
        self._torque = [0.0, 0.0, 0.0]
        self._initialized = False
        self._error = ""
        self._gain = None                                  # the LQR gain (control.LQRGain) of law 2
        self._variables: list[dict] = []
        for n in self._u_in:
            ref = n.endswith("_ref")
            unit = "rad" if ref else _unit(n, coord_units)
            text = (f"set point of {n[:-4]}" if ref else f"measured {n} (connect the spacecraft output of that name)")
            self._register_var(n, "Real", "input", "continuous", unit=unit, description=text, start=0.0,
                               getter=lambda n=n: self._u_in[n],
                               setter=lambda v, n=n: self._u_in.__setitem__(n, float(v)))
        for n, (typ, unit, text, var) in self._par_meta.items():
            self._register_var(n, typ, "parameter", var, unit=unit, description=text, start=self._p[n],
                               getter=lambda n=n: self._p[n], setter=lambda v, n=n: self._set_par(n, v))
        for i, a in enumerate("xyz"):
            self._register_var(f"torque_{a}", "Real", "output", "discrete", unit="N.m",
                               description=f"control torque about body {a} (connect to the spacecraft's torque_ctrl_{a})",
                               getter=lambda i=i: self._output(i))
        self._check_model_description(_HERE, _FLEXFMU_NOTE)

    # ------------------------------------------------------------ variables
    def initial_dependencies(self) -> dict:
        deps = list(self._u_in) + list(self._p)
        return {f"torque_{a}": deps for a in "xyz"}

    def output_dependencies(self) -> dict:
        return {f"torque_{a}": list(self._u_in) for a in "xyz"}

    def _set_par(self, name, value):
        if self._initialized and self._par_meta[name][3] == _FIXED:
            self.log(f"parameter {name} is fixed: the value set after initialization is ignored", Fmi2Status.warning)
            return
        self._p[name] = int(value) if self._par_meta[name][0] == "Integer" else float(value)

    # ---------------------------------------------------------------- law (flexfmu.control)
    def _lqr_law(self) -> LQRLaw:
        return LQRLaw(*(self._p[w] for w in LQRLaw.weights), torque_max=max(self._p["torque_max"], 0.0))

    def _lqr(self):
        """(K, x_op, u_op) of control.lqr_design with the weights (the native FMU's build-time gain)."""
        g = lqr_design(self._model, self._lqr_law(), self._sc.orbit.to_orbit())
        if g.rigid_only:
            self.log(g.note, Fmi2Status.warning)
        self._gain = g
        return g.K, g.x_op, g.u_op

    def _law(self):
        """The torque [N.m] of the current inputs and parameters (ValueError naming a bad one)."""
        bad = [n for n, v in self._u_in.items() if not math.isfinite(v)]
        if bad:
            raise ValueError("non-finite input " + ", ".join(bad))
        law, tmax = self._p["law"], max(self._p["torque_max"], 0.0)
        if law == 0:
            return [0.0, 0.0, 0.0]
        if law == 1:
            ctl = Controller(self._model, PDLaw(tuple(self._p[f"kp_{a}"] for a in "xyz"),
                                                tuple(self._p[f"kd_{a}"] for a in "xyz"), tmax), None, tuple(self._xnames))
        elif law == 2:
            if self._gain is None:
                self._lqr()
            ctl = Controller(self._model, self._lqr_law(), self._gain, tuple(self._xnames))
        else:
            raise ValueError(f"law = {law}: must be 0, 1 or 2")
        return [float(v) for v in ctl.torque([self._u_in[n] for n in self._xnames], [self._u_in[n] for n in REFS])]

    def _output(self, i):
        self._update()
        return self._torque[i]

    def _update(self):
        """The sample at the current time when due (zero-order hold between samples).  Never
        raises (called from getReal): a failure is logged, the torque held, the next doStep fails."""
        if not self._initialized or self._error:
            return
        try:
            if self._clock.due(self._t, self._k):
                self._torque = self._law()
                self._k = self._clock.next_index(self._t)
        except Exception as e:  # noqa: BLE001
            self._error = f"{self.instance_name}: control law failed at t = {self._t:.9g} s: {e}"
            self.log(self._error, Fmi2Status.error)

    # ------------------------------------------------------------- FMI calls
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = self._t = float(start_time)

    def exit_initialization_mode(self):
        self._flush_notes()
        self._error = ""
        try:
            for n, v in self._p.items():
                if not math.isfinite(v):
                    raise ValueError(f"parameter {n} = {v!r} must be finite")
            if self._p["law"] not in (0, 1, 2):
                raise ValueError(f"parameter law = {self._p['law']!r}: must be 0 (off), 1 (PD) or 2 (LQR)")
            if self._p["sample_period"] < 0:
                raise ValueError(f"parameter sample_period = {self._p['sample_period']!r} must be >= 0")
            for w in LQRLaw.weights:
                if self._p[w] < 0 or (w == "r_torque" and self._p[w] <= 0):
                    raise ValueError(f"parameter {w} = {self._p[w]!r} must be {'> 0' if w == 'r_torque' else '>= 0'}")
            self._clock = SampleClock(self._p["sample_period"], self._t0)
            self._gain = None
            if self._p["law"] == 2:
                self._lqr()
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
            self._t = float(current_time) + float(step_size)
            return True
        except Exception as e:  # noqa: BLE001 - the host must not crash
            return self._fail(f"doStep at t = {current_time!r} s failed: {e}")

    # ------------------------------------------------------------- FMU state
    def _get_fmu_state(self):
        st = self._snapshot()
        g = self._gain
        st["_gain"] = None if g is None else [g.K.tolist(), g.x_op.tolist(), g.u_op.tolist(), g.rigid_only, g.note]
        return st

    def _set_fmu_state_unsafe(self, state):
        self._restore(state)
        g = state.get("_gain")
        self._gain = None if g is None else LQRGain(np.array(g[0]), np.array(g[1]), np.array(g[2]), *g[3:])
        if self._initialized:
            self._clock = SampleClock(self._p["sample_period"], self._t0)
