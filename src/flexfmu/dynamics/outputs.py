"""Named outputs derived from the state (stable names shared with the FMUs), declared once as groups.

Units: angles rad, rates rad/s, accelerations rad/s^2, lengths m, point
accelerations micro-g (1 ug = 9.80665e-6 m/s^2), momentum N m s, energy J.
``alpha_*_ugpm`` is the angular acceleration in micro-g per metre (a point
1 m from O_c feels 1 ug: alpha / 9.80665e-6).

Each :class:`OutputGroup` declares its outputs (``specs``), whether their values need
the equations of motion (``dynamic``) and how to evaluate them from one
:class:`Sample` (``evaluate``): the output order is the order of the groups, each
group's values in the order of its specs.  The built-in groups (:data:`CORE_GROUPS`)
are also computed by the compiled core, in the same order (``native/c/flexcore.c``,
``fc_outputs``); :func:`register_group` adds a group from outside flexfmu (a user's
module, a test).  Such an added group is evaluated here, in Python, after the core:
:func:`flexfmu.simulate.simulate` and :func:`flexfmu.simulate.simulate_native` append
its columns; FMUs carry only the core groups (:func:`core_output_specs`).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, NamedTuple, Optional

import numpy as np

from .attitude import dcm_to_euler, euler_rate_matrix, quat_to_dcm
from .eom import Inputs, evaluate, field_coordinates, lengths_at, point_kinematics
from .invariants import invariants
from .structure import SystemModel

G0 = 9.80665
MICRO_G = G0 * 1e-6


class OutputSpec(NamedTuple):
    name: str
    unit: str
    description: str


class Sample:
    """One instant of a model: time t [s], state x, theta_dot [rad/s], and for dynamic
    groups the held inputs and n2 = mu / R^3 [1/s^2]; ``lengths`` (l, l_dot, l_ddot) of the
    deploying members when not the profile at t (a one-sided limit at a deployment breakpoint,
    flexfmu.propagate.lengths_one_sided).  What several groups share (the attitude, the
    equations of motion) is computed on first use and kept."""

    def __init__(self, model: SystemModel, t: float, x: np.ndarray, theta_dot: float,
                 inputs: Optional[Inputs] = None, n2: float = 0.0, lengths: Optional[tuple] = None):
        self.model, self.t, self.x, self.theta_dot, self.inputs, self.n2 = model, t, x, theta_dot, inputs, n2
        self.lengths = lengths
        lay = model.layout
        self.w = x[lay.omega]
        self.p = x[lay.p]
        self.p_dot = x[lay.p_dot]

    @cached_property
    def q_OB(self) -> np.ndarray:
        """The attitude quaternion, normalized (scalar first)."""
        q = self.x[self.model.layout.quaternion]
        return q / np.linalg.norm(q)

    @cached_property
    def C_OB(self) -> np.ndarray:
        return quat_to_dcm(self.q_OB)

    @cached_property
    def omega_BO_B(self) -> np.ndarray:
        """Angular velocity of B relative to the orbital frame, B components [rad/s]."""
        return self.w - self.theta_dot * self.C_OB[0, :]      # row 0 of C_OB: the orbit normal x_O in B

    @cached_property
    def dynamics(self) -> tuple:
        """:func:`flexfmu.dynamics.eom.evaluate` at this instant: (xdot, wdot, (kin, mt, A_c, oB, xO))."""
        if self.inputs is None:
            raise ValueError(f"Sample at t = {self.t!r} s: a dynamic output group needs the inputs")
        return evaluate(self.model, self.t, self.x, self.inputs, self.theta_dot, self.n2, self.lengths)


@dataclass(frozen=True)
class OutputGroup:
    """A group of outputs: ``name`` (unique), ``specs(model)`` -> list of :class:`OutputSpec`,
    ``dynamic`` True when the values need the equations of motion (accelerations, momentum),
    ``evaluate(sample)`` -> the values [SI, as the specs' units], in the specs' order."""

    name: str
    specs: Callable[[SystemModel], list]
    dynamic: bool
    evaluate: Callable[[Sample], list]


# ------------------------------------------------------------------ the built-in groups
def _attitude_specs(model):
    return [
        OutputSpec("pitch", "rad", "libration pitch psi about the orbit normal"),
        OutputSpec("roll", "rad", "libration roll phi about the local horizontal"),
        OutputSpec("yaw", "rad", "libration yaw lambda about the local vertical"),
        OutputSpec("pitch_rate", "rad/s", "d(pitch)/dt"),
        OutputSpec("roll_rate", "rad/s", "d(roll)/dt"),
        OutputSpec("yaw_rate", "rad/s", "d(yaw)/dt"),
        OutputSpec("q0", "1", "attitude quaternion q_OB, scalar part"),
        OutputSpec("q1", "1", "attitude quaternion q_OB, x"),
        OutputSpec("q2", "1", "attitude quaternion q_OB, y"),
        OutputSpec("q3", "1", "attitude quaternion q_OB, z"),
    ]


def _attitude(s: Sample) -> list:
    pitch, roll, yaw = dcm_to_euler(s.C_OB)
    try:
        rates = np.linalg.solve(euler_rate_matrix(roll, yaw), s.omega_BO_B)
    except np.linalg.LinAlgError:       # roll = +-90 deg: Euler rates undefined
        rates = np.full(3, np.nan)
    return [pitch, roll, yaw, *rates, *s.q_OB]


def _rate_specs(model):
    s = [OutputSpec(f"omega_{a}", "rad/s", f"inertial angular velocity of B, body {a}") for a in "xyz"]
    return s + [OutputSpec(f"omega_rel_{a}", "rad/s", f"angular velocity of B relative to the orbital frame, body {a}")
                for a in "xyz"]


def _alpha_specs(model):
    s = [OutputSpec(f"alpha_{a}", "rad/s2", f"inertial angular acceleration of B, body {a}") for a in "xyz"]
    return s + [OutputSpec(f"alpha_{a}_ugpm", "ug/m", f"angular acceleration about body {a} in micro-g per metre")
                for a in "xyz"]


def _alpha(s: Sample) -> list:
    wdot = s.dynamics[1]
    return [*wdot, *(wdot / MICRO_G)]


def _coordinate_specs(model):
    cs = model.layout.coordinates
    return ([OutputSpec(c.name, c.unit, f"generalized coordinate ({c.kind}) of {c.member}") for c in cs]
            + [OutputSpec(f"{c.name}_rate", c.rate_unit, f"rate of {c.name}") for c in cs])


def _tip_specs(model):
    return [OutputSpec(name, "m", f"elastic tip deflection of {name.split('.')[0]} (own modes, member frame)")
            for name in model.tips]


def _length_specs(model):
    return [OutputSpec(f"{name}.length", "m", f"current deployed length of {name}")
            for name in model.member_lengths if name != "Bc"]


def _lengths(s: Sample) -> list:
    m = s.model
    l = (s.lengths if s.lengths is not None else lengths_at(m, s.t))[0] if m.deploying else ()
    l_now = dict(zip([d.name for d in m.deploying], l))
    return [l_now.get(name, L) for name, L in m.member_lengths.items() if name != "Bc"]


def _probe_specs(model):
    s = []
    for name in model.probes:
        s += [OutputSpec(f"{name}.acc_{a}", "ug", f"specific force at point {name}, body {a}") for a in "xyz"]
        s.append(OutputSpec(f"{name}.acc", "ug", f"magnitude of the specific force at point {name}"))
    return s


def _probes(s: Sample) -> list:
    model = s.model
    if not model.probes:
        return []
    xdot, wdot, (kin, mt, A_c, oB, xO) = s.dynamics
    w = s.w
    pdd = xdot[model.layout.p_dot]
    G = s.n2 * (3.0 * np.outer(oB, oB) - np.eye(3)) if model.gravity else np.zeros((3, 3))
    fc = field_coordinates(model, s.p, s.p_dot)
    out = []
    for ps in model.probes.values():
        rho, Psi, v, b = (a[0] for a in point_kinematics(ps, fc))
        a_rel = Psi @ pdd + np.cross(wdot, rho) + b + 2 * np.cross(w, v) + np.cross(w, np.cross(w, rho))
        sf = a_rel + A_c - G @ (rho - mt.r_c)
        out += [*(sf / MICRO_G), float(np.linalg.norm(sf) / MICRO_G)]
    return out


def _wheel_specs(model):
    return [OutputSpec(f"{w}.speed", "rad/s", f"spin rate of wheel {w} relative to B") for w in model.layout.wheel_names]


def _momentum_specs(model):
    s = [OutputSpec(f"H_{a}", "N.m.s", f"angular momentum about the centre of mass, body {a}") for a in "xyz"]
    return s + [
        OutputSpec("H", "N.m.s", "magnitude of the angular momentum about the centre of mass"),
        OutputSpec("kinetic_energy", "J", "kinetic energy relative to the centre of mass"),
        OutputSpec("elastic_energy", "J", "strain energy of modes and joints"),
        OutputSpec("gravity_energy", "J", "gravity-gradient potential n^2/2 (3 o.J o - tr J)"),
        OutputSpec("energy", "J", "kinetic + elastic + gravity-gradient energy"),
    ]


def _momentum(s: Sample) -> list:
    m = s.model
    kin, mt = s.dynamics[2][:2]
    inv = invariants(m, s.t, s.x, s.n2 if m.gravity else 0.0, lengths=s.lengths, kin=kin, mt=mt)
    return [*inv.H_B, float(np.linalg.norm(inv.H_B)), inv.T, inv.U_el, inv.U_gg, inv.T + inv.U_el + inv.U_gg]


def _aux_specs(model):
    """The loads' auxiliary states (a thermal lag's curvature, a thruster's delta-v): none for a model
    without such loads."""
    return [OutputSpec(a.name, a.unit, a.description) for a in model.layout.aux_states]


#: the built-in groups, in output order (the compiled core's order too)
CORE_GROUPS: tuple[OutputGroup, ...] = (
    OutputGroup("attitude", _attitude_specs, False, _attitude),
    OutputGroup("rates", _rate_specs, False, lambda s: [*s.w, *s.omega_BO_B]),
    OutputGroup("angular_acceleration", _alpha_specs, True, _alpha),
    OutputGroup("coordinates", _coordinate_specs, False, lambda s: [*s.p, *s.p_dot]),
    OutputGroup("tips", _tip_specs, False, lambda s: [float(v @ s.p) for v in s.model.tips.values()]),
    OutputGroup("lengths", _length_specs, False, _lengths),
    OutputGroup("probes", _probe_specs, True, _probes),
    OutputGroup("wheels", _wheel_specs, False, lambda s: list(s.x[s.model.layout.wheels])),
    OutputGroup("momentum_energy", _momentum_specs, True, _momentum),
    OutputGroup("aux", _aux_specs, False, lambda s: list(s.x[s.model.layout.aux])),
)
_EXTRA: list[OutputGroup] = []      # groups added by register_group, after the core ones


def register_group(group: OutputGroup) -> OutputGroup:
    """Add ``group`` after the existing groups (evaluated in Python, see the module docstring).
    Raises ValueError if its name is taken.  Returns the group."""
    if not isinstance(group, OutputGroup):
        raise ValueError(f"register_group takes an OutputGroup, got {type(group).__name__}")
    if any(g.name == group.name for g in groups()):
        raise ValueError(f"an output group named {group.name!r} is already registered")
    _EXTRA.append(group)
    return group


def unregister_group(name: str) -> None:
    """Remove the added group ``name`` (the built-in groups stay). Raises KeyError if absent."""
    for i, g in enumerate(_EXTRA):
        if g.name == name:
            del _EXTRA[i]
            return
    raise KeyError(f"no added output group named {name!r}; added: {[g.name for g in _EXTRA]}")


def groups() -> tuple[OutputGroup, ...]:
    """Every output group, in output order: the core ones, then the added ones."""
    return CORE_GROUPS + tuple(_EXTRA)


def extra_groups() -> tuple[OutputGroup, ...]:
    """The groups added by :func:`register_group` (not computed by the compiled core)."""
    return tuple(_EXTRA)


# ------------------------------------------------------------------ the output vector
def output_specs(model: SystemModel) -> list[OutputSpec]:
    """Every output in order, with unit and description."""
    return [s for g in groups() for s in g.specs(model)]


def core_output_specs(model: SystemModel) -> list[OutputSpec]:
    """The outputs of the built-in groups, in order: what the compiled core and the FMUs give."""
    return [s for g in CORE_GROUPS for s in g.specs(model)]


def output_names(model: SystemModel) -> list[str]:
    return [o.name for o in output_specs(model)]


def needs_dynamics(model: SystemModel) -> np.ndarray:
    """Per output (in :func:`output_names` order): True where its value needs the
    equations of motion (accelerations, point specific forces, momentum and
    energies), False where the state alone gives it (angles, rates, modal
    coordinates, tips, lengths, wheel speeds)."""
    return np.array([g.dynamic for g in groups() for _ in g.specs(model)], bool)


def evaluate_groups(model: SystemModel, sample: Sample, which, dynamic: Optional[bool] = None) -> list:
    """Values of the groups ``which`` (all of them, or only the dynamic / state ones), in order."""
    out = []
    for g in which:
        if dynamic is None or g.dynamic == dynamic:
            vals = list(g.evaluate(sample))
            if len(vals) != len(g.specs(model)):
                raise ValueError(f"output group {g.name!r} returned {len(vals)} values for "
                                 f"{len(g.specs(model))} outputs")
            out += vals
    return out


def evaluate_state_outputs(model: SystemModel, t: float, x: np.ndarray, theta_dot: float) -> np.ndarray:
    """The outputs the state alone gives, in :func:`output_names` order; NaN where
    :func:`needs_dynamics` is True.  Bitwise the values :func:`evaluate_outputs` returns."""
    dyn = needs_dynamics(model)
    out = np.full(dyn.size, np.nan)
    out[~dyn] = evaluate_groups(model, Sample(model, t, x, theta_dot), groups(), dynamic=False)
    return out


def evaluate_outputs(model: SystemModel, t: float, x: np.ndarray, inputs: Inputs,
                     theta_dot: float, n2: float, lengths: Optional[tuple] = None) -> np.ndarray:
    """All outputs at one instant, in :func:`output_names` order (``lengths``: as :class:`Sample`)."""
    return np.array(evaluate_groups(model, Sample(model, t, x, theta_dot, inputs, n2, lengths), groups()), float)


def evaluate_extra(model: SystemModel, t: float, x: np.ndarray, inputs: Inputs,
                   theta_dot: float, n2: float) -> np.ndarray:
    """The outputs of the added groups only (what follows the core's outputs), at one instant."""
    return np.array(evaluate_groups(model, Sample(model, t, x, theta_dot, inputs, n2), extra_groups()), float)
