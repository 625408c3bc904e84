"""Co-simulation master algorithms over :class:`~flexfmu.cosim.participants.Unit`.

Shape of scipy's ``OdeSolver``: a :class:`Master` is created, ``initialize()``d,
then ``step()``ped while ``status == "running"``; ``run()`` does the loop.

* Time is an integer tick count: t = start_time + tick * base_step, no drift.
  A stop time that is not a whole number of base steps ends with one shorter
  last tick, which ends exactly at ``stop_time`` (never rounded up to a whole
  step); ``tail`` [s] is its length, 0 when the stop time is whole.
* Multi-rate: unit i steps every ``rates[i]`` ticks with h = rates[i] * base_step
  and holds its outputs in between; its last step is cut at the stop time.
* :class:`GaussSeidel` steps units in data-flow order, each using the outputs
  its upstream units just produced; :class:`Jacobi` steps all units on the
  values of the previous exchange.
* Inputs may be extrapolated (order 0, 1 or 2) from the history of the source
  output to the middle of the receiving unit's step (the history is kept only
  when extrapolating).
* Direct feedthrough is a declared dependency of an output on an input (unknown
  dependencies count as all inputs); outputs that depend on states only are not.
* Cost: what is read and written each step is planned once (one get per source
  instance, one set per receiving unit, the same name tuples every step, so an
  FMU unit reuses its value-reference arrays); stop conditions read the row just
  recorded when it holds their ports.
* Adaptive communication step (``adaptive=Adaptive(...)``): step doubling on
  the coupling signals, rejection and rollback through FMU state get/set,
  steps of a power-of-two number of ticks, cut short to land exactly on the
  record times (``record_every``) and the stop time; statistics in ``stats``.
* Consistent initialization: outputs are propagated through the connections
  (in Gauss-Seidel order, repeated to a fixed point) before the first step.
* Verdicts (``status``): ``finished``; a stop condition's verdict (``tumbled``,
  ``stopped``); ``tumbled`` also when a flexfmu spacecraft FMU refuses a step
  with fmi2Discard because it passed its own ``tumble_limit`` (its state is then
  at the step's end, docs/fmu-status.md, and the last row carries that time);
  ``failed`` when a unit fails, naming the instance, time and FMI message;
  ``interrupted`` on Ctrl-C (SIGINT is deferred to the end of the current
  step, a second Ctrl-C interrupts at once).  Rows recorded so far are kept
  (and streamed to ``Recording.sink`` as they are made).
"""
from __future__ import annotations

import math
import os
import signal
import threading
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable, Mapping, Optional, Sequence

import numpy as np

from ..config.schema import is_real
from .connections import (Connection, ConnectionError_, Port, algebraic_loops, feedthrough, gauss_seidel_order,
                          validate)
from .participants import Unit, UnitError

STOP_VERDICTS = ("tumbled", "stopped")
MAX_TICKS = 10 ** 8            # communication steps of one run: beyond, a run takes days (or never ends)
FMI2_DISCARD = 2               # fmi2Status of a refused doStep (fmpy's FMICallException.status)
_TUMBLE_MARK = "tumbling: "    # how flexfmu FMUs word a tumble discard (spacecraft_slave.py)
_NUMERIC = ("Real", "Integer", "Boolean", "Enumeration")


def _is_pow2(n) -> bool:
    return isinstance(n, int) and not isinstance(n, bool) and n >= 1 and n & (n - 1) == 0


def tumble_reason(err: UnitError) -> Optional[str]:
    """The FMU's own words when ``err`` is a doStep refused with fmi2Discard because the
    spacecraft passed its ``tumble_limit`` (e.g. ``|pitch| = 1.59 rad exceeds tumble_limit
    = 1.5708 rad at t = 32 s``); None for any other failure."""
    if getattr(err.__cause__, "status", None) != FMI2_DISCARD:
        return None
    text = getattr(err, "detail", str(err))
    i = text.rfind(_TUMBLE_MARK)          # the newest message: the log may hold earlier ones
    if i < 0:
        return None
    return text[i + len(_TUMBLE_MARK):].split(" | ")[0].strip()


