"""Co-simulation master algorithms over :class:`~flexfmu.cosim.units.Unit`.

Shape of scipy's ``OdeSolver``: a :class:`Master` is created, ``initialize()``d,
then ``step()``ped while ``status == "running"``; ``run()`` does the loop.

* Time is an integer tick count: t = tick * base_step, no drift.
* Multi-rate: unit i steps every ``rates[i]`` ticks with h = rates[i] * base_step
  and holds its outputs in between.
* :class:`GaussSeidel` steps units in data-flow order, each using the outputs
  its upstream units just produced; :class:`Jacobi` steps all units on the
  values of the previous exchange.
* Inputs may be extrapolated (order 0, 1 or 2) from the history of the source
  output to the middle of the receiving unit's step.
* Adaptive communication step (``adaptive=Adaptive(...)``): step doubling on
  the coupling signals, rejection and rollback through FMU state get/set,
  steps of a power-of-two number of ticks; statistics in ``stats``.
* Consistent initialization: outputs are propagated through the connections
  (in Gauss-Seidel order, repeated to a fixed point) before the first step.
* A unit failure ends the run with status ``failed`` and a message naming the
  instance, time and FMI message; what was recorded so far is kept.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping, Optional, Sequence

import numpy as np

from .connections import Connection, ConnectionError_, Port, algebraic_loops, gauss_seidel_order, validate
from .units import Unit, UnitError


@dataclass(frozen=True)
class StopCondition:
    """End the run with ``verdict`` when |value of ``port``| exceeds ``limit``."""

    port: Port
    limit: float
    verdict: str = "tumbled"


@dataclass(frozen=True)
class Adaptive:
    """Step-doubling control of the communication step: error of the coupling
    signals per tick, weighted by atol + rtol |y|; steps between ``min_ticks``
    and ``max_ticks`` (powers of two)."""

    rtol: float = 1e-4
    atol: float = 1e-8
    min_ticks: int = 1
    max_ticks: int = 1024
    order: int = 1                  # expected order of the coupling error (GS/ZOH: 1)


@dataclass
class Stats:
    accepted: int = 0
    rejected: int = 0
    steps_per_unit: dict = field(default_factory=dict)


@dataclass
class Recording:
    """Recorded outputs: ``t`` [s] and one column per ``instance.variable``."""

    names: list
    t: list = field(default_factory=list)
    rows: list = field(default_factory=list)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.t), (np.array(self.rows, dtype=float) if self.rows else np.zeros((0, len(self.names))))

    def column(self, name: str) -> np.ndarray:
        i = self.names.index(name)
        return np.array([r[i] for r in self.rows], dtype=float)


class Master:
    """Base of the master algorithms; subclasses implement :meth:`_exchange_step`."""

    def __init__(self, units: Mapping[str, Unit], connections: Sequence[Connection], *, base_step: float,
                 stop_time: float, start_time: float = 0.0, rates: Optional[Mapping[str, int]] = None,
                 extrapolation: int = 0, record: Sequence[str] = (), record_every: int = 1,
                 start_values: Optional[Mapping[str, Mapping[str, object]]] = None,
                 stop_conditions: Sequence[StopCondition] = (), adaptive: Optional[Adaptive] = None,
                 allow_algebraic_loops: bool = False):
        self.units = dict(units)
        self.connections = list(connections)
        problems = validate(self.units, self.connections)
        if not (math.isfinite(base_step) and base_step > 0):
            problems.append(f"base_step must be a finite number > 0, got {base_step!r}")
        self.rates = {n: 1 for n in self.units}
        for n, r in (rates or {}).items():
            if n not in self.units:
                problems.append(f"rates: no instance named {n!r}")
            elif not (isinstance(r, int) and r >= 1):
                problems.append(f"rates[{n!r}] must be an integer >= 1, got {r!r}")
            else:
                self.rates[n] = r
        if extrapolation not in (0, 1, 2):
            problems.append(f"extrapolation order must be 0, 1 or 2, got {extrapolation!r}")
        self.record_ports = []
        for r in record:
            try:
                p = Port.parse(r)
            except ValueError as e:
                problems.append(f"record: {e}")
                continue
            if p.instance not in self.units or p.variable not in self.units[p.instance].variables:
                problems.append(f"record: no variable {r!r}")
            self.record_ports.append(p)
        for sc in stop_conditions:
            u = self.units.get(sc.port.instance)
            if u is None or sc.port.variable not in u.variables:
                problems.append(f"stop condition: no variable {sc.port}")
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
        self.stop_tick = int(round((stop_time - start_time) / base_step))
        if abs(self.stop_tick * base_step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
            raise ConnectionError_([f"stop_time {stop_time} is not a whole number of base steps {base_step}"])
        self.extrapolation = extrapolation
        self.record_every = max(1, int(record_every))
        self.start_values = {k: dict(v) for k, v in (start_values or {}).items()}
        self.stop_conditions = list(stop_conditions)
        self.adaptive = adaptive
        self.order = gauss_seidel_order(self.units, self.connections)
        self.inputs_of = {n: [c for c in self.connections if c.dst.instance == n] for n in self.units}
        self.history: dict[Port, list] = {c.src: [] for c in self.connections}
        self.tick = 0
        self.unit_tick = {n: 0 for n in self.units}
        self._has_feedthrough = {n: any(u.variables[o].depends_on is None or u.variables[o].depends_on
                                        for o in u.outputs()) and bool(self.inputs_of[n])
                                 for n, u in self.units.items()}
        self.status = "created"
        self.message = ""
        self.stats = Stats(steps_per_unit={n: 0 for n in self.units})
        self.recording = Recording([str(p) for p in self.record_ports])
        self._next_h = adaptive.min_ticks if adaptive else 1

    @property
    def t(self) -> float:
        return self.start_time + self.tick * self.base_step

    # ------------------------------------------------------------------ set-up
    def initialize(self) -> None:
        """Instantiate, set start values, and propagate initial outputs through
        the connections to a fixed point before the first step."""
        try:
            for n in self.order:
                u = self.units[n]
                u.instantiate()
                u.setup(self.start_time, self.start_time + self.stop_tick * self.base_step)
                sv = self.start_values.get(n, {})
                if sv:
                    u.set(list(sv), list(sv.values()))
                u.enter_initialization()
            for _ in range(max(2, len(self.units))):
                changed = False
                for n in self.order:
                    changed |= self._pull_inputs(n, exact=True)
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
            self.status, self.message = "failed", str(e)

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        """Advance by one communication step (one tick, or the adaptive step)."""
        if self.status != "running":
            raise RuntimeError(f"step() on a master whose status is {self.status!r}")
        try:
            if self.adaptive is None:
                self._exchange_step(self.tick, 1)
                self.tick += 1
                self.stats.accepted += 1
            else:
                self._adaptive_step()
            self._settle()
            if self.tick % self.record_every == 0 or self.tick >= self.stop_tick:
                self._record()
            if self._check_stop():
                return
            if self.tick >= self.stop_tick:
                self.status, self.message = "finished", "completed"
        except UnitError as e:
            self.status, self.message = "failed", str(e)
            self._record_safely()

    def run(self, progress: Optional[Callable[[float], None]] = None) -> "Master":
        """Initialize if needed and step to the stop time (Ctrl-C stops cleanly)."""
        if self.status == "created":
            self.initialize()
        try:
            while self.status == "running":
                self.step()
                if progress is not None:
                    progress(self.tick / max(1, self.stop_tick))
        except KeyboardInterrupt:
            self.status, self.message = "stopped", f"interrupted at t = {self.t:.9g} s"
        return self

    def terminate(self) -> None:
        for u in self.units.values():
            try:
                u.terminate()
            except Exception:           # the run's verdict is already decided
                pass

    def _exchange_step(self, tick: int, ticks: int) -> None:
        raise NotImplementedError

    def _due(self, name: str, tick: int) -> bool:
        return tick % self.rates[name] == 0

    def _do_step(self, name: str, tick: int, ticks: int) -> None:
        h = self.rates[name] * self.base_step * ticks
        t = self.start_time + tick * self.base_step
        self.units[name].do_step(t, h)
        self.unit_tick[name] = tick + self.rates[name] * ticks
        self.stats.steps_per_unit[name] += 1

    # ------------------------------------------------------------------ data exchange
    def _pull_inputs(self, name: str, exact: bool = False, t_mid: Optional[float] = None) -> bool:
        """Set a unit's inputs from its sources; returns whether any changed."""
        conns = self.inputs_of[name]
        if not conns:
            return False
        changed = False
        by_src: dict[str, list[Connection]] = {}
        for c in conns:
            by_src.setdefault(c.src.instance, []).append(c)
        names, values = [], []
        for src, cs in by_src.items():
            vals = self.units[src].get([c.src.variable for c in cs])
            for c, v in zip(cs, vals):
                if not exact and self.extrapolation and t_mid is not None:
                    v = self._extrapolate(c.src, v, t_mid)
                names.append(c.dst.variable)
                values.append(v)
        cur = self.units[name].get(names)
        changed = any(a != b for a, b in zip(cur, values))
        self.units[name].set(names, values)
        return changed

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
        # Lagrange form in ticks (exact integers): the polynomial of degree k through the samples;
        # plain floats, as this runs per input per step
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
        coupling history."""
        for n in self.order:
            if self._has_feedthrough[n]:
                self._pull_inputs(n, exact=True)
        self._sample_history()

    def _sample_history(self) -> None:
        by_src: dict[str, list[Port]] = {}
        for p in self.history:
            by_src.setdefault(p.instance, []).append(p)
        for src, ports in by_src.items():
            vals = self.units[src].get([p.variable for p in ports])
            for p, v in zip(ports, vals):
                h = self.history[p]
                if h and h[-1][0] == self.tick:
                    h[-1] = (self.tick, v)
                else:
                    h.append((self.tick, v))
                    del h[:-3]

    def _coupling_values(self) -> np.ndarray:
        vals = []
        by_src: dict[str, list[Port]] = {}
        for p in self.history:
            by_src.setdefault(p.instance, []).append(p)
        for src, ports in by_src.items():
            vals += [float(v) for v in self.units[src].get([p.variable for p in ports])]
        return np.array(vals)

    # ------------------------------------------------------------------ adaptivity
    def _adaptive_step(self) -> None:
        """Step doubling: one step of H ticks vs two of H/2 from the same state."""
        ad = self.adaptive
        while True:
            H = min(self._next_h, self.stop_tick - self.tick)
            if H < 2 * ad.min_ticks:            # too short to halve: take it, try a longer one next
                self._exchange_step(self.tick, H)
                self.tick += H
                self.stats.accepted += 1
                self._next_h = min(ad.max_ticks, max(2 * ad.min_ticks, 2 * H))
                return
            saved = {n: u.get_state() for n, u in self.units.items()}
            hist = {p: list(h) for p, h in self.history.items()}
            self._exchange_step(self.tick, H)
            self.tick += H
            self._settle()                      # feedthrough outputs consistent at the end
            y_big = self._coupling_values()
            self.tick -= H
            self._restore(saved, hist)
            half = H // 2
            self._exchange_step(self.tick, half)
            self.tick += half
            self._settle()
            self._exchange_step(self.tick, H - half)
            self.tick += H - half
            self._settle()
            y_small = self._coupling_values()
            scale = ad.atol + ad.rtol * np.abs(y_small)
            err = float(np.max(np.abs(y_small - y_big) / scale)) if y_small.size else 0.0
            if err <= 1.0:
                self._free(saved)
                self.stats.accepted += 1
                fac = 2 if err < 0.5 ** (ad.order + 1) else 1
                self._next_h = int(min(ad.max_ticks, H * fac))
                return
            self.tick -= H
            self._restore(saved, hist)
            self._free(saved)
            self.stats.rejected += 1
            if H // 2 < ad.min_ticks:
                raise UnitError("master", self.t, f"communication step below min_ticks = {ad.min_ticks} "
                                f"cannot meet the tolerance (error {err:.3g})")
            self._next_h = H // 2

    def _restore(self, saved, hist) -> None:
        for n, s in saved.items():
            self.units[n].set_state(s)
            self.unit_tick[n] = self.tick
        self.history = {p: list(h) for p, h in hist.items()}

    def _free(self, saved) -> None:
        for n, s in saved.items():
            self.units[n].free_state(s)

    # ------------------------------------------------------------------ results
    def _record(self) -> None:
        if not self.record_ports:
            return
        row = []
        by_inst: dict[str, list[int]] = {}
        for i, p in enumerate(self.record_ports):
            by_inst.setdefault(p.instance, []).append(i)
        row = [0.0] * len(self.record_ports)
        for inst, idx in by_inst.items():
            vals = self.units[inst].get([self.record_ports[i].variable for i in idx])
            for i, v in zip(idx, vals):
                row[i] = v
        if self.recording.t and self.recording.t[-1] == self.t:
            self.recording.rows[-1] = row
        else:
            self.recording.t.append(self.t)
            self.recording.rows.append(row)

    def _record_safely(self) -> None:
        try:
            self._record()
        except UnitError:
            pass

    def _check_stop(self) -> bool:
        for sc in self.stop_conditions:
            v = self.units[sc.port.instance].get([sc.port.variable])[0]
            if not (abs(v) <= sc.limit):
                self.status = sc.verdict
                self.message = f"{sc.verdict} at t = {self.t:.9g} s: |{sc.port}| = {abs(v):.6g} > {sc.limit:.6g}"
                self._record_safely()
                return True
        return False


class GaussSeidel(Master):
    """Units step in data-flow order; each takes its sources' newest outputs."""

    def _exchange_step(self, tick: int, ticks: int) -> None:
        for n in self.order:
            if self._due(n, tick):
                h = self.rates[n] * self.base_step * ticks
                self._pull_inputs(n, t_mid=self.start_time + tick * self.base_step + 0.5 * h)
                self._do_step(n, tick, ticks)


class Jacobi(Master):
    """All due units take the values of the previous exchange, then step."""

    def _exchange_step(self, tick: int, ticks: int) -> None:
        due = [n for n in self.order if self._due(n, tick)]
        values = {}
        for n in due:
            h = self.rates[n] * self.base_step * ticks
            values[n] = self._gather(n, self.start_time + tick * self.base_step + 0.5 * h)
        for n in due:
            names, vals = values[n]
            if names:
                self.units[n].set(names, vals)
        for n in due:
            self._do_step(n, tick, ticks)

    def _gather(self, name: str, t_mid: float):
        names, vals = [], []
        for c in self.inputs_of[name]:
            v = self.units[c.src.instance].get([c.src.variable])[0]
            if self.extrapolation:
                v = self._extrapolate(c.src, v, t_mid)
            names.append(c.dst.variable)
            vals.append(v)
        return names, vals


ALGORITHMS = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}
