"""Monolithic simulation: the reference that co-simulation results are compared with.

Integrates the equations of :mod:`flexfmu.dynamics.eom` with scipy's ODE
solvers (default DOP853, rtol 1e-9 and per-component absolute tolerances,
docs/model.md "Integration"), piecewise between the breakpoints of the
deployment profiles; where a constant-velocity profile starts or stops the
velocities jump by the momentum-conserving impulse of
:func:`flexfmu.dynamics.invariants.velocity_jump`.

The solver is stepped here (not through ``solve_ivp``) so that samples are
taken as soon as a step passes them and handed in chunks to an optional
``sink`` (e.g. a :class:`CsvWriter`), and so that a stop request
(``should_stop``, e.g. a :class:`SigintFlag`) is honoured between two steps.
Solver failure is data: the result carries ``status``, ``message``,
``warnings`` and everything computed up to the failure.
"""
from __future__ import annotations

import io
import math
import time as _time
import warnings as _warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from . import native
from .config.model import Spacecraft
from .dynamics import outputs as _outputs
from .dynamics.eig import generalized_eigh
from .dynamics.eom import Inputs, derivative, evaluate, lengths_at, stiffness_damping
from .dynamics.invariants import velocity_jump
from .dynamics.outputs import evaluate_outputs, output_specs
from .dynamics.structure import SystemModel, build
from .native.textout import csv_rows
from .orbit import KeplerOrbit
from .propagate import (MIN_RTOL, PieceLengths, Propagator, _environment, _load_schedule, _rhs_cost,
                        absolute_tolerances, breakpoint_eps, check_convention, deployment_breakpoints, initial_state,
                        jump_lengths, lengths_one_sided)

#: scipy's solver classes by name (imported only when the Python driver runs: the C path
#: never needs scipy.integrate, whose import is a third of a short run's process wall)
METHODS = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")
# explicit methods: (stability bound |h omega| on the imaginary axis, right-hand sides per step),
# the bound from each tableau's stability function |R(i y)| <= 1 (scipy's A, B coefficients)
EXPLICIT = {"RK23": (1.73, 3), "RK45": (1.0, 6), "DOP853": (5.96, 12)}
MAX_STOP_TIME = 1e9            # s (31.7 years): beyond, a typo rather than a study
MIN_STOP_TIME = 1e-6           # s
MAX_SAMPLES = 10_000_000       # rows: ~ 4 GB of outputs for pmc
STATUS_NAMES = {0: "completed", 1: "tumbled", -1: "failed", -2: "interrupted"}


# eq=False: array fields have no value equality (a generated == would raise), so compare by identity
@dataclass(eq=False)
class SimulationResult:
    """Outputs ``y`` (len(t), len(names)) at times ``t`` [s]; ``states`` the raw
    state vectors; ``status`` 0 success, -1 integration failure, -2 interrupted
    (Ctrl-C): the samples computed before are kept.  ``t_reached`` [s] the time
    the integration got to, ``samples_planned`` the number of samples asked
    for, ``warnings`` everything worth a look (clamped tolerance, stiffness,
    solver warnings, samples not computed)."""

    t: np.ndarray
    y: np.ndarray
    names: list
    units: list
    states: np.ndarray
    status: int = 0
    message: str = "completed"
    wall_time: float = 0.0
    n_rhs: int = 0
    warnings: list = field(default_factory=list)
    t_reached: float = 0.0
    samples_planned: int = 0

    @property
    def success(self) -> bool:
        return self.status == 0

    @property
    def verdict(self) -> str:
        """'completed', 'failed' or 'interrupted'."""
        return STATUS_NAMES.get(self.status, "failed")

    def column(self, name: str) -> np.ndarray:
        try:
            return self.y[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no output named {name!r}; known: {self.names}") from None

    def write_csv(self, path: Path) -> Path:
        with CsvWriter(path, self.names) as w:
            w.write(self.t, self.y)
        return Path(path)


# --------------------------------------------------------------------------- checks
def check_times(stop_time, output_interval=None, *, stop_name: str = "stop_time",
                interval_name: str = "output_interval") -> tuple[float, float]:
    """(stop_time, interval) [s] validated: finite, positive, within
    [MIN_STOP_TIME, MAX_STOP_TIME], interval <= stop_time and at most
    MAX_SAMPLES samples.  The interval defaults to stop_time / 500.
    Raises ValueError naming the argument (``stop_name``, ``interval_name``)."""
    try:
        stop = float(stop_time)
    except (TypeError, ValueError):
        raise ValueError(f"{stop_name} must be a number of seconds, got {stop_time!r}") from None
    if not math.isfinite(stop) or stop <= 0:
        raise ValueError(f"{stop_name} must be a finite number of seconds > 0, got {stop_time!r}")
    if not MIN_STOP_TIME <= stop <= MAX_STOP_TIME:
        raise ValueError(f"{stop_name} = {stop:g} s is outside [{MIN_STOP_TIME:g}, {MAX_STOP_TIME:g}] s")
    if output_interval is None:
        return stop, stop / 500.0
    try:
        dt = float(output_interval)
    except (TypeError, ValueError):
        raise ValueError(f"{interval_name} must be a number of seconds, got {output_interval!r}") from None
    if not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"{interval_name} must be a finite number of seconds > 0, got {output_interval!r}")
    if dt > stop:
        raise ValueError(f"{interval_name} = {dt:g} s is longer than {stop_name} = {stop:g} s")
    if stop / dt > MAX_SAMPLES:
        raise ValueError(f"{interval_name} = {dt:g} s gives {stop / dt:.3g} samples in {stop:g} s, more than "
                         f"{MAX_SAMPLES:,}: choose a longer interval")
    return stop, dt


