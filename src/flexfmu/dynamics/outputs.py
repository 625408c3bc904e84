"""Named outputs derived from the state (stable names shared with the FMUs).

Units: angles rad, rates rad/s, accelerations rad/s^2, lengths m, point
accelerations micro-g (1 ug = 9.80665e-6 m/s^2), momentum N m s, energy J.
``alpha_*_ugpm`` is the angular acceleration in micro-g per metre (a point
1 m from O_c feels 1 ug: alpha / 9.80665e-6).
"""
from __future__ import annotations

import weakref
from typing import NamedTuple

import numpy as np

from .attitude import dcm_to_euler, euler_rate_matrix, quat_to_dcm
from .eom import Inputs, evaluate, field_coordinates, point_kinematics
from .invariants import invariants
from .structure import SystemModel

G0 = 9.80665
MICRO_G = G0 * 1e-6


class OutputSpec(NamedTuple):
    name: str
    unit: str
    description: str


def output_specs(model: SystemModel) -> list[OutputSpec]:
    """Every output in order, with unit and description."""
    s = [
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
    for a in "xyz":
        s.append(OutputSpec(f"omega_{a}", "rad/s", f"inertial angular velocity of B, body {a}"))
    for a in "xyz":
        s.append(OutputSpec(f"omega_rel_{a}", "rad/s", f"angular velocity of B relative to the orbital frame, body {a}"))
    for a in "xyz":
        s.append(OutputSpec(f"alpha_{a}", "rad/s2", f"inertial angular acceleration of B, body {a}"))
    for a in "xyz":
        s.append(OutputSpec(f"alpha_{a}_ugpm", "ug/m", f"angular acceleration about body {a} in micro-g per metre"))
    for c in model.layout.coordinates:
        unit = "rad" if c.kind in ("torsion", "hinge") else "m"
        s.append(OutputSpec(c.name, unit, f"generalized coordinate ({c.kind}) of {c.member}"))
    for c in model.layout.coordinates:
        unit = "rad/s" if c.kind in ("torsion", "hinge") else "m/s"
        s.append(OutputSpec(f"{c.name}_rate", unit, f"rate of {c.name}"))
    for name in model.tips:
        s.append(OutputSpec(name, "m", f"elastic tip deflection of {name.split('.')[0]} (own modes, member frame)"))
    for name in model.member_lengths:
        if name != "Bc":
            s.append(OutputSpec(f"{name}.length", "m", f"current deployed length of {name}"))
    for name in model.probes:
        for a in "xyz":
            s.append(OutputSpec(f"{name}.acc_{a}", "ug", f"specific force at point {name}, body {a}"))
        s.append(OutputSpec(f"{name}.acc", "ug", f"magnitude of the specific force at point {name}"))
    for w in model.layout.wheel_names:
        s.append(OutputSpec(f"{w}.speed", "rad/s", f"spin rate of wheel {w} relative to B"))
    for a in "xyz":
        s.append(OutputSpec(f"H_{a}", "N.m.s", f"angular momentum about the centre of mass, body {a}"))
    s += [
        OutputSpec("H", "N.m.s", "magnitude of the angular momentum about the centre of mass"),
        OutputSpec("kinetic_energy", "J", "kinetic energy relative to the centre of mass"),
        OutputSpec("elastic_energy", "J", "strain energy of modes and joints"),
        OutputSpec("gravity_energy", "J", "gravity-gradient potential n^2/2 (3 o.J o - tr J)"),
        OutputSpec("energy", "J", "kinetic + elastic + gravity-gradient energy"),
    ]
    return s


def output_names(model: SystemModel) -> list[str]:
    return [o.name for o in output_specs(model)]


def needs_dynamics(model: SystemModel) -> np.ndarray:
    """Per output (in :func:`output_names` order): True where its value needs the
    equations of motion (accelerations, point specific forces, momentum and
    energies), False where the state alone gives it (angles, rates, modal
    coordinates, tips, lengths, wheel speeds)."""
    specs = output_specs(model)
    dyn = np.zeros(len(specs), bool)
    for i, o in enumerate(specs):
        dyn[i] = (o.name.startswith("alpha_") or o.name[:2] == "H_" or o.name in _DYNAMIC_NAMES
                  or any(o.name.startswith(f"{p}.acc") for p in model.probes))
    return dyn


_DYNAMIC_NAMES = frozenset({"H", "kinetic_energy", "elastic_energy", "gravity_energy", "energy"})


def evaluate_state_outputs(model: SystemModel, t: float, x: np.ndarray, theta_dot: float) -> np.ndarray:
    """The outputs the state alone gives, in :func:`output_names` order; NaN where
    :func:`needs_dynamics` is True.  Bitwise the values :func:`evaluate_outputs` returns."""
    dyn, idx = _masks(model)
    out = np.full(dyn.size, np.nan)
    out[idx] = _state_part(model, t, x, theta_dot)
    return out


def evaluate_outputs(model: SystemModel, t: float, x: np.ndarray, inputs: Inputs,
                     theta_dot: float, n2: float) -> np.ndarray:
    """All outputs at one instant, in :func:`output_names` order."""
    lay = model.layout
    xdot, wdot, (kin, mt, A_c, oB, xO) = evaluate(model, t, x, inputs, theta_dot, n2)
    w = x[lay.omega]
    p = x[lay.p]
    pd = x[lay.p_dot]
    pdd = xdot[lay.p_dot]
    dyn = [*wdot, *(wdot / MICRO_G)]
    G = n2 * (3.0 * np.outer(oB, oB) - np.eye(3)) if model.gravity else np.zeros((3, 3))
    fc = field_coordinates(model, p, pd)
    for ps in model.probes.values():
        rho, Psi, v, b = (a[0] for a in point_kinematics(ps, fc))
        a_rel = Psi @ pdd + np.cross(wdot, rho) + b + 2 * np.cross(w, v) + np.cross(w, np.cross(w, rho))
        sf = a_rel + A_c - G @ (rho - mt.r_c)
        dyn += [*(sf / MICRO_G), float(np.linalg.norm(sf) / MICRO_G)]
    inv = invariants(model, t, x, n2 if model.gravity else 0.0, kin=kin, mt=mt)
    dyn += [*inv.H_B, float(np.linalg.norm(inv.H_B)), inv.T, inv.U_el, inv.U_gg, inv.T + inv.U_el + inv.U_gg]
    mask, idx = _masks(model)
    out = np.empty(mask.size)
    out[idx] = _state_part(model, t, x, theta_dot)
    out[mask] = dyn
    return out


def _state_part(model: SystemModel, t: float, x: np.ndarray, theta_dot: float) -> list:
    """Values of the state-only outputs, in output order."""
    lay = model.layout
    q = x[lay.quaternion] / np.linalg.norm(x[lay.quaternion])
    C = quat_to_dcm(q)
    pitch, roll, yaw = dcm_to_euler(C)
    w = x[lay.omega]
    w_BO = w - theta_dot * C[0, :]           # row 0 of C_OB: the orbit normal x_O in B
    try:
        rates = np.linalg.solve(euler_rate_matrix(roll, yaw), w_BO)
    except np.linalg.LinAlgError:       # roll = +-90 deg: Euler rates undefined
        rates = np.full(3, np.nan)
    p = x[lay.p]
    out = [pitch, roll, yaw, *rates, *q, *w, *w_BO, *p, *x[lay.p_dot]]
    out += [float(v @ p) for v in model.tips.values()]
    if model.deploying:
        from .eom import lengths_at

        l_now = dict(zip([d.name for d in model.deploying], lengths_at(model, t)[0]))
    else:
        l_now = {}
    out += [l_now.get(name, L) for name, L in model.member_lengths.items() if name != "Bc"]
    out += list(x[lay.wheels])
    return out


_MASKS: dict = {}     # id(model) -> (weak reference, mask, state indices); models are frozen, not hashable


def _masks(model: SystemModel) -> tuple[np.ndarray, np.ndarray]:
    """(:func:`needs_dynamics` mask, indices of the state-only outputs), cached per model."""
    hit = _MASKS.get(id(model))
    if hit is None or hit[0]() is not model:
        key = id(model)
        mask = needs_dynamics(model)
        hit = (weakref.ref(model, lambda _r: _MASKS.pop(key, None)), mask, np.flatnonzero(~mask))
        _MASKS[key] = hit
    return hit[1:]
