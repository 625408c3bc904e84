"""The propagator: the whole integration of a chunk in C, one foreign call per chunk.

:class:`Propagator` owns a model's compiled core (:class:`flexfmu.native.Core`),
its per-component tolerances (the rule of :func:`flexfmu.simulate.absolute_tolerances`),
the deployment breakpoints and velocity jumps (computed in C from the data
block, equal to :func:`flexfmu.simulate.deployment_breakpoints`), an optional
tumble limit and the integrator's step size, which carries over from one
:meth:`Propagator.advance` to the next (FMU doStep continuity).  One call
integrates [t, t_end] with the inputs held, samples every output at the
requested times from the dense output and returns the final state
(``c/propagate.h`` documents the loop).

:func:`simulate_native` is :func:`flexfmu.simulate.simulate` on top of it:
the same sample grid (:func:`flexfmu.simulate.sample_times`), the same
result type, chunks of 1/50 of the run (progress after each, Ctrl-C or
``should_stop`` between two keeps what was computed, status -2).

Statuses are data: ``AdvanceResult.status`` is ``"ok"``, ``"tumbled"`` or
``"failed"`` (with a message); invalid arguments raise ValueError naming
the argument.  Units: SI, times in s.
"""
from __future__ import annotations

import ctypes
import math
import time as _time
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from . import native
from .dynamics.eom import Inputs
from .dynamics import outputs as _outputs
from .dynamics.structure import SystemModel
from .orbit import KeplerOrbit
from .simulate import (MIN_RTOL, SimulationResult, absolute_tolerances, check_solver, check_times, initial_state,
                       is_interrupt, start_run, stiffness_warning)

__all__ = ["Propagator", "AdvanceResult", "AdvanceStats", "simulate_native", "CHUNKS"]

CHUNKS = 50                 # chunks per simulate_native run: progress and Ctrl-C granularity
STATUS = {native.FP_OK: "ok", native.FP_TUMBLED: "tumbled", native.FP_FAILED: "failed"}
TUMBLE_STATUS = 1           # SimulationResult.status of a run ended by the tumble limit


@dataclass(frozen=True)
class AdvanceStats:
    """Work of one :meth:`Propagator.advance`: right-hand sides of the integrator (steps,
    dense output, restarts), accepted and rejected steps, output evaluations (one
    right-hand side each), right-hand sides with a singular mass matrix, velocity jumps
    applied, and the step size carried to the next call [s] (0: to be selected)."""

    nfev: int
    steps: int
    rejected: int
    output_evals: int
    rhs_failures: int
    jumps: int
    h_next: float


@dataclass(frozen=True)
class AdvanceResult:
    """Result of one :meth:`Propagator.advance`.

    ``status`` "ok" (t_end reached), "tumbled" (``t`` is the crossing of the tumble
    limit) or "failed" (``t``, ``x`` the last accepted step; ``message`` says why);
    ``x`` the state at ``t`` after every event there; ``samples`` (k, n_outputs) the
    outputs at the first k requested sample times (k = all of them unless tumbled or
    failed), ``states`` (k, state size) the states there; ``stats`` the work done."""

    status: str
    message: str
    t: float
    x: np.ndarray
    samples: np.ndarray
    states: np.ndarray
    stats: AdvanceStats

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _axes_mask(axes: Sequence[str]) -> int:
    mask = 0
    for a in axes:
        if a not in native.FP_AXES:
            raise ValueError(f"tumble_axes: {a!r} is not one of {', '.join(native.FP_AXES)}")
        mask |= native.FP_AXES[a]
    return mask


def _f64(name: str, value, size: int) -> np.ndarray:
    """``value`` as a contiguous float64 vector of ``size`` entries, or ValueError naming it."""
    try:
        a = np.ascontiguousarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of {size} numbers, got {value!r}") from None
    if a.size != size:
        raise ValueError(f"{name} must have {size} elements, got {a.size}")
    return a