def check_solver(method, rtol, atol, *, method_name: str = "method", rtol_name: str = "rtol",
                 atol_name: str = "atol", resolve: bool = True) -> tuple:
    """(solver class, rtol used, warnings): a known method (a name of METHODS or an
    OdeSolver subclass), 0 < rtol < 1 (below
    MIN_RTOL it is raised to MIN_RTOL with a warning, as scipy would silently),
    finite atol >= 0.  Raises ValueError naming the argument.  ``resolve=False``
    checks without importing scipy and returns the method's name instead of its class."""
    if isinstance(method, type):
        from scipy.integrate import OdeSolver

        cls = method if issubclass(method, OdeSolver) else None     # as solve_ivp takes it
    elif isinstance(method, str) and method in METHODS:
        if resolve:
            import scipy.integrate

            cls = getattr(scipy.integrate, method)
        else:
            cls = method
    else:
        cls = None
    if cls is None:
        raise ValueError(f"{method_name} {method!r} is not one of {', '.join(METHODS)}")
    notes = []
    try:
        r = float(rtol)
        a = float(atol)
    except (TypeError, ValueError):
        raise ValueError(f"{rtol_name} and {atol_name} must be numbers, got {rtol!r}, {atol!r}") from None
    if not (math.isfinite(r) and 0 < r < 1):
        raise ValueError(f"{rtol_name} must be a number in (0, 1), got {rtol!r}")
    if not (math.isfinite(a) and a >= 0):
        raise ValueError(f"{atol_name} must be a finite number >= 0, got {atol!r}")
    if r < MIN_RTOL:
        notes.append(f"{rtol_name} = {r:g} is below the solvers' floor 100 eps; {MIN_RTOL:.3g} was used")
        r = MIN_RTOL
    return cls, r, notes


def sample_times(stop_time: float, interval: float) -> np.ndarray:
    """0, dt, 2 dt, ... up to ``stop_time`` [s], which always ends the grid: a
    shorter last interval rather than a lost final state.  A last multiple within
    round-off (1e-9 dt) of ``stop_time`` is taken as ``stop_time`` itself."""
    n = int(math.floor(stop_time / interval + 1e-9))
    t = np.arange(n + 1, dtype=float) * interval
    if stop_time - t[-1] > 1e-9 * interval:
        t = np.append(t, stop_time)
    else:
        t[-1] = stop_time
    return t


# --------------------------------------------------------------------------- model helpers
def start_run(model: SystemModel, orbit: KeplerOrbit, x0, stop_time: float, dt: float, notes: list,
              warn: Optional[Callable[[str], None]]):
    """What both drivers (Python here, C in flexfmu.propagate) begin with: the initial
    state (``x0`` checked against the layout, else the spacecraft's), the sample grid,
    and the warnings list with ``note(text)``, which also calls ``warn``; ``notes`` are
    noted first.  Returns (x, t_out, warnings, note)."""
    x = initial_state(model, orbit) if x0 is None else np.array(x0, float)
    if x.shape != (model.layout.size,):
        raise ValueError(f"x0 must have {model.layout.size} components (layout {model.layout.names}), "
                         f"got shape {x.shape}")
    warnings_: list[str] = []

    def note(text: str) -> None:
        warnings_.append(text)
        if warn is not None:
            warn(text)

    for text in notes:
        note(text)
    return x, sample_times(stop_time, dt), warnings_, note


def _modes(model: SystemModel, orbit: KeplerOrbit, t: float, x: np.ndarray):
    """(w2 [rad^2/s^2], V, M) of K v = w^2 M v at time ``t`` [s], M the elastic mass with the
    attitude free (M_pp - M_wp^T J^-1 M_wp); None for a rigid model or a mass matrix
    that is not positive definite (no estimate rather than a wrong one)."""
    if model.layout.n == 0:
        return None
    _, thd, _, _, n2 = orbit.state_scalar(t)
    _, _, (_, mt, _, _, _) = evaluate(model, t, x, Inputs.zero(model), thd, n2)
    K, _ = stiffness_damping(model, lengths_at(model, t)[0] if model.deploying else None)
    M = mt.M_pp - mt.M_wp.T @ np.linalg.solve(mt.J, mt.M_wp)
    try:
        w2, V = generalized_eigh(0.5 * (K + K.T), 0.5 * (M + M.T))
    except (np.linalg.LinAlgError, ValueError):
        return None
    return np.maximum(w2, 0.0), V, M



