"""The spacecraft FMU's parameters and inputs, declared once (embedded in every spacecraft FMU).

:func:`spacecraft_parameters` lists, for one model, every parameter of the spacecraft FMU
with its start value, the configuration override key it sets (``None``: a run setting the
slave applies itself, e.g. ``rtol``), unit, description, variability, type and the role
of the native FMU (``flexfmu.fmi.native_build``: the ``FFM_PAR_*`` constant, its index and
value check).  The pythonfmu slave (``spacecraft_slave.py``) registers exactly these and
turns the changed ones into overrides (:func:`overrides`); the native builder maps the
same names to its roles, so both FMU kinds get the same parameters from this one table.
:func:`spacecraft_inputs` does the same for the inputs (name, unit, description, start, native
``FFM_IN_*`` role and index).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Union

import numpy as np

from flexfmu.dynamics.eom import Inputs

VARIABILITIES = ("fixed", "tunable")
TYPES = ("Real", "Boolean")

INITIAL = (("pitch0", "pitch", "rad"), ("roll0", "roll", "rad"), ("yaw0", "yaw", "rad"),
           ("pitch_rate0", "pitch_rate", "rad/s"), ("roll_rate0", "roll_rate", "rad/s"),
           ("yaw_rate0", "yaw_rate", "rad/s"))
# (parameter suffix, key under <member>.deploy, Deployment attribute, unit, native role, description)
DEPLOY = (("deploy_start", "start", "start", "s", "FFM_PAR_DEPLOY_START", "start time of the length change"),
          ("deploy_duration", "duration", "duration", "s", "FFM_PAR_DEPLOY_DURATION",
           "duration of the length change"),
          ("deploy_from", "from", "from_length", "m", "FFM_PAR_DEPLOY_FROM", "length before the change"),
          ("deploy_to", "to", "to_length", "m", "FFM_PAR_DEPLOY_TO", "length after the change"),
          ("deploy_acceleration", "acceleration", "acceleration", "m/s2", "FFM_PAR_DEPLOY_ACCEL",
           "acceleration of a trapezoidal velocity profile; 0 = constant velocity"))
LOAD_CHECKS = {"": "FFM_CHECK_FINITE", "nonneg": "FFM_CHECK_NONNEG", "unit": "FFM_CHECK_UNIT"}


@dataclass(frozen=True)
class Parameter:
    """One FMU parameter: ``start`` (float, or bool for type "Boolean"), ``key`` the
    configuration override it sets (None: none), ``unit`` (None: dimensionless), ``role`` /
    ``index`` / ``check`` its native-FMU role; ``none_at_zero``: the value 0 overrides the
    key with None (the trapezoid acceleration's "constant velocity")."""

    name: str
    start: Union[float, bool]
    key: Optional[str]
    unit: Optional[str]
    description: str
    variability: str = "fixed"
    type: str = "Real"
    role: str = ""
    index: int = 0
    check: str = "FFM_CHECK_FINITE"
    none_at_zero: bool = False

    def __post_init__(self):
        if self.variability not in VARIABILITIES:
            raise ValueError(f"parameter {self.name}: variability {self.variability!r} is not one of {VARIABILITIES}")
        if self.type not in TYPES:
            raise ValueError(f"parameter {self.name}: type {self.type!r} is not one of {TYPES}")
        if not isinstance(self.start, bool if self.type == "Boolean" else float):
            raise ValueError(f"parameter {self.name}: start {self.start!r} is not a {self.type}")
        if not self.role.startswith("FFM_PAR_"):
            raise ValueError(f"parameter {self.name}: role {self.role!r} is not a native FFM_PAR_* role")

    def convert(self, value) -> Union[float, bool]:
        """``value`` as this parameter's Python type."""
        return bool(value) if self.type == "Boolean" else float(value)


def _tip_parameters(model) -> list:
    """``<tip>0`` per tip deflection output: initial deflection of the member's tip along the
    member y or z axis (the bending direction of a ``.tip`` output is y when it has y modes)."""
    sc, out = model.spacecraft, []
    for j, tip in enumerate(model.tips):
        member, what = tip.split(".")
        m = None if member == "Bc" else sc.member(member)
        if what == "tip":
            modes = m.modes if m is not None else sc.central.beam.modes
            direction = "y" if modes.y > 0 else "z"
        else:
            direction = what[-1]
        tips = sc.central.beam.initial_tip if member == "Bc" else m.initial_tip
        out.append(Parameter(f"{tip}0", float(tips[0 if direction == "y" else 1]), f"{member}.tip_{direction}", "m",
                             f"initial elastic tip deflection of {member} along member {direction}",
                             role="FFM_PAR_TIP", index=j))
    return out


def _deploy_parameters(model) -> list:
    """The deployment profile of each deploying member with one (index: its place in model.deploying)."""
    sc, out = model.spacecraft, []
    for d, dm in enumerate(model.deploying):
        pr = sc.member(dm.name).deploy
        if pr is None:
            continue
        for suffix, key, attr, unit, role, text in DEPLOY:
            v = getattr(pr, attr)
            out.append(Parameter(f"{dm.name}.{suffix}", 0.0 if v is None else float(v), f"{dm.name}.deploy.{key}",
                                 unit, f"{text} of {dm.name}", role=role, index=d,
                                 none_at_zero=key == "acceleration"))
        out.append(Parameter(f"{dm.name}.deploy_enabled", bool(pr.enabled), f"{dm.name}.deploy.enabled", None,
                             f"whether {dm.name} changes length (false: it keeps deploy_from)", type="Boolean",
                             role="FFM_PAR_DEPLOY_ENABLED", index=d))
    return out


def _damping_parameters(model) -> list:
    """A modal damping ratio per flexible member (the central beam first, when it has modes)."""
    sc = model.spacecraft
    beam = sc.central.beam if sc.central is not None else None
    damped = ([("Bc", beam.damping_ratio)] if beam is not None and beam.modes.total else []) + \
             [(m.name, m.damping_ratio) for m in sc.members if m.flexible]
    return [Parameter(f"{name}.damping_ratio", float(zeta), f"{name}.damping_ratio", None,
                      f"modal damping ratio of the elastic modes of {name}", role="FFM_PAR_DAMPING", index=g)
            for g, (name, zeta) in enumerate(damped)]


def spacecraft_parameters(model, env=None) -> tuple:
    """Every parameter of the spacecraft FMU of ``model`` (a SystemModel), in registration
    order; ``env`` its environment and actuator loads (flexfmu.loads.registry.Environment, or
    None), whose main parameters are tunable FMU parameters."""
    sc = model.spacecraft
    ini = sc.initial
    pars = [Parameter(name, float(getattr(ini, key)), key, unit,
                      f"initial libration {key} (Euler angle sequence pitch-roll-yaw relative to the orbital frame)",
                      role="FFM_PAR_INITIAL", index=i) for i, (name, key, unit) in enumerate(INITIAL)]
    pars += _tip_parameters(model) + _deploy_parameters(model) + _damping_parameters(model)
    pars.append(Parameter("linear", False, None, None,
                          "integrate the linear equations x' = A x + B u about the gravity-gradient equilibrium "
                          "(flexfmu.dynamics.linear) instead of the nonlinear ones; fixed-length configurations only",
                          type="Boolean", role="FFM_PAR_LINEAR"))
    pars.append(Parameter("stiffening", bool(sc.options.stiffening), "options.stiffening", None,
                          "second-degree displacement field (foreshortening, geometric stiffening)", type="Boolean",
                          role="FFM_PAR_STIFFENING"))
    for v in (env.fmu_parameters() if env is not None else ()):
        pars.append(Parameter(v.name, float(v.start), None, v.unit, v.description, variability="tunable",
                              role="FFM_PAR_LOAD", index=v.offset, check=LOAD_CHECKS[v.check]))
    pars.append(Parameter("rtol", 1e-9, None, None, "relative tolerance of the DOP853 integration in each step",
                          variability="tunable", role="FFM_PAR_RTOL"))
    pars.append(Parameter("tumble_limit", math.pi / 2, None, "rad",
                          "doStep fails (discard) when |pitch|, |roll| or |yaw| exceeds this",
                          variability="tunable", role="FFM_PAR_TUMBLE"))
    names = [p.name for p in pars]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"{sc.name}: FMU parameter names used twice: {', '.join(dup)} (rename a member or a load)")
    return tuple(pars)