class Propagator:
    """Integrates a model in C, chunk by chunk (see the module docstring).

    ``rtol`` relative tolerance (>= 100 eps), ``atol`` the absolute tolerance of the
    quaternion, scaled per component as :func:`flexfmu.simulate.absolute_tolerances`;
    ``orbit`` the Keplerian orbit used by :meth:`advance` calls that give no
    ``theta_dot``/``n2``; ``tumble_limit`` [rad] (None: no limit) on ``tumble_axes``;
    ``h_max`` [s] and ``max_steps`` (step attempts per call, 0: no limit) bound the
    integrator.  ``convention`` at the deployment breakpoints: "simulate" (the default) as
    :func:`flexfmu.simulate.simulate` (the lengths of a velocity jump at tb -+ 1e-9 max(1, |tb|),
    the profile at t everywhere: both agree to round-off, the momenta are conserved across a
    jump to ~l_dot eps / l, 1e-10), or "exact" (the jump at l(tb) with the one-sided rates,
    momenta conserved to round-off; the integration leaving a breakpoint, and samples there,
    see the profile's right limit).
    Raises ValueError on bad arguments, NativeUnavailable without the core.
    Not thread-safe: one per thread.
    """

    def __init__(self, model: SystemModel, rtol: float = 1e-9, atol: float = 1e-12, *,
                 orbit: Optional[KeplerOrbit] = None, tumble_limit: Optional[float] = None,
                 tumble_axes: Sequence[str] = ("pitch", "roll"), h_max: float = math.inf, max_steps: int = 0,
                 convention: str = "simulate", core: Optional[native.Core] = None):
        rtol, atol = _tolerances(rtol, atol)
        self.model = model
        self.core = core if core is not None else native.Core(model)
        self._lib = native.library()
        self.rtol = float(rtol)
        self.atol = absolute_tolerances(model, float(atol))
        self.size = self.core.size
        specs = _outputs.core_output_specs(model)        # the core computes the built-in groups
        self.names = [s.name for s in specs]
        self.units = [s.unit for s in specs]
        self.n_outputs = self.core.n_outputs
        if len(self.names) != self.n_outputs:
            raise ValueError(f"Propagator: the core has {self.n_outputs} outputs, core_output_specs {len(self.names)}")
        err = ctypes.create_string_buffer(512)
        handle = self._lib.fp_create(ctypes.addressof(self.core._m), self.rtol, self.atol.ctypes.data,
                                     self.atol.size, err, 512)
        if not handle:
            raise ValueError(f"Propagator: {err.value.decode()}")
        self._p = handle
        self.orbit = None
        self.loads = None
        if orbit is not None:
            self.set_orbit(orbit)
        if convention not in native.FP_CONVENTIONS:
            raise ValueError(f"convention must be one of {', '.join(map(repr, native.FP_CONVENTIONS))}, "
                             f"got {convention!r}")
        self._lib.fp_set_convention(self._p, native.FP_CONVENTIONS[convention])
        self.convention = convention
        self.set_tumble(tumble_limit, tumble_axes)
        self.set_limits(h_max=h_max, max_steps=max_steps)
        self._call = native.Advance()
        self._zeros_Q = np.zeros(max(1, self.core.n))
        self._zeros_w = np.zeros(max(1, self.core.n_wheels))

    def __del__(self):
        p, lib = getattr(self, "_p", None), getattr(self, "_lib", None)
        if p and lib is not None:
            lib.fp_free(p)
            self._p = None

    # ------------------------------------------------------------------ configuration
    def _fail(self, what: str) -> None:
        raise ValueError(f"Propagator.{what}: {self._lib.fp_message(self._p).decode()}")

    def set_orbit(self, orbit: KeplerOrbit) -> None:
        """The orbit whose theta_dot(t) and mu / R(t)^3 the calls without held values use."""
        if not isinstance(orbit, KeplerOrbit):
            raise ValueError(f"orbit must be a flexfmu.orbit.KeplerOrbit, got {type(orbit).__name__}")
        self._orbit_c = native.Orbit.of(orbit)
        if self._lib.fp_set_orbit(self._p, ctypes.addressof(self._orbit_c)) != native.FP_OK:
            self._fail("set_orbit")
        self.orbit = orbit

    def orbit_state(self, t: float) -> tuple[float, float, float, float]:
        """(theta [rad], theta_dot [rad/s], R [m], mu / R^3 [1/s^2]) of the orbit at t [s], from C."""
        if self.orbit is None:
            raise ValueError("Propagator.orbit_state: no orbit (give orbit= or call set_orbit)")
        out = np.zeros(4)
        self._lib.fp_orbit_state(ctypes.addressof(self._orbit_c), float(t), out.ctypes.data)
        return tuple(float(v) for v in out)

    def set_loads(self, loads) -> None:
        """Evaluate the environment and actuator loads ``loads`` (a :class:`flexfmu.loads.native.NativeLoads`,
        kept alive here; None: none) in every right-hand side and output; the C loop sets their orbit
        state at each time of calls on the orbit."""
        from .loads.native import _lib

        if loads is not None and self.orbit is not None:
            loads.set_orbit(self.orbit)
        if _lib().fp_set_loads(self._p, loads.address if loads is not None else None) != native.FP_OK:
            self._fail("set_loads")
        self.loads = loads

    def set_tumble(self, limit: Optional[float], axes: Sequence[str] = ("pitch", "roll")) -> None:
        """Tumble limit [rad] on ``axes`` (of "pitch", "roll", "yaw"); None: no limit."""
        if limit is None:
            lim, mask = 0.0, 0
        else:
            try:
                lim = float(limit)
            except (TypeError, ValueError):
                raise ValueError(f"tumble_limit must be a number of radians, got {limit!r}") from None
            if not (math.isfinite(lim) and lim > 0):
                raise ValueError(f"tumble_limit must be finite and > 0 rad, got {limit!r}")
            mask = _axes_mask(axes)
            if not mask:
                raise ValueError("tumble_axes is empty: name at least one of pitch, roll, yaw")
        if self._lib.fp_set_tumble(self._p, lim, mask) != native.FP_OK:
            self._fail("set_tumble")
        self.tumble_limit = None if limit is None else lim
        self.tumble_axes = tuple(axes) if limit is not None else ()

    def set_input_rates(self, t0: float, torque_rate=None, Q_rate=None) -> None:
        """Inputs affine in time over the next calls: each call's held torque and Q plus
        ``torque_rate`` (3, N m/s) and ``Q_rate`` (n, N/s or N m/s) times (t - ``t0``) [s]
        (piecewise-linear loads, the calls cut at their corners).  Both None: held again."""
        if torque_rate is None and Q_rate is None:
            rc = self._lib.fp_set_input_rates(self._p, 0.0, None, None)
        else:
            tr = _f64("torque_rate", np.zeros(3) if torque_rate is None else torque_rate, 3)
            qr = _f64("Q_rate", np.zeros(self.core.n) if Q_rate is None else Q_rate, self.core.n)
            rc = self._lib.fp_set_input_rates(self._p, _scalar("t0", t0), tr.ctypes.data,
                                              qr.ctypes.data if self.core.n else None)
        if rc != native.FP_OK:
            self._fail("set_input_rates")

    def set_limits(self, h_max: float = math.inf, h_min: float = 0.0, max_steps: int = 0) -> None:
        """Largest and smallest step [s], step attempts per call (0: no limit)."""
        if self._lib.fp_set_limits(self._p, float(h_max), float(h_min), int(max_steps)) != native.FP_OK:
            self._fail("set_limits")

    @property
    def step(self) -> float:
        """The step size the next call tries first [s] (0: selected as scipy does)."""
        return float(self._lib.fp_get_step(self._p))

    @step.setter
    def step(self, h: float) -> None:
        if self._lib.fp_set_step(self._p, float(h)) != native.FP_OK:
            self._fail("step")

    def reset_step(self) -> None:
        """Forget the carried step size: the next call selects its initial step."""
        self.step = 0.0

    @property
    def breakpoints(self) -> list[tuple[float, bool]]:
        """(time [s], jumps) of the deployment breakpoints, ascending; the steps end on them."""
        cap = max(1, 4 * self.core.n_dep)
        ts, js = np.zeros(cap), np.zeros(cap, np.int32)
        count = self._lib.fp_breakpoints(self._p, ts.ctypes.data, js.ctypes.data, cap)
        return [(float(ts[i]), bool(js[i])) for i in range(count)]

    # ------------------------------------------------------------------ states
    def jump(self, t: float, x: np.ndarray) -> np.ndarray:
        """``x`` after the velocity jump of a constant-velocity deployment starting or stopping
        at t [s] (a copy of x when t is no such breakpoint)."""
        xa = _f64("x", x, self.size)
        y = np.empty(self.size)
        if self._lib.fp_jump(self._p, float(t), xa.ctypes.data, y.ctypes.data) != native.FP_OK:
            raise np.linalg.LinAlgError(self._lib.fp_message(self._p).decode())
        return y

    def initial_state(self, orbit: Optional[KeplerOrbit] = None, t0: float = 0.0) -> np.ndarray:
        """The spacecraft's initial state (:func:`flexfmu.simulate.initial_state`) after any
        velocity jump at ``t0`` [s]: the state :meth:`advance` expects at t0."""
        orbit = orbit if orbit is not None else self.orbit
        if orbit is None:
            raise ValueError("Propagator.initial_state: no orbit (give orbit= here or to the Propagator)")
        return self.jump(t0, initial_state(self.model, orbit))

    # ------------------------------------------------------------------ one chunk
    def advance(self, x: np.ndarray, t: float, t_end: float, inputs: Optional[Inputs] = None,
                theta_dot: Optional[float] = None, n2: Optional[float] = None,
                sample_times: Optional[np.ndarray] = None, *, end_jump: bool = True,
                out: Optional[np.ndarray] = None, states_out: Optional[np.ndarray] = None) -> AdvanceResult:
        """Integrate from (t, x) to t_end [s] in one C call.

        ``x`` the state at t after every event at t (e.g. :meth:`initial_state`, or the
        ``x`` of the previous result); ``inputs`` held over the call (default zero);
        ``theta_dot`` [rad/s] and ``n2`` = mu / R^3 [1/s^2] held (both given) or from the
        orbit (neither given); ``sample_times`` [s] non-decreasing in [t, t_end], where
        every output is evaluated (a sample at a breakpoint is after its jump);
        ``end_jump`` False leaves a velocity jump at t_end out of the returned state.
        ``out`` / ``states_out`` optional (len(sample_times), n_outputs) / (.., size)
        float64 C-contiguous arrays receiving the samples (no copy).
        Raises ValueError on bad arguments (sizes, non-finite values, t_end < t)."""
        xa = np.array(_f64("x", x, self.size))         # a copy: C writes the final state into it
        if inputs is None:
            torque, Q, wheel = np.zeros(3), self._zeros_Q, self._zeros_w
        else:
            torque = _f64("inputs.torque", inputs.torque, 3)
            Q = _f64("inputs.Q", inputs.Q, self.core.n) if self.core.n else self._zeros_Q
            wheel = _f64("inputs.wheel", inputs.wheel, self.core.n_wheels) if self.core.n_wheels else self._zeros_w
        c = self._call
        if (theta_dot is None) != (n2 is None):
            raise ValueError("Propagator.advance: give both theta_dot and n2 (held), or neither (from the orbit)")
        if theta_dot is None:
            if self.orbit is None:
                raise ValueError("Propagator.advance: no theta_dot/n2 and no orbit (give orbit= to the Propagator)")
            c.orbit, c.theta_dot, c.n2 = native.FP_ORBIT_KEPLER, 0.0, 0.0
        else:
            c.orbit, c.theta_dot, c.n2 = native.FP_ORBIT_HELD, _scalar("theta_dot", theta_dot), _scalar("n2", n2)
        ts = np.zeros(0) if sample_times is None else np.ascontiguousarray(sample_times, dtype=np.float64)
        if ts.ndim != 1:
            raise ValueError(f"sample_times must be a 1-D array of times [s], got shape {ts.shape}")
        k = ts.size
        Y = _out_array("out", out, (k, self.n_outputs))
        X = _out_array("states_out", states_out, (k, self.size))
        c.t, c.t_end = _scalar("t", t), _scalar("t_end", t_end)
        c.x = xa.ctypes.data
        c.torque, c.Q, c.wheel = torque.ctypes.data, Q.ctypes.data, wheel.ctypes.data
        c.flags = 0 if end_jump else native.FP_NO_END_JUMP
        c.sample_t, c.n_samples = (ts.ctypes.data if k else None), k
        c.sample_y = Y.ctypes.data if k else None
        c.sample_x = X.ctypes.data if k else None
        status = self._lib.fp_advance_call(self._p, ctypes.addressof(c))
        message = c.message.decode(errors="replace")
        if status == native.FP_BAD_INPUT:
            raise ValueError(f"Propagator.advance: {message}")
        done = int(c.samples_done)
        stats = AdvanceStats(int(c.nfev), int(c.steps), int(c.rejected), int(c.output_evals),
                             int(c.rhs_failures), int(c.jumps), float(c.h_next))
        return AdvanceResult(STATUS.get(status, "failed"), message or "ok", float(c.t_out), xa, Y[:done],
                             X[:done], stats)


