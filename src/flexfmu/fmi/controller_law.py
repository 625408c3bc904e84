"""The controller FMU's variables and law, declared once (embedded in every controller FMU).

:class:`ControllerModel` is the controller of one spacecraft description: its inputs,
parameters, output dependencies, LQR gain, sample clock and torque (all the controller FMU's
slave holds is the values).  :func:`controller_parameters` lists the parameters (start
values: :mod:`flexfmu.control`'s defaults or the spacecraft's ``[control]`` table),
:func:`controller_inputs` the measured
Euler-form state and the set points; :func:`check_parameters` says what is wrong with a set of
values; :func:`controller_of` binds the law the values select (0 off, 1 PD, 2 LQR) to the model
(:class:`flexfmu.control.Controller`); :func:`gain_to_list` / :func:`gain_from_list` carry an
LQR gain through a serialized FMU state.  Units: SI, angles in rad, torques in N.m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Union

import numpy as np

from flexfmu.config import loads_spacecraft
from flexfmu.config.control import REFS
from flexfmu.control import Controller, LQRGain, LQRLaw, PDLaw, SampleClock, law_of, lqr_design, pd_defaults
from flexfmu.dynamics.linear import state_names
from flexfmu.dynamics.structure import build

LAWS = {"pd": 1, "lqr": 2}            # the parameter law: 0 off, 1 PD, 2 LQR
VARIABILITIES = ("fixed", "tunable")
TYPES = ("Real", "Integer")
_RATES = ("pitch_rate", "roll_rate", "yaw_rate")


@dataclass(frozen=True)
class ControlParameter:
    """One controller FMU parameter: ``start`` (int for type "Integer"), ``unit`` (None:
    dimensionless), ``description``, ``variability`` "fixed" or "tunable"."""

    name: str
    type: str
    start: Union[float, int]
    unit: Optional[str]
    description: str
    variability: str

    def __post_init__(self):
        if self.type not in TYPES:
            raise ValueError(f"controller parameter {self.name}: type {self.type!r} is not one of {TYPES}")
        if self.variability not in VARIABILITIES:
            raise ValueError(f"controller parameter {self.name}: variability {self.variability!r} is not one of "
                             f"{VARIABILITIES}")

    def convert(self, value) -> Union[float, int]:
        """``value`` as this parameter's Python type."""
        return int(value) if self.type == "Integer" else float(value)


def controller_parameters(model, spec) -> tuple:
    """The parameters of the controller FMU of ``model``, in registration order, their start values
    from the ``[control]`` table ``spec`` (a ControlSpec; None: PD with control.pd_defaults)."""
    pd, lqr = (law_of(spec, model) if spec is not None and spec.kind == k else None for k in ("pd", "lqr"))
    pd, lqr = pd or pd_defaults(model), lqr or LQRLaw()
    out = [ControlParameter("law", "Integer", LAWS[spec.kind] if spec is not None else 1, None,
                            "control law: 0 off, 1 PD, 2 LQR", "tunable")]
    for g, unit, what in (("kp", "N.m/rad", "proportional"), ("kd", "N.m.s/rad", "derivative")):
        out += [ControlParameter(f"{g}_{a}", "Real", float(getattr(pd, g)[i]), unit, f"PD {what} gain about body {a}",
                                 "tunable") for i, a in enumerate("xyz")]
    for n, unit, text in (("q_angle", "1/rad2", "LQR weight of the libration angles"),
                          ("q_rate", "s2/rad2", "LQR weight of the libration rates"),
                          ("q_modal", "1/m2", "LQR weight of the generalized coordinates"),
                          ("q_modal_rate", "s2/m2", "LQR weight of the generalized coordinate rates"),
                          ("r_torque", "1/(N.m)2", "LQR weight of the torques")):
        out.append(ControlParameter(n, "Real", float(getattr(lqr, n)), unit, text, "fixed"))
    out.append(ControlParameter("torque_max", "Real", float(spec.torque_max) if spec is not None else 0.0, "N.m",
                                "saturation of each torque component; <= 0: none", "tunable"))
    out.append(ControlParameter("sample_period", "Real", float(spec.sample_period) if spec is not None else 0.0, "s",
                                "sample period; 0: sample at every communication point", "fixed"))
    return tuple(out)