def overrides(params, values: dict) -> dict:
    """The configuration overrides of the parameter ``values`` (name -> value) that differ from
    their start in ``params`` (the table of :func:`spacecraft_parameters`)."""
    ov = {}
    for p in params:
        v = values[p.name]
        if p.key is None or v == p.start:
            continue
        ov[p.key] = None if (p.none_at_zero and v == 0.0) else v
    return ov


def check_run_settings(values: dict) -> None:
    """ValueError naming the first bad kind of parameter value in ``values`` (name -> value): a
    non-finite one, rtol outside (0, 1), tumble_limit <= 0 [rad]."""
    bad = [f"{n} = {v!r}" for n, v in values.items() if isinstance(v, float) and not math.isfinite(v)]
    if bad:
        raise ValueError("non-finite parameter " + ", ".join(bad))
    if not (0.0 < values["rtol"] < 1.0):
        raise ValueError(f"parameter rtol = {values['rtol']!r}: must be in (0, 1)")
    if not values["tumble_limit"] > 0.0:
        raise ValueError(f"parameter tumble_limit = {values['tumble_limit']!r}: must be > 0")


def changed_parameters(params, values: dict) -> str:
    """"name = value (override key), ..." of the parameter ``values`` that differ from their start
    in ``params`` (for the message of a failed initialization; "" when none changed)."""
    return ", ".join(f"{p.name} = {values[p.name]!r}" + (f" (override {p.key})" if p.key else "")
                     for p in params if values[p.name] != p.start)


@dataclass(frozen=True)
class Input:
    """One FMU input: unit (None: dimensionless), description, ``start`` value and the native
    FMU's ``FFM_IN_*`` role and index (axis, coordinate, wheel or load-input offset)."""

    name: str
    unit: Optional[str]
    description: str
    start: float
    role: str
    index: int = 0


