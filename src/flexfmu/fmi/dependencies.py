"""Which inputs and states each output of the spacecraft FMU depends on, measured (embedded in
every spacecraft FMU, used by the builder for ``<ModelStructure>``).

An output depends on a state component or an input when perturbing it changes the output's
value, bit for bit, at one of a few generic states (and probe times): the union over them is
kept, an over-approximation of nothing.  ``evaluate(x, u, t)`` is the FMU's output vector at
state x, FMU input values u (name -> value) and time t [s].
"""
from __future__ import annotations

import numpy as np

ORBIT_INPUTS = ("theta_dot", "mu_over_R3")     # scaled, not shifted: a rate and an n^2 keep their sign


def _changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Where two output vectors differ (NaN equal to NaN)."""
    return ~((a == b) | (np.isnan(a) & np.isnan(b)))


def initial_dependencies(names, evaluate, start, x0, u0: dict, t0: float, parameters) -> dict:
    """Output name -> the inputs and ``parameters`` (names; every one is listed, an
    over-approximation) its value after initialization depends on: each input perturbed at the
    start state ``start(u)`` (re-derived: theta_dot sets the initial rate, a load's inputs its
    auxiliary states' start) against x0 and at a generic state (``names`` the outputs in order)."""
    xg = x0 + 1e-2 * np.random.default_rng(1).standard_normal(x0.size)
    xg[0:4] /= np.linalg.norm(xg[0:4])
    out = {n: list(parameters) for n in names}
    for name in u0:
        u = dict(u0, **{name: u0[name] * 1.5 if name in ORBIT_INPUTS else u0[name] + 1.0})
        x1 = start(u)
        changed = np.zeros(len(names), bool)
        for xa, xb in ((x0, x1), (xg, xg)):
            changed |= _changed(evaluate(xa, u0, t0), evaluate(xb, u, t0))
        for n, c in zip(names, changed):
            if c:
                out[n].append(name)
    return out


def probe_times(model, t0: float) -> list:
    """t0 and, per deploying member with a profile, mid-deployment and 1 s after its end: one time
    in each regime (stowed, deploying, deployed) of its length."""
    times = {t0}
    for dm in model.deploying:
        if dm.profile is not None:
            p = dm.profile
            times |= {p.start + 0.5 * p.duration, p.start + p.duration + 1.0}
    return sorted(times)


def output_dependency_table(model, names, evaluate, x0, u0: dict, t0: float) -> dict:
    """Output name -> (state indices, input names) its value depends on at fixed time (in model
    exchange outputs are functions of the continuous states and inputs), from one generic state
    near x0 per :func:`probe_times` time."""
    lay = model.layout
    rng = np.random.default_rng(11)
    inputs = list(u0)
    dep_x = np.zeros((len(names), lay.size), bool)
    dep_u = np.zeros((len(names), len(inputs)), bool)
    for t in probe_times(model, t0):
        x = x0 + 0.05 * rng.standard_normal(lay.size)
        x[lay.quaternion] = [1.0, 0.02, -0.03, 0.01] + 0.01 * rng.standard_normal(4)
        x[lay.quaternion] /= np.linalg.norm(x[lay.quaternion])
        x[lay.omega] *= 0.01
        u = {n: (v or 0.1) * (1.0 + 0.1 * rng.standard_normal()) for n, v in u0.items()}
        y0 = evaluate(x, u, t)
        for j in range(lay.size):
            xp = x.copy()
            xp[j] += 1e-4 * max(1.0, abs(x[j]))
            dep_x[:, j] |= _changed(y0, evaluate(xp, u, t))
        for j, n in enumerate(inputs):
            dep_u[:, j] |= _changed(y0, evaluate(x, dict(u, **{n: u[n] * 1.01}), t))   # u[n] != 0
    return {n: ([int(j) for j in np.flatnonzero(dep_x[i])], [inputs[j] for j in np.flatnonzero(dep_u[i])])
            for i, n in enumerate(names)}