def _tolerances(rtol, atol) -> tuple[float, float]:
    """(rtol, atol) checked: 100 eps <= rtol < 1 (no silent clamping here), finite atol >= 0."""
    try:
        r, a = float(rtol), float(atol)
    except (TypeError, ValueError):
        raise ValueError(f"rtol and atol must be numbers, got {rtol!r}, {atol!r}") from None
    if not (math.isfinite(r) and MIN_RTOL <= r < 1):
        raise ValueError(f"rtol must be a number in [100 eps = {MIN_RTOL:.3g}, 1), got {rtol!r}")
    if not (math.isfinite(a) and a >= 0):
        raise ValueError(f"atol must be a finite number >= 0, got {atol!r}")
    return r, a


def _scalar(name: str, v) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {v!r}") from None
    return f


def _out_array(name: str, a: Optional[np.ndarray], shape: tuple) -> np.ndarray:
    if a is None:
        return np.empty(shape)
    if (not isinstance(a, np.ndarray) or a.dtype != np.float64 or a.shape != shape
            or not a.flags.c_contiguous or not a.flags.writeable):
        raise ValueError(f"{name} must be a writeable C-contiguous float64 array of shape {shape}, got "
                         f"{getattr(a, 'dtype', type(a).__name__)} {getattr(a, 'shape', '')}")
    return a