@dataclass(frozen=True)
class StopCondition:
    """End the run with ``verdict`` (``tumbled`` or ``stopped``) when |value of
    ``port``| exceeds ``limit`` (> 0, in the variable's unit)."""

    port: Port
    limit: float
    verdict: str = "tumbled"

    def __post_init__(self):
        if not (is_real(self.limit, finite=True) and self.limit > 0):
            raise ValueError(f"stop condition on {self.port}: limit must be a finite number > 0, got {self.limit!r}")
        if self.verdict not in STOP_VERDICTS:
            raise ValueError(f"stop condition on {self.port}: verdict must be one of {STOP_VERDICTS}, "
                             f"got {self.verdict!r}")


@dataclass(frozen=True)
class Adaptive:
    """Step-doubling control of the communication step: error of the coupling
    signals per tick, weighted by atol + rtol |y| (rtol dimensionless, atol in
    the signals' units); steps between ``min_ticks`` and ``max_ticks`` ticks
    (powers of two)."""

    rtol: float = 1e-4
    atol: float = 1e-8
    min_ticks: int = 1
    max_ticks: int = 1024
    order: int = 1                  # expected order of the coupling error (GS/ZOH: 1)

    def __post_init__(self):
        problems = self.problems(self.rtol, self.atol, self.min_ticks, self.max_ticks, self.order)
        if problems:
            raise ValueError("adaptive stepping: " + "; ".join(f"{k} {m}" for k, m in problems))

    @staticmethod
    def problems(rtol, atol, min_ticks, max_ticks, order=1) -> list[tuple[str, str]]:
        """(field, message) for every invalid setting (empty when all are valid)."""
        out = []
        if not (is_real(rtol, finite=True) and 0 <= rtol < 1):
            out.append(("rtol", f"must be a number in [0, 1), got {rtol!r}"))
        if not (is_real(atol, finite=True) and atol >= 0):
            out.append(("atol", f"must be a finite number >= 0, got {atol!r}"))
        if not out and rtol == 0 and atol == 0:
            out.append(("rtol", "and atol are both 0: no step can meet a zero tolerance"))
        for name, v in (("min_ticks", min_ticks), ("max_ticks", max_ticks)):
            if not _is_pow2(v):
                out.append((name, f"must be a power of two >= 1 (1, 2, 4, ...), got {v!r}"))
        if _is_pow2(min_ticks) and _is_pow2(max_ticks) and min_ticks > max_ticks:
            out.append(("min_ticks", f"= {min_ticks} is larger than max_ticks = {max_ticks}"))
        if not (isinstance(order, int) and not isinstance(order, bool) and 1 <= order <= 4):
            out.append(("order", f"must be an integer in 1..4, got {order!r}"))
        return out


@dataclass
class Stats:
    accepted: int = 0
    rejected: int = 0
    clipped: int = 0                # adaptive steps cut short to land on a record time or the end
    unchecked: int = 0              # adaptive steps at < 2 min_ticks taken after a rejection
    worst_rejected_error: float = 0.0   # largest weighted error of a rejected step (1 = tolerance)
    steps_per_unit: dict = field(default_factory=dict)


@dataclass
class Recording:
    """Recorded outputs: ``t`` [s] and one column per ``instance.variable``;
    ``sink(t, row)``, when given, receives every new row as it is recorded."""

    names: list
    t: list = field(default_factory=list)
    rows: list = field(default_factory=list)
    sink: Optional[Callable[[float, list], None]] = None

    def append(self, t: float, row: list) -> None:
        self.t.append(t)
        self.rows.append(row)
        if self.sink is not None:
            self.sink(t, row)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.t), (np.array(self.rows, dtype=float) if self.rows else np.zeros((0, len(self.names))))

    def column(self, name: str) -> np.ndarray:
        i = self.names.index(name)
        return np.array([r[i] for r in self.rows], dtype=float)