def spacecraft_inputs(model, env=None) -> tuple:
    """Every input of the spacecraft FMU of ``model``, in registration order: the disturbance and
    control torques, the orbital rate and mu / R^3 (start: the configuration's orbit at t = 0), a
    generalized force per coordinate, a motor torque per torque-mode wheel and the inputs of the
    environment and actuator loads ``env``."""
    orbit0 = model.spacecraft.orbit.to_orbit().state_scalar(0.0)
    out = [Input(f"torque_{kind}_{a}", "N.m", f"{what} torque on the central body, body {a}", 0.0,
                 f"FFM_IN_TORQUE_{kind.upper()}", i)
           for kind, what in (("dist", "disturbance"), ("ctrl", "control")) for i, a in enumerate("xyz")]
    out.append(Input("theta_dot", "rad/s", "orbital rate d(true anomaly)/dt (start: the configuration's orbit at "
                     "t = 0)", float(orbit0[1]), "FFM_IN_THETA_DOT"))
    out.append(Input("mu_over_R3", "1/s2", "mu / R^3 of the orbit, the gravity-gradient n^2 (start: the "
                     "configuration's orbit at t = 0)", float(orbit0[4]), "FFM_IN_N2"))
    out += [Input(f"{c.name}.Q", c.force_unit, f"generalized force on coordinate {c.name} ({c.kind} of {c.member}): "
                  "actuators, thermal or other loads on the structure", 0.0, "FFM_IN_Q", i)
            for i, c in enumerate(model.layout.coordinates)]
    out += [Input(f"{w}.torque", "N.m", f"motor torque of wheel {w} about its axis (reaction on the body)", 0.0,
                  "FFM_IN_WHEEL", i)
            for i, (w, torque_mode) in enumerate(zip(model.layout.wheel_names, model.wheel_torque_mode)) if torque_mode]
    out += [Input(v.name, v.unit, v.description, float(v.start), "FFM_IN_LOAD", v.offset)
            for v in (env.fmu_inputs() if env is not None else ())]
    return tuple(out)


class EquationInputs:
    """The map from the FMU input values (name -> value) of the table ``inputs`` (of
    :func:`spacecraft_inputs`) to the equations' inputs, by role: torque = disturbance + control
    [N.m], Q per coordinate, a motor torque per wheel (0 for a speed-mode wheel), and the held
    theta_dot [rad/s] and mu / R^3 [1/s^2].  The load inputs are the loads' (not here)."""

    def __init__(self, model, inputs):
        by_role = {}
        for i in inputs:
            by_role.setdefault(i.role, {})[i.index] = i.name
        self._dist = [by_role["FFM_IN_TORQUE_DIST"][k] for k in range(3)]
        self._ctrl = [by_role["FFM_IN_TORQUE_CTRL"][k] for k in range(3)]
        self._Q = [by_role.get("FFM_IN_Q", {})[k] for k in range(model.layout.n)]
        wheels = by_role.get("FFM_IN_WHEEL", {})
        self._wheel = [wheels.get(k) for k in range(model.layout.n_wheels)]

    def __call__(self, u: dict):
        """(flexfmu.dynamics.eom.Inputs, theta_dot, mu_over_R3) of the FMU input values ``u``."""
        torque = np.array([u[d] + u[c] for d, c in zip(self._dist, self._ctrl)])
        return (Inputs(torque, np.array([u[n] for n in self._Q], dtype=float),
                       np.array([u[n] if n else 0.0 for n in self._wheel], dtype=float)),
                u["theta_dot"], u["mu_over_R3"])


class LoadVariables:
    """The environment and actuator loads' variables in the input table ``inputs`` (of
    :func:`spacecraft_inputs`) and the main parameters of ``env`` (an Environment or None):
    ``inputs`` their input names (Environment.fmu_inputs order), ``parameters`` parameter name ->
    offset in the packed doubles.  False when the model has no such variables."""

    def __init__(self, env, inputs):
        rows = [i for i in inputs if i.role == "FFM_IN_LOAD"]
        self.inputs = tuple(i.name for i in rows)
        self._offsets = tuple(i.index for i in rows)
        self.parameters = {v.name: v.offset for v in env.fmu_parameters()} if env is not None else {}

    def __bool__(self) -> bool:
        return bool(self.inputs or self.parameters)

    def names(self) -> set:
        """The names of the loads that have variables (the prefix of '<load>.<variable>')."""
        return {n.split(".")[0] for n in self.inputs + tuple(self.parameters)}

    def input_values(self, u: dict) -> list:
        """The load inputs' values of the FMU input values ``u``, in Environment.fmu_inputs order."""
        return [u[n] for n in self.inputs]

    def input_offsets(self, u: dict) -> dict:
        """Environment input offset -> value of the FMU input values ``u``."""
        return {off: u[n] for n, off in zip(self.inputs, self._offsets)}

    def parameter_values(self, p: dict) -> dict:
        """Packed-doubles offset -> value of the FMU parameter values ``p``."""
        return {off: p[name] for name, off in self.parameters.items()}