def _dominant(V: np.ndarray, M: np.ndarray, i: int, names: list) -> list:
    """Coordinates carrying at least half the largest kinetic-energy share of mode ``i``
    (all of them when symmetric members share a mode: no round-off tie decides)."""
    share = np.abs(V[:, i] * (M @ V[:, i]))
    return [n for n, s in zip(names, share) if s >= 0.5 * share.max()]


def natural_frequencies(model: SystemModel, orbit: KeplerOrbit, t: float = 0.0,
                        x: Optional[np.ndarray] = None) -> list[tuple[float, list]]:
    """(frequency [Hz], dominant coordinate names) of the elastic modes at time ``t`` [s]
    (attitude free, see :func:`_modes`), increasing; empty when there is no estimate."""
    x = initial_state(model, orbit) if x is None else x
    return _frequencies(model, _modes(model, orbit, t, x))


def _frequencies(model: SystemModel, modes) -> list[tuple[float, list]]:
    """natural_frequencies of the result ``modes`` of :func:`_modes` (None: no estimate)."""
    if modes is None:
        return []
    w2, V, M = modes
    names = [c.name for c in model.layout.coordinates]
    return [(math.sqrt(w) / (2 * math.pi), _dominant(V, M, i, names)) for i, w in enumerate(w2)]


def _where(coords: list, model: SystemModel) -> str:
    """'B1.z1, B2.z1 (members B1, B2)'."""
    members = list(dict.fromkeys(c.member for c in model.layout.coordinates if c.name in coords))
    return f"{', '.join(coords)} (member{'s' if len(members) > 1 else ''} {', '.join(members)})"


# an oscillation excited to 1e-4 .. 1e-2 m at rtol 1e-9 costs DOP853 7 .. 18 steps a period (sfu, pmc), Radau more
STEPS_PER_PERIOD = 10
EXCITED = 1e4             # x the elastic tolerance 100 atol [m]: an amplitude above it is resolved, not damped
QUIET_WALL = 60.0         # s: a run estimated to take longer because of one mode earns a warning
STEP_OVERHEAD = 1.5       # a solver step costs ~1 .. 2 x its right-hand sides (sfu, pmc with DOP853)


def rhs_seconds(model: SystemModel, orbit: KeplerOrbit, x: np.ndarray, calls: int = 5) -> float:
    """Wall time [s] of one right-hand side on this machine (best of ``calls``, after a first
    call that may compile)."""
    u = Inputs.zero(model)
    _, thd, _, _, n2 = orbit.state_scalar(0.0)
    derivative(model, 0.0, x, u, thd, n2)
    best = math.inf
    for _ in range(calls):
        t0 = _time.perf_counter()
        derivative(model, 0.0, x, u, thd, n2)
        best = min(best, _time.perf_counter() - t0)
    return best