def time_grid(start_time: float, stop_time: float, base_step: float) -> tuple[int, int, float]:
    """(whole ticks, ticks of the run, tail [s]): the run is ``whole`` base steps
    plus, when (stop - start) is not a whole number of them (beyond 1e-9 relative
    round-off), one shorter last tick of ``tail`` seconds."""
    span = stop_time - start_time
    n = round(span / base_step)
    if n >= 1 and abs(n * base_step - span) <= 1e-9 * span:
        return n, n, 0.0
    whole = int(span // base_step)
    tail = span - whole * base_step
    return whole, whole + 1, tail


class Master:
    """Base of the master algorithms; subclasses implement :meth:`_exchange_step`.

    ``base_step``, ``start_time``, ``stop_time`` in seconds; ``record_every``: record
    every that many ticks (None: after every communication step); ``rates``: ticks
    per step of each unit."""

    def __init__(self, units: Mapping[str, Unit], connections: Sequence[Connection], *, base_step: float,
                 stop_time: float, start_time: float = 0.0, rates: Optional[Mapping[str, int]] = None,
                 extrapolation: int = 0, record: Sequence[str] = (), record_every: Optional[int] = None,
                 start_values: Optional[Mapping[str, Mapping[str, object]]] = None,
                 stop_conditions: Sequence[StopCondition] = (), adaptive: Optional[Adaptive] = None,
                 allow_algebraic_loops: bool = False):
        self.units = dict(units)
        self.connections = list(connections)
        problems = validate(self.units, self.connections)
        problems += self._time_problems(base_step, start_time, stop_time)
        self.rates = {n: 1 for n in self.units}
        for n, r in (rates or {}).items():
            if n not in self.units:
                problems.append(f"rates: no instance named {n!r}")
            elif not (isinstance(r, int) and not isinstance(r, bool) and r >= 1):
                problems.append(f"rates[{n!r}] must be an integer >= 1, got {r!r}")
            else:
                self.rates[n] = r
        if extrapolation not in (0, 1, 2) or isinstance(extrapolation, bool):
            problems.append(f"extrapolation order must be 0, 1 or 2, got {extrapolation!r}")
        if record_every is not None and not (isinstance(record_every, int) and not isinstance(record_every, bool)
                                             and record_every >= 1):
            problems.append(f"record_every must be an integer number of ticks >= 1 (or None), got {record_every!r}")
        self.record_ports = []
        for r in record:
            try:
                p = Port.parse(r)
            except ValueError as e:
                problems.append(f"record: {e}")
                continue
            problems += self._numeric_problems("record", p)
            self.record_ports.append(p)
        for sc in stop_conditions:
            problems += self._numeric_problems("stop condition", sc.port)
        if adaptive is not None:
            if any(r != 1 for r in self.rates.values()):
                problems.append("adaptive stepping and multi-rate rates cannot be combined")
            for n, u in self.units.items():
                if not u.can_get_set_state:
                    problems.append(f"adaptive stepping needs FMU state get/set; {n} cannot")
        loops = algebraic_loops(self.units, self.connections)
        if loops and not allow_algebraic_loops:
            problems += [f"algebraic loop: {' -> '.join(l)}" for l in loops]
        if problems:
            raise ConnectionError_(problems)
        self.base_step = float(base_step)
        self.start_time = float(start_time)
        self.stop_time = float(stop_time)
        self.whole_ticks, self.end_tick, self.tail = time_grid(self.start_time, self.stop_time, self.base_step)
        self._end_tc = self.whole_ticks + self.tail / self.base_step       # the end, in ticks
        self.extrapolation = extrapolation
        self.record_every = record_every
        self.start_values = {k: dict(v) for k, v in (start_values or {}).items()}
        self.stop_conditions = list(stop_conditions)
        self.adaptive = adaptive
        self.order = gauss_seidel_order(self.units, self.connections)
        self.inputs_of = {n: [c for c in self.connections if c.dst.instance == n] for n in self.units}
        self.history: dict[Port, list] = {c.src: [] for c in self.connections}
        self.tick = 0
        self.unit_tick = {n: 0 for n in self.units}
        # an output that depends on states only (ModelStructure) is no feedthrough: only
        # dependencies on inputs (unknown = all inputs) make a unit need its inputs at a
        # communication point before its outputs are read
        self._has_feedthrough = {n: any(feedthrough(u).values()) and bool(self.inputs_of[n])
                                 for n, u in self.units.items()}
        self._settle_units = [n for n in self.order if self._has_feedthrough[n]]
        self._inputs_plan = {n: self._input_plan(n) for n in self.units}
        self._history_plan = self._reads(list(self.history), lambda p: self.history[p])
        self.status = "created"
        self.message = ""
        self.stats = Stats(steps_per_unit={n: 0 for n in self.units})
        self.recording = Recording([str(p) for p in self.record_ports])
        self._record_plan = self._reads(self.record_ports, None)
        self._stop_plan = self._reads([sc.port for sc in self.stop_conditions], None)
        # the stop conditions read from the row recorded at the same communication point
        # (nothing moves in between) when every port they watch is recorded
        stop_ports = [sc.port for sc in self.stop_conditions]
        self._stop_in_row = ([self.record_ports.index(p) for p in stop_ports]
                             if all(p in self.record_ports for p in stop_ports) else None)
        self._last_row: Optional[tuple[float, list]] = None     # (t, row) of the newest record
        self._next_h = adaptive.min_ticks if adaptive else 1
        self._tumbles: list[tuple[str, str]] = []      # (instance, reason) of FMU tumbles in this step
        self._interrupt_requested = False
        self._instantiated: list[str] = []             # units with an FMI instance, to terminate
        self._after_rejection = False
        self._t_done = self.start_time                 # the last communication point reached

    # ------------------------------------------------------------------ plans (made once)
    def _reads(self, ports: Sequence[Port], attach) -> list[tuple]:
        """One read per instance of ``ports`` (instances in order of first appearance):
        [(unit, variable names (tuple), indices into ``ports``, attach(port) of each)];
        the same tuple of names each step lets an FMU unit reuse its value-reference arrays."""
        groups: dict[str, list[int]] = {}
        for i, p in enumerate(ports):
            groups.setdefault(p.instance, []).append(i)
        return [(self.units[inst], tuple(ports[i].variable for i in idx), idx,
                 [attach(ports[i]) for i in idx] if attach else None)
                for inst, idx in groups.items()]

    def _input_plan(self, name: str) -> Optional[tuple]:
        """How unit ``name``'s inputs are fed: (the unit, its input names (tuple) grouped by
        source instance, the reads of those sources (:meth:`_reads`, with the source ports));
        None without inputs."""
        conns = self.inputs_of[name]
        if not conns:
            return None
        reads = self._reads([c.src for c in conns], lambda p: p)
        return self.units[name], tuple(conns[i].dst.variable for _, _, idx, _ in reads for i in idx), reads

    def _time_problems(self, base_step, start_time, stop_time) -> list[str]:
        out = []
        for name, v in (("base_step", base_step), ("start_time", start_time), ("stop_time", stop_time)):
            if not is_real(v, finite=True):
                out.append(f"{name} must be a finite number [s], got {v!r}")
        if out:
            return out
        if not base_step > 0:
            return [f"base_step must be > 0 s, got {base_step!r}"]
        span = stop_time - start_time
        if not span > 0:
            return [f"stop_time {stop_time!r} s must be later than start_time {start_time!r} s"]
        if base_step > span * (1 + 1e-9):
            return [f"base_step {base_step!r} s is longer than the run ({span!r} s)"]
        if span / base_step > MAX_TICKS:
            return [f"the run is {span / base_step:.3g} base steps ({span!r} s / {base_step!r} s); "
                    f"at most {MAX_TICKS:.0e}"]
        return []

    def _numeric_problems(self, what: str, p: Port) -> list[str]:
        u = self.units.get(p.instance)
        if u is None:
            return [f"{what}: no instance named {p.instance!r} (instances: {sorted(self.units)})"]
        v = u.variables.get(p.variable)
        if v is None:
            return [f"{what}: {p.instance} has no variable {p.variable!r}"]
        if v.type not in _NUMERIC:
            return [f"{what}: {p} is a {v.type}; only numbers can be {'recorded' if what == 'record' else 'limited'}"]
        return []

    def _time(self, tick: int) -> float:
        """Time [s] of a tick; the end tick is exactly ``stop_time``."""
        return self.stop_time if tick >= self.end_tick else self.start_time + tick * self.base_step

    def _tc(self, tick: int) -> float:
        """A tick's position on the time axis in base steps (the end tick may be fractional)."""
        return self._end_tc if tick >= self.end_tick else tick

    @property
    def t(self) -> float:
        return self._time(self.tick)

    # ------------------------------------------------------------------ set-up
    def initialize(self) -> None:
        """Instantiate, set start values, and propagate initial outputs through
        the connections to a fixed point before the first step."""
        try:
            for n in self.order:
                u = self.units[n]
                u.instantiate()
                self._instantiated.append(n)
                u.setup(self.start_time, self.stop_time)
                sv = self.start_values.get(n, {})
                if sv:
                    u.set(list(sv), list(sv.values()))
                u.enter_initialization()
            for _ in range(max(2, len(self.units))):
                changed = False
                for n in self.order:
                    changed |= self._pull_inputs(n, exact=True, changed=True)
                if not changed:
                    break
            for n in self.order:
                self.units[n].exit_initialization()
            for n in self.order:
                self._pull_inputs(n, exact=True)
            self._sample_history()
            self.status = "running"
            self._record()
            self._check_stop()
        except UnitError as e:
            self._fail(e)

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        """Advance by one communication step (one tick, or the adaptive step)."""
        if self.status != "running":
            raise RuntimeError(f"step() on a master whose status is {self.status!r}")
        if self._tumbles:
            self._tumbles.clear()
        try:
            if self.adaptive is None:
                self._exchange_step(self.tick, 1)
                self.tick += 1
                self.stats.accepted += 1
            else:
                self._adaptive_step()
            self._settle()
            self._t_done = self.t
            at_end = self.tick >= self.end_tick
            if at_end or self._tumbles or self.record_every is None or self.tick % self.record_every == 0:
                self._record()
            if self._check_stop():
                return
            if at_end:
                self.status, self.message = "finished", "completed"
        except UnitError as e:
            self._fail(e)

    def run(self, progress: Optional[Callable[[float], None]] = None) -> "Master":
        """Initialize if needed and step to the stop time.  Ctrl-C (SIGINT, in the
        main thread) is deferred to the end of the current step and ends the run
        with status ``interrupted``; a second Ctrl-C interrupts at once."""
        with self._deferred_sigint():
            try:
                if self.status == "created":
                    self.initialize()
                while self.status == "running":
                    if self._interrupt_requested:
                        self._interrupt(consistent=True)
                        break
                    self.step()
                    if progress is not None:
                        progress(self.tick / self.end_tick)
            except KeyboardInterrupt:
                self._interrupt(consistent=False)
            except OSError as e:               # the recording's sink (results file) failed
                self.status, self.message = "failed", f"writing the results failed at t = {self._t_done:.9g} s: {e}"
        return self

    def terminate(self) -> None:
        """Terminate and free the units that were instantiated (each once)."""
        while self._instantiated:
            try:
                self.units[self._instantiated.pop()].terminate()
            except Exception:           # the run's verdict is already decided
                pass

    @contextmanager
    def _deferred_sigint(self):
        """SIGINT sets a flag checked between steps (a KeyboardInterrupt inside an
        FMU's Python code would turn into an FMU failure); the second one raises."""
        if (threading.current_thread() is not threading.main_thread()
                or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
            yield
            return

        def handler(signum, frame):
            if self._interrupt_requested:
                raise KeyboardInterrupt
            self._interrupt_requested = True
            # os.write, not print: a handler may run while the progress bar is writing to stderr
            os.write(2, b"\nflexfmu: interrupted: stopping after the current step (Ctrl-C again to stop now)\n")

        previous = signal.signal(signal.SIGINT, handler)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, previous)

    def _interrupt(self, consistent: bool) -> None:
        """End with ``interrupted`` at the last communication point; when the units are
        all there (``consistent``), its state is recorded."""
        self.status, self.message = "interrupted", f"interrupted at t = {self._t_done:.9g} s"
        if consistent and self.tick <= self.end_tick and self.t == self._t_done:
            self._record_safely()

    def _fail(self, e: UnitError) -> None:
        if self._interrupt_requested:       # the unit was hit by the Ctrl-C, not by its physics
            self.status = "interrupted"
            self.message = f"interrupted at t = {self._t_done:.9g} s ({e})"
        else:
            self.status, self.message = "failed", str(e)

    def _exchange_step(self, tick: int, ticks: int) -> None:
        raise NotImplementedError

    def _due(self, name: str, tick: int) -> bool:
        """Whether unit ``name`` steps at ``tick`` (for algorithms; the built-in ones inline it)."""
        return tick % self.rates[name] == 0

    def _span(self, name: str, tick: int, ticks: int) -> tuple[float, float, int]:
        """(t0, h) [s] and the end tick of unit ``name``'s step from ``tick`` (cut at the end)."""
        k1 = tick + self.rates[name] * ticks
        t0 = self.start_time + tick * self.base_step
        if k1 >= self.end_tick:
            return t0, self.stop_time - t0, self.end_tick
        return t0, (self.start_time + k1 * self.base_step) - t0, k1

    def _do_step(self, name: str, tick: int, ticks: int, span=None) -> None:
        t0, h, k1 = span or self._span(name, tick, ticks)
        try:
            self.units[name].do_step(t0, h)
        except UnitError as e:
            reason = tumble_reason(e)
            if reason is None:
                raise
            self._tumbles.append((name, reason))       # state at the step's end: the exchange goes on
        self.unit_tick[name] = k1
        self.stats.steps_per_unit[name] += 1

    # ------------------------------------------------------------------ data exchange
    def _pull_inputs(self, name: str, exact: bool = False, t_mid: Optional[float] = None,
                     changed: bool = False) -> bool:
        """Set a unit's inputs from its sources (extrapolated to ``t_mid`` unless ``exact``);
        with ``changed``, returns whether any input changed (one more read, wanted only by
        the fixed point of the initialization), else False."""
        plan = self._inputs_plan[name]
        if plan is None:
            return False
        unit, names, reads = plan
        values = self._source_values(reads, None if exact or not self.extrapolation else t_mid)
        moved = changed and any(a != b for a, b in zip(unit.get(names), values))
        unit.set(names, values)
        return moved

    def _source_values(self, reads, t_mid: Optional[float]) -> list:
        """The current outputs of an input plan's sources, one read per source instance,
        extrapolated to ``t_mid`` [s] unless it is None."""
        if t_mid is None and len(reads) == 1:
            return reads[0][0].get(reads[0][1])
        values: list = []
        for src, names, _, ports in reads:
            vals = src.get(names)
            if t_mid is not None:
                vals = [self._extrapolate(p, v, t_mid) for p, v in zip(ports, vals)]
            values += vals
        return values

    def _extrapolate(self, port: Port, current, t_mid: float):
        """Polynomial through the last samples of ``port`` (the exchange history
        plus its current value, newer when its unit has already stepped, as in
        Gauss-Seidel) evaluated at t_mid."""
        if not isinstance(current, float):
            return current
        samples = list(self.history[port])               # (tick, value): exact comparisons
        k_now = self.unit_tick[port.instance]
        if not samples or k_now > samples[-1][0]:
            samples.append((k_now, current))
        k = min(self.extrapolation, len(samples) - 1)
        if k <= 0:
            return current
        last = samples[-(k + 1):]
        if last[-1][0] >= self.end_tick:                # the end tick may be a short one
            last = [(self._tc(ki), yi) for ki, yi in last]
        # Lagrange form in ticks (whole numbers, but for a short last tick): the polynomial of
        # degree k through the samples; plain floats, as this runs per input per step
        x = (t_mid - self.start_time) / self.base_step
        val = 0.0
        for i, (ki, yi) in enumerate(last):
            li = 1.0
            for j, (kj, _) in enumerate(last):
                if i != j:
                    li *= (x - kj) / (ki - kj)
            val += li * yi
        return float(val)

    def _settle(self) -> None:
        """At a communication point: give units with direct feedthrough their
        inputs at this time (so their outputs are consistent), then sample the
        coupling history.  A unit that tumbled in this step is left alone: its step failed
        (FMI 2.0 allows no fmi2SetReal in that state), the run ends with its verdict."""
        tumbled = {name for name, _ in self._tumbles}
        for n in self._settle_units:
            if n not in tumbled:
                self._pull_inputs(n, exact=True)
        self._sample_history()

    def _sample_history(self) -> None:
        """Append the coupling outputs at this tick to ``history`` (the last 3 samples of
        each); only extrapolation reads it, so without extrapolation nothing is read."""
        if not self.extrapolation:
            return
        tick = self.tick
        for src, names, _, hists in self._history_plan:
            for h, v in zip(hists, src.get(names)):
                if h and h[-1][0] == tick:
                    h[-1] = (tick, v)
                else:
                    h.append((tick, v))
                    del h[:-3]

    def _coupling_values(self) -> np.ndarray:
        vals: list = []
        for src, names, _, _ in self._history_plan:
            vals += [float(v) for v in src.get(names)]
        return np.array(vals)

    # ------------------------------------------------------------------ adaptivity
    def _next_landing(self) -> int:
        """The next tick a step must land on: the next record tick or the end."""
        if self.record_every is None:
            return self.end_tick
        return min(self.end_tick, (self.tick // self.record_every + 1) * self.record_every)

    def _adaptive_step(self) -> None:
        """Step doubling: one step of H ticks vs two of H/2 from the same state.
        H is cut short to land on the next record time or the end (a cut step keeps
        the proposal for the next one); a tumble inside a trial rejects it, so the
        tumble is found to within a step of fewer than 2 min_ticks.  A step below
        2 min_ticks cannot be checked: when one follows a rejection it is counted in
        ``stats.unchecked`` (the tolerance was not shown to be met)."""
        ad = self.adaptive
        while True:
            H = min(self._next_h, self._next_landing() - self.tick)
            clipped = H < self._next_h
            if H < 2 * ad.min_ticks:            # too short to halve: take it, try a longer one next
                self._exchange_step(self.tick, H)
                self.tick += H
                self.stats.accepted += 1
                self.stats.clipped += clipped
                if self._after_rejection:
                    self.stats.unchecked += 1
                    self._after_rejection = False
                if not clipped:
                    self._next_h = min(ad.max_ticks, max(2 * ad.min_ticks, 2 * H))
                return
            saved = {n: u.get_state() for n, u in self.units.items()}
            hist = {p: list(h) for p, h in self.history.items()}
            err = self._doubling_error(H, saved, hist)
            if err is not None and err <= 1.0:
                self._free(saved)
                self.stats.accepted += 1
                self.stats.clipped += clipped
                self._after_rejection = False
                if not clipped:
                    fac = 2 if err < 0.5 ** (ad.order + 1) else 1
                    self._next_h = int(min(ad.max_ticks, H * fac))
                return
            self._restore(saved, hist)
            self._free(saved)
            self.stats.rejected += 1
            if err is not None:                 # the tolerance, not a tumble, rejected it
                self._after_rejection = True
                self.stats.worst_rejected_error = max(self.stats.worst_rejected_error, err)
            self._next_h = 1 << ((H - 1).bit_length() - 1)      # the largest power of two below H

    def _doubling_error(self, H: int, saved, hist) -> Optional[float]:
        """Weighted error of one step of H ticks against two of H/2 (1 = the tolerance),
        the units left after the two halves when it is <= 1; None when a unit tumbled
        (the step is rejected and the caller restores the units)."""
        ad = self.adaptive
        t0 = self.tick
        self._exchange_step(t0, H)
        self.tick = t0 + H
        self._settle()                          # feedthrough outputs consistent at the end
        y_big = self._coupling_values()
        tumbled = bool(self._tumbles)
        self.tick = t0
        self._restore(saved, hist)
        if tumbled:
            return None
        half = H // 2
        for k0, ticks in ((t0, half), (t0 + half, H - half)):
            self._exchange_step(k0, ticks)
            self.tick = k0 + ticks
            self._settle()
            if self._tumbles:
                self.tick = t0
                return None
        y_small = self._coupling_values()
        if not y_small.size:
            return 0.0
        scale = ad.atol + ad.rtol * np.abs(y_small)
        with np.errstate(divide="ignore", invalid="ignore"):
            err = float(np.max(np.abs(y_small - y_big) / scale))
        if not math.isfinite(err):              # a zero scale (rtol = atol = 0 is refused) or NaN
            err = 0.0 if np.array_equal(y_small, y_big) else math.inf
        if err > 1.0:
            self.tick = t0
        return err

    def _restore(self, saved, hist) -> None:
        for n, s in saved.items():
            self.units[n].set_state(s)
            self.unit_tick[n] = self.tick
        for p, h in hist.items():           # in place: the history plan holds these lists
            self.history[p][:] = h
        self._tumbles.clear()

    def _free(self, saved) -> None:
        for n, s in saved.items():
            self.units[n].free_state(s)

    # ------------------------------------------------------------------ results
    def _record(self) -> None:
        """Record the outputs at the current time, once per time."""
        if not self.record_ports:
            return
        t = self.t
        if self.recording.t and self.recording.t[-1] == t:
            return
        plan = self._record_plan
        if len(plan) == 1:                  # the ports of one instance, in their order
            row = list(plan[0][0].get(plan[0][1]))
        else:
            row = [0.0] * len(self.record_ports)
            for unit, names, idx, _ in plan:
                for i, v in zip(idx, unit.get(names)):
                    row[i] = v
        self._last_row = (t, row)
        self.recording.append(t, row)

    def _record_safely(self) -> None:
        try:
            self._record()
        except UnitError:
            pass

    def _check_stop(self) -> bool:
        """Apply the stop conditions and the FMU tumbles of this step: a tumble
        (either kind) wins over a ``stopped`` condition; non-finite values fail."""
        if not (self.stop_conditions or self._tumbles):
            return False
        fired = []
        for sc, v in zip(self.stop_conditions, self._stop_values()):
            if not math.isfinite(v):
                self.status = "failed"
                self.message = f"{sc.port} is not finite ({v!r}) at t = {self.t:.9g} s"
                return True
            if abs(v) > sc.limit:
                fired.append((sc, abs(v)))
        tumbled = [f for f in fired if f[0].verdict == "tumbled"]
        if tumbled or (fired and not self._tumbles):
            sc, value = (tumbled or fired)[0]
            verdict, message = sc.verdict, f"|{sc.port}| = {value:.6g} > {sc.limit:.6g}"
        elif self._tumbles:
            name, reason = self._tumbles[0]
            verdict, message = "tumbled", f"{name}: {reason}"
        else:
            return False
        self._record()
        self.status, self.message = verdict, f"{verdict} at t = {self.t:.9g} s: {message}"
        return True

    def _stop_values(self) -> list:
        """The values of the stop conditions' ports now: from the row recorded at this time
        when it holds them all, else one read per instance."""
        last = self._last_row
        if self._stop_in_row is not None and last is not None and last[0] == self.t:
            row = last[1]
            return [row[i] for i in self._stop_in_row]
        values = [None] * len(self.stop_conditions)
        for unit, names, idx, _ in self._stop_plan:
            for i, v in zip(idx, unit.get(names)):
                values[i] = v
        return values


class GaussSeidel(Master):
    """Units step in data-flow order; each takes its sources' newest outputs."""

    def _exchange_step(self, tick: int, ticks: int) -> None:
        rates, plans = self.rates, self._inputs_plan
        for n in self.order:
            if tick % rates[n] == 0:
                span = self._span(n, tick, ticks)
                if plans[n] is not None:
                    self._pull_inputs(n, t_mid=span[0] + 0.5 * span[1])
                self._do_step(n, tick, ticks, span)


class Jacobi(Master):
    """All due units take the values of the previous exchange, then step."""

    def _exchange_step(self, tick: int, ticks: int) -> None:
        due = [n for n in self.order if tick % self.rates[n] == 0]
        values = {}
        for n in due:
            plan = self._inputs_plan[n]
            if plan is not None:
                t0, h, _ = self._span(n, tick, ticks)
                values[n] = self._source_values(plan[2], t0 + 0.5 * h if self.extrapolation else None)
        for n, vals in values.items():
            unit, names, _ = self._inputs_plan[n]
            unit.set(names, vals)
        for n in due:
            self._do_step(n, tick, ticks)


ALGORITHMS = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}
