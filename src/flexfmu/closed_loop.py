"""``flexfmu simulate`` with a controller: the closed loop through the compiled propagator.

The run is cut at the controller's sample instants k Ts (and at the load breaks): at each
instant the Euler-form state is measured (the spacecraft FMU's state outputs, from the
compiled core), the law of :mod:`flexfmu.control` gives the torque, and
:meth:`flexfmu.propagate.Propagator.advance` integrates to the next edge with that torque
held (zero-order hold), the integrator's step size carried from one call to the next.
This is what the co-simulation master does with the spacecraft FMU and the controller FMU
at a communication step equal to the sample period, on a circular orbit (the orbit FMU's
theta_dot and mu / R^3 are then constant): the two agree to round-off, measured bitwise
(tests/fmi/test_fmi_controller_simulate.py, tests/test_control_cosim_run.py).  On an
eccentric orbit the co-simulation holds theta_dot and mu / R^3 over each step, this run
does not: they differ by that step error.  Units: SI, times in s.
"""
from __future__ import annotations

import dataclasses
import time as _time
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from .config.errors import ConfigError, Problem
from .control import KINDS, ControlSpec, Controller, SampleClock, ZeroOrderHold
from .dynamics.eom import Inputs
from .dynamics.structure import SystemModel
from .orbit import KeplerOrbit
from .propagate import Propagator, _environment, _load_schedule, _rhs_cost
from .simulate import SimulationResult, check_solver, check_times, is_interrupt, start_run, stiffness_warning

__all__ = ["ControlledRun", "simulate_controlled", "control_for_run", "control_summary"]


@dataclass(frozen=True)
class ControlledRun:
    """A closed-loop run: ``result`` as :func:`flexfmu.simulate.simulate` returns it,
    ``sample_t`` [s] the controller's sample instants reached and ``torque`` (k, 3) [N.m] the
    torque (body x, y, z) computed there and held until the next one."""

    result: SimulationResult
    sample_t: np.ndarray
    torque: np.ndarray


def _edges(clock: SampleClock, breaks: Sequence[float], stop_time: float) -> list:
    """The ends of the C calls: the sample instants, the load breaks inside (0, stop_time), stop_time."""
    return sorted({*clock.instants(stop_time), *[b for b in breaks if 0.0 < b < stop_time], stop_time})