def stiffness_warning(model: SystemModel, orbit: KeplerOrbit, stop_time: float, method: str,
                      atol: float = 1e-12, x0: Optional[np.ndarray] = None,
                      rhs_cost: Optional[float] = None) -> Optional[str]:
    """A warning, naming the mode's coordinate and member, when the model's highest natural
    frequency makes the run take longer than QUIET_WALL (``rhs_cost`` [s] per right-hand
    side, measured when not given):

    - excited at t = 0 (modal amplitude above EXCITED x the elastic tolerance 100 atol
      [m]): every method must resolve it, ~STEPS_PER_PERIOD steps a period;
    - otherwise, for an explicit ``method``: its stability bound on the step (frequencies
      at t = 0, the deployment breakpoints and ``stop_time``); an implicit method (Radau,
      LSODA) need not resolve the mode.
    """
    x = initial_state(model, orbit) if x0 is None else np.asarray(x0, float)
    lay = model.layout
    m0 = _modes(model, orbit, 0.0, x)
    if m0 is None:
        return None
    w2, V, M = m0
    names = [c.name for c in lay.coordinates]
    bound, stages = EXPLICIT.get(method, (None, 12))
    cost = [rhs_cost]

    def wall(steps: float) -> float:
        if cost[0] is None:
            cost[0] = rhs_seconds(model, orbit, x)
        return steps * stages * STEP_OVERHEAD * cost[0]

    q = V.T @ (M @ x[lay.p])                    # modal coordinates (V is M-orthonormal)
    qd = V.T @ (M @ x[lay.p_dot])
    for i in reversed(range(w2.size)):
        w = math.sqrt(w2[i])
        if w == 0.0:
            break
        steps = stop_time * w / (2 * math.pi) * STEPS_PER_PERIOD
        if steps < 1000 or wall(steps) <= QUIET_WALL:
            break                                # the lower modes are cheaper still
        amp = math.hypot(q[i], qd[i] / w) * float(np.abs(V[:, i]).max())      # [m] or [rad]
        if amp > EXCITED * 100 * atol:
            coords = _dominant(V, M, i, names)
            unit = lay.coordinates[lay.index(coords[0])].unit
            who = ", ".join(dict.fromkeys(c.member for c in lay.coordinates if c.name in coords))
            return (f"expensive: a mode of {_where(coords, model)} at {w / (2 * math.pi):.3g} Hz is excited at "
                    f"t = 0 (amplitude {amp:.2g} {unit}): every method must resolve it, at least {steps:.2g} "
                    f"steps (~{STEPS_PER_PERIOD} a period, ~{_duration(wall(steps))} here) for {stop_time:g} s. "
                    f"Reduce the initial deflection, the stiffness or the modes of {who}, or shorten the run")
    if bound is None:
        return None
    # the modes change in time only with the deployed lengths (K and M of _modes): without a
    # deploying member those at t = 0 (m0) hold for the whole run
    later = sorted({stop_time, *[b for b, _ in deployment_breakpoints(model, stop_time)]} - {0.0}) \
        if model.deploying else []
    freqs = _frequencies(model, m0) + [fc for t in later for fc in natural_frequencies(model, orbit, t, x)]
    best = max(freqs, default=None)
    if best is None or best[0] <= 0:
        return None
    f, coords = best
    h = bound / (2 * math.pi * f)
    steps = stop_time / h
    if steps < 1000 or wall(steps) <= QUIET_WALL:
        return None
    return (f"stiff: a mode of {_where(coords, model)} at {f:.3g} Hz; the "
            f"explicit {method} is stable only with steps below {h:.2g} s: at least {steps:.2g} steps "
            f"(~{_duration(wall(steps))} here) for {stop_time:g} s. That mode is not excited at t = 0: "
            f"an implicit method need not resolve it, use method Radau or LSODA (--method Radau)")


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.2g} h"


