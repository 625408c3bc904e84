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
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from .config.control import KINDS, ControlSpec
from .control import Controller, SampleClock, ZeroOrderHold
from .dynamics.eom import Inputs
from .dynamics.outputs import core_output_specs
from .dynamics.structure import SystemModel
from .orbit import KeplerOrbit
from .problems import ConfigError, Problem
from .simulate import SimulationResult, simulate_native

__all__ = ["ControlledRun", "simulate_controlled", "control_for_run", "control_summary"]


@dataclass(frozen=True)
class ControlledRun:
    """A closed-loop run: ``result`` as :func:`flexfmu.simulate.simulate` returns it,
    ``sample_t`` [s] the controller's sample instants reached and ``torque`` (k, 3) [N.m] the
    torque (body x, y, z) computed there and held until the next one."""

    result: SimulationResult
    sample_t: np.ndarray
    torque: np.ndarray


class _SampledLaw:
    """The hook of :func:`flexfmu.simulate.simulate_native` for a sampled controller: the law
    evaluated on the core's state outputs at each sample instant, held (zero-order hold) until
    the next; records the instants and torques."""

    def __init__(self, controller: Controller, clock: SampleClock, ref: np.ndarray, measured: np.ndarray):
        self.controller, self.clock, self.ref, self.measured = controller, clock, ref, measured
        self.hold = ZeroOrderHold(clock, np.zeros(3))
        self.sample_t: list = []
        self.torques: list = []

    def instants(self, stop_time: float) -> list:
        return list(self.clock.instants(stop_time))

    def torque(self, t: float, x: np.ndarray, prop) -> np.ndarray:
        def law() -> np.ndarray:
            y = prop.core.state_outputs(t, x, prop.orbit_state(t)[1])
            tau = np.asarray(self.controller.torque(y[self.measured], self.ref), float)
            self.sample_t.append(t)
            self.torques.append(tau)
            return tau

        return self.hold.update(t, law)


def simulate_controlled(model: SystemModel, orbit: KeplerOrbit, stop_time: float, controller: Controller,
                        clock: SampleClock, *, ref: Sequence[float] = (0.0, 0.0, 0.0),
                        output_interval: Optional[float] = None, rtol: float = 1e-9, atol: float = 1e-12,
                        inputs: Optional[Inputs] = None, x0: Optional[np.ndarray] = None,
                        progress: Optional[Callable[[float], None]] = None,
                        sink: Optional[Callable[[np.ndarray, np.ndarray], None]] = None,
                        should_stop: Optional[Callable[[], bool]] = None,
                        warn: Optional[Callable[[str], None]] = None, loads=()) -> ControlledRun:
    """Integrate the closed loop from 0 to ``stop_time`` [s] (see the module docstring):
    :func:`flexfmu.simulate.simulate_native` with the sampled law as its hook.

    ``controller`` the law on ``model``; ``clock`` its sample period (> 0) from t0 = 0;
    ``ref`` the set points (pitch, roll, yaw) [rad].  The other arguments as
    :func:`flexfmu.simulate.simulate_native` (``inputs`` and ``loads`` are added to the
    control torque); a sample of the outputs at a sample instant or load break is taken
    after it (with the new torque).  Statuses as simulate: 0 completed, -1 failed (the
    integration, or the law on a non-finite measurement), -2 interrupted.
    Raises ValueError on bad arguments, before any work."""
    if not isinstance(controller, Controller) or controller.model is not model:
        raise ValueError("controller must be a flexfmu.control.Controller of this model (Controller.of(model, law))")
    if not (isinstance(clock, SampleClock) and clock.period > 0 and clock.t0 == 0.0):
        raise ValueError(f"clock must be a flexfmu.control.SampleClock with period > 0 s from t0 = 0, got {clock!r}")
    names = [s.name for s in core_output_specs(model)]
    hook = _SampledLaw(controller, clock, np.asarray(ref, float), np.array([names.index(n) for n in controller.names]))
    res = simulate_native(model, orbit, stop_time, output_interval=output_interval, rtol=rtol, atol=atol,
                          inputs=inputs, x0=x0, progress=progress, sink=sink, should_stop=should_stop, warn=warn,
                          loads=loads, hook=hook)
    return ControlledRun(res, np.array(hook.sample_t), np.array(hook.torques).reshape(-1, 3))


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