def simulate_controlled(model: SystemModel, orbit: KeplerOrbit, stop_time: float, controller: Controller,
                        clock: SampleClock, *, ref: Sequence[float] = (0.0, 0.0, 0.0),
                        output_interval: Optional[float] = None, rtol: float = 1e-9, atol: float = 1e-12,
                        inputs: Optional[Inputs] = None, x0: Optional[np.ndarray] = None,
                        progress: Optional[Callable[[float], None]] = None,
                        sink: Optional[Callable[[np.ndarray, np.ndarray], None]] = None,
                        should_stop: Optional[Callable[[], bool]] = None,
                        warn: Optional[Callable[[str], None]] = None, loads=()) -> ControlledRun:
    """Integrate the closed loop from 0 to ``stop_time`` [s] (see the module docstring).

    ``controller`` the law on ``model``; ``clock`` its sample period (> 0) from t0 = 0;
    ``ref`` the set points (pitch, roll, yaw) [rad].  The other arguments as
    :func:`flexfmu.propagate.simulate_native` (``inputs`` and ``loads`` are added to the
    control torque); a sample of the outputs at a sample instant or load break is taken
    after it (with the new torque).  Statuses as simulate: 0 completed, -1 failed (the
    integration, or the law on a non-finite measurement), -2 interrupted.
    Raises ValueError on bad arguments, before any work."""
    stop_time, dt = check_times(stop_time, output_interval)
    _, rtol, notes = check_solver("DOP853", rtol, atol, resolve=False)
    if not isinstance(controller, Controller) or controller.model is not model:
        raise ValueError("controller must be a flexfmu.control.Controller of this model (Controller.of(model, law))")
    if not (isinstance(clock, SampleClock) and clock.period > 0 and clock.t0 == 0.0):
        raise ValueError(f"clock must be a flexfmu.control.SampleClock with period > 0 s from t0 = 0, got {clock!r}")
    ref = np.asarray(ref, float)
    u = inputs if inputs is not None else Inputs.zero(model)
    sched = _load_schedule(model, loads, u)
    x, t_out, warnings_, note = start_run(model, orbit, x0, stop_time, dt, notes, warn)
    prop = Propagator(model, rtol, atol, orbit=orbit)
    hint = stiffness_warning(model, orbit, stop_time, "DOP853", atol, x, rhs_cost=_rhs_cost(prop.core, x))
    if hint:
        note(hint)
    measured = np.array([prop.names.index(n) for n in controller.names])
    breaks = set(sched.breaks(stop_time)) if sched is not None else set()
    env = _environment(prop, orbit)
    if env is not None:
        breaks |= set(env.environment.breaks(stop_time))
    edges = _edges(clock, sorted(breaks), stop_time)
    Y = np.empty((t_out.size, prop.n_outputs))
    X = np.empty((t_out.size, prop.size))
    hold = ZeroOrderHold(clock, np.zeros(3))
    sample_t: list = []
    torques: list = []

    def law(t: float, x: np.ndarray) -> np.ndarray:
        y = prop.core.state_outputs(t, x, prop.orbit_state(t)[1])
        tau = np.asarray(controller.torque(y[measured], ref), float)
        sample_t.append(t)
        torques.append(tau)
        return tau

    status, message, t_reached, done, n_rhs = 0, "completed", 0.0, 0, 0
    wall0 = _time.perf_counter()
    try:
        x = prop.jump(0.0, x)
        for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            if should_stop is not None and should_stop():
                status, message = -2, f"interrupted at t = {t_reached:.6g} s"
                break
            last = i == len(edges) - 2
            try:
                tau = hold.update(a, lambda: law(a, x))
            except ValueError as e:              # a non-finite measurement: data, not a crash
                status, message = -1, f"control law failed at t = {a:.6g} s: {e}"
                break
            base = u if sched is None else sched.inputs_on(a, b)
            if sched is not None and not sched.piecewise_constant:
                prop.set_input_rates(a, *sched.rates_on(a, b))
            if env is not None:                  # schedules (thrusters) are constant on a chunk
                env.set_inputs(env.environment.inputs_at(a))
            k1 = int(np.searchsorted(t_out, b, side="right" if last else "left"))
            r = prop.advance(x, a, b, Inputs(np.asarray(base.torque, float) + tau, base.Q, base.wheel),
                             sample_times=t_out[done:k1], out=Y[done:k1], states_out=X[done:k1], end_jump=not last)
            n_rhs += r.stats.nfev + r.stats.output_evals
            if sink is not None and r.samples.shape[0]:
                sink(t_out[done:done + r.samples.shape[0]], r.samples)
            done += r.samples.shape[0]
            t_reached, x = r.t, r.x
            if progress is not None:
                progress(min(t_reached / stop_time, 1.0))
            if r.status != "ok":
                status, message = -1, r.message
                break
    except KeyboardInterrupt as e:               # between two chunks (a C call is not interrupted)
        if not is_interrupt(e):
            raise
        status, message = -2, f"interrupted at t = {t_reached:.6g} s"
    if done < t_out.size:
        note(f"{t_out.size - done} of {t_out.size} planned samples not computed: the run ended at "
             f"t = {t_reached:.6g} s" + (f", the last sample is at t = {t_out[done - 1]:.6g} s" if done else ""))
    if status == 0 and warnings_:
        message = f"completed with {len(warnings_)} warning{'s' if len(warnings_) > 1 else ''}"
    res = SimulationResult(t_out[:done].copy(), Y[:done], prop.names, prop.units, X[:done], status, message,
                           _time.perf_counter() - wall0, n_rhs, warnings_, t_reached, t_out.size)
    return ControlledRun(res, np.array(sample_t), np.array(torques).reshape(-1, 3))


def control_for_run(spec: Optional[ControlSpec], kind: Optional[str] = None, sample_period: Optional[float] = None,
                    file: str = "the description") -> Optional[ControlSpec]:
    """The controller of a ``flexfmu simulate`` run: the spacecraft's ``[control]`` table
    ``spec`` (None: none) with the command line's ``--control KIND`` ("pd", "lqr", or "off":
    no controller) and ``--sample-period SECONDS``; ConfigError naming the option."""
    if kind is not None and kind not in KINDS + ("off",):
        raise ConfigError(Problem("--control", f"must be pd, lqr or off, got {kind!r}"))
    if kind == "off":
        return None
    if kind is not None and spec is not None and spec.kind != kind:
        raise ConfigError(Problem("--control", f"{kind} but the [control] table of {file} has kind = {spec.kind!r} "
                                  f"(its gains or weights would be lost): edit the table, or --control off"))
    if spec is None and kind is None:
        if sample_period is not None:
            raise ConfigError(Problem("--sample-period", f"no controller: {file} has no [control] table "
                                      "and no --control pd|lqr was given"))
        return None
    if spec is None and sample_period is None:
        raise ConfigError(Problem("--sample-period", f"--control {kind} needs --sample-period SECONDS "
                                  f"({file} has no [control] table)"))
    try:
        if spec is None:
            return ControlSpec(kind, sample_period)
        return spec if sample_period is None else dataclasses.replace(spec, sample_period=sample_period)
    except ConfigError as e:
        raise ConfigError([Problem("--sample-period", p.message) for p in e.problems]) from None


def control_summary(spec: ControlSpec, controller: Controller) -> dict:
    """What simulate.json records of the controller: kind, sample period [s], the law's values."""
    out = {"kind": spec.kind, "sample_period": spec.sample_period, "reference": list(spec.ref)}
    out.update({k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(controller.law).items()})
    if controller.gain is not None:
        out["rigid_only"] = controller.gain.rigid_only
        if controller.gain.note:
            out["note"] = controller.gain.note
    return out