# --------------------------------------------------------------------------- writing and interrupting
class CsvWriter:
    """results.csv written as the run goes: a header, then rows appended and
    flushed per chunk, so the file is valid (whole rows) after every chunk."""

    def __init__(self, path: Path, names: list):
        import csv  # lazy: the header's quoting; a run through the API writes no file (its start-up)

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rows = 0
        self._f = self.path.open("wb")
        buf = io.StringIO()
        csv.writer(buf).writerow(["time"] + list(names))
        self._f.write(buf.getvalue().encode("utf-8"))
        self._f.flush()

    def write(self, t: np.ndarray, y: np.ndarray) -> None:
        """Append rows (time [s], outputs); usable as ``simulate(..., sink=writer.write)``.
        Each value in digits that read back to the same double, laid out as ``repr`` (and
        csv.writer) would, and repr's digits in all but ~0.1 % of values; formatted by the
        compiled core when it is there (``native/textout.py``: 60 ns a value against 600 ns
        for ``repr``)."""
        if len(t) == 0:
            return
        table = np.column_stack([np.asarray(t, float), np.asarray(y, float).reshape(len(t), -1)])
        self._f.write(csv_rows(table))
        self._f.flush()                           # one write per chunk: no half rows on a crash
        self.rows += len(t)

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    def __enter__(self) -> "CsvWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SigintFlag:
    """While active (``with SigintFlag() as stop:``), Ctrl-C (SIGINT) only sets a flag,
    read by calling the object (``simulate(..., should_stop=stop)``), so no
    KeyboardInterrupt is raised inside compiled code or scipy (where it surfaces as
    SystemError).  A second Ctrl-C raises KeyboardInterrupt as usual, an escape
    from a hang.  The previous handler is restored on exit.  Outside the main
    thread signals cannot be caught, and an ignored SIGINT stays ignored: the
    flag then stays unset."""

    def __init__(self) -> None:
        self.requested = False
        self._old = None

    def _handler(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __call__(self) -> bool:
        return self.requested

    def __enter__(self) -> "SigintFlag":
        import signal  # lazy: only a command line catches Ctrl-C (the API's start-up)
        import threading  # lazy: as signal

        if threading.current_thread() is threading.main_thread():
            if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
                return self                     # ignored by our parent (nohup, `cmd &`): stays ignored
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        if self._old is not None:
            import signal  # lazy: as in __enter__

            signal.signal(signal.SIGINT, self._old)
            self._old = None


def is_interrupt(e: BaseException) -> bool:
    """A KeyboardInterrupt, or an error it caused (numba's dispatcher and C
    extensions turn a KeyboardInterrupt raised inside them into SystemError)."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


class _Stop(Exception):
    """Raised inside the stepping loop when a stop is requested."""


# --------------------------------------------------------------------------- the integration
def simulate(model: SystemModel, orbit: KeplerOrbit, stop_time: float, *,
             output_interval: Optional[float] = None, rtol: float = 1e-9, atol: float = 1e-12,
             method: str = "DOP853", inputs: Optional[Inputs] = None,
             x0: Optional[np.ndarray] = None,
             progress: Optional[Callable[[float], None]] = None,
             sink: Optional[Callable[[np.ndarray, np.ndarray], None]] = None,
             should_stop: Optional[Callable[[], bool]] = None,
             warn: Optional[Callable[[str], None]] = None,
             flush_every: float = 0.5, engine: str = "auto", loads=(), convention: str = "exact") -> SimulationResult:
    """Integrate from 0 to ``stop_time`` [s] and sample the outputs every
    ``output_interval`` [s] (default stop_time / 500), always including
    ``stop_time`` (a shorter last interval).

    ``engine``: ``"c"`` integrates in the compiled core
    (:func:`simulate_native`: DOP853 in C, one call per
    chunk of 1/50 of the run), ``"python"`` steps scipy's solver over the
    reference equations; ``"auto"`` (default) takes C for DOP853 when the core
    is available (:func:`flexfmu.native.available`), else Python.  ``loads``
    (:class:`flexfmu.loads.Load` descriptions) add time-varying torques and
    generalized forces to ``inputs``: both engines restart the integration at every
    load break time and evaluate the loads at every right-hand side and sample
    (the C core as value + slope x time on each segment).  The two
    take the same steps and agree to round-off amplified by the step control
    (measured 5e-10 of the peak, tests/native/test_propagate.py).

    ``convention`` at the deployment breakpoints, both engines (:class:`flexfmu.propagate.Propagator`):
    "exact" (default; a velocity jump conserves the generalized momenta to round-off, a
    solver run starting on a breakpoint sees the profiles' right limit, one ending on it the
    left) or "simulate" (the earlier convention, to reproduce results made with it).  A sample
    at a breakpoint is the state after its jump, its outputs with the right limit (the left at
    ``stop_time``, where the state is the one before a jump there).

    ``progress(fraction)`` is called after every solver step; ``sink(t, y)``
    receives the samples in chunks as they are computed (at least every
    ``flush_every`` s of wall time, and at the end); ``should_stop()`` is polled
    between steps: True ends the run as interrupted (status -2).  ``warn(text)``
    is called with each warning as it arises (they are also in the result).
    A KeyboardInterrupt during the run also ends it as interrupted.
    Raises ValueError on bad times, method or tolerances, before any work.
    """
    if engine not in ("auto", "c", "python"):
        raise ValueError(f"engine must be 'auto', 'c' or 'python', got {engine!r}")
    check_convention(convention)
    sched = _schedule(model, loads, inputs)
    if use_core(method, engine):
        return simulate_native(model, orbit, stop_time, output_interval=output_interval, rtol=rtol, atol=atol,
                               inputs=inputs, x0=x0, progress=progress, sink=sink, should_stop=should_stop,
                               warn=warn, loads=sched.loads if sched is not None else (), convention=convention)
    env = _reference_loads(model)       # [[environment]] / [[actuators]]: their Python reference
    stop_time, dt = check_times(stop_time, output_interval)
    solver_cls, rtol, notes = check_solver(method, rtol, atol)
    u = inputs if inputs is not None else Inputs.zero(model)
    x, t_out, warnings_, note = start_run(model, orbit, x0, stop_time, dt, notes, warn)
    hint = stiffness_warning(model, orbit, stop_time, solver_cls.__name__, atol, x)
    if hint:
        note(hint)

    atol_v = absolute_tolerances(model, atol)
    orbit_at = orbit.state_scalar
    counter = [0]

    rhs_failures: list[str] = []
    nan = np.full(x.size, np.nan)

    seg = [0.0, 0.0]                     # the current segment [a, b]: a load break at b is left out

    def inputs_at(t):
        if sched is None:
            return u
        return sched.inputs_at(t, left=t > 0.5 * (seg[0] + seg[1]))

    env_u = [None]                       # the loads' inputs held on the segment (schedules switch at its ends)

    def loaded(t, y, base: Inputs, u_env=None, lengths=None) -> Inputs:
        """``base`` plus the environment and actuator loads' torque and generalized forces at (t, y),
        with the loads' inputs ``u_env`` (default: their schedules at t) and the deploying members'
        ``lengths`` (default: the profile at t; the rhs passes the one-sided limit at a breakpoint)."""
        if env is None:
            return base
        tau, Q = env.generalized_force(t, y, orbit, u_env, lengths)
        return Inputs(np.asarray(base.torque, float) + tau, np.asarray(base.Q, float) + Q, base.wheel)

    aux = model.layout.aux
    piece = PieceLengths(model, deployment_breakpoints(model, math.inf), convention)   # one-sided limits

    def rhs(t, y):
        counter[0] += 1
        # a trial stage of an oversized step can overflow: NaN makes the solver reject the step and
        # shrink it, where an exception from the equations would end the run
        if not np.isfinite(y).all():
            return nan
        _, thd, _, _, n2 = orbit_at(t)
        try:
            lengths = piece.at(t)            # the one-sided limit on a breakpoint, for the loads too
            xd = derivative(model, t, y, loaded(t, y, inputs_at(t), env_u[0], lengths), thd, n2, lengths)[0]
            if env is not None and aux.stop > aux.start:
                xd[aux] = env.aux_derivative(t, y, orbit, env_u[0], lengths)
            return xd
        except (np.linalg.LinAlgError, ZeroDivisionError, FloatingPointError) as e:
            rhs_failures.append(f"{type(e).__name__} at t = {t:.6g} s: {e}")
            return nan

    base_at = (lambda t: u) if sched is None else sched.inputs_at
    sampler = _Sampler(t_out, model, orbit, lambda t, y, lengths=None: loaded(t, y, base_at(t), None, lengths), sink,
                       flush_every)
    breaks = list(sched.breaks(stop_time)) if sched is not None else []
    if env is not None:
        breaks += list(env.breaks(stop_time))
    fine, jumps = _segments(model, stop_time, breaks)
    status, message = 0, "completed"
    t_reached = 0.0
    wall0 = _time.perf_counter()
    with _warnings.catch_warnings(record=True) as caught:
        try:
            for a, b in zip(fine[:-1], fine[1:]):
                last = b == fine[-1]
                if a in jumps:
                    x = velocity_jump(model, a, x, *jump_lengths(model, a, convention))
                sampler.at_start(a, x)
                seg[:] = a, b
                piece.start(a, b)
                if env is not None:
                    env_u[0] = env.inputs_at(a)
                solver = solver_cls(rhs, a, x, b, rtol=rtol, atol=atol_v)
                while solver.status == "running":
                    if should_stop is not None and should_stop():
                        raise _Stop
                    msg = solver.step()
                    if solver.status == "failed":
                        why = (f"; the equations failed {len(rhs_failures)} times, last {rhs_failures[-1]}"
                               if rhs_failures else "")
                        status, message = -1, f"integration failed at t = {solver.t:.6g} s: {msg}{why}"
                        break
                    if not np.all(np.isfinite(solver.y)):
                        status, message = -1, f"integration failed at t = {solver.t:.6g} s: the state is not finite"
                        break
                    sampler.after_step(solver, b, last)
                    t_reached = solver.t
                    if progress is not None:
                        progress(min(t_reached / stop_time, 1.0))
                if status:
                    break
                x = solver.y
        except _Stop:
            status, message = -2, f"interrupted at t = {t_reached:.6g} s"
        except (KeyboardInterrupt, SystemError) as e:
            if not is_interrupt(e):
                raise
            status, message = -2, f"interrupted at t = {t_reached:.6g} s"
        sampler.emit()
    _report_python_warnings(caught, note)
    t_all, Y, X = sampler.arrays()
    if t_all.size < t_out.size:
        note(f"{t_out.size - t_all.size} of {t_out.size} planned samples not computed: the run ended at "
             f"t = {t_reached:.6g} s" + (f", the last sample is at t = {t_all[-1]:.6g} s" if t_all.size else ""))
    if status == 0 and warnings_:
        message = f"completed with {len(warnings_)} warning{'s' if len(warnings_) > 1 else ''}"
    return SimulationResult(t_all, Y, sampler.names, sampler.units, X, status, message,
                            _time.perf_counter() - wall0, counter[0], warnings_, t_reached, t_out.size)


# --------------------------------------------------------------------------- the whole run in C
CHUNKS = 50                 # chunks per simulate_native run: progress and Ctrl-C granularity
TUMBLE_STATUS = 1           # SimulationResult.status of a run ended by the tumble limit


def chunk_edges(breakpoints: Sequence[float], stop_time: float, chunks: int = CHUNKS) -> list[float]:
    """The ends [s] of the C calls of :func:`simulate_native`: the breakpoints in (0,
    stop_time) and 0, stop_time, each interval between them cut into pieces of at most
    stop_time / chunks.  The same edges as the segments of :func:`simulate`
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
                    restart: bool = True, convention: str = "exact", loads=(), hook=None) -> SimulationResult:
    """:func:`simulate` (method DOP853) with the integration in C (:class:`flexfmu.propagate.Propagator`).

    Integrates from 0 to ``stop_time`` [s] in ``chunks`` C calls; samples every output on
    :func:`sample_times` (every ``output_interval`` [s], default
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
    ``hook`` (a sampled controller, :func:`flexfmu.closed_loop.simulate_controlled`): an object
    with ``instants(stop_time)`` [s] and ``torque(t, x, prop)`` [N.m]; the C calls then end at its
    instants and the load breaks only (not ``chunks``), the step size carries over (as an FMU's
    doStep), each call adds ``torque`` at its start to the inputs, a sample at an instant is taken
    after it, and a ValueError of ``torque`` ends the run as failed (status -1, its message).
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
    if hook is None:
        edges = chunk_edges([b for b, _ in prop.breakpoints] + sorted(load_breaks), stop_time, chunks)
    else:                                            # a sampled controller: its instants, no restarts
        instants = {t for t in hook.instants(stop_time) if 0.0 < t < stop_time}
        edges = sorted({0.0, *instants, *[b for b in load_breaks if 0.0 < b < stop_time], stop_time})
        load_breaks = load_breaks | instants        # a sample there is taken after it, as at a load break
        restart = False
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
            k1 = int(np.searchsorted(t_out, b, side="left" if b in load_breaks and not last else "right"))
            if sched is not None and not sched.piecewise_constant:
                prop.set_input_rates(a, *sched.rates_on(a, b))
            if env is not None:                      # schedules (thrusters) are constant on a chunk
                env.set_inputs(env.environment.inputs_at(a))
            held = u if sched is None else sched.inputs_on(a, b)
            if hook is not None:
                try:
                    tau = hook.torque(a, x, prop)
                except ValueError as e:              # a non-finite measurement: data, not a crash
                    status, message = -1, f"control law failed at t = {a:.6g} s: {e}"
                    break
                held = Inputs(np.asarray(held.torque, float) + tau, held.Q, held.wheel)
            r = prop.advance(x, a, b, held, sample_times=t_out[done:k1],
                             out=Y[done:k1], states_out=X[done:k1],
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


def use_core(method: str, engine: str = "auto") -> bool:
    """Whether simulate runs in the compiled core: DOP853 only (the C integrator);
    ``engine="c"`` insists (ValueError naming why it cannot), ``"python"`` declines."""
    if engine == "python":
        return False
    dop = isinstance(method, str) and method.upper() == "DOP853"
    if engine == "c":
        if not dop:
            raise ValueError(f"engine 'c' integrates with DOP853 only, got method {method!r}")
        if not native.available():
            raise ValueError(f"engine 'c': the compiled core is not available ({native.unavailable_reason()})")
        return True
    return dop and native.available()


def _schedule(model: SystemModel, loads, inputs: Optional[Inputs]):
    """The :class:`flexfmu.loads.Schedule` of ``loads`` over ``inputs``, None without loads."""
    if not loads:
        return None
    from .loads import schedule  # lazy: the time-table loads, only when a run has some

    return schedule(model, loads, inputs)


def _segments(model: SystemModel, stop_time: float, extra=()) -> tuple[list, set]:
    """(edges, jumps): the solver restarts at every edge; ``jumps`` the edges where the
    deploying velocities jump.  Segments end at the deployment breakpoints and at the
    ``extra`` times [s] (load breaks); long ones
    are cut into 50 pieces per run (kept from the earlier driver: the step sequences,
    hence the results, are unchanged)."""
    bps = deployment_breakpoints(model, stop_time)
    chunk = stop_time / 50.0
    edges = sorted({0.0, stop_time, *[b for b, _ in bps], *[t for t in extra if 0.0 < t < stop_time]})
    fine = [edges[0]]
    for a, b in zip(edges[:-1], edges[1:]):
        k = max(1, int(np.ceil((b - a) / chunk - 1e-9)))
        fine += [a + (b - a) * (i + 1) / k for i in range(k - 1)] + [b]
    return fine, {b for b, j in bps if j}


def _reference_loads(model: SystemModel):
    """The spacecraft's environment and actuator loads for the Python engine (their reference
    modules, flexfmu.loads.registry.Environment), None without any."""
    sc = model.spacecraft
    if not (getattr(sc, "environment", ()) or getattr(sc, "actuators", ())):
        return None
    from .loads import registry  # lazy: the loads' physics, only for a craft with loads

    return registry.resolve(model)


class _Sampler:
    """The sample grid ``t_out`` [s] walked by the solver's steps: the states at the
    sample times (the step's dense output inside a step, its end state at its end),
    their outputs evaluated and handed to ``sink`` in chunks, at least every
    ``flush_every`` s of wall time."""

    def __init__(self, t_out, model, orbit, u, sink, flush_every):
        # u: inputs(t, x, lengths) at a sample (time-varying loads, right-continuous: the sample at a
        # break time is the state after it; environment loads depend on the state)
        self.t_out, self.model, self.orbit_at = t_out, model, orbit.state_scalar
        self.bp_times = [tb for tb, _ in deployment_breakpoints(model, math.inf)]
        self.u = u
        self.sink, self.flush_every = sink, flush_every
        specs = output_specs(model)
        self.names, self.units = [s.name for s in specs], [s.unit for s in specs]
        self.k = 0                                  # next sample
        self.pend_t, self.pend_x, self.pend_l = [], [], []     # pend_l: the lengths of each chunk (None: profile)
        self.out_t, self.out_y, self.out_x = [], [], []
        self.last_flush = _time.perf_counter()

    def _limit(self, t: float, side: float):
        """The profiles' one-sided limit at a deployment breakpoint within breakpoint_eps of t [s]
        (``side`` +1 right, -1 left), None when t is on none (the profile at t)."""
        tb = next((tb for tb in self.bp_times if abs(tb - t) <= breakpoint_eps(tb)), None)
        return None if tb is None else lengths_one_sided(self.model, tb, side)

    def at_start(self, a: float, x: np.ndarray) -> None:
        """Samples at a segment's start ``a``: its (post-jump) state, with the profiles' right
        limit where ``a`` is a breakpoint."""
        j = self.k
        while j < self.t_out.size and self.t_out[j] <= a:
            j += 1
        if j > self.k:
            self.pend_t.append(self.t_out[self.k:j]); self.pend_x.append(np.tile(x, (j - self.k, 1)))
            self.pend_l.append(self._limit(a, 1.0))
            self.k = j

    def after_step(self, solver, b: float, last: bool) -> None:
        """Samples the step passed; one at the segment's end ``b`` belongs to the next
        segment (after a jump), except at the end of the run."""
        t_new, t_out = solver.t, self.t_out
        j = self.k
        while j < t_out.size and (t_out[j] < t_new or (t_out[j] == t_new and (last or t_new < b))):
            j += 1
        if j > self.k:
            ts = t_out[self.k:j]
            xs = np.empty((ts.size, solver.y.size))
            inner = ts < t_new
            if inner.any():
                xs[inner] = solver.dense_output()(ts[inner]).T
            xs[~inner] = solver.y
            # the end of the run on a breakpoint: the state before its jump, with the left limit
            limit = self._limit(t_new, -1.0) if not inner.all() else None
            if limit is not None and inner.any():           # a chunk holds one kind of lengths
                self.pend_t.append(ts[inner]); self.pend_x.append(xs[inner]); self.pend_l.append(None)
                ts, xs = ts[~inner], xs[~inner]
            self.pend_t.append(ts); self.pend_x.append(xs); self.pend_l.append(limit)
            self.k = j
        if self.pend_t and _time.perf_counter() - self.last_flush >= self.flush_every:
            self.emit()

    def emit(self) -> None:
        """Outputs of the pending samples, kept and handed to the sink."""
        if not self.pend_t:
            return
        lens = [L for t, L in zip(self.pend_t, self.pend_l) for _ in range(t.size)]
        ts, xs = np.concatenate(self.pend_t), np.vstack(self.pend_x)
        self.pend_t.clear(); self.pend_x.clear(); self.pend_l.clear()
        Y = np.empty((ts.size, len(self.names)))
        for i, (ti, xi, li) in enumerate(zip(ts, xs, lens)):
            _, thd, _, _, n2 = self.orbit_at(ti)
            Y[i] = evaluate_outputs(self.model, ti, xi, self.u(ti, xi, li), thd, n2, li)
        self.out_t.append(ts); self.out_y.append(Y); self.out_x.append(xs)
        if self.sink is not None:
            self.sink(ts, Y)
        self.last_flush = _time.perf_counter()

    def arrays(self):
        """(t, y, states) of every sample emitted."""
        if not self.out_t:
            return np.zeros(0), np.zeros((0, len(self.names))), np.zeros((0, self.model.layout.size))
        return np.concatenate(self.out_t), np.vstack(self.out_y), np.vstack(self.out_x)


def _report_python_warnings(caught, note) -> None:
    """RuntimeWarning and UserWarning raised during the integration become result warnings
    (each text once, however often the equations raised it); others are shown as usual."""
    reported = set()
    for w in caught:
        if issubclass(w.category, (RuntimeWarning, UserWarning)) and not w.category.__module__.startswith("numba"):
            text = f"{w.category.__name__} during the integration: {w.message}"
            if text not in reported:
                reported.add(text)
                note(text)
        else:
            _warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def run(spacecraft: Spacecraft, stop_time: float, **kw) -> SimulationResult:
    """Build and simulate a spacecraft description on its own orbit, with its ``loads``
    (unless ``loads=`` is given)."""
    kw.setdefault("loads", spacecraft.loads)
    return simulate(build(spacecraft), spacecraft.orbit.to_orbit(), stop_time, **kw)