@dataclass(frozen=True)
class ControlInput:
    """One controller FMU input: the measured state or a set point (start 0)."""

    name: str
    unit: Optional[str]
    description: str
    start: float = 0.0


def _unit(name: str, coordinates: dict) -> Optional[str]:
    """The unit of the measured state ``name`` (``coordinates``: coordinate name -> unit)."""
    if name in ("pitch", "roll", "yaw"):
        return "rad"
    if name in _RATES or name.endswith(".speed"):
        return "rad/s"
    if name.endswith("_rate"):
        u = coordinates.get(name[:-5])
        return None if u is None else u + "/s"
    return coordinates.get(name)


def controller_inputs(model, state_names) -> tuple:
    """The controller FMU's inputs (:class:`ControlInput`): the Euler-form state ``state_names``
    (the spacecraft FMU's output names) and the set points ``pitch_ref`` ... [rad]."""
    coordinates = {c.name: c.unit for c in model.layout.coordinates}
    return (tuple(ControlInput(n, _unit(n, coordinates), f"measured {n} (connect the spacecraft output of that name)")
                  for n in state_names)
            + tuple(ControlInput(n, "rad", f"set point of {n[:-4]}") for n in REFS))


def check_parameters(values: dict) -> None:
    """ValueError naming the first bad parameter value of ``values`` (name -> value)."""
    for n, v in values.items():
        if not math.isfinite(v):
            raise ValueError(f"parameter {n} = {v!r} must be finite")
    if values["law"] not in (0, 1, 2):
        raise ValueError(f"parameter law = {values['law']!r}: must be 0 (off), 1 (PD) or 2 (LQR)")
    if values["sample_period"] < 0:
        raise ValueError(f"parameter sample_period = {values['sample_period']!r} must be >= 0")
    for w in LQRLaw.weights:
        if values[w] < 0 or (w == "r_torque" and values[w] <= 0):
            raise ValueError(f"parameter {w} = {values[w]!r} must be {'> 0' if w == 'r_torque' else '>= 0'}")


def lqr_law(values: dict) -> LQRLaw:
    """The LQR weights and saturation of the parameter ``values``."""
    return LQRLaw(*(values[w] for w in LQRLaw.weights), torque_max=max(values["torque_max"], 0.0))


def controller_of(model, values: dict, gain: Optional[LQRGain], names: tuple) -> Optional[Controller]:
    """The controller the parameter ``values`` select on ``model`` (None: law 0, off); ``gain``
    the LQR gain of law 2 (control.lqr_design), ``names`` the measured state's names."""
    law, tmax = values["law"], max(values["torque_max"], 0.0)
    if law == 0:
        return None
    if law == 1:
        return Controller(model, PDLaw(tuple(values[f"kp_{a}"] for a in "xyz"),
                                       tuple(values[f"kd_{a}"] for a in "xyz"), tmax), None, names)
    if law == 2:
        return Controller(model, lqr_law(values), gain, names)
    raise ValueError(f"law = {law}: must be 0, 1 or 2")


def gain_to_list(g: Optional[LQRGain]):
    """The LQR gain as JSON-able lists (None stays None)."""
    return None if g is None else [g.K.tolist(), g.x_op.tolist(), g.u_op.tolist(), g.rigid_only, g.note]


def gain_from_list(v) -> Optional[LQRGain]:
    """The LQR gain of :func:`gain_to_list`."""
    return None if v is None else LQRGain(np.array(v[0]), np.array(v[1]), np.array(v[2]), *v[3:])