# --------------------------------------------------------------------------- the whole run
def chunk_edges(breakpoints: Sequence[float], stop_time: float, chunks: int = CHUNKS) -> list[float]:
    """The ends [s] of the C calls of :func:`simulate_native`: the breakpoints in (0,
    stop_time) and 0, stop_time, each interval between them cut into pieces of at most
    stop_time / chunks.  The same edges as the segments of :func:`flexfmu.simulate.simulate`
    (its ``_segments``; a test keeps them equal), where scipy's solver restarts, so that a
    restarted run takes the same steps."""
    piece = stop_time / float(chunks)
    edges = sorted({0.0, stop_time, *[b for b in breakpoints if 0.0 <= b < stop_time]})
    fine = [edges[0]]
    for a, b in zip(edges[:-1], edges[1:]):
        k = max(1, int(np.ceil((b - a) / piece - 1e-9)))
        fine += [a + (b - a) * (i + 1) / k for i in range(k - 1)] + [b]
    return fine


def simulate_native(model: SystemModel, orbit: KeplerOrbit, stop_time: float, *,
                    output_interval: Optional[float] = None, rtol: float = 1e-9, atol: float = 1e-12,
                    inputs: Optional[Inputs] = None, x0: Optional[np.ndarray] = None,
                    progress: Optional[Callable[[float], None]] = None,
                    sink: Optional[Callable[[np.ndarray, np.ndarray], None]] = None,
                    should_stop: Optional[Callable[[], bool]] = None,
                    warn: Optional[Callable[[str], None]] = None,
                    tumble_limit: Optional[float] = None, chunks: int = CHUNKS,
                    restart: bool = True, convention: str = "simulate", loads=()) -> SimulationResult:
    """:func:`flexfmu.simulate.simulate` (method DOP853) with the integration in C.

    Integrates from 0 to ``stop_time`` [s] in ``chunks`` C calls; samples every output on
    :func:`flexfmu.simulate.sample_times` (every ``output_interval`` [s], default
    stop_time / 500, and ``stop_time``); the state at t = 0 (``x0`` or the spacecraft's
    initial state) gets the velocity jump of a deployment starting at 0, as in simulate.
    After each chunk: ``progress(fraction)``, ``sink(t, y)`` with the chunk's samples,
    ``should_stop()`` polled (True ends the run as interrupted, status -2, as does
    Ctrl-C); ``warn(text)`` with each warning.  ``tumble_limit`` [rad] on pitch and roll
    ends the run at the crossing with status 1 (None: no limit).  ``restart`` True selects a
    new initial step at every chunk, as simulate restarts scipy's solver at every segment:
    both then take the same steps and agree to round-off, far below the tolerance; False
    carries the step size over (a few steps fewer, results equal to the tolerance).
    ``convention`` at the deployment breakpoints: see :class:`Propagator`.
    ``loads`` (:class:`flexfmu.loads.Load`) are added to ``inputs``: the chunks also end at
    every load break (a table's times, a step, a pulse's ends), so each load is affine on a
    chunk: each C call holds its value at the chunk's start, plus its slope times the time
    since (:meth:`Propagator.set_input_rates`, only when a load is piecewise linear); a
    sample at a break time is taken after the break, as in simulate.
    Raises ValueError on bad times or tolerances, before any work."""
    stop_time, dt = check_times(stop_time, output_interval)
    _, rtol, notes = check_solver("DOP853", rtol, atol, resolve=False)
    if not (isinstance(chunks, int) and chunks >= 1):
        raise ValueError(f"chunks must be an integer >= 1, got {chunks!r}")
    u = inputs if inputs is not None else Inputs.zero(model)
    sched = _load_schedule(model, loads, u)
    x, t_out, warnings_, note = start_run(model, orbit, x0, stop_time, dt, notes, warn)
    prop = Propagator(model, rtol, atol, orbit=orbit, tumble_limit=tumble_limit, convention=convention)
    hint = stiffness_warning(model, orbit, stop_time, "DOP853", atol, x, rhs_cost=_rhs_cost(prop.core, x))
    if hint:
        note(hint)
    Y = np.empty((t_out.size, prop.n_outputs))
    X = np.empty((t_out.size, prop.size))
    extra = _Extra(model, orbit, u, sched)           # output groups added from outside (flexfmu.dynamics.outputs)
    load_breaks = set(sched.breaks(stop_time)) if sched is not None else set()
    env = _environment(prop, orbit)                  # [[environment]] / [[actuators]] of the spacecraft
    if env is not None:
        load_breaks |= set(env.environment.breaks(stop_time))
    edges = chunk_edges([b for b, _ in prop.breakpoints] + sorted(load_breaks), stop_time, chunks)
    status, message, t_reached, done, n_rhs, failures = 0, "completed", 0.0, 0, 0, 0
    wall0 = _time.perf_counter()
    try:
        x = prop.jump(0.0, x)
        for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            if should_stop is not None and should_stop():
                status, message = -2, f"interrupted at t = {t_reached:.6g} s"
                break
            last = i == len(edges) - 2
            if restart:
                prop.reset_step()
            # a sample at a load break belongs to the next chunk: after the break, as in simulate
            k1 = int(np.searchsorted(t_out, b, side="left" if b in load_breaks else "right"))
            if sched is not None and not sched.piecewise_constant:
                prop.set_input_rates(a, *sched.rates_on(a, b))
            if env is not None:                      # schedules (thrusters) are constant on a chunk
                env.set_inputs(env.environment.inputs_at(a))
            r = prop.advance(x, a, b, u if sched is None else sched.inputs_on(a, b), sample_times=t_out[done:k1], out=Y[done:k1], states_out=X[done:k1],
                             end_jump=not last)           # simulate keeps the state before a jump at stop_time
            n_rhs += r.stats.nfev + r.stats.output_evals
            failures += r.stats.rhs_failures
            if sink is not None and r.samples.shape[0]:
                ts = t_out[done:done + r.samples.shape[0]]
                sink(ts, extra.rows(ts, r.samples, r.states))
            done += r.samples.shape[0]
            t_reached = r.t
            x = r.x
            if progress is not None:
                progress(min(t_reached / stop_time, 1.0))
            if r.status == "tumbled":
                status, message = TUMBLE_STATUS, r.message
                break
            if r.status != "ok":
                status, message = -1, r.message
                break
    except KeyboardInterrupt as e:               # between two chunks (a C call is not interrupted)
        if not is_interrupt(e):
            raise
        status, message = -2, f"interrupted at t = {t_reached:.6g} s"
    if failures:
        note(f"the mass matrix was singular in {failures} right-hand sides (those steps were rejected)")
    if done < t_out.size:
        note(f"{t_out.size - done} of {t_out.size} planned samples not computed: the run ended at "
             f"t = {t_reached:.6g} s" + (f", the last sample is at t = {t_out[done - 1]:.6g} s" if done else ""))
    if status == 0 and warnings_:
        message = f"completed with {len(warnings_)} warning{'s' if len(warnings_) > 1 else ''}"
    wall = _time.perf_counter() - wall0
    return SimulationResult(t_out[:done].copy(), extra.rows(t_out[:done], Y[:done], X[:done]), prop.names + extra.names,
                            prop.units + extra.units, X[:done], status, message, wall, n_rhs, warnings_, t_reached,
                            t_out.size)