class ControllerModel:
    """The controller of the spacecraft TOML text ``toml_text`` (the FMU's spacecraft.toml):
    ``model``, ``names`` the measured Euler-form state's names (state_names), ``inputs`` and
    ``parameters`` (the FMU's variables, start values from its ``[control]`` table), ``gain`` the
    LQR gain of the last :meth:`design` (None before), ``clock`` the sample clock of the last
    :meth:`initialize`; ``warn(message)`` is told when a gain is designed on the rigid
    libration alone.  ``values`` are parameter values, ``measured`` input values (name -> value)."""

    def __init__(self, toml_text: str, warn: Callable[[str], None]):
        self.spacecraft = loads_spacecraft(toml_text, file="spacecraft.toml")
        self.model = build(self.spacecraft)
        self.names = tuple(state_names(self.model))
        self.inputs = controller_inputs(self.model, self.names)
        self.parameters = controller_parameters(self.model, getattr(self.spacecraft, "control", None))
        self.gain: Optional[LQRGain] = None
        self.clock: Optional[SampleClock] = None
        self._warn = warn

    def output_dependencies(self) -> dict:
        """Output name -> the inputs it depends on directly (every one: the law reads them all)."""
        return {f"torque_{a}": [i.name for i in self.inputs] for a in "xyz"}

    def initial_dependencies(self) -> dict:
        """Output name -> the inputs and parameters its value after initialization depends on."""
        deps = [i.name for i in self.inputs] + [p.name for p in self.parameters]
        return {f"torque_{a}": deps for a in "xyz"}

    def initialize(self, values: dict, t0: float) -> None:
        """Start at t0 [s] with the parameter ``values`` (ValueError naming a bad one): the sample
        clock, and the LQR gain designed anew when law 2 is chosen."""
        check_parameters(values)
        self.clock = SampleClock(values["sample_period"], t0)
        self.gain = None
        if values["law"] == 2:
            self.design(values)

    def design(self, values: dict) -> LQRGain:
        """The LQR gain of the weights in the parameter ``values`` (control.lqr_design about the
        equilibrium of the configuration's orbit at t = 0), kept as ``gain``; ``rigid_only`` and
        ``note`` say when it was designed on the rigid libration alone (and ``warn`` is told)."""
        self.gain = lqr_design(self.model, lqr_law(values), self.spacecraft.orbit.to_orbit())
        if self.gain.rigid_only:
            self._warn(self.gain.note)
        return self.gain

    def torque(self, values: dict, measured: dict) -> list:
        """The torque [N.m] (body x, y, z) of the parameter ``values`` and the input values
        ``measured`` (the state and the set points); ValueError naming the non-finite inputs or a
        bad law.  The LQR gain is designed first when there is none (law 2 chosen later)."""
        bad = [n for n, v in measured.items() if not math.isfinite(v)]
        if bad:
            raise ValueError("non-finite input " + ", ".join(bad))
        if values["law"] == 2 and self.gain is None:
            self.design(values)
        ctl = controller_of(self.model, values, self.gain, self.names)
        if ctl is None:
            return [0.0, 0.0, 0.0]
        return [float(v) for v in ctl.torque([measured[n] for n in self.names], [measured[n] for n in REFS])]

    def sample(self, t: float, k: int, values: dict, measured: dict) -> Optional[tuple]:
        """(torque [N.m], the next sample's index) when sample ``k`` is due at t [s] on ``clock``
        (zero-order hold: the torque is held until then), None when it is not."""
        if not self.clock.due(t, k):
            return None
        return self.torque(values, measured), self.clock.next_index(t)

    def state(self):
        """What an FMU state carries of the controller beyond the slave's values: the LQR gain."""
        return gain_to_list(self.gain)

    def restore(self, gain, values: dict, t0: float, initialized: bool) -> None:
        """The gain of :meth:`state` and, when ``initialized``, the sample clock of ``values`` from t0 [s]."""
        self.gain = gain_from_list(gain)
        if initialized:
            self.clock = SampleClock(values["sample_period"], t0)