class _Extra:
    """The output groups added by :func:`flexfmu.dynamics.outputs.register_group`, evaluated in
    Python from the sampled states after the core's outputs (nothing to do without them)."""

    def __init__(self, model: SystemModel, orbit: KeplerOrbit, u: Inputs, sched):
        self.model, self.orbit, self.u, self.sched = model, orbit, u, sched
        self.groups = _outputs.extra_groups()
        specs = [s for g in self.groups for s in g.specs(model)]
        self.names = [s.name for s in specs]
        self.units = [s.unit for s in specs]

    def rows(self, t: np.ndarray, y: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``y`` (the core's outputs at times t) with the added groups' columns appended."""
        if not self.groups:
            return y
        cols = np.empty((t.size, len(self.names)))
        for i, ti in enumerate(t):
            _, thd, _, _, n2 = self.orbit.state_scalar(float(ti))
            u = self.u if self.sched is None else self.sched.inputs_at(float(ti))
            sample = _outputs.Sample(self.model, float(ti), x[i], thd, u, n2)
            cols[i] = _outputs.evaluate_groups(self.model, sample, self.groups)
        return np.hstack([y, cols])


def _environment(prop: Propagator, orbit: KeplerOrbit):
    """The spacecraft's environment and actuator loads (flexfmu.loads.registry), compiled and set on
    ``prop``; None without any."""
    from .loads import registry

    env = registry.resolve(prop.model)
    if env is None:
        return None
    from .loads.native import NativeLoads

    loads = NativeLoads(env, orbit)
    prop.set_loads(loads)
    return loads


def _load_schedule(model: SystemModel, loads, u: Inputs):
    """The Schedule of ``loads`` over ``u`` (None without loads)."""
    if not loads:
        return None
    from .loads import schedule

    return schedule(model, loads, u)


def _rhs_cost(core: native.Core, x: np.ndarray) -> float:
    """Wall time [s] of one compiled right-hand side here (the stiffness estimate's unit)."""
    return core.rhs_seconds(0.0, x, Inputs.zero(core.model), 1e-3, 1e-6)
